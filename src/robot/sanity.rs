//! A cheap dynamic check of a robot, run by `flexslew robot check`: a robot file whose
//! numbers are each in range can still describe an arm that no stage can integrate (a link
//! so soft that the full motor torques bend it beyond what Newton's method follows at the
//! planner's step). The check runs what the stages run, briefly:
//!
//! 1. the design model's modes about the maneuver's start (hub and elbow free, Eq. 1
//!    linearized): finite, none negative;
//! 2. the design model (Eq. 1) by Newmark–Newton at the step the planner uses
//!    ([`DESIGN_STEP_S`]) under bang–bang torques at the motors' limits, +τ_max for half of
//!    [`DESIGN_SPAN_S`], then −τ_max (the shape of a minimum-time optimum);
//! 3. the testbed (truth model, servos and sensors), strategy B, for the first
//!    [`TESTBED_SPAN_S`] of a one-second straight-line quintic move along the maneuver.

use super::Robot;
use crate::dynamics::{modes, simulate, ElbowJoint, HubBoundary, NewmarkSettings, State};
use crate::fem::{inverse_kinematics, FeModel};
use crate::testbed::{reference::straight_line_quintic, run_testbed, Strategy, TestbedSettings};

/// Newmark step of the design-model check, s (the planner's is t_f divided by its number
/// of steps).
pub const DESIGN_STEP_S: f64 = 0.005;
/// Span of the design-model check, s.
pub const DESIGN_SPAN_S: f64 = 0.4;
/// Span of the testbed check, s.
pub const TESTBED_SPAN_S: f64 = 0.02;

/// What the dynamic check saw.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DynamicCheck {
    /// The design model's lowest flexible frequencies about the start (hub and elbow
    /// free), Hz (at most four).
    pub frequencies_hz: Vec<f64>,
    /// Newmark steps of the design model under the torque limits.
    pub design_steps: usize,
    /// Control periods of the testbed run.
    pub testbed_periods: usize,
}

/// Why a robot fails the dynamic check: which part and the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("dynamic check, {stage}: {reason}")]
pub struct DynamicCheckError {
    pub stage: &'static str,
    pub reason: String,
}

impl Robot {
    /// The dynamic check of the module doc.
    pub fn dynamic_check(&self) -> Result<DynamicCheck, DynamicCheckError> {
        let fail = |stage, reason: String| DynamicCheckError { stage, reason };
        let m = &self.maneuver;
        let q0 = inverse_kinematics(self, m.start, m.elbow).ok_or_else(|| {
            fail(
                "start",
                "the maneuver's start point is outside the arm's workspace".into(),
            )
        })?;
        let model = FeModel::new(self);
        let stage = "modes of the design model";
        let md = modes(&model, q0[1], HubBoundary::Free, ElbowJoint::Free)
            .map_err(|e| fail(stage, e.to_string()))?;
        if let Some(f) = md.frequencies_hz.iter().find(|f| !f.is_finite()) {
            return Err(fail(stage, format!("a frequency is {f}")));
        }
        let frequencies_hz: Vec<f64> = md
            .frequencies_hz
            .iter()
            .copied()
            .filter(|&f| f > 1e-3)
            .take(4)
            .collect();

        let stage = "design model under the torque limits";
        let settings = NewmarkSettings::default();
        let limit = [self.motors[0].torque_max, self.motors[1].torque_max];
        let torque = |t: f64| {
            let s = if t < 0.5 * DESIGN_SPAN_S { 1.0 } else { -1.0 };
            [s * limit[0], s * limit[1]]
        };
        let h = simulate(
            &model,
            &State::at_rest(0.0, model.undeformed(q0)),
            &torque,
            DESIGN_STEP_S,
            DESIGN_SPAN_S,
            settings,
        )
        .map_err(|e| {
            fail(
                stage,
                format!(
                    "{e}; ±τ_max ({} and {} N·m) bend the arm beyond what the planner can \
                         integrate (links too soft or too light for the motors?)",
                    crate::io::fmt_num(limit[0]),
                    crate::io::fmt_num(limit[1])
                ),
            )
        })?;

        let stage = "testbed (truth model, servos, sensors)";
        let rate = self.sensors.sample_rate_hz;
        let mut tr = straight_line_quintic(self, 1.0, rate.min(1e4))
            .map_err(|e| fail(stage, e.to_string()))?;
        tr.samples.retain(|s| s.t <= TESTBED_SPAN_S + 1e-12);
        let s = TestbedSettings {
            settle_time: 0.0,
            node_log_every: 0,
            ..TestbedSettings::default()
        };
        let run =
            run_testbed(self, &tr, Strategy::B, &s).map_err(|e| fail(stage, e.to_string()))?;
        Ok(DynamicCheck {
            frequencies_hz,
            design_steps: h.len() - 1,
            testbed_periods: run.log.rows.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_arm_passes() {
        let c = Robot::sandia().dynamic_check().unwrap();
        assert_eq!(c.design_steps, 80);
        assert_eq!(c.testbed_periods, 21, "{c:?}");
        // Freeing the hub stiffens the lowest mode against the clamped hub's (3.69 Hz with
        // the elbow free, `dynamics::modes`' tests): the unconstrained arm's first flexible
        // mode lies above it.
        assert!(c.frequencies_hz[0] > 3.69, "{c:?}");
        assert!(c.frequencies_hz.windows(2).all(|w| w[0] <= w[1]), "{c:?}");
    }

    #[test]
    fn a_link_too_soft_for_its_motors_is_rejected() {
        let mut r = Robot::sandia();
        let link = r
            .segments
            .iter()
            .rposition(|s| s.kind == crate::robot::SegmentKind::Link)
            .unwrap();
        // 0.3 mm instead of 1.59 mm thick: EI falls by (0.3/1.59)³.
        r.segments[link].ei *= (0.3f64 / 1.59).powi(3);
        let e = r.dynamic_check().unwrap_err();
        assert_eq!(e.stage, "design model under the torque limits", "{e}");
        assert!(e.to_string().contains("did not converge"), "{e}");
    }
}
