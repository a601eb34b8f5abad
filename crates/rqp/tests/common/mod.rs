//! Hock–Schittkowski test problems (W. Hock, K. Schittkowski, *Test Examples for Nonlinear
//! Programming Codes*, Lecture Notes in Economics and Mathematical Systems 187, 1981),
//! transcribed from the published definitions with hand-derived gradients (checked
//! against central differences in `hock_schittkowski.rs`). Inequalities are `g(x) >= 0`,
//! as in the book.
#![allow(dead_code)]
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;
use rqp::{Dims, EvalError, Evaluation, Problem, Request};

/// Fills values and derivatives at `x`.
pub type EvalFn = fn(&[f64], &mut Evaluation);

/// Fills the Hessian of the Lagrangian `f - lambda^T c - mu^T g` at `x`.
pub type HessFn = fn(&[f64], &[f64], &[f64], &mut DMatrix<f64>);

/// One HS problem with its standard start and published solution.
pub struct Hs {
    pub name: &'static str,
    pub dims: Dims,
    pub x0: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub f_star: f64,
    pub x_star: Vec<f64>,
    pub eval: EvalFn,
    /// Fill derivatives during `Values` (and set `gradients_filled`).
    pub fill_gradients_with_values: bool,
    /// The exact Hessian of the Lagrangian, where transcribed.
    pub hess: Option<HessFn>,
    /// Offer the exact Hessian (when there is one) to the solver.
    pub offer_hessian: bool,
}

impl Problem for Hs {
    fn dims(&self) -> Dims {
        self.dims
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l.copy_from_slice(&self.lower);
        u.copy_from_slice(&self.upper);
    }
    fn evaluate(&mut self, x: &[f64], r: Request, e: &mut Evaluation) -> Result<(), EvalError> {
        (self.eval)(x, e);
        if r == Request::Values && self.fill_gradients_with_values {
            e.gradients_filled = true;
        }
        Ok(())
    }
    fn hessian(
        &mut self,
        x: &[f64],
        lambda: &[f64],
        mu: &[f64],
        out: &mut DMatrix<f64>,
    ) -> Result<bool, EvalError> {
        match self.hess {
            Some(h) if self.offer_hessian => {
                out.fill(0.0);
                h(x, lambda, mu, out);
                Ok(true)
            }
            _ => Ok(false),
        }
    }
}

/// Fill `out` from the rows of `m`.
fn set(out: &mut DMatrix<f64>, m: &[&[f64]]) {
    for (i, r) in m.iter().enumerate() {
        for (j, v) in r.iter().enumerate() {
            out[(i, j)] = *v;
        }
    }
}

const INF: f64 = f64::INFINITY;

fn hs(
    name: &'static str,
    (n, n_eq, n_ineq): (usize, usize, usize),
    x0: &[f64],
    f_star: f64,
    x_star: &[f64],
    eval: EvalFn,
) -> Hs {
    Hs {
        name,
        dims: Dims { n, n_eq, n_ineq },
        x0: x0.to_vec(),
        lower: vec![-INF; n],
        upper: vec![INF; n],
        f_star,
        x_star: x_star.to_vec(),
        eval,
        fill_gradients_with_values: false,
        hess: None,
        offer_hessian: true,
    }
}

pub fn hs6() -> Hs {
    let mut p = hs("HS6", (2, 1, 0), &[-1.2, 1.0], 0.0, &[1.0, 1.0], |x, e| {
        e.f = (1.0 - x[0]).powi(2);
        e.grad_f[0] = -2.0 * (1.0 - x[0]);
        e.grad_f[1] = 0.0;
        e.c[0] = 10.0 * (x[1] - x[0] * x[0]);
        e.jac_c[(0, 0)] = -20.0 * x[0];
        e.jac_c[(0, 1)] = 10.0;
    });
    p.hess = Some(|_, l, _, h| set(h, &[&[2.0 + 20.0 * l[0], 0.0], &[0.0, 0.0]]));
    p
}

pub fn hs7() -> Hs {
    let s3 = 3f64.sqrt();
    hs("HS7", (2, 1, 0), &[2.0, 2.0], -s3, &[0.0, s3], |x, e| {
        let a = 1.0 + x[0] * x[0];
        e.f = a.ln() - x[1];
        e.grad_f[0] = 2.0 * x[0] / a;
        e.grad_f[1] = -1.0;
        e.c[0] = a * a + x[1] * x[1] - 4.0;
        e.jac_c[(0, 0)] = 4.0 * a * x[0];
        e.jac_c[(0, 1)] = 2.0 * x[1];
    })
}

