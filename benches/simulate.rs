//! Simulating the design model (11 nodes) and the 8-elements-per-link truth mesh for 1.2 s
//! at dt = 1 ms under a bang–bang torque.

use criterion::{criterion_group, criterion_main, Criterion};
use flexslew::dynamics::{simulate, Newmark, NewmarkSettings};
use flexslew::fem::{inverse_kinematics, FeModel};
use flexslew::Robot;
use nalgebra::DVector;
use std::hint::black_box;

fn bang_bang(t: f64) -> [f64; 2] {
    if t < 0.6 {
        [7.0, -2.25]
    } else {
        [-7.0, 2.25]
    }
}

fn run(model: &FeModel, q0: [f64; 2]) -> f64 {
    let s = NewmarkSettings::default();
    let mut nm = Newmark::new(model, s);
    let start = nm
        .start(
            model,
            0.0,
            model.undeformed(q0),
            DVector::zeros(model.n),
            bang_bang(0.0),
        )
        .unwrap();
    let h = simulate(model, &start, &bang_bang, 1e-3, 1.2, s).unwrap();
    h.tip_x[h.len() - 1]
}

fn bench(c: &mut Criterion) {
    let robot = Robot::sandia();
    let q0 = inverse_kinematics(&robot, robot.maneuver.start, robot.maneuver.elbow).unwrap();
    let design = FeModel::new(&robot);
    let truth = FeModel::new(&robot.remeshed(8));
    c.bench_function("simulate 1.2 s, design model (11 nodes)", |b| {
        b.iter(|| black_box(run(&design, q0)))
    });
    c.bench_function("simulate 1.2 s, 8 elements per link (21 nodes)", |b| {
        b.iter(|| black_box(run(&truth, q0)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
