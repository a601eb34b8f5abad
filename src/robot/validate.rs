//! From the robot file as written (`super::raw`) to a validated [`Robot`]: every value
//! checked against its accepted range, every error naming the field, its line and what
//! would be accepted.

use super::defaults;
use super::raw::*;
use super::*;
use std::ops::Range;
use toml::Spanned;

mod chain;
mod hardware;
mod maneuver;
mod places;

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

/// The largest plausible value of a quantity in `unit`: far beyond any arm this model
/// describes, so that a typo (a payload of 1e12 kg) is an error, not a run.
pub fn plausible_max(unit: &str) -> f64 {
    match unit {
        "m" => 100.0,
        "kg" | "kg/m" | "kg·m²" => 1e4,
        "N·m²" => 1e12,
        "Pa" => 1e13,
        "N·m" => 1e5,
        "N·m/rad" => 1e7,
        "N·m·s/rad" => 1e6,
        "s" => 1.0,
        "Hz" => MAX_SAMPLE_RATE_HZ,
        "rad/s" => 1e5,
        _ => f64::MAX,
    }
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
        let max = plausible_max(unit);
        if rule.accepts(x) && x <= max {
            Ok(x)
        } else {
            let bound = if max < f64::MAX {
                format!(", at most {} {unit}", crate::io::fmt_num(max))
            } else {
                String::new()
            };
            Err(self.err(
                Some(v.span()),
                field,
                format!(
                    "got {}; accepted: {} ({unit}){bound}",
                    crate::io::fmt_num(x),
                    rule.describe()
                ),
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
        defaults::MODEL_DAMPING,
    )?;
    let (segments, elbow) = chain::chain(raw, ctx)?;
    let length: f64 = segments.iter().map(|s| s.length).sum();
    let point_masses = places::point_masses(raw, ctx, length)?;
    let rotary_inertias = places::rotary_inertias(raw, ctx, length)?;
    let motors = hardware::motors(raw, ctx)?;
    let servos = hardware::servos(raw, ctx)?;
    let sensors = hardware::sensors(raw, ctx)?;
    let truth = hardware::truth(raw, ctx, &segments)?;
    let inboard: f64 = segments[..elbow].iter().map(|s| s.length).sum();
    let outboard: f64 = segments[elbow..].iter().map(|s| s.length).sum();
    let maneuver = maneuver::maneuver(raw, ctx, inboard, outboard)?;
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
