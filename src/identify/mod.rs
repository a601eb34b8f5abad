//! Identification of a servo-driven joint's input/output operator (Eq. 7, 8).
//!
//! The operator is θ_m/θ_c = K(s + n_0)/(s² + d_1 s + d_0) (Eq. 7, [`TransferFunction`]).
//! Given a command θ_c and a measured angle θ_m on one uniform time base (a [`ServoLog`]),
//! [`identify()`] finds (K, n_0, d_1, d_0) minimizing ∫(θ̃_m − θ_m)² dt, θ̃_m being Eq. (8)
//! simulated exactly (zero-order hold) from the steady state at θ_c(0).
pub mod fit;
pub mod lm;
pub mod log;
pub mod tf;

pub use fit::{identify, Fit, IdentifyError, IdentifySettings, StartKind};
pub use lm::{LmSettings, LmStatus};
pub use log::{LogColumns, LogError, ServoLog};
pub use tf::{Discrete, TfError, TransferFunction, PAPER_HUB_TF};
