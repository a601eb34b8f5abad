//! `[motor.*]` (Eq. 4), `[servo.*]` (Eq. 5), `[sensors]` and `[truth]` (the testbed).

use super::*;

const JOINTS: [&str; 2] = ["hub", "elbow"];

pub(super) fn motors(raw: &RawRobot, ctx: &Ctx) -> Result<[Motor; 2]> {
    let section = ctx.required(
        &raw.motor,
        None,
        "motor",
        "[motor.hub] and [motor.elbow], each with torque_max (N·m)",
    )?;
    let mut out = [Motor {
        torque_max: 0.0,
        rotor_inertia: 0.0,
        friction: 0.0,
        planning_fraction: 1.0,
    }; 2];
    for (j, joint) in JOINTS.iter().enumerate() {
        let at = format!("motor.{joint}");
        let raw_motor = match j {
            0 => &section.get_ref().hub,
            _ => &section.get_ref().elbow,
        };
        let m = ctx.required(
            raw_motor,
            Some(section.span()),
            &at,
            &format!("[{at}] with torque_max (N·m)"),
        )?;
        let here = Some(m.span());
        let m = m.get_ref();
        out[j] = Motor {
            torque_max: ctx.required_number(
                &m.torque_max,
                here,
                &format!("{at}.torque_max"),
                Rule::Positive,
                "N·m",
            )?,
            rotor_inertia: ctx.optional_number(
                &m.rotor_inertia,
                &format!("{at}.rotor_inertia"),
                Rule::NonNegative,
                "kg·m²",
                defaults::ROTOR_INERTIA[j],
            )?,
            friction: ctx.optional_number(
                &m.friction,
                &format!("{at}.friction"),
                Rule::NonNegative,
                "N·m·s/rad",
                defaults::FRICTION[j],
            )?,
            planning_fraction: planning_fraction(ctx, &m.planning_fraction, &at, j)?,
        };
    }
    Ok(out)
}

/// `motor.*.planning_fraction`: in (0, 1].
fn planning_fraction(ctx: &Ctx, v: &S<f64>, at: &str, j: usize) -> Result<f64> {
    let Some(v) = v else {
        return Ok(defaults::PLANNING_FRACTION[j]);
    };
    let x = *v.get_ref();
    if x > 0.0 && x <= 1.0 {
        Ok(x)
    } else {
        Err(ctx.err(
            Some(v.span()),
            format!("{at}.planning_fraction"),
            format!(
                "got {}; accepted: a fraction in (0, 1] of torque_max (the optimizer plans \
                 at torque_max × planning_fraction; 1: no headroom)",
                crate::io::fmt_num(x)
            ),
        ))
    }
}

/// A pair of numbers (`names` says which: "[hub, elbow]"), each in [lo, hi].
#[allow(clippy::too_many_arguments)]
fn pair(
    ctx: &Ctx,
    v: &S<Vec<f64>>,
    parent: Option<Range<usize>>,
    field: &str,
    names: &str,
    (lo, hi): (f64, f64),
    what: &str,
    default: [f64; 2],
) -> Result<[f64; 2]> {
    let Some(v) = v else {
        return Ok(default);
    };
    let span = Some(v.span()).or(parent);
    let accepted = format!(
        "two numbers {names}, each from {} to {} {what}",
        crate::io::fmt_num(lo),
        crate::io::fmt_num(hi)
    );
    let x = v.get_ref();
    if x.len() != 2 {
        return Err(ctx.err(
            span,
            field,
            format!("got {} values; accepted: {accepted}", x.len()),
        ));
    }
    for (i, &xi) in x.iter().enumerate() {
        if !(xi >= lo && xi <= hi) {
            return Err(ctx.err(
                span,
                format!("{field}[{i}]"),
                format!("got {}; accepted: {accepted}", crate::io::fmt_num(xi)),
            ));
        }
    }
    Ok([x[0], x[1]])
}

/// The accepted range of the truth model's parameter-error factors (EI, tip mass).
pub const FACTOR_RANGE: (f64, f64) = (0.1, 10.0);

pub(super) fn servos(raw: &RawRobot, ctx: &Ctx) -> Result<[Servo; 2]> {
    let mut out = defaults::SERVOS;
    let Some(section) = &raw.servo else {
        return Ok(out);
    };
    for (j, joint) in JOINTS.iter().enumerate() {
        let raw_servo = match j {
            0 => &section.get_ref().hub,
            _ => &section.get_ref().elbow,
        };
        if let Some(s) = raw_servo {
            let s = s.get_ref();
            let at = format!("servo.{joint}");
            out[j].kp = ctx.optional_number(
                &s.kp,
                &format!("{at}.kp"),
                Rule::Positive,
                "N·m/rad",
                out[j].kp,
            )?;
            out[j].kd = ctx.optional_number(
                &s.kd,
                &format!("{at}.kd"),
                Rule::Positive,
                "N·m·s/rad",
                out[j].kd,
            )?;
        }
    }
    Ok(out)
}

