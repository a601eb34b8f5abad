//! Dynamics of the FE model: Newmark-β–Newton integration of Eq. (1) ([`newmark`]),
//! fixed-step simulation with recorded histories ([`mod@simulate`]), torque tables from CSV
//! ([`torque`]) and linearized modes ([`mod@modes`]).

pub mod lu;
pub mod modes;
pub mod newmark;
pub mod simulate;
pub mod torque;

pub use modes::{modes, ElbowJoint, HubBoundary, Modes};
pub use newmark::{Newmark, NewmarkSettings, State, StepStats};
pub use simulate::{simulate, History};
pub use torque::TorqueTable;

/// A failure of the integrator, with where it happened.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    #[error("Newmark step {step} (t = {t:.6} s) did not converge: scaled residual {residual:.3e} after {iterations} Newton iterations (try a smaller time step)")]
    NewmarkNotConverged {
        step: usize,
        t: f64,
        residual: f64,
        iterations: usize,
    },
    #[error("Newmark step {step} (t = {t:.6} s): singular step Jacobian")]
    SingularJacobian { step: usize, t: f64 },
    #[error("the mass matrix is singular (a node with no mass or inertia?)")]
    SingularMass,
    #[error("non-finite value (NaN or inf) in the state, torque or time step at step {step} (t = {t:.6} s)")]
    NonFinite { step: usize, t: f64 },
    #[error("state has {got} entries, the model has {expected} nodes")]
    BadState { expected: usize, got: usize },
    #[error("invalid simulation setting: {0}")]
    Setting(String),
}

#[cfg(test)]
mod tests;
