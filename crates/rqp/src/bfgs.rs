//! Damped BFGS approximation of the Hessian of the Lagrangian (M. J. D. Powell, "A fast
//! algorithm for nonlinearly constrained optimization calculations", 1978).
//!
//! With `s = x_{k+1} - x_k`, `y = grad L(x_{k+1}, lambda_{k+1}) - grad L(x_k, lambda_{k+1})`:
//! when `s^T y < theta_min s^T B s` the update uses `r = t y + (1 - t) B s` with
//! `t = (1 - theta_min) s^T B s / (s^T B s - s^T y)`, so that `s^T r = theta_min s^T B s > 0`
//! and `B` stays positive definite. `B <- B - (B s)(B s)^T / s^T B s + r r^T / s^T r`.

use nalgebra::{DMatrix, DVector};

/// The quasi-Newton matrix and its work vectors.
#[derive(Debug, Clone)]
pub(crate) struct Bfgs {
    pub b: DMatrix<f64>,
    bs: DVector<f64>,
    r: DVector<f64>,
    /// Whether the first update still has to rescale the identity.
    fresh: bool,
}

impl Bfgs {
    pub fn new(n: usize) -> Self {
        Self {
            b: DMatrix::identity(n, n),
            bs: DVector::zeros(n),
            r: DVector::zeros(n),
            fresh: true,
        }
    }

    /// Back to the identity (rescaled at the next update).
    pub fn reset(&mut self) {
        self.b.fill_with_identity();
        self.fresh = true;
    }

    /// Damped update; returns whether damping was applied (`None` if the step was too
    /// small to update).
    pub fn update(&mut self, s: &DVector<f64>, y: &DVector<f64>, theta_min: f64) -> Option<bool> {
        let ss = s.norm_squared();
        if ss <= 0.0 || !ss.is_finite() {
            return None;
        }
        if self.fresh {
            // Shanno–Phua scaling of the initial matrix: B0 = (y^T y / s^T y) I.
            let sy = s.dot(y);
            let yy = y.norm_squared();
            if sy > 1e-12 * ss.sqrt() * yy.sqrt() && yy > 0.0 {
                let g = (yy / sy).clamp(1e-6, 1e6);
                self.b.fill_with_identity();
                self.b *= g;
            }
            self.fresh = false;
        }
        self.bs.gemv(1.0, &self.b, s, 0.0);
        let sbs = s.dot(&self.bs);
        if sbs <= f64::MIN_POSITIVE {
            return None;
        }
        let sy = s.dot(y);
        let damped = sy < theta_min * sbs;
        if damped {
            let t = (1.0 - theta_min) * sbs / (sbs - sy);
            self.r.copy_from(y);
            self.r *= t;
            self.r.axpy(1.0 - t, &self.bs, 1.0);
        } else {
            self.r.copy_from(y);
        }
        let sr = s.dot(&self.r);
        if sr <= f64::MIN_POSITIVE || !sr.is_finite() {
            return None;
        }
        self.b.ger(-1.0 / sbs, &self.bs, &self.bs, 1.0);
        self.b.ger(1.0 / sr, &self.r, &self.r, 1.0);
        // Keep exact symmetry against round-off.
        let n = self.b.nrows();
        for i in 0..n {
            for j in 0..i {
                let v = 0.5 * (self.b[(i, j)] + self.b[(j, i)]);
                self.b[(i, j)] = v;
                self.b[(j, i)] = v;
            }
        }
        Some(damped)
    }
}
