//! The identification's own Levenberg–Marquardt against the `levenberg-marquardt` crate
//! (MINPACK's algorithm) on the same residuals of Eq. (8), from the same start: both must
//! reach the same minimum of a noisy (nonzero-residual) fit.

use flexslew::identify::{identify, IdentifySettings, ServoLog, TransferFunction};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra034::{storage::Owned, DVector, Dyn, OMatrix, Vector4, U4};

struct Eq8 {
    u: Vec<f64>,
    y: Vec<f64>,
    h: f64,
    x: Vector4<f64>,
}

fn tf_of(x: &Vector4<f64>) -> TransferFunction {
    TransferFunction {
        k: x[0].exp(),
        n0: x[1].exp(),
        d1: x[2].exp(),
        d0: x[3].exp(),
    }
}

impl Eq8 {
    fn r(&self, x: &Vector4<f64>) -> Option<Vec<f64>> {
        let sim = tf_of(x).simulate(self.h, &self.u).ok()?;
        Some(
            sim.iter()
                .zip(&self.y)
                .map(|(s, y)| self.h.sqrt() * (s - y))
                .collect(),
        )
    }
}

impl LeastSquaresProblem<f64, Dyn, U4> for Eq8 {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U4>;
    type ParameterStorage = Owned<f64, U4>;
    fn set_params(&mut self, x: &Vector4<f64>) {
        self.x = *x;
    }
    fn params(&self) -> Vector4<f64> {
        self.x
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        self.r(&self.x).map(DVector::from_vec)
    }
    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U4>> {
        let n = self.u.len();
        let mut j = OMatrix::<f64, Dyn, U4>::zeros(n);
        for c in 0..4 {
            let (mut xp, mut xm) = (self.x, self.x);
            xp[c] += 1e-6;
            xm[c] -= 1e-6;
            let (rp, rm) = (self.r(&xp)?, self.r(&xm)?);
            for i in 0..n {
                j[(i, c)] = (rp[i] - rm[i]) / 2e-6;
            }
        }
        Some(j)
    }
}

#[test]
fn same_minimum_as_the_crate() {
    let truth = TransferFunction {
        k: 2.19,
        n0: 10.0,
        d1: 2.23,
        d0: 21.9,
    };
    let n = 1201;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let u: Vec<f64> = t
        .iter()
        .map(|&t| {
            let s = (t / 0.9).min(1.0);
            -1.0212 + 1.3712 * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
        })
        .collect();
    // Deterministic, noise-like misfit of about 1 mrad.
    let y: Vec<f64> = truth
        .simulate(1e-3, &u)
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, v)| v + 1e-3 * ((i as f64 * 0.731).sin() + (i as f64 * 2.113).cos()))
        .collect();
    let log = ServoLog::new(t, u.clone(), y.clone(), "oracle").unwrap();
    let ours = identify(&log, &IdentifySettings::default()).unwrap();
    let x0 = Vector4::new(
        ours.start.k.ln(),
        ours.start.n0.ln(),
        ours.start.d1.ln(),
        ours.start.d0.ln(),
    );
    let problem = Eq8 {
        u,
        y,
        h: 1e-3,
        x: x0,
    };
    let (solved, report) = LevenbergMarquardt::new().minimize(problem);
    assert!(
        report.termination.was_successful(),
        "{:?}",
        report.termination
    );
    let theirs = tf_of(&solved.params());
    for (name, a, b) in [
        ("K", ours.tf.k, theirs.k),
        ("n0", ours.tf.n0, theirs.n0),
        ("d1", ours.tf.d1, theirs.d1),
        ("d0", ours.tf.d0, theirs.d0),
    ] {
        assert!(((a - b) / b).abs() < 1e-6, "{name}: ours {a}, crate {b}");
    }
    let cost_theirs = report.objective_function;
    let cost_ours = 0.5 * ours.rms_error.powi(2) * 1201.0 * 1e-3;
    assert!(
        ((cost_ours - cost_theirs) / cost_theirs).abs() < 1e-8,
        "{cost_ours} vs {cost_theirs}"
    );
}
