//! Identification of a servo-driven joint's input/output operator (Eq. 7, 8).
//!
//! The operator is θ_m/θ_c = K(s + n_0)/(s² + d_1 s + d_0) (Eq. 7, [`TransferFunction`]).
//! Given a command θ_c and a measured angle θ_m on one uniform time base (a [`ServoLog`]),
//! [`identify()`] finds (K, n_0, d_1, d_0) minimizing ∫(θ̃_m − θ_m)² dt, θ̃_m being Eq. (8)
//! simulated exactly (zero-order hold) from the steady state at θ_c(0).
//!
//! ```
//! use flexslew::identify::{identify, IdentifySettings, ServoLog, TransferFunction};
//! let truth = TransferFunction { k: 2.19, n0: 10.0, d1: 2.23, d0: 21.9 };
//! let t: Vec<f64> = (0..1201).map(|i| i as f64 * 1e-3).collect();
//! let u: Vec<f64> = t.iter().map(|&t| (t / 0.9).min(1.0)).collect(); // a ramp and hold
//! let y = truth.simulate(1e-3, &u).unwrap(); // Eq. (8), exact ZOH
//! let log = ServoLog::new(t, u, y, "synthetic").unwrap();
//! let fit = identify(&log, &IdentifySettings::default()).unwrap();
//! assert!((fit.tf.n0 / truth.n0 - 1.0).abs() < 1e-6);
//! println!("poles {:?}, zero {}, DC gain {}, R² {}", fit.poles, fit.zero, fit.dc_gain, fit.r2);
//! ```
pub mod fit;
pub mod lm;
pub mod load;
pub mod log;
pub mod tf;

pub use fit::{identify, search_box, Fit, FitStatus, IdentifyError, IdentifySettings, StartKind};
pub use lm::{LmSettings, LmStatus};
pub use load::{identify_with_load, LoadFit, LoadOperator};
pub use log::{LogColumns, LogError, ServoLog};
pub use tf::{Discrete, TfError, TransferFunction, PAPER_HUB_TF};
