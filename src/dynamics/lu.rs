//! Dense LU factorization with partial pivoting into preallocated storage (no allocation
//! per factorization, unlike `nalgebra::LU::new`), for the Newmark step Jacobian.

use nalgebra::{DMatrix, DVector};

/// LU factors P A = L U of a square matrix, stored in place.
#[derive(Debug, Clone)]
pub struct DenseLu {
    lu: DMatrix<f64>,
    piv: Vec<usize>,
}

impl DenseLu {
    /// Storage for n × n matrices.
    pub fn new(n: usize) -> DenseLu {
        DenseLu {
            lu: DMatrix::zeros(n, n),
            piv: vec![0; n],
        }
    }

    /// Factor `a`; returns false when a pivot is zero or not finite (singular matrix).
    pub fn factor(&mut self, a: &DMatrix<f64>) -> bool {
        let n = self.lu.nrows();
        assert_eq!(a.shape(), (n, n), "matrix must match the factor storage");
        let lu = self.lu.as_mut_slice();
        lu.copy_from_slice(a.as_slice());
        for k in 0..n {
            let col = &lu[k * n..(k + 1) * n];
            let (mut p, mut best) = (k, col[k].abs());
            for (i, v) in col.iter().enumerate().skip(k + 1) {
                if v.abs() > best {
                    best = v.abs();
                    p = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return false;
            }
            self.piv[k] = p;
            if p != k {
                for c in lu.chunks_exact_mut(n) {
                    c.swap(k, p);
                }
            }
            // Column k below the pivot becomes L's; the trailing columns get the rank-1 update.
            let (left, right) = lu.split_at_mut((k + 1) * n);
            let colk = &mut left[k * n..];
            let d = 1.0 / colk[k];
            for l in &mut colk[k + 1..] {
                *l *= d;
            }
            let l = &colk[k + 1..];
            for c in right.chunks_exact_mut(n) {
                let f = c[k];
                if f != 0.0 {
                    for (x, &li) in c[k + 1..].iter_mut().zip(l) {
                        *x -= li * f;
                    }
                }
            }
        }
        true
    }

    /// Solve A x = b in place (b becomes x).
    pub fn solve_in_place(&self, b: &mut DVector<f64>) {
        assert_eq!(
            b.len(),
            self.piv.len(),
            "right-hand side must match the matrix"
        );
        self.substitute(b.as_mut_slice());
    }

    /// Solve A X = B in place for every column of B.
    pub fn solve_columns_in_place(&self, b: &mut DMatrix<f64>) {
        assert_eq!(
            b.nrows(),
            self.piv.len(),
            "right-hand sides must match the matrix"
        );
        self.substitute(b.as_mut_slice());
    }

    /// The inverse A⁻¹ into `inv` (n × n): one solve per column of the identity. For many
    /// right-hand sides a product with the inverse (a matrix multiplication, vectorized)
    /// is several times faster than as many substitutions.
    pub fn inverse_into(&self, inv: &mut DMatrix<f64>) {
        inv.fill_with_identity();
        self.solve_columns_in_place(inv);
    }

    /// The substitutions of P A = L U for the columns of `cols` (column-major, n each).
    /// Each step is applied to all columns before the next (the columns' updates are
    /// independent, so they overlap instead of waiting on each other); zeros ahead of a
    /// column's first non-zero are skipped in the forward pass.
    fn substitute(&self, cols: &mut [f64]) {
        let n = self.piv.len();
        let lu = &self.lu.as_slice()[..n * n];
        for col in cols.chunks_exact_mut(n) {
            for (k, &p) in self.piv.iter().enumerate() {
                if p != k {
                    col.swap(k, p);
                }
            }
        }
        // Forward substitution with unit lower L, column by column of L.
        for (c, l) in lu.chunks_exact(n).enumerate() {
            let l = &l[c + 1..];
            for col in cols.chunks_exact_mut(n) {
                let (head, tail) = col.split_at_mut(c + 1);
                let x = head[c];
                if x != 0.0 {
                    for (bi, &li) in tail.iter_mut().zip(l) {
                        *bi -= li * x;
                    }
                }
            }
        }
        // Back substitution with U.
        for (c, u) in lu.chunks_exact(n).enumerate().rev() {
            let (u, d) = (&u[..c], u[c]);
            for col in cols.chunks_exact_mut(n) {
                let (head, tail) = col.split_at_mut(c);
                let x = tail[0] / d;
                tail[0] = x;
                for (bi, &ui) in head.iter_mut().zip(u) {
                    *bi -= ui * x;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_against_nalgebra() {
        let a = DMatrix::from_fn(7, 7, |i, j| {
            ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 0.5 } else { 0.0 }
        });
        let b = DVector::from_fn(7, |i, _| i as f64 - 2.0);
        let mut lu = DenseLu::new(7);
        assert!(lu.factor(&a));
        let mut x = b.clone();
        lu.solve_in_place(&mut x);
        let xr = a.clone().lu().solve(&b).unwrap();
        assert!((x - &xr).amax() < 1e-12);
        let mut bm = DMatrix::from_fn(7, 3, |i, j| (i + 2 * j) as f64);
        let want = a.clone().lu().solve(&bm).unwrap();
        lu.solve_columns_in_place(&mut bm);
        assert!((bm - want).amax() < 1e-12);
        let mut inv = DMatrix::zeros(7, 7);
        lu.inverse_into(&mut inv);
        assert!((&a * &inv - DMatrix::identity(7, 7)).amax() < 1e-12);
        assert!(!lu.factor(&DMatrix::zeros(7, 7)));
    }
}