pub fn hs14() -> Hs {
    let s7 = 7f64.sqrt();
    let mut p = hs(
        "HS14",
        (2, 1, 1),
        &[2.0, 2.0],
        9.0 - 23.0 * s7 / 8.0,
        &[0.5 * (s7 - 1.0), 0.25 * (s7 + 1.0)],
        |x, e| {
            e.f = (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2);
            e.grad_f[0] = 2.0 * (x[0] - 2.0);
            e.grad_f[1] = 2.0 * (x[1] - 1.0);
            e.c[0] = x[0] - 2.0 * x[1] + 1.0;
            e.jac_c[(0, 0)] = 1.0;
            e.jac_c[(0, 1)] = -2.0;
            e.g[0] = -0.25 * x[0] * x[0] - x[1] * x[1] + 1.0;
            e.jac_g[(0, 0)] = -0.5 * x[0];
            e.jac_g[(0, 1)] = -2.0 * x[1];
        },
    );
    p.hess = Some(|_, _, m, h| set(h, &[&[2.0 + 0.5 * m[0], 0.0], &[0.0, 2.0 + 2.0 * m[0]]]));
    p
}

pub fn hs26() -> Hs {
    hs(
        "HS26",
        (3, 1, 0),
        &[-2.6, 2.0, 2.0],
        0.0,
        &[1.0, 1.0, 1.0],
        |x, e| {
            let a = x[0] - x[1];
            let b = x[1] - x[2];
            e.f = a * a + b.powi(4);
            e.grad_f[0] = 2.0 * a;
            e.grad_f[1] = -2.0 * a + 4.0 * b.powi(3);
            e.grad_f[2] = -4.0 * b.powi(3);
            e.c[0] = (1.0 + x[1] * x[1]) * x[0] + x[2].powi(4) - 3.0;
            e.jac_c[(0, 0)] = 1.0 + x[1] * x[1];
            e.jac_c[(0, 1)] = 2.0 * x[1] * x[0];
            e.jac_c[(0, 2)] = 4.0 * x[2].powi(3);
        },
    )
}

pub fn hs28() -> Hs {
    let mut p = hs(
        "HS28",
        (3, 1, 0),
        &[-4.0, 1.0, 1.0],
        0.0,
        &[0.5, -0.5, 0.5],
        |x, e| {
            let a = x[0] + x[1];
            let b = x[1] + x[2];
            e.f = a * a + b * b;
            e.grad_f[0] = 2.0 * a;
            e.grad_f[1] = 2.0 * a + 2.0 * b;
            e.grad_f[2] = 2.0 * b;
            e.c[0] = x[0] + 2.0 * x[1] + 3.0 * x[2] - 1.0;
            e.jac_c[(0, 0)] = 1.0;
            e.jac_c[(0, 1)] = 2.0;
            e.jac_c[(0, 2)] = 3.0;
        },
    );
    p.hess = Some(|_, _, _, h| set(h, &[&[2.0, 2.0, 0.0], &[2.0, 4.0, 2.0], &[0.0, 2.0, 2.0]]));
    p
}

pub fn hs35() -> Hs {
    let mut p = hs(
        "HS35",
        (3, 0, 1),
        &[0.5, 0.5, 0.5],
        1.0 / 9.0,
        &[4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0],
        |x, e| {
            e.f = 9.0 - 8.0 * x[0] - 6.0 * x[1] - 4.0 * x[2]
                + 2.0 * x[0] * x[0]
                + 2.0 * x[1] * x[1]
                + x[2] * x[2]
                + 2.0 * x[0] * x[1]
                + 2.0 * x[0] * x[2];
            e.grad_f[0] = -8.0 + 4.0 * x[0] + 2.0 * x[1] + 2.0 * x[2];
            e.grad_f[1] = -6.0 + 4.0 * x[1] + 2.0 * x[0];
            e.grad_f[2] = -4.0 + 2.0 * x[2] + 2.0 * x[0];
            e.g[0] = 3.0 - x[0] - x[1] - 2.0 * x[2];
            e.jac_g[(0, 0)] = -1.0;
            e.jac_g[(0, 1)] = -1.0;
            e.jac_g[(0, 2)] = -2.0;
        },
    );
    p.lower = vec![0.0; 3];
    p.hess = Some(|_, _, _, h| set(h, &[&[4.0, 2.0, 2.0], &[2.0, 4.0, 0.0], &[2.0, 0.0, 2.0]]));
    p
}

