//! The rest conditions at t_f (why three: `docs/minimum-time.md`), each a set of rows
//! linear in the final state: R_θ (θ − θ_B) + R_θ̇ θ̇ + R_θ̈ θ̈ = 0.
//!
//! - `modal` (default): linearize Eq. (1) about the undeformed arm at q_B with hub and
//!   elbow free, M φ̈ + K φ = 0; M-orthonormal modes Φ (Cholesky M = L Lᵀ, symmetric
//!   eigenproblem of L⁻¹ K L⁻ᵀ). Rows: the velocities Φ_rᵀ M θ̇ of the two rigid-body modes,
//!   and the displacements Φ_fᵀ M (θ − θ_B) and velocities Φ_fᵀ M θ̇ of the flexible modes
//!   below the cutoff.
//! - `joints`: the paper's Eq. (3) rows q̇_1 = q̇_2 = 0, q̈_1 = q̈_2 = 0.
//! - `exact`: every nodal rate and every element deformation θ_b − θ_a zero.

use crate::fem::residual::Trig;
use crate::fem::FeModel;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Which rest condition holds at t_f.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RestCondition {
    /// Rigid-mode velocities and flexible modes below the cutoff at rest (default).
    #[default]
    Modal,
    /// Joint rates and accelerations zero (the paper's Eq. 3).
    Joints,
    /// All nodal rates and element deformations zero.
    Exact,
}

impl RestCondition {
    pub fn name(self) -> &'static str {
        match self {
            RestCondition::Modal => "modal",
            RestCondition::Joints => "joints",
            RestCondition::Exact => "exact",
        }
    }
}

impl std::str::FromStr for RestCondition {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "modal" => Ok(RestCondition::Modal),
            "joints" => Ok(RestCondition::Joints),
            "exact" => Ok(RestCondition::Exact),
            _ => Err(format!(
                "unknown rest condition `{s}` (expected modal, joints or exact)"
            )),
        }
    }
}

/// The rows of a rest condition.
#[derive(Debug, Clone)]
pub struct RestRows {
    pub condition: RestCondition,
    /// Row names, for violation tables.
    pub names: Vec<String>,
    pub theta: DMatrix<f64>,
    pub rate: DMatrix<f64>,
    pub accel: DMatrix<f64>,
    /// θ_B, the undeformed arm at the end configuration.
    pub theta_end: DVector<f64>,
    /// Natural frequencies (hub and elbow free) of the flexible modes constrained, Hz.
    pub constrained_hz: Vec<f64>,
    /// All natural frequencies of the linearized arm, Hz (rigid modes first).
    pub frequencies_hz: Vec<f64>,
}

/// Why the rest rows could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestError {
    #[error("the linearized mass matrix at the end configuration is not positive definite")]
    MassNotPositive,
}

/// Linearized mass and stiffness of Eq. (1) about the undeformed arm at rest at `theta`.
pub fn linearized(model: &FeModel, theta: &DVector<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = model.n;
    let z = DVector::zeros(n);
    let (mut jt, mut jv, mut ja) = (
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
    );
    model.residual_jacobians(&Trig::of(theta), &z, &z, &mut jt, &mut jv, &mut ja);
    let m = (&ja + ja.transpose()) * 0.5;
    let k = (&jt + jt.transpose()) * 0.5;
    (m, k)
}

/// M-orthonormal modes of (K, M): frequencies ascending (Hz; negative round-off clipped to
/// 0) and Φ with Φᵀ M Φ = I (columns in the same order).
pub fn orthonormal_modes(
    m: &DMatrix<f64>,
    k: &DMatrix<f64>,
) -> Result<(Vec<f64>, DMatrix<f64>), RestError> {
    let chol = m.clone().cholesky().ok_or(RestError::MassNotPositive)?;
    let l = chol.l();
    let x = l
        .solve_lower_triangular(k)
        .ok_or(RestError::MassNotPositive)?; // L⁻¹ K
    let a = l
        .solve_lower_triangular(&x.transpose())
        .ok_or(RestError::MassNotPositive)?; // L⁻¹ K L⁻ᵀ
    let a = (&a + a.transpose()) * 0.5;
    let eig = SymmetricEigen::new(a);
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let n = m.nrows();
    let mut v = DMatrix::zeros(n, n);
    let mut hz = Vec::with_capacity(n);
    for (c, &i) in order.iter().enumerate() {
        v.set_column(c, &eig.eigenvectors.column(i));
        hz.push(eig.eigenvalues[i].max(0.0).sqrt() / (2.0 * std::f64::consts::PI));
    }
    let phi = l
        .tr_solve_lower_triangular(&v)
        .ok_or(RestError::MassNotPositive)?; // L⁻ᵀ V
    Ok((hz, phi))
}

