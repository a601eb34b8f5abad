//! Speculative trial steps of the Newton method ([`rqp::NewtonSettings::speculative_trials`]):
//! with a problem that can be copied ([`rqp::Problem::fork`]) the step a rejection would try
//! next is restored on a second thread, and the iterates are those of the serial method.

mod common;

use common::{suite, Hs};
use rqp::{Dims, EvalError, Evaluation, HessianSource, Method, NewtonSettings, Problem, Request};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// An HS problem whose copies count their evaluations.
struct Forking {
    p: Hs,
    /// Evaluations made by copies.
    by_copies: Arc<AtomicUsize>,
    copy: bool,
}

impl Forking {
    fn new(name: &str, by_copies: Arc<AtomicUsize>, copy: bool) -> Forking {
        let p = suite().into_iter().find(|p| p.name == name).unwrap();
        Forking { p, by_copies, copy }
    }
}

impl Problem for Forking {
    fn dims(&self) -> Dims {
        self.p.dims()
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.p.bounds(l, u)
    }
    fn evaluate(&mut self, x: &[f64], r: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        if self.copy {
            self.by_copies.fetch_add(1, Ordering::Relaxed);
        }
        self.p.evaluate(x, r, e)
    }
    fn fork(&self) -> Option<Box<dyn Problem + Send>> {
        Some(Box::new(Forking::new(
            self.p.name,
            self.by_copies.clone(),
            true,
        )))
    }
}

fn settings(speculative: bool) -> rqp::Settings {
    rqp::Settings {
        method: Method::Newton,
        newton: NewtonSettings {
            hessian: HessianSource::Differences,
            speculative_trials: speculative,
            ..NewtonSettings::default()
        },
        ..rqp::Settings::default()
    }
}

#[test]
fn speculative_trials_give_the_serial_iterates() {
    let mut used = 0;
    for name in suite().iter().map(|p| p.name) {
        let counter = Arc::new(AtomicUsize::new(0));
        let mut serial = Forking::new(name, counter.clone(), false);
        let x0 = serial.p.x0.clone();
        let a = rqp::solve(&mut serial, &x0, &settings(false)).unwrap();
        assert_eq!(
            counter.load(Ordering::Relaxed),
            0,
            "{name}: copied without speculation"
        );
        let mut spec = Forking::new(name, counter.clone(), false);
        let b = rqp::solve(&mut spec, &x0, &settings(true)).unwrap();
        assert_eq!(a.status, b.status, "{name}");
        assert_eq!(a.iterations, b.iterations, "{name}");
        assert_eq!(a.x, b.x, "{name}: the iterates differ");
        assert_eq!(a.f, b.f, "{name}");
        used += usize::from(counter.load(Ordering::Relaxed) > 0);
    }
    // The copies evaluated on several problems (a rejected step was tried on the second
    // thread; 8 of the 13), so the equalities above are not vacuous.
    assert!(used >= 5, "speculation used on {used} problems");
}
