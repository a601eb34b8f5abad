//! Subcommands: each parses its arguments, calls the library, prints or writes results.

pub mod common;
pub mod identify;
pub mod modes;
pub mod optimize;
pub mod optimize_summary;
pub mod precompensate;
#[cfg(feature = "plot")]
pub mod report;
pub mod robot;
pub mod run;
pub mod simulate;
pub mod sweep;
pub mod testbed;
