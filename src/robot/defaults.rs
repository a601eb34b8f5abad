//! The defaults of the optional parts of a robot file (servos, sensors, truth model), each stated
//! once here. The embedded default file (`default.toml`) repeats them as documentation;
//! a test checks that it agrees with this module.

use super::{ElbowBranch, Maneuver, Sensors, Servo, TruthModel};

/// Design-model bending damping η, s: 0, the optimizer's model is undamped as in the paper.
pub const MODEL_DAMPING: f64 = 0.0;

/// Motor rotor inertia J_m of the hub and elbow motors, kg·m² (assumed, not in the paper).
pub const ROTOR_INERTIA: [f64; 2] = [0.003, 0.0005];

/// Motor viscous friction B_m of the hub and elbow motors, N·m·s/rad (assumed, not in the paper).
pub const FRICTION: [f64; 2] = [0.05, 0.02];

/// Share of τ_max the optimizer plans with (hub, elbow); the rest is the servos' headroom
/// (chosen from whole-pipeline measurements, `docs/testbed.md`, "Torque headroom").
pub const PLANNING_FRACTION: [f64; 2] = [0.9, 0.9];

/// PD servo gains (Eq. 5) of the hub and elbow (assumed, not in the paper):
/// hub K_p = 300 N·m/rad, K_D = 27 N·m·s/rad; elbow K_p = 27, K_D = 2.4: 2.5 Hz loops with
/// damping ratio 0.7 on the default arm's rigid inertias (`docs/testbed.md`, "Choosing the
/// servo gains").
pub const SERVOS: [Servo; 2] = [
    Servo {
        kp: 300.0,
        kd: 27.0,
    },
    Servo { kp: 27.0, kd: 2.4 },
];

/// The elbow branch when a `[maneuver]` section leaves it out: q2 > 0.
pub const ELBOW_BRANCH: ElbowBranch = ElbowBranch::Positive;

impl Default for Sensors {
    /// The paper's control computer: 1000 Hz, 4096-count encoders, 12-bit tachometer A/D,
    /// 100 Hz Euler low-pass; assumed: ±10 rad/s A/D range, 0.002 rad/s noise.
    fn default() -> Self {
        Sensors {
            sample_rate_hz: 1000.0,
            encoder_counts_per_rev: 4096,
            tach_bits: 12,
            tach_range: 10.0,
            tach_noise_std: 0.002,
            tach_filter_hz: 100.0,
        }
    }
}

impl Default for TruthModel {
    /// Assumed: 8 elements per flexible link, η = 0.002 s, 4 Newmark sub-steps per 1 ms;
    /// Coulomb friction 0.15 N·m (hub) and 0.02 N·m (elbow), static friction 0.20 N·m and
    /// 0.03 N·m; amplifiers saturating at ±τ_max; link EI 0.97 (inboard) and 1.04
    /// (outboard) of the design's; tip mass 1.1 of the design's (0.11 kg against 0.1 kg).
    fn default() -> Self {
        TruthModel {
            elements_per_link: 8,
            damping: 0.002,
            substeps: 4,
            coulomb_friction: [0.15, 0.02],
            static_friction: [0.20, 0.03],
            amplifier_saturation: true,
            link_ei_factor: [0.97, 1.04],
            tip_mass_factor: 1.1,
        }
    }
}

impl TruthModel {
    /// The truth model without imperfections: no joint friction, amplifiers saturating at
    /// ±τ_max (a physical limit, kept), no parameter error; mesh, damping and sub-steps
    /// as [`TruthModel::default`].
    pub fn ideal() -> Self {
        TruthModel {
            coulomb_friction: [0.0; 2],
            static_friction: [0.0; 2],
            link_ei_factor: [1.0; 2],
            tip_mass_factor: 1.0,
            ..TruthModel::default()
        }
    }
}

impl Default for Maneuver {
    /// Assumed (not in the paper): tip from (0.8, −0.5) m to (0.8, +0.5) m, elbow q2 > 0.
    fn default() -> Self {
        Maneuver {
            start: [0.8, -0.5],
            end: [0.8, 0.5],
            elbow: ELBOW_BRANCH,
        }
    }
}
