//! Dense strictly convex QP by the Goldfarb–Idnani dual active-set method.
//!
//! ```text
//!     minimize    1/2 x^T H x + q^T x
//!     subject to  A_eq x  = b_eq
//!                 A_in x >= b_in
//!                 lower <= x <= upper      (entries may be -inf / +inf)
//! ```
//!
//! `H` must be symmetric positive definite. The method (D. Goldfarb, A. Idnani, "A
//! numerically stable dual method for solving strictly convex quadratic programs",
//! Math. Programming 27, 1983) starts from the unconstrained minimizer and adds violated
//! constraints one at a time, keeping the multipliers of the active set dual feasible;
//! it works on `J = L^-T Q` (`H = L L^T`) and the triangular `R` of the active normals,
//! both updated by Givens rotations. Bounds are handled as constraints with unit normals
//! (`O(n)` per check). On return the multipliers are exact for the active set found:
//! `H x + q = A_eq^T lambda + A_in^T mu + z`, `mu >= 0`, `z_j > 0` on an active lower bound,
//! `z_j < 0` on an active upper bound.
//!
//! Warm start: constraints listed in `warm` (e.g. the previous active set) are added first
//! whenever they are violated, which is legitimate in the dual method (any violated
//! constraint may enter) and usually saves most of the active-set changes.
//!
//! ```
//! use nalgebra::DMatrix;
//! use rqp::qp::{Constraint, QpData, QpSolver};
//!
//! // min 1/2 |x|^2 - x0 - x1  s.t.  x0 + x1 <= 1 (as -x0 - x1 >= -1),  x1 <= 0.25
//! let h = DMatrix::identity(2, 2);
//! let a_in = DMatrix::from_row_slice(1, 2, &[-1.0, -1.0]);
//! let none = DMatrix::zeros(0, 2);
//! let data = QpData {
//!     h: &h, q: &[-1.0, -1.0], a_eq: &none, b_eq: &[], a_in: &a_in, b_in: &[-1.0],
//!     lower: &[f64::NEG_INFINITY; 2], upper: &[f64::INFINITY, 0.25],
//! };
//! let sol = QpSolver::new().solve(&data, &[]).unwrap();
//! assert!((sol.x[0] - 0.75).abs() < 1e-12 && (sol.x[1] - 0.25).abs() < 1e-12);
//! assert!((sol.mu[0] - 0.25).abs() < 1e-12);           // H x + q = A_in^T mu + z
//! assert!((sol.z[1] + 0.5).abs() < 1e-12);             // upper bound active: z < 0
//! assert!(sol.active.contains(&Constraint::Upper(1)));
//! ```

use nalgebra::{Cholesky, DMatrix, DVector};

/// One constraint of a [`QpData`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Constraint {
    /// Row `i` of `A_eq x = b_eq`.
    Eq(usize),
    /// Row `i` of `A_in x >= b_in`.
    Ineq(usize),
    /// `x_j >= lower_j`.
    Lower(usize),
    /// `x_j <= upper_j`.
    Upper(usize),
}

/// A QP instance (borrowed data).
#[derive(Debug, Clone, Copy)]
pub struct QpData<'a> {
    /// Hessian `H`, `n x n`, symmetric positive definite.
    pub h: &'a DMatrix<f64>,
    /// Linear term `q`, length `n`.
    pub q: &'a [f64],
    /// Equality matrix, `m_eq x n`.
    pub a_eq: &'a DMatrix<f64>,
    /// Equality right-hand side, length `m_eq`.
    pub b_eq: &'a [f64],
    /// Inequality matrix, `m_in x n` (rows `a_i^T x >= b_i`).
    pub a_in: &'a DMatrix<f64>,
    /// Inequality right-hand side, length `m_in`.
    pub b_in: &'a [f64],
    /// Lower bounds, length `n` (`-inf` for none).
    pub lower: &'a [f64],
    /// Upper bounds, length `n` (`+inf` for none).
    pub upper: &'a [f64],
}

