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
        self.lu.copy_from(a);
        let n = self.lu.nrows();
        for k in 0..n {
            let mut p = k;
            let mut best = self.lu[(k, k)].abs();
            for i in k + 1..n {
                let v = self.lu[(i, k)].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return false;
            }
            self.piv[k] = p;
            if p != k {
                self.lu.swap_rows(k, p);
            }
            let d = 1.0 / self.lu[(k, k)];
            for i in k + 1..n {
                self.lu[(i, k)] *= d;
            }
            for c in k + 1..n {
                let f = self.lu[(k, c)];
                if f != 0.0 {
                    for i in k + 1..n {
                        let l = self.lu[(i, k)];
                        self.lu[(i, c)] -= l * f;
                    }
                }
            }
        }
        true
    }

    /// Solve A x = b in place (b becomes x).
    pub fn solve_in_place(&self, b: &mut DVector<f64>) {
        let n = self.lu.nrows();
        for k in 0..n {
            b.swap_rows(k, self.piv[k]);
        }
        for c in 0..n {
            let x = b[c];
            for i in c + 1..n {
                b[i] -= self.lu[(i, c)] * x;
            }
        }
        for c in (0..n).rev() {
            b[c] /= self.lu[(c, c)];
            let x = b[c];
            for i in 0..c {
                b[i] -= self.lu[(i, c)] * x;
            }
        }
    }

    /// Solve A X = B in place for every column of B.
    pub fn solve_columns_in_place(&self, b: &mut DMatrix<f64>) {
        let n = self.lu.nrows();
        for k in 0..n {
            b.swap_rows(k, self.piv[k]);
        }
        for j in 0..b.ncols() {
            let mut col = b.column_mut(j);
            for c in 0..n {
                let x = col[c];
                for i in c + 1..n {
                    col[i] -= self.lu[(i, c)] * x;
                }
            }
            for c in (0..n).rev() {
                col[c] /= self.lu[(c, c)];
                let x = col[c];
                for i in 0..c {
                    col[i] -= self.lu[(i, c)] * x;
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
        assert!(!lu.factor(&DMatrix::zeros(7, 7)));
    }
}
