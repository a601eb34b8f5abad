//! rqp: recursive (sequential) quadratic programming for small, dense nonlinear programs
//! with expensive evaluations.
//!
//! In flexslew it solves the minimum-time problem of the paper (Eq. 2, 3: minimize t_f
//! subject to the end conditions C(x)), which the paper solves by "recursive quadratic
//! programming"; the crate itself knows nothing about robots.
//!
//! ```text
//!     minimize f(x)  subject to  c(x) = 0,  g(x) >= 0,  l <= x <= u
//! ```
//!
//! Inequalities are `g(x) >= 0` throughout the crate. Each iteration solves the QP
//!
//! ```text
//!     min_d  grad f^T d + 1/2 d^T B d
//!     s.t.   c + J_c d = 0,  g + J_g d >= 0,  l - x <= d <= u - x,  |d_j| <= max_step_j
//! ```
//!
//! with a dense Goldfarb–Idnani dual active-set method ([`qp`]), `B` a damped (Powell) BFGS
//! approximation of the Hessian of the Lagrangian `L = f - lambda^T c - mu^T g`, then a
//! backtracking line search on the L1 exact-penalty merit function
//! `phi = f + sum nu_i |c_i| + sum nu_i max(0, -g_i)` (Powell's weights), with a second-order correction against the
//! Maratos effect. An inconsistent QP is re-solved in elastic mode (L1 penalty on the
//! constraint violations); a problem whose constraints cannot be met is reported as
//! locally infeasible. Bounds hold at every evaluated point.
//!
//! That is the default method, [`Method::Bfgs`]. [`Method::Newton`] (chosen in
//! [`Settings::method`]) takes Newton steps on the Hessian of the Lagrangian (exact, by
//! products, or by differences of the exact gradients; see [`HessianSource`]) through
//! feasible iterates, restoring feasibility after every step; see [`NewtonSettings`].
//!
//! ```
//! use rqp::{Dims, EvalError, Evaluation, Problem, Request, Settings, Status};
//!
//! /// HS6: min (1 - x0)^2  s.t. 10 (x1 - x0^2) = 0.
//! struct Hs6;
//! impl Problem for Hs6 {
//!     fn dims(&self) -> Dims { Dims { n: 2, n_eq: 1, n_ineq: 0 } }
//!     fn evaluate(&mut self, x: &[f64], req: Request, e: &mut Evaluation)
//!         -> Result<(), EvalError> {
//!         match req {
//!             Request::Values => {
//!                 e.f = (1.0 - x[0]).powi(2);
//!                 e.c[0] = 10.0 * (x[1] - x[0] * x[0]);
//!             }
//!             Request::Gradients => {
//!                 e.grad_f[0] = -2.0 * (1.0 - x[0]);
//!                 e.grad_f[1] = 0.0;
//!                 e.jac_c[(0, 0)] = -20.0 * x[0];
//!                 e.jac_c[(0, 1)] = 10.0;
//!             }
//!         }
//!         Ok(())
//!     }
//! }
//!
//! let sol = rqp::solve(&mut Hs6, &[-1.2, 1.0], &Settings::default()).unwrap();
//! assert_eq!(sol.status, Status::Converged);
//! assert!((sol.x[0] - 1.0).abs() < 1e-6 && sol.f < 1e-12);
//! ```

// Dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

mod bfgs;
mod error;
mod eval;
mod fd;
mod newton;
mod observer;
mod problem;
pub mod qp;
mod result;
mod settings;
mod solver;
mod subproblem;

pub use error::SolveError;
pub use fd::{FiniteDifference, Scheme, ValueProblem};
pub use newton::{restore, Restoration, Restored, RestoredPoint};
pub use observer::{Action, IterationInfo, Observer, Silent, TablePrinter};
pub use problem::{Dims, EvalError, Evaluation, LeastSquares, Problem, Request};
pub use result::{Counts, KktResidual, Solution, Status, Violation};
pub use settings::{
    HessianRefresh, HessianSource, Method, NewtonSettings, RestoreRows, RestoreSettings, Settings,
};
pub use solver::{solve, solve_with_observer};