/// Solution of a QP.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct QpSolution {
    /// Minimizer.
    pub x: Vec<f64>,
    /// Objective `1/2 x^T H x + q^T x` at `x`.
    pub objective: f64,
    /// Multipliers of the equalities.
    pub lambda: Vec<f64>,
    /// Multipliers of the inequalities, `>= 0`.
    pub mu: Vec<f64>,
    /// Bound multipliers (`> 0` lower active, `< 0` upper active).
    pub z: Vec<f64>,
    /// Active set at the solution (equalities first).
    pub active: Vec<Constraint>,
    /// Constraints added or dropped.
    pub iterations: usize,
}

/// Why a QP has no solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum QpError {
    /// `H` is not (numerically) positive definite.
    #[error("QP Hessian is not positive definite")]
    NotPositiveDefinite,
    /// The constraints are inconsistent (names the constraint that could not be met).
    #[error("QP constraints are infeasible (constraint {0:?} cannot be satisfied)")]
    Infeasible(Constraint),
    /// Too many active-set changes.
    #[error("QP active-set iteration limit reached")]
    IterationLimit,
    /// A dimension does not match.
    #[error("QP data dimensions do not match")]
    Dimension,
}

/// Reusable Goldfarb–Idnani solver (workspace kept between solves).
#[derive(Debug, Clone)]
pub struct QpSolver {
    /// Maximum number of active-set changes per solve. Default 1000.
    pub max_iterations: usize,
    /// A constraint counts as violated when `a^T x - b < -feasibility_tol * (1 + |b|)`.
    /// Default 1e-12.
    pub feasibility_tol: f64,
    j: DMatrix<f64>,
    r: DMatrix<f64>,
    nt: DMatrix<f64>,
    x: DVector<f64>,
    d: DVector<f64>,
    z: DVector<f64>,
    rv: Vec<f64>,
    u: Vec<f64>,
    active: Vec<Constraint>,
    is_active: Vec<bool>,
}

impl Default for QpSolver {
    fn default() -> Self {
        Self {
            max_iterations: 1000,
            feasibility_tol: 1e-12,
            j: DMatrix::zeros(0, 0),
            r: DMatrix::zeros(0, 0),
            nt: DMatrix::zeros(0, 0),
            x: DVector::zeros(0),
            d: DVector::zeros(0),
            z: DVector::zeros(0),
            rv: Vec::new(),
            u: Vec::new(),
            active: Vec::new(),
            is_active: Vec::new(),
        }
    }
}

impl QpSolver {
    /// A solver with default settings.
    pub fn new() -> Self {
        Self::default()
    }

    fn index(&self, c: Constraint, me: usize, mi: usize) -> usize {
        let n = self.x.len();
        match c {
            Constraint::Eq(i) => i,
            Constraint::Ineq(i) => me + i,
            Constraint::Lower(j) => me + mi + j,
            Constraint::Upper(j) => me + mi + n + j,
        }
    }

    /// Slack `a^T x - b` of a constraint at the current `x`, and `b`.
    fn slack(&self, c: Constraint, p: &QpData) -> (f64, f64) {
        let me = p.b_eq.len();
        match c {
            Constraint::Eq(i) => (self.nt.column(i).dot(&self.x) - p.b_eq[i], p.b_eq[i]),
            Constraint::Ineq(i) => (self.nt.column(me + i).dot(&self.x) - p.b_in[i], p.b_in[i]),
            Constraint::Lower(j) => (self.x[j] - p.lower[j], p.lower[j]),
            Constraint::Upper(j) => (p.upper[j] - self.x[j], p.upper[j]),
        }
    }

    /// `d = J^T a` for the normal `a` of `c`.
    fn compute_d(&mut self, c: Constraint, me: usize) {
        match c {
            Constraint::Eq(i) => self.d.gemv_tr(1.0, &self.j, &self.nt.column(i), 0.0),
            Constraint::Ineq(i) => self.d.gemv_tr(1.0, &self.j, &self.nt.column(me + i), 0.0),
            Constraint::Lower(k) => {
                for (t, v) in self.d.iter_mut().enumerate() {
                    *v = self.j[(k, t)];
                }
            }
            Constraint::Upper(k) => {
                for (t, v) in self.d.iter_mut().enumerate() {
                    *v = -self.j[(k, t)];
                }
            }
        }
    }

