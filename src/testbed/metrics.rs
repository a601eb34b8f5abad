//! The figures of merit of a testbed run (the paper's Fig. 7, 11, 12),
//! all read from the 1 kHz log:
//!
//! - maximum and RMS perpendicular distance of the true tip from the line AB on [0, t_f]
//!   (RMS over the log samples in that window);
//! - tip position error |r_tip(t_f) − B| (the log interpolated linearly at t_f);
//! - residual vibration: max |r_tip − B| over [t_f, t_f + settle];
//! - maximum joint tracking error per joint on [0, t_f], degrees, of the encoder angle (as
//!   the paper's Fig. 11, 12) or of the true angle (a setting), against the optimal q*;
//! - saturation time per joint: control periods whose commanded torque exceeded τ_max
//!   (and was clipped), times the period, over the whole run.

use super::log::ServoLog;
use super::servo::{trajectory_at, Cursor};
use crate::robot::Maneuver;
use crate::trajectory::Trajectory;

/// Which joint angle the tracking error is measured with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JointAngleSource {
    /// The encoder reading (what the hardware sees; the paper's Fig. 11, 12). The default.
    #[default]
    Encoder,
    /// The true joint angle of the truth model.
    True,
}

/// The figures of merit of one run; field names are the JSON keys.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TestbedMetrics {
    /// Maximum perpendicular tip deviation from the line AB on [0, t_f], m.
    pub max_tip_deviation_m: f64,
    /// RMS perpendicular tip deviation on [0, t_f], m.
    pub rms_tip_deviation_m: f64,
    /// Tip distance from B at t_f, m.
    pub final_tip_error_m: f64,
    /// Maximum tip distance from B over [t_f, t_f + settle], m.
    pub residual_vibration_m: f64,
    /// Maximum |q_j − q*_j| on [0, t_f], degrees.
    pub max_joint_error_deg: [f64; 2],
    /// Time with the commanded torque clipped at ±τ_max, s.
    pub saturation_s: [f64; 2],
}

impl TestbedMetrics {
    /// The metrics as JSON keys and values, for the check of every output.
    pub fn values(&self) -> [(&'static str, f64); 8] {
        [
            ("max_tip_deviation_m", self.max_tip_deviation_m),
            ("rms_tip_deviation_m", self.rms_tip_deviation_m),
            ("final_tip_error_m", self.final_tip_error_m),
            ("residual_vibration_m", self.residual_vibration_m),
            ("max_joint_error_deg[0]", self.max_joint_error_deg[0]),
            ("max_joint_error_deg[1]", self.max_joint_error_deg[1]),
            ("saturation_s[0]", self.saturation_s[0]),
            ("saturation_s[1]", self.saturation_s[1]),
        ]
    }
}

/// Compute the metrics of `log` against the optimal `reference` and the maneuver's line.
pub fn compute_metrics(
    log: &ServoLog,
    reference: &Trajectory,
    maneuver: &Maneuver,
    t_f: f64,
    saturated_periods: [usize; 2],
    dt: f64,
    source: JointAngleSource,
) -> TestbedMetrics {
    let (a, b) = (maneuver.start, maneuver.end);
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    let u = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
    let eps = 1e-9 * dt;
    let (mut max_d, mut sum_d2, mut n) = (0.0f64, 0.0, 0usize);
    let mut joint = [0.0f64; 2];
    let mut residual = 0.0f64;
    let mut cursor = Cursor::default();
    for r in &log.rows {
        let dist_b = (r.tip_x - b[0]).hypot(r.tip_y - b[1]);
        if r.t >= t_f - eps {
            residual = residual.max(dist_b);
        }
        if r.t > t_f + eps {
            continue;
        }
        let d = ((r.tip_x - a[0]) * u[1] - (r.tip_y - a[1]) * u[0]).abs();
        max_d = max_d.max(d);
        sum_d2 += d * d;
        n += 1;
        let (q_ref, _) = trajectory_at(reference, &mut cursor, r.t);
        let q = match source {
            JointAngleSource::Encoder => [r.q1_enc, r.q2_enc],
            JointAngleSource::True => [r.q1_true, r.q2_true],
        };
        for j in 0..2 {
            joint[j] = joint[j].max((q[j] - q_ref[2 * j]).abs().to_degrees());
        }
    }
    TestbedMetrics {
        max_tip_deviation_m: max_d,
        rms_tip_deviation_m: if n > 0 {
            (sum_d2 / n as f64).sqrt()
        } else {
            0.0
        },
        final_tip_error_m: {
            let p = tip_at(log, t_f);
            (p[0] - b[0]).hypot(p[1] - b[1])
        },
        residual_vibration_m: residual,
        max_joint_error_deg: joint,
        saturation_s: [
            saturated_periods[0] as f64 * dt,
            saturated_periods[1] as f64 * dt,
        ],
    }
}

/// The logged tip at time `t`, interpolated linearly (the end rows outside the log; the
/// origin for an empty log).
fn tip_at(log: &ServoLog, t: f64) -> [f64; 2] {
    let r = &log.rows;
    let i = r.partition_point(|x| x.t < t);
    if r.is_empty() {
        return [0.0; 2];
    }
    if i == r.len() || i == 0 {
        let x = r[i.min(r.len() - 1)];
        return [x.tip_x, x.tip_y];
    }
    let (p, q) = (r[i - 1], r[i]);
    let w = (t - p.t) / (q.t - p.t);
    [
        p.tip_x + w * (q.tip_x - p.tip_x),
        p.tip_y + w * (q.tip_y - p.tip_y),
    ]
}
