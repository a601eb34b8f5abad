//! Linearized modes of Eq. (1) about an undeformed configuration.
//!
//! About the straight-link configuration θ* with elbow angle q2, at rest, Eq. (1) linearizes
//! to M_lin δθ̈ + K_lin δθ = 0 with M_lin,mn = M_mn cos(θ*_m − θ*_n) and K_lin = ∂r/∂θ. Hub
//! and elbow conditions are imposed by a map θ = T θ_r (clamped hub: θ_0 = 0; locked elbow:
//! θ_{j+1} = θ_j). The generalized eigenproblem K_r φ = ω² M_r φ is solved as a symmetric one:
//! Cholesky M_r = L Lᵀ, then the eigenvalues of L⁻¹ K_r L⁻ᵀ.

use super::DynamicsError;
use crate::fem::residual::Trig;
use crate::fem::FeModel;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// The hub's boundary condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HubBoundary {
    /// θ_0 held fixed.
    Clamped,
    /// The hub turns freely.
    Free,
}

/// The elbow joint's condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElbowJoint {
    /// q2 held fixed (θ_{j+1} = θ_j + const).
    Locked,
    /// The elbow turns freely.
    Free,
}

/// Natural frequencies and mode shapes, in ascending frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// Natural frequencies, Hz (rigid-body modes are 0).
    pub frequencies_hz: Vec<f64>,
    /// Eigenvalues ω², (rad/s)² (tiny negative round-off on rigid-body modes is kept).
    pub eigenvalues: Vec<f64>,
    /// Mode shapes in nodal angles, one column per mode, normalized so that φᵀ M_lin φ = I.
    pub shapes: DMatrix<f64>,
    /// The linearized mass matrix M_lin (n × n).
    pub mass: DMatrix<f64>,
    /// The linearized stiffness matrix K_lin (n × n).
    pub stiffness: DMatrix<f64>,
}

/// Modes about the undeformed arm at elbow angle `elbow_angle` (rad).
pub fn modes(
    model: &FeModel,
    elbow_angle: f64,
    hub: HubBoundary,
    elbow: ElbowJoint,
) -> Result<Modes, DynamicsError> {
    if !elbow_angle.is_finite() {
        return Err(DynamicsError::Setting(format!(
            "elbow angle {elbow_angle}: must be finite"
        )));
    }
    let n = model.n;
    let theta = model.undeformed([0.0, elbow_angle]);
    let trig = Trig::of(&theta);
    let zero = DVector::zeros(n);
    let mut m_lin = DMatrix::zeros(n, n);
    let mut k_lin = DMatrix::zeros(n, n);
    model.jacobian(&trig, &zero, &zero, [1.0, 0.0, 0.0], &mut m_lin);
    model.jacobian(&trig, &zero, &zero, [0.0, 0.0, 1.0], &mut k_lin);
    let k_lin = (&k_lin + k_lin.transpose()) * 0.5;

    // Reduced coordinates: every node but the clamped hub and the locked elbow's outboard node.
    let j = model.elbow_node;
    let kept: Vec<usize> = (0..n)
        .filter(|&i| {
            !(hub == HubBoundary::Clamped && i == 0 || elbow == ElbowJoint::Locked && i == j + 1)
        })
        .collect();
    let mut t = DMatrix::zeros(n, kept.len());
    for (c, &i) in kept.iter().enumerate() {
        t[(i, c)] = 1.0;
        if elbow == ElbowJoint::Locked && i == j {
            t[(j + 1, c)] = 1.0;
        }
    }
    let mr = t.transpose() * &m_lin * &t;
    let kr = t.transpose() * &k_lin * &t;
    let chol = nalgebra::Cholesky::new(mr).ok_or(DynamicsError::SingularMass)?;
    let l = chol.l();
    let x = l
        .solve_lower_triangular(&kr)
        .ok_or(DynamicsError::SingularMass)?;
    let a = l
        .solve_lower_triangular(&x.transpose())
        .ok_or(DynamicsError::SingularMass)?;
    let a = (&a + a.transpose()) * 0.5;
    let eig = SymmetricEigen::new(a);
    let mut order: Vec<usize> = (0..kept.len()).collect();
    order.sort_by(|&p, &q| eig.eigenvalues[p].total_cmp(&eig.eigenvalues[q]));
    let lt = l.transpose();
    let mut shapes = DMatrix::zeros(n, kept.len());
    let mut eigenvalues = Vec::with_capacity(kept.len());
    for (c, &p) in order.iter().enumerate() {
        let y = eig.eigenvectors.column(p).into_owned();
        let phi_r = lt
            .solve_upper_triangular(&y)
            .ok_or(DynamicsError::SingularMass)?;
        let mut phi = &t * phi_r;
        // Sign convention: the largest nodal angle is positive.
        let imax = phi.iamax();
        if phi[imax] < 0.0 {
            phi.neg_mut();
        }
        shapes.set_column(c, &phi);
        eigenvalues.push(eig.eigenvalues[p]);
    }
    let frequencies_hz = eigenvalues
        .iter()
        .map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
        .collect();
    Ok(Modes {
        frequencies_hz,
        eigenvalues,
        shapes,
        mass: m_lin,
        stiffness: k_lin,
    })
}