    /// `z = J2 d2` (primal direction) and `r = R^-1 d1` (dual direction); returns `d2^T d2`.
    fn directions(&mut self) -> f64 {
        let n = self.x.len();
        let q = self.active.len();
        self.z.fill(0.0);
        let mut dd2 = 0.0;
        for t in q..n {
            let dt = self.d[t];
            dd2 += dt * dt;
            if dt != 0.0 {
                for k in 0..n {
                    self.z[k] += self.j[(k, t)] * dt;
                }
            }
        }
        for i in (0..q).rev() {
            let mut s = self.d[i];
            for k in i + 1..q {
                s -= self.r[(i, k)] * self.rv[k];
            }
            self.rv[i] = s / self.r[(i, i)];
        }
        dd2
    }

    /// Append the constraint whose `d = J^T a` is in `self.d` to the factorization.
    /// Returns false when it is linearly dependent on the active ones.
    fn add_constraint(&mut self, c: Constraint, idx: usize, r_norm: &mut f64) -> bool {
        let n = self.x.len();
        let q = self.active.len();
        for jj in (q + 1..n).rev() {
            let cc0 = self.d[jj - 1];
            let ss0 = self.d[jj];
            let h = cc0.hypot(ss0);
            if h == 0.0 {
                continue;
            }
            self.d[jj] = 0.0;
            let (mut cc, mut ss) = (cc0 / h, ss0 / h);
            if cc < 0.0 {
                cc = -cc;
                ss = -ss;
                self.d[jj - 1] = -h;
            } else {
                self.d[jj - 1] = h;
            }
            let xny = ss / (1.0 + cc);
            for k in 0..n {
                let t1 = self.j[(k, jj - 1)];
                let t2 = self.j[(k, jj)];
                let a = t1 * cc + t2 * ss;
                self.j[(k, jj - 1)] = a;
                self.j[(k, jj)] = xny * (t1 + a) - t2;
            }
        }
        if q >= n || self.d[q].abs() <= f64::EPSILON * *r_norm {
            return false;
        }
        for i in 0..=q {
            self.r[(i, q)] = self.d[i];
        }
        *r_norm = r_norm.max(self.d[q].abs());
        self.active.push(c);
        self.is_active[idx] = true;
        true
    }

    /// Drop the active constraint at position `l`, re-triangularizing `R` and updating `J`.
    fn delete_constraint(&mut self, l: usize, idx: usize) {
        let n = self.x.len();
        let q = self.active.len();
        self.is_active[idx] = false;
        self.active.remove(l);
        self.u.remove(l);
        for i in l..q - 1 {
            for k in 0..q {
                self.r[(k, i)] = self.r[(k, i + 1)];
            }
        }
        for k in 0..q {
            self.r[(k, q - 1)] = 0.0;
        }
        let q = q - 1;
        for jj in l..q {
            let cc0 = self.r[(jj, jj)];
            let ss0 = self.r[(jj + 1, jj)];
            let h = cc0.hypot(ss0);
            if h == 0.0 {
                continue;
            }
            let (mut cc, mut ss) = (cc0 / h, ss0 / h);
            self.r[(jj + 1, jj)] = 0.0;
            if cc < 0.0 {
                self.r[(jj, jj)] = -h;
                cc = -cc;
                ss = -ss;
            } else {
                self.r[(jj, jj)] = h;
            }
            let xny = ss / (1.0 + cc);
            for k in jj + 1..q {
                let t1 = self.r[(jj, k)];
                let t2 = self.r[(jj + 1, k)];
                let a = t1 * cc + t2 * ss;
                self.r[(jj, k)] = a;
                self.r[(jj + 1, k)] = xny * (t1 + a) - t2;
            }
            for k in 0..n {
                let t1 = self.j[(k, jj)];
                let t2 = self.j[(k, jj + 1)];
                let a = t1 * cc + t2 * ss;
                self.j[(k, jj)] = a;
                self.j[(k, jj + 1)] = xny * (a + t1) - t2;
            }
        }
    }