impl RestRows {
    /// The rows of `condition` for the end configuration `theta_end` (undeformed at q_B).
    pub fn new(
        model: &FeModel,
        condition: RestCondition,
        theta_end: &DVector<f64>,
        cutoff_hz: f64,
    ) -> Result<RestRows, RestError> {
        let n = model.n;
        let j = model.elbow_node;
        let (mmat, kmat) = linearized(model, theta_end);
        let (hz, phi) = orthonormal_modes(&mmat, &kmat)?;
        let mut names = Vec::new();
        let mut rows_t: Vec<DVector<f64>> = Vec::new();
        let mut rows_v: Vec<DVector<f64>> = Vec::new();
        let mut rows_a: Vec<DVector<f64>> = Vec::new();
        let zero = DVector::<f64>::zeros(n);
        let mut push = |name: String, t: DVector<f64>, v: DVector<f64>, a: DVector<f64>| {
            names.push(name);
            rows_t.push(t);
            rows_v.push(v);
            rows_a.push(a);
        };
        let mut constrained_hz = Vec::new();
        match condition {
            RestCondition::Modal => {
                let mphi = &mmat * &phi; // column i: M φ_i
                for i in 0..2.min(n) {
                    push(
                        format!("rigid mode {} rate", i + 1),
                        zero.clone(),
                        mphi.column(i).into_owned(),
                        zero.clone(),
                    );
                }
                for (i, &f) in hz.iter().enumerate().skip(2) {
                    if f >= cutoff_hz {
                        continue;
                    }
                    constrained_hz.push(f);
                    let row = mphi.column(i).into_owned();
                    push(
                        format!("mode {} ({f:.2} Hz) displacement", i - 1),
                        row.clone(),
                        zero.clone(),
                        zero.clone(),
                    );
                    push(
                        format!("mode {} ({f:.2} Hz) rate", i - 1),
                        zero.clone(),
                        row,
                        zero.clone(),
                    );
                }
            }
            RestCondition::Joints => {
                let mut e0 = zero.clone();
                e0[0] = 1.0;
                let mut e2 = zero.clone();
                e2[j + 1] = 1.0;
                e2[j] = -1.0;
                push("hub rate".into(), zero.clone(), e0.clone(), zero.clone());
                push("elbow rate".into(), zero.clone(), e2.clone(), zero.clone());
                push("hub acceleration".into(), zero.clone(), zero.clone(), e0);
                push("elbow acceleration".into(), zero.clone(), zero.clone(), e2);
            }
            RestCondition::Exact => {
                for i in 0..n {
                    let mut e = zero.clone();
                    e[i] = 1.0;
                    push(format!("node {i} rate"), zero.clone(), e, zero.clone());
                }
                for a in 0..n - 1 {
                    if a == j {
                        continue;
                    }
                    let mut e = zero.clone();
                    e[a + 1] = 1.0;
                    e[a] = -1.0;
                    push(
                        format!("element {a}-{} deformation", a + 1),
                        e,
                        zero.clone(),
                        zero.clone(),
                    );
                }
            }
        }
        let stack = |rows: &[DVector<f64>]| {
            let mut m = DMatrix::zeros(rows.len(), n);
            for (r, v) in rows.iter().enumerate() {
                m.set_row(r, &v.transpose());
            }
            m
        };
        Ok(RestRows {
            condition,
            names,
            theta: stack(&rows_t),
            rate: stack(&rows_v),
            accel: stack(&rows_a),
            theta_end: theta_end.clone(),
            constrained_hz,
            frequencies_hz: hz,
        })
    }

    /// Append the paper's joint-rate rows q̇_1 = q̇_2 = 0 (Eq. 3) for the elbow between nodes
    /// `elbow_node` and `elbow_node + 1`. With the modal rows they bring the part of the joint
    /// rates carried by the modes above the cutoff to zero at t_f (the modal rows alone leave
    /// the joints turning with the stiff modes above the cutoff).
    pub fn add_joint_rates(&mut self, elbow_node: usize) {
        let n = self.theta.ncols();
        let r = self.len();
        let grow = |m: &DMatrix<f64>| m.clone().resize_vertically(r + 2, 0.0);
        self.theta = grow(&self.theta);
        self.accel = grow(&self.accel);
        self.rate = grow(&self.rate);
        self.rate[(r, 0)] = 1.0;
        self.rate[(r + 1, elbow_node + 1)] = 1.0;
        self.rate[(r + 1, elbow_node)] = -1.0;
        debug_assert!(elbow_node + 1 < n);
        self.names.push("hub rate".into());
        self.names.push("elbow rate".into());
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Row values at a final state.
    pub fn values(
        &self,
        theta: &DVector<f64>,
        rate: &DVector<f64>,
        accel: &DVector<f64>,
    ) -> DVector<f64> {
        &self.theta * (theta - &self.theta_end) + &self.rate * rate + &self.accel * accel
    }

    /// Row gradients w.r.t. the decision vector from the final-state sensitivities.
    pub fn jacobian(
        &self,
        s_theta: &DMatrix<f64>,
        s_rate: &DMatrix<f64>,
        s_accel: &DMatrix<f64>,
    ) -> DMatrix<f64> {
        &self.theta * s_theta + &self.rate * s_rate + &self.accel * s_accel
    }
}
