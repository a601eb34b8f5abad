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
        };
    }
    Ok(out)
}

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
    Ok(TruthModel {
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