    /// Solve `p`, adding the violated constraints of `warm` first.
    pub fn solve(&mut self, p: &QpData, warm: &[Constraint]) -> Result<QpSolution, QpError> {
        let n = p.q.len();
        let me = p.b_eq.len();
        let mi = p.b_in.len();
        if p.h.shape() != (n, n)
            || p.a_eq.shape() != (me, n) && me > 0
            || p.a_in.shape() != (mi, n) && mi > 0
            || p.lower.len() != n
            || p.upper.len() != n
        {
            return Err(QpError::Dimension);
        }
        // Factor H = L L^T and set J = L^-T.
        let chol = Cholesky::new(p.h.clone()).ok_or(QpError::NotPositiveDefinite)?;
        let l = chol.l();
        let lmin = l
            .diagonal()
            .iter()
            .fold(f64::INFINITY, |a, &b| a.min(b.abs()));
        let lmax = l.diagonal().iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        if lmin.is_nan() || lmin <= 1e-10 * lmax {
            return Err(QpError::NotPositiveDefinite);
        }
        let mut linv = DMatrix::identity(n, n);
        if !l.solve_lower_triangular_mut(&mut linv) {
            return Err(QpError::NotPositiveDefinite);
        }
        self.j = linv.transpose();
        self.r = DMatrix::zeros(n, n);
        self.nt = DMatrix::zeros(n, me + mi);
        for i in 0..me {
            for k in 0..n {
                self.nt[(k, i)] = p.a_eq[(i, k)];
            }
        }
        for i in 0..mi {
            for k in 0..n {
                self.nt[(k, me + i)] = p.a_in[(i, k)];
            }
        }
        self.d = DVector::zeros(n);
        self.z = DVector::zeros(n);
        self.rv = vec![0.0; n];
        self.u.clear();
        self.active.clear();
        self.is_active = vec![false; me + mi + 2 * n];
        // Unconstrained minimizer x = -J J^T q.
        let qv = DVector::from_column_slice(p.q);
        let jtq = self.j.tr_mul(&qv);
        self.x = -(&self.j * jtq);
        let mut f = 0.5 * qv.dot(&self.x); // tracked for reference; recomputed at the end
        let mut r_norm = 1.0f64;
        let mut iterations = 0usize;

        // Equalities.
        for i in 0..me {
            let c = Constraint::Eq(i);
            self.compute_d(c, me);
            let dd = self.d.norm_squared();
            let dd2 = self.directions();
            let (s, b) = self.slack(c, p);
            let q = self.active.len();
            if dd2 <= 1e-24 * dd.max(f64::MIN_POSITIVE) || dd == 0.0 {
                // Dependent on earlier equalities: fine if consistent, skipped.
                if s.abs() > 1e-9 * (1.0 + b.abs()) {
                    return Err(QpError::Infeasible(c));
                }
                continue;
            }
            let t2 = -s / dd2;
            self.x.axpy(t2, &self.z, 1.0);
            f += t2 * dd2 * (0.5 * t2);
            for k in 0..q {
                self.u[k] -= t2 * self.rv[k];
            }
            let idx = self.index(c, me, mi);
            if !self.add_constraint(c, idx, &mut r_norm) {
                if s.abs() > 1e-9 * (1.0 + b.abs()) {
                    return Err(QpError::Infeasible(c));
                }
                continue;
            }
            self.u.push(t2);
            iterations += 1;
        }

        // Inequalities and bounds.
        while let Some(cp) = self.most_violated(p, warm, me, mi) {
            let idx_p = self.index(cp, me, mi);
            let mut u_new = 0.0;
            loop {
                iterations += 1;
                if iterations > self.max_iterations {
                    return Err(QpError::IterationLimit);
                }
                self.compute_d(cp, me);
                let dd = self.d.norm_squared();
                let dd2 = self.directions();
                let q = self.active.len();
                // Partial step: largest dual step keeping active multipliers >= 0.
                let mut t1 = f64::INFINITY;
                let mut drop = None;
                for k in 0..q {
                    if !matches!(self.active[k], Constraint::Eq(_)) && self.rv[k] > 0.0 {
                        let t = self.u[k] / self.rv[k];
                        if t < t1 {
                            t1 = t;
                            drop = Some(k);
                        }
                    }
                }
                let (s, _) = self.slack(cp, p);
                let t2 = if dd2 <= 1e-24 * dd.max(f64::MIN_POSITIVE) {
                    f64::INFINITY
                } else {
                    -s / dd2
                };
                let t = t1.min(t2);
                if t == f64::INFINITY {
                    return Err(QpError::Infeasible(cp));
                }
                if t2 == f64::INFINITY {
                    // Dual step only.
                    for k in 0..q {
                        self.u[k] -= t * self.rv[k];
                    }
                    u_new += t;
                    let l = drop.expect("finite t1 has an index");
                    let idx = self.index(self.active[l], me, mi);
                    self.delete_constraint(l, idx);
                    continue;
                }
                self.x.axpy(t, &self.z, 1.0);
                f += t * dd2 * (0.5 * t + u_new);
                for k in 0..q {
                    self.u[k] -= t * self.rv[k];
                }
                u_new += t;
                if t2 <= t1 {
                    if !self.add_constraint(cp, idx_p, &mut r_norm) {
                        return Err(QpError::Infeasible(cp));
                    }
                    self.u.push(u_new);
                    break;
                }
                let l = drop.expect("partial step has an index");
                let idx = self.index(self.active[l], me, mi);
                self.delete_constraint(l, idx);
            }
        }

        let hx = p.h * &self.x;
        let _ = f;
        let mut sol = QpSolution {
            x: self.x.as_slice().to_vec(),
            objective: 0.5 * self.x.dot(&hx) + qv.dot(&self.x),
            lambda: vec![0.0; me],
            mu: vec![0.0; mi],
            z: vec![0.0; n],
            active: self.active.clone(),
            iterations,
        };
        for (k, c) in self.active.iter().enumerate() {
            let u = self.u[k];
            match *c {
                Constraint::Eq(i) => sol.lambda[i] = u,
                Constraint::Ineq(i) => sol.mu[i] = u.max(0.0),
                Constraint::Lower(j) => sol.z[j] += u.max(0.0),
                Constraint::Upper(j) => sol.z[j] -= u.max(0.0),
            }
        }
        Ok(sol)
    }