pub fn hs39() -> Hs {
    hs(
        "HS39",
        (4, 2, 0),
        &[2.0; 4],
        -1.0,
        &[1.0, 1.0, 0.0, 0.0],
        |x, e| {
            e.f = -x[0];
            e.grad_f.copy_from_slice(&[-1.0, 0.0, 0.0, 0.0]);
            e.c[0] = x[1] - x[0].powi(3) - x[2] * x[2];
            e.c[1] = x[0] * x[0] - x[1] - x[3] * x[3];
            e.jac_c.fill(0.0);
            e.jac_c[(0, 0)] = -3.0 * x[0] * x[0];
            e.jac_c[(0, 1)] = 1.0;
            e.jac_c[(0, 2)] = -2.0 * x[2];
            e.jac_c[(1, 0)] = 2.0 * x[0];
            e.jac_c[(1, 1)] = -1.0;
            e.jac_c[(1, 3)] = -2.0 * x[3];
        },
    )
}

pub fn hs43() -> Hs {
    let mut p = hs(
        "HS43",
        (4, 0, 3),
        &[0.0; 4],
        -44.0,
        &[0.0, 1.0, 2.0, -1.0],
        |x, e| {
            let (a, b, c, d) = (x[0], x[1], x[2], x[3]);
            e.f = a * a + b * b + 2.0 * c * c + d * d - 5.0 * a - 5.0 * b - 21.0 * c + 7.0 * d;
            e.grad_f.copy_from_slice(&[
                2.0 * a - 5.0,
                2.0 * b - 5.0,
                4.0 * c - 21.0,
                2.0 * d + 7.0,
            ]);
            e.g[0] = 8.0 - a * a - b * b - c * c - d * d - a + b - c + d;
            e.g[1] = 10.0 - a * a - 2.0 * b * b - c * c - 2.0 * d * d + a + d;
            e.g[2] = 5.0 - 2.0 * a * a - b * b - c * c - 2.0 * a + b + d;
            let rows = [
                [
                    -2.0 * a - 1.0,
                    -2.0 * b + 1.0,
                    -2.0 * c - 1.0,
                    -2.0 * d + 1.0,
                ],
                [-2.0 * a + 1.0, -4.0 * b, -2.0 * c, -4.0 * d + 1.0],
                [-4.0 * a - 2.0, -2.0 * b + 1.0, -2.0 * c, 1.0],
            ];
            for (i, r) in rows.iter().enumerate() {
                for j in 0..4 {
                    e.jac_g[(i, j)] = r[j];
                }
            }
        },
    );
    p.hess = Some(|_, _, m, h| {
        let d = [
            2.0 + 2.0 * (m[0] + m[1] + 2.0 * m[2]),
            2.0 + 2.0 * m[0] + 4.0 * m[1] + 2.0 * m[2],
            4.0 + 2.0 * (m[0] + m[1] + m[2]),
            2.0 + 2.0 * m[0] + 4.0 * m[1],
        ];
        for j in 0..4 {
            h[(j, j)] = d[j];
        }
    });
    p
}

pub fn hs48() -> Hs {
    let mut p = hs(
        "HS48",
        (5, 2, 0),
        &[3.0, 5.0, -3.0, 2.0, -2.0],
        0.0,
        &[1.0; 5],
        |x, e| {
            e.f = (x[0] - 1.0).powi(2) + (x[1] - x[2]).powi(2) + (x[3] - x[4]).powi(2);
            e.grad_f[0] = 2.0 * (x[0] - 1.0);
            e.grad_f[1] = 2.0 * (x[1] - x[2]);
            e.grad_f[2] = -2.0 * (x[1] - x[2]);
            e.grad_f[3] = 2.0 * (x[3] - x[4]);
            e.grad_f[4] = -2.0 * (x[3] - x[4]);
            e.c[0] = x.iter().sum::<f64>() - 5.0;
            e.c[1] = x[2] - 2.0 * (x[3] + x[4]) + 3.0;
            for j in 0..5 {
                e.jac_c[(0, j)] = 1.0;
            }
            let r = [0.0, 0.0, 1.0, -2.0, -2.0];
            for j in 0..5 {
                e.jac_c[(1, j)] = r[j];
            }
        },
    );
    p.hess = Some(|_, _, _, h| {
        set(
            h,
            &[
                &[2.0, 0.0, 0.0, 0.0, 0.0],
                &[0.0, 2.0, -2.0, 0.0, 0.0],
                &[0.0, -2.0, 2.0, 0.0, 0.0],
                &[0.0, 0.0, 0.0, 2.0, -2.0],
                &[0.0, 0.0, 0.0, -2.0, 2.0],
            ],
        )
    });
    p
}

