//! `[maneuver]`: the tip's straight line, checked against the arm's reach.

use super::*;

fn point(v: &Spanned<Vec<f64>>, ctx: &Ctx, field: &str) -> Result<[f64; 2]> {
    match v.get_ref().as_slice() {
        &[x, y] if x.is_finite() && y.is_finite() => Ok([x, y]),
        other => Err(ctx.err(
            Some(v.span()),
            field,
            format!("got {other:?}; accepted: [x, y], two finite numbers (m)"),
        )),
    }
}

pub(super) fn maneuver(raw: &RawRobot, ctx: &Ctx, inboard: f64, outboard: f64) -> Result<Maneuver> {
    let Some(section) = &raw.maneuver else {
        return Ok(Maneuver::default());
    };
    let m = section.get_ref();
    let here = Some(section.span());
    let expected = "[x, y], the tip point in m";
    let start = point(
        ctx.required(&m.start, here.clone(), "maneuver.start", expected)?,
        ctx,
        "maneuver.start",
    )?;
    let end = point(
        ctx.required(&m.end, here.clone(), "maneuver.end", expected)?,
        ctx,
        "maneuver.end",
    )?;
    let elbow = match &m.elbow {
        None => defaults::ELBOW_BRANCH,
        Some(e) => match e.get_ref().as_str() {
            "positive" => ElbowBranch::Positive,
            "negative" => ElbowBranch::Negative,
            other => {
                return Err(ctx.err(
                    Some(e.span()),
                    "maneuver.elbow",
                    format!("got \"{other}\"; accepted: \"positive\" (q2 > 0) or \"negative\""),
                ))
            }
        },
    };
    let (inner, outer) = ((inboard - outboard).abs(), inboard + outboard);
    let reach = format!("the arm reaches distances strictly between {inner:.4} and {outer:.4} m");
    for (p, name, v) in [(start, "start", &m.start), (end, "end", &m.end)] {
        let r = p[0].hypot(p[1]);
        if !(r > inner && r < outer) {
            return Err(ctx.err(
                v.as_ref().map(|v| v.span()),
                format!("maneuver.{name}"),
                format!("({}, {}) is {r:.4} m from the hub; {reach}", p[0], p[1]),
            ));
        }
    }
    let d = [end[0] - start[0], end[1] - start[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    if len2 == 0.0 {
        return Err(ctx.err(
            m.end.as_ref().map(|v| v.span()),
            "maneuver.end",
            "equals maneuver.start; accepted: a point other than the start",
        ));
    }
    // Closest point of the line segment to the hub.
    let u = (-(start[0] * d[0] + start[1] * d[1]) / len2).clamp(0.0, 1.0);
    let closest = (start[0] + u * d[0]).hypot(start[1] + u * d[1]);
    if closest <= inner {
        return Err(ctx.err(
            here,
            "maneuver",
            format!("the line from start to end passes {closest:.4} m from the hub; {reach}"),
        ));
    }
    Ok(Maneuver { start, end, elbow })
}
