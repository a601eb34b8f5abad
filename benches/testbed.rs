//! One testbed run of a 0.9 s straight-line maneuver plus 2 s of settling on the default
//! robot's 8-element truth model (4 Newmark sub-steps per 1 ms period), strategies A and B.
//! Target: ≤ 50 ms per run (≥ 60× real time).

use criterion::{criterion_group, criterion_main, Criterion};
use flexslew::testbed::reference::straight_line_quintic;
use flexslew::testbed::{run_testbed, Strategy, TestbedSettings};
use flexslew::Robot;
use std::hint::black_box;

fn testbed_run(c: &mut Criterion) {
    let robot = Robot::sandia();
    let tr = straight_line_quintic(&robot, 0.9, 1000.0).unwrap();
    let settings = TestbedSettings::default();
    let mut g = c.benchmark_group("testbed");
    g.sample_size(20);
    for (name, strategy) in [
        ("strategy_A_0.9s+2s", Strategy::A),
        ("strategy_B_0.9s+2s", Strategy::B),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| run_testbed(black_box(&robot), &tr, strategy.clone(), &settings).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, testbed_run);
criterion_main!(benches);
