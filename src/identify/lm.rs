//! A small Levenberg–Marquardt solver for the few-parameter fit of Eq. (8).
//!
//! Minimizes ½‖r(x)‖² over x ∈ ℝᴾ. Steps solve (JᵀJ + λ D) δ = −Jᵀr with Marquardt's
//! scaling D = diag(JᵀJ); λ is updated from the gain ratio ρ (Nielsen's rule: on success
//! λ ← λ·max(1/3, 1 − (2ρ − 1)³), on failure λ ← λ·ν, ν ← 2ν). The Jacobian is by central
//! differences of the residuals (for Eq. 8 one residual evaluation is one 2-state
//! simulation, so 2P of them per Jacobian is cheap).
//!
//! Why not the `levenberg-marquardt` crate: it is built on nalgebra 0.34 while flexslew uses
//! 0.35, so it would bring a second nalgebra into every build with conversions at the
//! boundary, for a 4-parameter problem that needs ~100 lines. Writing it here keeps one
//! nalgebra, gives the JᵀJ at the optimum for the parameter correlations, and lets a
//! residual evaluation report "outside the model's domain" (unstable denominator) as a
//! failed step, and a box projects trial points ([`Residuals::project`]). The crate (MINPACK's algorithm) is the oracle in `tests/identify_oracle.rs`:
//! from the same start both reach the same minimum of a noisy fit of Eq. (8).

use nalgebra::{DMatrix, SMatrix, SVector};

/// Settings of [`minimize`]; defaults documented per field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmSettings {
    /// Maximum number of iterations (Jacobian evaluations). Default 200.
    pub max_iterations: usize,
    /// Maximum number of residual evaluations, Jacobians and rejected trial steps
    /// included (bounds the work of every loop). Default 5000.
    pub max_evaluations: usize,
    /// Stop when every component of the step satisfies |δ_j| ≤ xtol (|x_j| + xtol).
    /// Default 1e-11.
    pub xtol: f64,
    /// Stop when an accepted step reduces the cost by less than ftol × cost. Default 1e-14.
    pub ftol: f64,
    /// Central-difference step in x (absolute; x is well scaled, e.g. logarithms).
    /// Default 1e-6.
    pub fd_step: f64,
    /// Initial damping relative to max diag(JᵀJ). Default 1e-3.
    pub initial_lambda: f64,
}

impl Default for LmSettings {
    fn default() -> Self {
        LmSettings {
            max_iterations: 200,
            max_evaluations: 5000,
            xtol: 1e-11,
            ftol: 1e-14,
            fd_step: 1e-6,
            initial_lambda: 1e-3,
        }
    }
}

/// Why [`minimize`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LmStatus {
    /// The step fell below `xtol`.
    SmallStep,
    /// An accepted step reduced the cost by less than `ftol` relative.
    SmallReduction,
    /// The residuals vanished (cost exactly zero, or the gradient is zero).
    ZeroResidual,
    /// No step reduced the cost even with very large damping (round-off floor).
    NoProgress,
    /// `max_iterations` reached.
    MaxIterations,
    /// `max_evaluations` reached.
    MaxEvaluations,
}

impl LmStatus {
    /// Whether the status is a convergence (everything but the two budgets).
    pub fn converged(self) -> bool {
        !matches!(self, LmStatus::MaxIterations | LmStatus::MaxEvaluations)
    }
}

/// A least-squares problem: residuals r(x) of fixed length.
pub trait Residuals<const P: usize> {
    /// Number of residuals.
    fn count(&self) -> usize;
    /// Fill `r` (length [`Residuals::count`]) at `x`; return false if `x` is outside the
    /// model's domain (the step is then rejected).
    fn eval(&mut self, x: &SVector<f64, P>, r: &mut [f64]) -> bool;
    /// Project a trial point onto the feasible set (a box, say) before it is evaluated.
    /// Default: no constraint.
    fn project(&self, _x: &mut SVector<f64, P>) {}
}

/// The minimizer and what it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct LmResult<const P: usize> {
    pub x: SVector<f64, P>,
    /// ½‖r‖² at `x`.
    pub cost: f64,
    /// JᵀJ at `x` (Gauss–Newton Hessian, for covariances).
    pub jtj: SMatrix<f64, P, P>,
    pub iterations: usize,
    /// Residual evaluations, Jacobians included.
    pub evaluations: usize,
    pub status: LmStatus,
}

