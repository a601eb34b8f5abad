//! The SQP iteration (placeholder: evaluates the start and stops).
use crate::problem::{Evaluation, Request};
use crate::{
    Counts, KktResidual, Observer, Problem, Settings, Silent, Solution, SolveError, Status,
};

/// Solve `problem` from `x0` (projected onto the bounds) with no observer.
pub fn solve<P: Problem + ?Sized>(
    problem: &mut P,
    x0: &[f64],
    settings: &Settings,
) -> Result<Solution, SolveError> {
    solve_with_observer(problem, x0, settings, &mut Silent)
}

/// Solve `problem` from `x0` (projected onto the bounds), calling `observer` after the
/// start and after every iteration.
pub fn solve_with_observer<P: Problem + ?Sized>(
    problem: &mut P,
    x0: &[f64],
    settings: &Settings,
    observer: &mut dyn Observer,
) -> Result<Solution, SolveError> {
    settings.validate()?;
    let _ = observer;
    let d = problem.dims();
    let mut e = Evaluation::new(d);
    problem
        .evaluate(x0, Request::Values, &mut e)
        .map_err(|err| SolveError::StartEvaluation(err.to_string()))?;
    Ok(Solution {
        status: Status::IterationLimit,
        x: x0.to_vec(),
        f: e.f,
        c: e.c,
        g: e.g,
        lambda: vec![0.0; d.n_eq],
        mu: vec![0.0; d.n_ineq],
        z: vec![0.0; d.n],
        iterations: 0,
        counts: Counts::default(),
        constraint_violation: 0.0,
        kkt: KktResidual::default(),
    })
}