    /// The violated inactive constraint to add next: the first violated one of `warm`,
    /// else the most violated (slack relative to `1 + |b|` and the normal's norm).
    fn most_violated(
        &self,
        p: &QpData,
        warm: &[Constraint],
        me: usize,
        mi: usize,
    ) -> Option<Constraint> {
        let n = self.x.len();
        let tol = self.feasibility_tol;
        let violated = |c: Constraint| -> Option<f64> {
            let valid = match c {
                Constraint::Eq(_) => false,
                Constraint::Ineq(i) => i < mi,
                Constraint::Lower(j) => j < n && p.lower[j] > f64::NEG_INFINITY,
                Constraint::Upper(j) => j < n && p.upper[j] < f64::INFINITY,
            };
            if !valid || self.is_active[self.index(c, me, mi)] {
                return None;
            }
            let (s, b) = self.slack(c, p);
            let scale = match c {
                Constraint::Ineq(i) => self.nt.column(me + i).norm().max(f64::MIN_POSITIVE),
                _ => 1.0,
            };
            (s < -tol * (1.0 + b.abs()) * scale.max(1.0)).then_some(s / scale)
        };
        for &c in warm {
            if violated(c).is_some() {
                return Some(c);
            }
        }
        let mut best: Option<(Constraint, f64)> = None;
        let mut consider = |c: Constraint| {
            if let Some(v) = violated(c) {
                if best.is_none_or(|(_, bv)| v < bv) {
                    best = Some((c, v));
                }
            }
        };
        for i in 0..mi {
            consider(Constraint::Ineq(i));
        }
        for j in 0..n {
            consider(Constraint::Lower(j));
            consider(Constraint::Upper(j));
        }
        best.map(|(c, _)| c)
    }
}
