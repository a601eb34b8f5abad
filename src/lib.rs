//! flexslew: minimum-time, straight-line tip trajectories for flexible-link robot arms,
//! and servo commands that make the joints follow them.
//!
//! The modules follow the pipeline, stage by stage (the documentation is in the repository's `docs/`):
//! [`robot`] → [`fem`] (Eq. 1) → [`dynamics`] (Newmark-β, modes) → [`plan`] (Eq. 2, 3)
//! → [`testbed`] (Eq. 4–6) → [`identify`] (Eq. 7, 8) → [`precompensate`] (Eq. 9) → [`report`];
//! [`pipeline`] runs them all. The general solver [`rqp`] is re-exported, so its types
//! (e.g. [`rqp::Action`] of the progress callbacks) need no dependency of their own.
//!
//! Features: `plot` (default) draws the report's figures and `report.html`; without it the
//! whole pipeline runs and writes every data file, and [`report`] reads output folders and
//! prints their summary. `cli` (default) builds the `flexslew` binary.

pub mod commands;
pub mod dynamics;
pub mod fem;
pub mod identify;
pub mod io;
pub mod pipeline;
pub mod plan;
pub mod precompensate;
pub mod report;
pub mod robot;
pub mod sweep;
pub mod testbed;
pub mod trajectory;

pub use robot::Robot;
pub use rqp;