/// Levenberg–Marquardt from `x0`. Returns `None` if the residuals cannot be evaluated at
/// `x0` (outside the model's domain).
pub fn minimize<const P: usize, R: Residuals<P>>(
    problem: &mut R,
    x0: SVector<f64, P>,
    s: &LmSettings,
) -> Option<LmResult<P>> {
    let n = problem.count();
    let mut r = vec![0.0; n];
    let mut r_try = vec![0.0; n];
    let mut rp = vec![0.0; n];
    let mut jac = DMatrix::<f64>::zeros(n, P);
    let mut evaluations = 1;
    let mut x = x0;
    if !problem.eval(&x, &mut r) {
        return None;
    }
    let mut cost = half_norm2(&r);
    let (mut jtj, mut g) = jacobian(
        problem,
        &x,
        &r,
        &mut rp,
        &mut r_try,
        &mut jac,
        s,
        &mut evaluations,
    );
    let mut lambda = s.initial_lambda * (0..P).map(|i| jtj[(i, i)]).fold(0.0, f64::max);
    let mut nu = 2.0;
    let mut iterations = 0;
    let finish = |x, cost, jtj, iterations, evaluations, status| {
        Some(LmResult {
            x,
            cost,
            jtj,
            iterations,
            evaluations,
            status,
        })
    };
    while iterations < s.max_iterations {
        if evaluations >= s.max_evaluations {
            return finish(
                x,
                cost,
                jtj,
                iterations,
                evaluations,
                LmStatus::MaxEvaluations,
            );
        }
        if cost == 0.0 || g.iter().all(|v| *v == 0.0) {
            return finish(
                x,
                cost,
                jtj,
                iterations,
                evaluations,
                LmStatus::ZeroResidual,
            );
        }
        let mut a = jtj;
        for i in 0..P {
            a[(i, i)] += lambda * jtj[(i, i)].max(1e-300);
        }
        let Some(delta) = a.cholesky().map(|c| c.solve(&(-g))) else {
            lambda = (lambda * nu).max(1e-300);
            nu *= 2.0;
            if lambda > 1e30 {
                return finish(x, cost, jtj, iterations, evaluations, LmStatus::NoProgress);
            }
            continue;
        };
        let mut x_try = x + delta;
        problem.project(&mut x_try);
        // Coordinates the projection held (on a bound, the step pushing out) are fixed and
        // the step re-solved for the others, so the free ones still take a full step.
        let held: Vec<usize> = (0..P)
            .filter(|&j| x_try[j] == x[j] && delta[j] != 0.0)
            .collect();
        if !held.is_empty() && held.len() < P {
            let mut a2 = a;
            let mut g2 = g;
            for &j in &held {
                for i in 0..P {
                    a2[(i, j)] = 0.0;
                    a2[(j, i)] = 0.0;
                }
                a2[(j, j)] = 1.0;
                g2[j] = 0.0;
            }
            if let Some(d2) = a2.cholesky().map(|c| c.solve(&(-g2))) {
                x_try = x + d2;
                problem.project(&mut x_try);
            }
        }
        let delta = x_try - x;
        if (0..P).all(|j| delta[j].abs() <= s.xtol * (x[j].abs() + s.xtol)) {
            return finish(x, cost, jtj, iterations, evaluations, LmStatus::SmallStep);
        }
        evaluations += 1;
        let ok = problem.eval(&x_try, &mut r_try);
        let cost_try = if ok {
            half_norm2(&r_try)
        } else {
            f64::INFINITY
        };
        // Predicted reduction of the Gauss–Newton model: −δᵀg − ½ δᵀJᵀJδ.
        let predicted = -delta.dot(&g) - 0.5 * delta.dot(&(jtj * delta));
        let rho = if predicted > 0.0 {
            (cost - cost_try) / predicted
        } else {
            -1.0
        };
        if ok && cost_try < cost && rho > 0.0 {
            iterations += 1;
            let reduction = cost - cost_try;
            x = x_try;
            std::mem::swap(&mut r, &mut r_try);
            cost = cost_try;
            (jtj, g) = jacobian(
                problem,
                &x,
                &r,
                &mut rp,
                &mut r_try,
                &mut jac,
                s,
                &mut evaluations,
            );
            lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
            nu = 2.0;
            if reduction <= s.ftol * (cost + reduction) {
                return finish(
                    x,
                    cost,
                    jtj,
                    iterations,
                    evaluations,
                    LmStatus::SmallReduction,
                );
            }
        } else {
            lambda = (lambda * nu).max(1e-300);
            nu *= 2.0;
            if lambda > 1e30 {
                return finish(x, cost, jtj, iterations, evaluations, LmStatus::NoProgress);
            }
        }
    }
    finish(
        x,
        cost,
        jtj,
        iterations,
        evaluations,
        LmStatus::MaxIterations,
    )
}

