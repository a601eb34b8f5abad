//! Cold solve of the default minimum-time problem (Eq. 2, 3) with its replay in continuous
//! time and the refinement levels, and where the time of a solve goes.

use criterion::{criterion_group, criterion_main, Criterion};
use flexslew::plan::{optimize, OptimizeSettings};
use flexslew::Robot;
use std::time::Duration;

fn cold_solve(c: &mut Criterion) {
    let robot = Robot::sandia();
    let settings = OptimizeSettings::default();
    let mut g = c.benchmark_group("optimize");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(60));
    g.bench_function("default_cold_solve", |b| {
        b.iter(|| {
            let r = optimize(&robot, &settings, &mut |_| rqp::Action::Continue).unwrap();
            std::hint::black_box(r.t_f)
        })
    });
    g.finish();
    // Where the time goes, from one solve's work counts.
    let r = optimize(&robot, &settings, &mut |_| rqp::Action::Continue).unwrap();
    let w = r.work;
    eprintln!(
        "levels (steps, t_f s, replay residual m): {:?}; replay holds: {}",
        r.levels
            .iter()
            .map(|l| (l.steps, l.t_f, l.replay_residual_vibration_m))
            .collect::<Vec<_>>(),
        r.replay_failures.is_empty()
    );
    eprintln!(
        "t_f {:.4} s; solve {:.2} s = simulation {:.2} s + sensitivities {:.2} s + Newton Hessian {:.2} s ({} passes on all threads) + solvers {:.2} s; {} simulations ({} with sensitivities) outside the Hessian, {} iterations",
        r.t_f,
        r.solve_seconds,
        w.simulation_seconds,
        w.sensitivity_seconds,
        w.hessian_seconds,
        w.hessian_passes,
        w.solver_seconds,
        w.simulations,
        w.sensitivity_passes,
        w.solver_iterations
    );
}

criterion_group!(benches, cold_solve);
criterion_main!(benches);