pub(super) fn sensors(raw: &RawRobot, ctx: &Ctx) -> Result<Sensors> {
    let d = Sensors::default();
    let Some(section) = &raw.sensors else {
        return Ok(d);
    };
    let s = section.get_ref();
    let sample_rate_hz = ctx.optional_number(
        &s.sample_rate_hz,
        "sensors.sample_rate_hz",
        Rule::Positive,
        "Hz",
        d.sample_rate_hz,
    )?;
    let tach_filter_hz = ctx.optional_number(
        &s.tach_filter_hz,
        "sensors.tach_filter_hz",
        Rule::Positive,
        "Hz",
        d.tach_filter_hz,
    )?;
    let sensors = Sensors {
        sample_rate_hz,
        encoder_counts_per_rev: ctx.optional_integer(
            &s.encoder_counts_per_rev,
            "sensors.encoder_counts_per_rev",
            2,
            u32::MAX as i64,
            d.encoder_counts_per_rev as i64,
        )? as u32,
        tach_bits: ctx.optional_integer(
            &s.tach_bits,
            "sensors.tach_bits",
            *TACH_BITS.start() as i64,
            *TACH_BITS.end() as i64,
            d.tach_bits as i64,
        )? as u32,
        tach_range: ctx.optional_number(
            &s.tach_range,
            "sensors.tach_range",
            Rule::Positive,
            "rad/s",
            d.tach_range,
        )?,
        tach_noise_std: ctx.optional_number(
            &s.tach_noise_std,
            "sensors.tach_noise_std",
            Rule::NonNegative,
            "rad/s",
            d.tach_noise_std,
        )?,
        tach_filter_hz,
    };
    // The rules between fields are the ones every stage applies (`Sensors::validate`).
    sensors.validate().map_err(|e| {
        let span = match e.field.as_str() {
            "sensors.sample_rate_hz" => s.sample_rate_hz.as_ref().map(|v| v.span()),
            "sensors.tach_noise_std" => s.tach_noise_std.as_ref().map(|v| v.span()),
            "sensors.tach_range" => s.tach_range.as_ref().map(|v| v.span()),
            _ => s.tach_filter_hz.as_ref().map(|v| v.span()),
        };
        ctx.err(
            span.or(Some(section.span())),
            e.field.clone(),
            format!("got {}; accepted: {}", e.value, e.accepted),
        )
    })?;
    Ok(sensors)
}

pub(super) fn truth(raw: &RawRobot, ctx: &Ctx, segments: &[Segment]) -> Result<TruthModel> {
    let d = TruthModel::default();
    let Some(section) = &raw.truth else {
        return Ok(d);
    };
    let t = section.get_ref();
    let elements_per_link = ctx.optional_integer(
        &t.elements_per_link,
        "truth.elements_per_link",
        1,
        MAX_ELEMENTS as i64,
        d.elements_per_link as i64,
    )? as usize;
    let total: usize = segments
        .iter()
        .map(|s| match s.kind {
            SegmentKind::Link => elements_per_link,
            SegmentKind::Bracket => s.elements,
        })
        .sum();
    if total > MAX_ELEMENTS {
        let span = t.elements_per_link.as_ref().map(|v| v.span());
        return Err(ctx.err(
            span,
            "truth.elements_per_link",
            format!(
                "{elements_per_link} elements per link make a truth model of {total} elements; \
                 accepted: at most {MAX_ELEMENTS} in all"
            ),
        ));
    }
    let here = Some(section.span());
    let n_m = plausible_max("N·m");
    let coulomb_friction = pair(
        ctx,
        &t.coulomb_friction,
        here.clone(),
        "truth.coulomb_friction",
        "[hub, elbow]",
        (0.0, n_m),
        "N·m (0: none)",
        d.coulomb_friction,
    )?;
    let static_friction = pair(
        ctx,
        &t.static_friction,
        here.clone(),
        "truth.static_friction",
        "[hub, elbow]",
        (0.0, n_m),
        "N·m, at least truth.coulomb_friction",
        d.static_friction,
    )?;
    for j in 0..2 {
        if static_friction[j] < coulomb_friction[j] {
            let span = t
                .static_friction
                .as_ref()
                .or(t.coulomb_friction.as_ref())
                .map(|v| v.span());
            return Err(ctx.err(
                span.or(here),
                format!("truth.static_friction[{j}]"),
                format!(
                    "got {} N·m below the Coulomb friction {} N·m of the {} joint; accepted: \
                     static (breakaway) friction at least the Coulomb (sliding) level",
                    crate::io::fmt_num(static_friction[j]),
                    crate::io::fmt_num(coulomb_friction[j]),
                    JOINTS[j]
                ),
            ));
        }
    }
    let link_ei_factor = pair(
        ctx,
        &t.link_ei_factor,
        here.clone(),
        "truth.link_ei_factor",
        "[inboard, outboard]",
        FACTOR_RANGE,
        "(truth EI / design EI of the links inboard and outboard of the elbow; 1: no error)",
        d.link_ei_factor,
    )?;
    let tip_mass_factor = match &t.tip_mass_factor {
        None => d.tip_mass_factor,
        Some(v) => {
            let x = *v.get_ref();
            let (lo, hi) = (0.0, FACTOR_RANGE.1);
            if !(x >= lo && x <= hi) {
                return Err(ctx.err(
                    Some(v.span()),
                    "truth.tip_mass_factor",
                    format!(
                        "got {}; accepted: a factor from {} to {} (truth tip mass / design tip \
                         mass; 1: no error)",
                        crate::io::fmt_num(x),
                        crate::io::fmt_num(lo),
                        crate::io::fmt_num(hi)
                    ),
                ));
            }
            x
        }
    };
    Ok(TruthModel {
        coulomb_friction,
        static_friction,
        amplifier_saturation: t
            .amplifier_saturation
            .as_ref()
            .map_or(d.amplifier_saturation, |v| *v.get_ref()),
        link_ei_factor,
        tip_mass_factor,
        elements_per_link,
        damping: ctx.optional_number(
            &t.damping,
            "truth.damping",
            Rule::NonNegative,
            "s",
            d.damping,
        )?,
        substeps: ctx.optional_integer(
            &t.substeps,
            "truth.substeps",
            1,
            MAX_SUBSTEPS as i64,
            d.substeps as i64,
        )? as usize,
    })
}
