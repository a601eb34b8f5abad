//! `[[point_mass]]` and `[[rotary_inertia]]` at named places or arc lengths.

use super::*;

const PLACES: &str = "\"hub\", \"elbow_inboard\", \"elbow_outboard\", \"tip\"";

fn place(v: &Spanned<RawPlace>, ctx: &Ctx, field: &str, length: f64) -> Result<Place> {
    let accepted = format!(
        "accepted: {PLACES} or an arc length s with 0 ≤ s ≤ {} m",
        short(length)
    );
    match v.get_ref() {
        RawPlace::Named(n) => match n.as_str() {
            "hub" => Ok(Place::Hub),
            "elbow_inboard" => Ok(Place::ElbowInboard),
            "elbow_outboard" => Ok(Place::ElbowOutboard),
            "tip" => Ok(Place::Tip),
            other => Err(ctx.err(
                Some(v.span()),
                field,
                format!("got \"{other}\"; {accepted}"),
            )),
        },
        RawPlace::ArcLength(s) => {
            if s.is_finite() && (0.0..=length).contains(s) {
                Ok(Place::ArcLength(*s))
            } else {
                Err(ctx.err(Some(v.span()), field, format!("got {s} m; {accepted}")))
            }
        }
    }
}

pub(super) fn point_masses(raw: &RawRobot, ctx: &Ctx, length: f64) -> Result<Vec<PointMass>> {
    let Some(list) = &raw.point_mass else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (i, p) in list.get_ref().iter().enumerate() {
        let at = format!("point_mass[{i}]");
        let here = Some(p.span());
        let pm = p.get_ref();
        let place_field = format!("{at}.at");
        let spot = ctx.required(&pm.at, here.clone(), &place_field, PLACES)?;
        out.push(PointMass {
            at: place(spot, ctx, &place_field, length)?,
            mass: ctx.required_number(
                &pm.mass,
                here,
                &format!("{at}.mass"),
                Rule::Positive,
                "kg",
            )?,
        });
    }
    Ok(out)
}

pub(super) fn rotary_inertias(
    raw: &RawRobot,
    ctx: &Ctx,
    length: f64,
) -> Result<Vec<RotaryInertia>> {
    let Some(list) = &raw.rotary_inertia else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (i, r) in list.get_ref().iter().enumerate() {
        let at = format!("rotary_inertia[{i}]");
        let here = Some(r.span());
        let ri = r.get_ref();
        let place_field = format!("{at}.at");
        let spot = ctx.required(&ri.at, here.clone(), &place_field, PLACES)?;
        out.push(RotaryInertia {
            at: place(spot, ctx, &place_field, length)?,
            inertia: ctx.required_number(
                &ri.inertia,
                here,
                &format!("{at}.inertia"),
                Rule::Positive,
                "kg·m²",
            )?,
        });
    }
    Ok(out)
}
