//! flexslew: minimum-time, straight-line tip trajectories for flexible-link robot arms,
//! and servo commands that make the joints follow them.
//!
//! The modules follow the pipeline (the documentation is in the repository's `docs/`):
//! [`robot`] → [`fem`] (Eq. 1) → [`dynamics`] (Newmark-β, modes) → [`plan`] (Eq. 2, 3)
//! → [`testbed`] (Eq. 4–6) → [`identify`] (Eq. 7, 8) → [`precompensate`] (Eq. 9) → [`report`].

pub mod commands;
pub mod dynamics;
pub mod fem;
pub mod identify;
pub mod io;
#[cfg(feature = "plot")]
pub mod pipeline;
pub mod plan;
pub mod precompensate;
#[cfg(feature = "plot")]
pub mod report;
pub mod robot;
pub mod testbed;
pub mod trajectory;

pub use robot::Robot;
