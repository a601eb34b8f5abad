//! Running the flexslew binary in the end-to-end tests.
#![allow(dead_code)]

use std::process::{Command, Output};

/// `flexslew ARGS`, its output captured.
pub fn flexslew(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexslew"))
        .args(args)
        .output()
        .expect("the flexslew binary runs")
}

/// The one JSON object a successful run printed on stdout.
pub fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}