pub fn hs71() -> Hs {
    let mut p = hs(
        "HS71",
        (4, 1, 1),
        &[1.0, 5.0, 5.0, 1.0],
        17.0140173,
        &[1.0, 4.7429994, 3.8211503, 1.3794082],
        |x, e| {
            let s = x[0] + x[1] + x[2];
            e.f = x[0] * x[3] * s + x[2];
            e.grad_f[0] = x[3] * s + x[0] * x[3];
            e.grad_f[1] = x[0] * x[3];
            e.grad_f[2] = x[0] * x[3] + 1.0;
            e.grad_f[3] = x[0] * s;
            e.c[0] = x.iter().map(|v| v * v).sum::<f64>() - 40.0;
            for j in 0..4 {
                e.jac_c[(0, j)] = 2.0 * x[j];
            }
            e.g[0] = x[0] * x[1] * x[2] * x[3] - 25.0;
            e.jac_g[(0, 0)] = x[1] * x[2] * x[3];
            e.jac_g[(0, 1)] = x[0] * x[2] * x[3];
            e.jac_g[(0, 2)] = x[0] * x[1] * x[3];
            e.jac_g[(0, 3)] = x[0] * x[1] * x[2];
        },
    );
    p.lower = vec![1.0; 4];
    p.upper = vec![5.0; 4];
    p
}

pub fn hs76() -> Hs {
    let mut p = hs(
        "HS76",
        (4, 0, 3),
        &[0.5; 4],
        -103.0 / 22.0,
        &[3.0 / 11.0, 23.0 / 11.0, 0.0, 6.0 / 11.0],
        |x, e| {
            let (a, b, c, d) = (x[0], x[1], x[2], x[3]);
            e.f = a * a + 0.5 * b * b + c * c + 0.5 * d * d - a * c + c * d - a - 3.0 * b + c - d;
            e.grad_f.copy_from_slice(&[
                2.0 * a - c - 1.0,
                b - 3.0,
                2.0 * c - a + d + 1.0,
                d + c - 1.0,
            ]);
            e.g[0] = 5.0 - a - 2.0 * b - c - d;
            e.g[1] = 4.0 - 3.0 * a - b - 2.0 * c + d;
            e.g[2] = b + 4.0 * c - 1.5;
            let rows = [
                [-1.0, -2.0, -1.0, -1.0],
                [-3.0, -1.0, -2.0, 1.0],
                [0.0, 1.0, 4.0, 0.0],
            ];
            for (i, r) in rows.iter().enumerate() {
                for j in 0..4 {
                    e.jac_g[(i, j)] = r[j];
                }
            }
        },
    );
    p.lower = vec![0.0; 4];
    p.hess = Some(|_, _, _, h| {
        set(
            h,
            &[
                &[2.0, 0.0, -1.0, 0.0],
                &[0.0, 1.0, 0.0, 0.0],
                &[-1.0, 0.0, 2.0, 1.0],
                &[0.0, 0.0, 1.0, 1.0],
            ],
        )
    });
    p
}

