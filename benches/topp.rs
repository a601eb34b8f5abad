//! The rigid-arm time-optimal path parametrization that starts every solve (the default
//! line on the default grid, with the half-grid solve of its error estimate).

use criterion::{criterion_group, criterion_main, Criterion};
use flexslew::plan::{time_optimal, OptimizeSettings, RigidArm};
use flexslew::Robot;

fn rigid_bound(c: &mut Criterion) {
    let robot = Robot::sandia();
    let arm = RigidArm::new(&robot);
    let tau_max = [robot.motors[0].torque_max, robot.motors[1].torque_max];
    let man = robot.maneuver;
    let grid = OptimizeSettings::default().rigid_grid;
    c.bench_function("rigid_bound_default_line", |b| {
        b.iter(|| {
            let r = time_optimal(&arm, tau_max, man.start, man.end, man.elbow, grid).unwrap();
            std::hint::black_box(r.t_f)
        })
    });
}

criterion_group!(benches, rigid_bound);
criterion_main!(benches);
