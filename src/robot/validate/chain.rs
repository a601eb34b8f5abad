//! The `[[chain]]`: segments hub to tip (link or bracket, EI directly or E h t³/12) and
//! the one elbow joint.

use super::*;

const KINDS: &str = "\"link\", \"bracket\" or \"joint\"";

/// The `[[chain]]` list: segments and the position of the one elbow joint.
pub(super) fn chain(raw: &RawRobot, ctx: &Ctx) -> Result<(Vec<Segment>, usize)> {
    let chain = ctx.required(
        &raw.chain,
        None,
        "chain",
        "[[chain]] entries from hub to tip (segments and one kind = \"joint\")",
    )?;
    let mut segments = Vec::new();
    let mut joints: Vec<(usize, usize, Range<usize>)> = Vec::new(); // (chain index, segments before, span)
    for (i, entry) in chain.get_ref().iter().enumerate() {
        let at = format!("chain[{i}]");
        let e = entry.get_ref();
        let kind = ctx.required(&e.kind, Some(entry.span()), &format!("{at}.kind"), KINDS)?;
        match kind.get_ref().as_str() {
            "joint" => {
                joint_has_no_segment_fields(e, ctx, &at)?;
                joints.push((i, segments.len(), kind.span()));
            }
            k @ ("link" | "bracket") => {
                let (kind, count) = if k == "link" {
                    let n = segments
                        .iter()
                        .filter(|s: &&Segment| s.kind == SegmentKind::Link);
                    (SegmentKind::Link, n.count())
                } else {
                    let n = segments
                        .iter()
                        .filter(|s: &&Segment| s.kind == SegmentKind::Bracket);
                    (SegmentKind::Bracket, n.count())
                };
                let default_name = format!("{k} {}", count + 1);
                segments.push(segment(entry, ctx, &at, kind, default_name)?);
            }
            other => {
                return Err(ctx.err(
                    Some(kind.span()),
                    format!("{at}.kind"),
                    format!("got \"{other}\"; accepted: {KINDS}"),
                ))
            }
        }
    }
    let total: usize = segments.iter().map(|s| s.elements).sum();
    if total > MAX_ELEMENTS {
        return Err(ctx.err(
            Some(chain.span()),
            "chain",
            format!(
                "the segments have {total} elements in all; accepted: at most {MAX_ELEMENTS} \
                 (the model's matrices are dense)"
            ),
        ));
    }
    let need = "exactly one entry with kind = \"joint\" (the elbow), with at least one \
                segment before and after it";
    match joints.as_slice() {
        [] => Err(ctx.err(
            Some(chain.span()),
            "chain",
            format!("no elbow joint; expected {need}"),
        )),
        [_, (i, _, span), ..] => Err(ctx.err(
            Some(span.clone()),
            format!("chain[{i}].kind"),
            format!("a second joint; expected {need} (flexslew models two-link arms)"),
        )),
        [(i, before, span)] => {
            if *before == 0 {
                Err(ctx.err(
                    Some(span.clone()),
                    format!("chain[{i}].kind"),
                    format!("the joint is at the hub (no segment before it); expected {need}"),
                ))
            } else if *before == segments.len() {
                Err(ctx.err(
                    Some(span.clone()),
                    format!("chain[{i}].kind"),
                    format!("the joint is at the tip (no segment after it); expected {need}"),
                ))
            } else {
                Ok((segments, *before))
            }
        }
    }
}

fn joint_has_no_segment_fields(e: &RawEntry, ctx: &Ctx, at: &str) -> Result<()> {
    let fields: [(&str, Option<Range<usize>>); 7] = [
        ("length", e.length.as_ref().map(|v| v.span())),
        ("ei", e.ei.as_ref().map(|v| v.span())),
        (
            "youngs_modulus",
            e.youngs_modulus.as_ref().map(|v| v.span()),
        ),
        ("height", e.height.as_ref().map(|v| v.span())),
        ("thickness", e.thickness.as_ref().map(|v| v.span())),
        (
            "mass_per_length",
            e.mass_per_length.as_ref().map(|v| v.span()),
        ),
        ("elements", e.elements.as_ref().map(|v| v.span())),
    ];
    for (name, span) in fields {
        if let Some(span) = span {
            return Err(ctx.err(
                Some(span),
                format!("{at}.{name}"),
                "a joint has no length, stiffness, mass or elements; accepted fields of a \
                 joint: kind, name (put its masses in [[point_mass]] / [[rotary_inertia]])",
            ));
        }
    }
    Ok(())
}

fn segment(
    entry: &Spanned<RawEntry>,
    ctx: &Ctx,
    at: &str,
    kind: SegmentKind,
    default_name: String,
) -> Result<Segment> {
    let e = entry.get_ref();
    let here = Some(entry.span());
    let f = |name: &str| format!("{at}.{name}");
    let length = ctx.required_number(&e.length, here.clone(), &f("length"), Rule::Positive, "m")?;
    let mass_per_length = ctx.required_number(
        &e.mass_per_length,
        here.clone(),
        &f("mass_per_length"),
        Rule::Positive,
        "kg/m",
    )?;
    let elements = ctx.integer(
        ctx.required(
            &e.elements,
            here.clone(),
            &f("elements"),
            &format!("an integer from 1 to {MAX_ELEMENTS}"),
        )?,
        &f("elements"),
        1,
        MAX_ELEMENTS as i64,
    )? as usize;
    let plate = [&e.youngs_modulus, &e.height, &e.thickness];
    let ei = match (&e.ei, plate.iter().any(|v| v.is_some())) {
        (Some(ei), false) => ctx.number(ei, &f("ei"), Rule::Positive, "N·m²")?,
        (Some(ei), true) => {
            return Err(ctx.err(
                Some(ei.span()),
                f("ei"),
                "give the stiffness either as ei or as youngs_modulus, height and thickness, \
                 not both",
            ))
        }
        (None, false) => {
            return Err(ctx.err(
                here,
                f("ei"),
                "missing; expected ei (N·m², a finite number > 0), or youngs_modulus (Pa), \
                 height (m) and thickness (m) with EI = E h t³ / 12",
            ))
        }
        (None, true) => {
            let m = ctx.required_number(
                &e.youngs_modulus,
                here.clone(),
                &f("youngs_modulus"),
                Rule::Positive,
                "Pa",
            )?;
            let h =
                ctx.required_number(&e.height, here.clone(), &f("height"), Rule::Positive, "m")?;
            let t = ctx.required_number(
                &e.thickness,
                here.clone(),
                &f("thickness"),
                Rule::Positive,
                "m",
            )?;
            let ei = m * h * t * t * t / 12.0;
            if !(ei.is_finite() && ei > 0.0) {
                return Err(ctx.err(
                    e.youngs_modulus.as_ref().map(|v| v.span()),
                    f("youngs_modulus"),
                    format!(
                        "E h t³ / 12 = {ei} N·m²; accepted: a finite EI > 0 (check the \
                         magnitudes of youngs_modulus, height and thickness)"
                    ),
                ));
            }
            ei
        }
    };
    Ok(Segment {
        kind,
        name: e
            .name
            .as_ref()
            .map_or(default_name, |n| n.get_ref().clone()),
        length,
        ei,
        mass_per_length,
        elements,
    })
}
