//! From the robot file as written ([`super::raw`]) to a validated [`Robot`]: every value
//! checked against its accepted range, every error naming the field, its line and what
//! would be accepted.

use super::defaults;
use super::raw::*;
use super::*;
use std::ops::Range;
use toml::Spanned;

/// The most beam elements a model may have (in all, and per segment): M and K are dense.
pub const MAX_ELEMENTS: usize = 1000;
/// The most Newmark sub-steps per control period of the truth model.
pub const MAX_SUBSTEPS: usize = 1000;
/// The highest sample rate accepted, Hz.
pub const MAX_SAMPLE_RATE_HZ: f64 = 1.0e6;
/// Tachometer A/D resolutions accepted, bits.
pub const TACH_BITS: std::ops::RangeInclusive<u32> = 1..=24;

type Result<T> = std::result::Result<T, RobotFileError>;

/// The text being read, for turning spans into line numbers.
pub(super) struct Ctx<'a> {
    pub text: &'a str,
    pub origin: &'a str,
}

/// What a number must be.
#[derive(Clone, Copy)]
enum Rule {
    Positive,
    NonNegative,
}

impl Rule {
    fn accepts(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Rule::Positive => v > 0.0,
                Rule::NonNegative => v >= 0.0,
            }
    }
    fn describe(self) -> &'static str {
        match self {
            Rule::Positive => "a finite number > 0",
            Rule::NonNegative => "a finite number ≥ 0",
        }
    }
}

impl Ctx<'_> {
    /// 1-based line of a byte offset.
    pub fn line_of(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        1 + self.text.as_bytes()[..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
    }

    pub fn err(
        &self,
        span: Option<Range<usize>>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> RobotFileError {
        RobotFileError {
            origin: self.origin.to_owned(),
            line: span.map(|s| self.line_of(s.start)),
            field: field.into(),
            message: message.into(),
        }
    }

    /// A syntax or type error from the TOML reader, with its line and the line's text.
    pub fn toml_error(&self, e: &toml::de::Error) -> RobotFileError {
        let mut message = e.message().trim().replace('\n', "; ");
        if let Some(span) = e.span() {
            let line = self.line_of(span.start);
            if let Some(text) = self.text.lines().nth(line - 1) {
                let text = text.trim();
                if !text.is_empty() {
                    let shown: String = text.chars().take(80).collect();
                    message.push_str(&format!(" (at `{shown}`)"));
                }
            }
        }
        self.err(e.span(), "", message)
    }

    fn required<'v, T>(
        &self,
        v: &'v S<T>,
        parent: Option<Range<usize>>,
        field: &str,
        expected: &str,
    ) -> Result<&'v Spanned<T>> {
        v.as_ref()
            .ok_or_else(|| self.err(parent, field, format!("missing; expected {expected}")))
    }

    fn number(&self, v: &Spanned<f64>, field: &str, rule: Rule, unit: &str) -> Result<f64> {
        let x = *v.get_ref();
        if rule.accepts(x) {
            Ok(x)
        } else {
            Err(self.err(
                Some(v.span()),
                field,
                format!("got {x}; accepted: {} ({unit})", rule.describe()),
            ))
        }
    }

    fn required_number(
        &self,
        v: &S<f64>,
        parent: Option<Range<usize>>,
        field: &str,
        rule: Rule,
        unit: &str,
    ) -> Result<f64> {
        let expected = format!("{} ({unit})", rule.describe());
        self.number(
            self.required(v, parent, field, &expected)?,
            field,
            rule,
            unit,
        )
    }

    fn optional_number(
        &self,
        v: &S<f64>,
        field: &str,
        rule: Rule,
        unit: &str,
        default: f64,
    ) -> Result<f64> {
        v.as_ref()
            .map_or(Ok(default), |v| self.number(v, field, rule, unit))
    }

    fn integer(&self, v: &Spanned<i64>, field: &str, lo: i64, hi: i64) -> Result<i64> {
        let n = *v.get_ref();
        if (lo..=hi).contains(&n) {
            Ok(n)
        } else {
            Err(self.err(
                Some(v.span()),
                field,
                format!("got {n}; accepted: an integer from {lo} to {hi}"),
            ))
        }
    }

    fn optional_integer(
        &self,
        v: &S<i64>,
        field: &str,
        lo: i64,
        hi: i64,
        default: i64,
    ) -> Result<i64> {
        v.as_ref()
            .map_or(Ok(default), |v| self.integer(v, field, lo, hi))
    }
}

