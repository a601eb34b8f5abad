//! Writing a robot back out as a robot file, and validating an in-memory robot by the
//! same rules as a file.

use super::*;
use std::fmt::Write;

/// A float as TOML: shortest round-trip digits, `nan` and `inf` spelled the TOML way.
fn float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{x:?}")
    }
}

/// A string as a TOML basic string.
fn string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn place(p: Place) -> String {
    match p {
        Place::Hub => "\"hub\"".into(),
        Place::ElbowInboard => "\"elbow_inboard\"".into(),
        Place::ElbowOutboard => "\"elbow_outboard\"".into(),
        Place::Tip => "\"tip\"".into(),
        Place::ArcLength(s) => float(s),
    }
}

impl Robot {
    /// This robot as a robot file (every section written out, EI given directly);
    /// [`Robot::from_toml_str`] reads it back to an equal robot.
    pub fn to_toml_string(&self) -> String {
        let mut t = String::new();
        let _ = self.write_toml(&mut t);
        t
    }

    fn write_toml(&self, t: &mut String) -> std::fmt::Result {
        writeln!(t, "name = {}", string(&self.name))?;
        writeln!(t, "design_damping = {}", float(self.damping))?;
        for (i, s) in self.segments.iter().enumerate() {
            if i == self.elbow {
                writeln!(t, "\n[[chain]]\nkind = \"joint\"\nname = \"elbow\"")?;
            }
            let kind = match s.kind {
                SegmentKind::Link => "link",
                SegmentKind::Bracket => "bracket",
            };
            writeln!(
                t,
                "\n[[chain]]\nkind = \"{kind}\"\nname = {}",
                string(&s.name)
            )?;
            writeln!(t, "length = {}\nei = {}", float(s.length), float(s.ei))?;
            writeln!(t, "mass_per_length = {}", float(s.mass_per_length))?;
            writeln!(t, "elements = {}", s.elements)?;
        }
        if self.elbow >= self.segments.len() {
            writeln!(t, "\n[[chain]]\nkind = \"joint\"\nname = \"elbow\"")?;
        }
        for p in &self.point_masses {
            writeln!(
                t,
                "\n[[point_mass]]\nat = {}\nmass = {}",
                place(p.at),
                float(p.mass)
            )?;
        }
        for r in &self.rotary_inertias {
            let (at, j) = (place(r.at), float(r.inertia));
            writeln!(t, "\n[[rotary_inertia]]\nat = {at}\ninertia = {j}")?;
        }
        for (joint, m) in ["hub", "elbow"].iter().zip(&self.motors) {
            writeln!(t, "\n[motor.{joint}]\ntorque_max = {}", float(m.torque_max))?;
            writeln!(t, "rotor_inertia = {}", float(m.rotor_inertia))?;
            writeln!(t, "friction = {}", float(m.friction))?;
            writeln!(t, "planning_fraction = {}", float(m.planning_fraction))?;
        }
        for (joint, s) in ["hub", "elbow"].iter().zip(&self.servos) {
            let (kp, kd) = (float(s.kp), float(s.kd));
            writeln!(t, "\n[servo.{joint}]\nkp = {kp}\nkd = {kd}")?;
        }
        let s = &self.sensors;
        writeln!(
            t,
            "\n[sensors]\nsample_rate_hz = {}",
            float(s.sample_rate_hz)
        )?;
        writeln!(t, "encoder_counts_per_rev = {}", s.encoder_counts_per_rev)?;
        writeln!(t, "tach_bits = {}", s.tach_bits)?;
        writeln!(t, "tach_range = {}", float(s.tach_range))?;
        writeln!(t, "tach_noise_std = {}", float(s.tach_noise_std))?;
        writeln!(t, "tach_filter_hz = {}", float(s.tach_filter_hz))?;
        let tr = &self.truth;
        writeln!(t, "\n[truth]\nelements_per_link = {}", tr.elements_per_link)?;
        writeln!(
            t,
            "damping = {}\nsubsteps = {}",
            float(tr.damping),
            tr.substeps
        )?;
        let pair = |p: [f64; 2]| format!("[{}, {}]", float(p[0]), float(p[1]));
        writeln!(t, "coulomb_friction = {}", pair(tr.coulomb_friction))?;
        writeln!(t, "static_friction = {}", pair(tr.static_friction))?;
        writeln!(t, "amplifier_saturation = {}", tr.amplifier_saturation)?;
        writeln!(t, "link_ei_factor = {}", pair(tr.link_ei_factor))?;
        writeln!(t, "tip_mass_factor = {}", float(tr.tip_mass_factor))?;
        let m = &self.maneuver;
        let pt = |p: [f64; 2]| format!("[{}, {}]", float(p[0]), float(p[1]));
        writeln!(
            t,
            "\n[maneuver]\nstart = {}\nend = {}",
            pt(m.start),
            pt(m.end)
        )?;
        let elbow = match m.elbow {
            ElbowBranch::Positive => "positive",
            ElbowBranch::Negative => "negative",
        };
        writeln!(t, "elbow = \"{elbow}\"")
    }

    /// Check a robot built in code by the rules of a robot file. The error names the field
    /// as in a file (`chain[i]` counts the elbow joint as an entry), without a line.
    pub fn validate(&self) -> Result<(), RobotFileError> {
        Robot::from_toml_str(&self.to_toml_string(), "robot")
            .map(|_| ())
            .map_err(|e| RobotFileError { line: None, ..e })
    }
}
