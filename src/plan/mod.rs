//! Minimum-time straight-line trajectories (Eq. 2, 3), DESIGN.md section 4.
//!
//! - [`controls`]: τ_i = τ_i,max sin α_i(σ) (Eq. 2) on a knot grid in σ = t/t_f;
//! - [`rigid`]: the rigid two-link arm and inverse kinematics of the undeformed arm;
//! - [`topp`]: the rigid-arm time-optimal bound along the line and the initial guess.

pub mod controls;
pub mod rigid;
pub mod topp;

pub use controls::{Controls, Interpolation};
pub use rigid::{inverse_kinematics, RigidArm};
pub use topp::{time_optimal, RigidOptimum, ToppError};
