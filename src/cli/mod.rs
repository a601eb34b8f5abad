//! Subcommands: each parses its arguments, calls the library, prints or writes results.

pub mod common;
pub mod modes;
pub mod robot;
pub mod simulate;
