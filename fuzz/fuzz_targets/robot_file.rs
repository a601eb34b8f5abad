//! A robot file is accepted or refused, never a panic; an accepted one builds its model.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(robot) = flexslew::Robot::from_toml_str(text, "fuzz.toml") {
        let _ = robot.validate();
        let model = flexslew::fem::FeModel::new(&robot);
        assert!(model.node_s.iter().all(|s| s.is_finite()));
    }
});
