//! Every CSV reader accepts finite rows with increasing times, or refuses; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The files are read as UTF-8 text.
    let text = String::from_utf8_lossy(data);
    let o = "fuzz.csv";
    if let Ok(t) = flexslew::dynamics::TorqueTable::from_csv_str(&text, o) {
        assert!(t.t.windows(2).all(|w| w[0] < w[1]));
        assert!(t.at(t.end()).iter().all(|v| v.is_finite()));
    }
    if let Ok(tr) = flexslew::trajectory::Trajectory::from_csv_str(&text, o) {
        assert!(tr.samples.windows(2).all(|w| w[0].t < w[1].t));
    }
    if let Ok(c) = flexslew::commands::JointCommands::from_csv_str(&text, o) {
        assert!(c.samples.windows(2).all(|w| w[0].t < w[1].t));
    }
    let _ = flexslew::testbed::ServoLog::from_csv_str(&text, o);
    let columns = flexslew::identify::LogColumns::for_joint(1);
    let _ = flexslew::identify::ServoLog::from_csv_str(&text, o, &columns);
    let _ = flexslew::report::TestbedLog::from_csv_str(&text, o);
    let _ = flexslew::report::NodeFrames::from_csv_str(&text, o);
});