pub fn hs77() -> Hs {
    hs(
        "HS77",
        (5, 2, 0),
        &[2.0; 5],
        0.24150513,
        &[1.166172, 1.182111, 1.380257, 1.506036, 0.6109203],
        |x, e| {
            e.f = (x[0] - 1.0).powi(2)
                + (x[0] - x[1]).powi(2)
                + (x[2] - 1.0).powi(2)
                + (x[3] - 1.0).powi(4)
                + (x[4] - 1.0).powi(6);
            e.grad_f[0] = 2.0 * (x[0] - 1.0) + 2.0 * (x[0] - x[1]);
            e.grad_f[1] = -2.0 * (x[0] - x[1]);
            e.grad_f[2] = 2.0 * (x[2] - 1.0);
            e.grad_f[3] = 4.0 * (x[3] - 1.0).powi(3);
            e.grad_f[4] = 6.0 * (x[4] - 1.0).powi(5);
            let s2 = 2f64.sqrt();
            e.c[0] = x[0] * x[0] * x[3] + (x[3] - x[4]).sin() - 2.0 * s2;
            e.c[1] = x[1] + x[2].powi(4) * x[3] * x[3] - 8.0 - s2;
            let co = (x[3] - x[4]).cos();
            let r0 = [2.0 * x[0] * x[3], 0.0, 0.0, x[0] * x[0] + co, -co];
            let r1 = [
                0.0,
                1.0,
                4.0 * x[2].powi(3) * x[3] * x[3],
                2.0 * x[2].powi(4) * x[3],
                0.0,
            ];
            for j in 0..5 {
                e.jac_c[(0, j)] = r0[j];
                e.jac_c[(1, j)] = r1[j];
            }
        },
    )
}

pub fn hs100() -> Hs {
    hs(
        "HS100",
        (7, 0, 4),
        &[1.0, 2.0, 0.0, 4.0, 0.0, 1.0, 1.0],
        680.6300573,
        &[
            2.330499, 1.951372, -0.4775414, 4.365726, -0.6244870, 1.038131, 1.594227,
        ],
        |x, e| {
            let [x1, x2, x3, x4, x5, x6, x7] = [x[0], x[1], x[2], x[3], x[4], x[5], x[6]];
            e.f = (x1 - 10.0).powi(2)
                + 5.0 * (x2 - 12.0).powi(2)
                + x3.powi(4)
                + 3.0 * (x4 - 11.0).powi(2)
                + 10.0 * x5.powi(6)
                + 7.0 * x6 * x6
                + x7.powi(4)
                - 4.0 * x6 * x7
                - 10.0 * x6
                - 8.0 * x7;
            e.grad_f.copy_from_slice(&[
                2.0 * (x1 - 10.0),
                10.0 * (x2 - 12.0),
                4.0 * x3.powi(3),
                6.0 * (x4 - 11.0),
                60.0 * x5.powi(5),
                14.0 * x6 - 4.0 * x7 - 10.0,
                4.0 * x7.powi(3) - 4.0 * x6 - 8.0,
            ]);
            e.g[0] = 127.0 - 2.0 * x1 * x1 - 3.0 * x2.powi(4) - x3 - 4.0 * x4 * x4 - 5.0 * x5;
            e.g[1] = 282.0 - 7.0 * x1 - 3.0 * x2 - 10.0 * x3 * x3 - x4 + x5;
            e.g[2] = 196.0 - 23.0 * x1 - x2 * x2 - 6.0 * x6 * x6 + 8.0 * x7;
            e.g[3] =
                -4.0 * x1 * x1 - x2 * x2 + 3.0 * x1 * x2 - 2.0 * x3 * x3 - 5.0 * x6 + 11.0 * x7;
            let rows = [
                [
                    -4.0 * x1,
                    -12.0 * x2.powi(3),
                    -1.0,
                    -8.0 * x4,
                    -5.0,
                    0.0,
                    0.0,
                ],
                [-7.0, -3.0, -20.0 * x3, -1.0, 1.0, 0.0, 0.0],
                [-23.0, -2.0 * x2, 0.0, 0.0, 0.0, -12.0 * x6, 8.0],
                [
                    -8.0 * x1 + 3.0 * x2,
                    -2.0 * x2 + 3.0 * x1,
                    -4.0 * x3,
                    0.0,
                    0.0,
                    -5.0,
                    11.0,
                ],
            ];
            for (i, r) in rows.iter().enumerate() {
                for j in 0..7 {
                    e.jac_g[(i, j)] = r[j];
                }
            }
        },
    )
}

/// All problems of the suite.
pub fn suite() -> Vec<Hs> {
    vec![
        hs6(),
        hs7(),
        hs14(),
        hs26(),
        hs28(),
        hs35(),
        hs39(),
        hs43(),
        hs48(),
        hs71(),
        hs76(),
        hs77(),
        hs100(),
    ]
}