fn half_norm2(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

/// Central-difference Jacobian into `jac`; returns (JᵀJ, Jᵀr). A one-sided difference is
/// used where one side leaves the domain.
#[allow(clippy::too_many_arguments)]
fn jacobian<const P: usize, R: Residuals<P>>(
    problem: &mut R,
    x: &SVector<f64, P>,
    r: &[f64],
    rp: &mut [f64],
    rm: &mut [f64],
    jac: &mut DMatrix<f64>,
    s: &LmSettings,
    evaluations: &mut usize,
) -> (SMatrix<f64, P, P>, SVector<f64, P>) {
    let h = s.fd_step;
    for j in 0..P {
        let mut xp = *x;
        xp[j] += h;
        let mut xm = *x;
        xm[j] -= h;
        *evaluations += 2;
        let okp = problem.eval(&xp, rp);
        let okm = problem.eval(&xm, rm);
        let mut col = jac.column_mut(j);
        for i in 0..r.len() {
            col[i] = match (okp, okm) {
                (true, true) => (rp[i] - rm[i]) / (2.0 * h),
                (true, false) => (rp[i] - r[i]) / h,
                (false, true) => (r[i] - rm[i]) / h,
                (false, false) => 0.0,
            };
        }
    }
    let mut jtj = SMatrix::<f64, P, P>::zeros();
    let mut g = SVector::<f64, P>::zeros();
    for a in 0..P {
        let ca = jac.column(a);
        g[a] = (0..r.len()).map(|i| ca[i] * r[i]).sum();
        for b in a..P {
            let v = ca.dot(&jac.column(b));
            jtj[(a, b)] = v;
            jtj[(b, a)] = v;
        }
    }
    (jtj, g)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as least squares: r = (10(x₂ − x₁²), 1 − x₁); minimum (1, 1).
    struct Rosen;
    impl Residuals<2> for Rosen {
        fn count(&self) -> usize {
            2
        }
        fn eval(&mut self, x: &SVector<f64, 2>, r: &mut [f64]) -> bool {
            r[0] = 10.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
            true
        }
    }

    /// Exponential fit y = a e^{−b t} with a domain restriction b > 0 and a nonzero residual.
    struct Expo(Vec<(f64, f64)>);
    impl Residuals<2> for Expo {
        fn count(&self) -> usize {
            self.0.len()
        }
        fn eval(&mut self, x: &SVector<f64, 2>, r: &mut [f64]) -> bool {
            if x[1] <= 0.0 {
                return false;
            }
            for (ri, (t, y)) in r.iter_mut().zip(&self.0) {
                *ri = x[0] * (-x[1] * t).exp() - y;
            }
            true
        }
    }

    /// Residuals that reject every trial step: the evaluation budget ends the iteration.
    struct Wall;
    impl Residuals<1> for Wall {
        fn count(&self) -> usize {
            1
        }
        fn eval(&mut self, x: &SVector<f64, 1>, r: &mut [f64]) -> bool {
            r[0] = x[0] - 1.0;
            x[0].abs() < 2e-6
        }
    }

    #[test]
    fn every_loop_is_bounded_by_a_budget() {
        let s = LmSettings {
            max_evaluations: 5,
            ..LmSettings::default()
        };
        let res = minimize(&mut Wall, SVector::<f64, 1>::new(0.0), &s).unwrap();
        assert_eq!(res.status, LmStatus::MaxEvaluations);
        assert!(!res.status.converged());
        assert_eq!(res.evaluations, 5);
        assert_eq!(res.x[0], 0.0);
    }

    #[test]
    fn rosenbrock_from_the_standard_start() {
        let res = minimize(
            &mut Rosen,
            SVector::<f64, 2>::new(-1.2, 1.0),
            &LmSettings::default(),
        )
        .unwrap();
        assert!(res.status.converged(), "{:?}", res.status);
        assert!(
            (res.x[0] - 1.0).abs() < 1e-9 && (res.x[1] - 1.0).abs() < 1e-9,
            "{}",
            res.x
        );
    }

    #[test]
    fn nonzero_residual_fit_satisfies_the_normal_equations() {
        // Data with a deliberate misfit; at the minimum Jᵀr = 0 (checked with the analytic
        // Jacobian; the solver's central differences are accurate to ~1e-10, hence 1e-8).
        let data: Vec<(f64, f64)> = (0..30)
            .map(|i| {
                let t = i as f64 * 0.1;
                (t, 2.0 * (-0.7 * t).exp() + 0.05 * (3.0 * t).sin())
            })
            .collect();
        let mut p = Expo(data.clone());
        let res = minimize(
            &mut p,
            SVector::<f64, 2>::new(1.0, 2.0),
            &LmSettings::default(),
        )
        .unwrap();
        let (a, b) = (res.x[0], res.x[1]);
        let (mut ga, mut gb) = (0.0, 0.0);
        for (t, y) in &data {
            let e = (-b * t).exp();
            let r = a * e - y;
            ga += r * e;
            gb += r * (-a * t * e);
        }
        assert!(ga.abs() < 1e-8 && gb.abs() < 1e-8, "gradient {ga} {gb}");
        assert!((a - 2.0).abs() < 0.05 && (b - 0.7).abs() < 0.05, "{a} {b}");
        assert!(minimize(
            &mut p,
            SVector::<f64, 2>::new(1.0, -1.0),
            &LmSettings::default()
        )
        .is_none());
    }
}