/// A length for messages: at most 9 significant digits, no float noise.
fn short(x: f64) -> String {
    format!("{}", format!("{x:.9e}").parse::<f64>().unwrap_or(x))
}

/// Check a parsed file and build the robot.
pub(super) fn robot_from_raw(raw: &RawRobot, ctx: &Ctx) -> Result<Robot> {
    let name = raw
        .name
        .as_ref()
        .map_or_else(|| "unnamed robot".to_owned(), |n| n.get_ref().clone());
    let damping = ctx.optional_number(
        &raw.design_damping,
        "design_damping",
        Rule::NonNegative,
        "s",
        defaults::DESIGN_DAMPING,
    )?;
    let (segments, elbow) = chain(raw, ctx)?;
    let length: f64 = segments.iter().map(|s| s.length).sum();
    let point_masses = point_masses(raw, ctx, length)?;
    let rotary_inertias = rotary_inertias(raw, ctx, length)?;
    let motors = motors(raw, ctx)?;
    let servos = servos(raw, ctx)?;
    let sensors = sensors(raw, ctx)?;
    let truth = truth(raw, ctx, &segments)?;
    let inboard: f64 = segments[..elbow].iter().map(|s| s.length).sum();
    let outboard: f64 = segments[elbow..].iter().map(|s| s.length).sum();
    let maneuver = maneuver(raw, ctx, inboard, outboard)?;
    Ok(Robot {
        name,
        segments,
        elbow,
        point_masses,
        rotary_inertias,
        damping,
        motors,
        servos,
        sensors,
        truth,
        maneuver,
    })
}

const KINDS: &str = "\"link\", \"bracket\" or \"joint\"";

/// The `[[chain]]` list: segments and the position of the one elbow joint.
fn chain(raw: &RawRobot, ctx: &Ctx) -> Result<(Vec<Segment>, usize)> {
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

fn point_masses(raw: &RawRobot, ctx: &Ctx, length: f64) -> Result<Vec<PointMass>> {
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

fn rotary_inertias(raw: &RawRobot, ctx: &Ctx, length: f64) -> Result<Vec<RotaryInertia>> {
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

const JOINTS: [&str; 2] = ["hub", "elbow"];

fn motors(raw: &RawRobot, ctx: &Ctx) -> Result<[Motor; 2]> {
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

fn servos(raw: &RawRobot, ctx: &Ctx) -> Result<[Servo; 2]> {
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
                Rule::NonNegative,
                "N·m/rad",
                out[j].kp,
            )?;
            out[j].kd = ctx.optional_number(
                &s.kd,
                &format!("{at}.kd"),
                Rule::NonNegative,
                "N·m·s/rad",
                out[j].kd,
            )?;
        }
    }
    Ok(out)
}

fn sensors(raw: &RawRobot, ctx: &Ctx) -> Result<Sensors> {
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
    if sample_rate_hz > MAX_SAMPLE_RATE_HZ {
        let span = s.sample_rate_hz.as_ref().map(|v| v.span());
        return Err(ctx.err(
            span,
            "sensors.sample_rate_hz",
            format!("got {sample_rate_hz}; accepted: 0 < rate ≤ {MAX_SAMPLE_RATE_HZ} Hz"),
        ));
    }
    let filter_max = sample_rate_hz / std::f64::consts::PI;
    let tach_filter_hz = ctx.optional_number(
        &s.tach_filter_hz,
        "sensors.tach_filter_hz",
        Rule::Positive,
        "Hz",
        d.tach_filter_hz,
    )?;
    if tach_filter_hz >= filter_max {
        let span = s.tach_filter_hz.as_ref().map(|v| v.span());
        return Err(ctx.err(
            span,
            "sensors.tach_filter_hz",
            format!(
                "got {tach_filter_hz}; accepted: 0 < corner < sample_rate_hz/π = {filter_max:.4} Hz \
                 (the Euler low-pass is unstable above it)"
            ),
        ));
    }
    Ok(Sensors {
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
    })
}

fn truth(raw: &RawRobot, ctx: &Ctx, segments: &[Segment]) -> Result<TruthModel> {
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

fn maneuver(raw: &RawRobot, ctx: &Ctx, inboard: f64, outboard: f64) -> Result<Maneuver> {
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
