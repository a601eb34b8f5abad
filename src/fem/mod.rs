//! The finite-element model of the paper's Eq. (1) (derivation in `docs/model.md`).
//!
//! Each node n carries the inertial angle θ_n of the arm's tangent β_n = (cos θ_n, sin θ_n).
//! Inside an element of length l from node a to node b the tangent *vector* is interpolated
//! linearly, so the position is quadratic, r(ξ) = r_a + (ξ − ξ²/2l) β_a + (ξ²/2l) β_b, and every
//! point of the arm is a fixed linear combination of nodal tangents, r(s) = Σ_n c_n(s) β_n.
//! The elbow is two collocated nodes j, j+1 with no element between them.
//!
//! Kinetic energy T = ½ Σ M_mn (γ_m·γ_n) θ̇_m θ̇_n, with M_mn = ∫ρA c_m c_n ds (3-point Gauss,
//! exact for the quadratic shape) + point masses + rotary inertias on nodes; strain energy
//! U = Σ_el (EI/l)(1 − β_a·β_b), i.e. K = Σ_el (EI/l)[[1, −1], [−1, 1]]. Lagrange's equations give
//! Eq. (1), evaluated in [`residual`].

mod kinematics;
pub mod residual;

pub use kinematics::{inverse_kinematics, two_link_inverse_kinematics};

use crate::robot::{Place, Robot};
use nalgebra::{DMatrix, DVector};

/// One beam element between nodes `a` and `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Element {
    pub a: usize,
    pub b: usize,
    /// Length l, m.
    pub length: f64,
    /// Bending stiffness EI, N·m².
    pub ei: f64,
    /// Mass per length ρA, kg/m.
    pub mass_per_length: f64,
}

/// The assembled model: dense mass and stiffness matrices of Eq. (1), position coefficients,
/// and the map from joint torques to generalized forces.
#[derive(Debug, Clone)]
pub struct FeModel {
    /// Number of nodes.
    pub n: usize,
    /// Inboard elbow node j; the outboard one is j + 1.
    pub elbow_node: usize,
    /// The elements, hub to tip.
    pub elements: Vec<Element>,
    /// Mass matrix M_mn of Eq. (1), kg·m².
    pub mass: DMatrix<f64>,
    /// Stiffness matrix K_mn of Eq. (1), N·m.
    pub stiffness: DMatrix<f64>,
    /// Bending damping η, s: dissipation ½ η (EI/l)(θ̇_b − θ̇_a)² per element.
    pub damping: f64,
    /// Viscous joint friction [hub, elbow], N·m·s/rad: −B_1 q̇_1 at the hub, −B_2 q̇_2 at the elbow.
    pub joint_friction: [f64; 2],
    /// Arc length of each node, m.
    pub node_s: Vec<f64>,
    /// Tip position coefficients: r_tip = Σ_n `tip_coeff[n]` β_n.
    pub tip_coeff: DVector<f64>,
    /// Node position coefficients: r_i = Σ_n node_coeff[(i, n)] β_n.
    pub node_coeff: DMatrix<f64>,
    /// Generalized forces of unit joint torques: Q = B τ (n × 2).
    torque_matrix: DMatrix<f64>,
}

/// Gauss–Legendre 3-point rule on [0, 1]: (abscissa, weight).
const GAUSS3: [(f64, f64); 3] = [
    (0.112_701_665_379_258_3, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.887_298_334_620_741_7, 5.0 / 18.0),
];

impl FeModel {
    /// Assemble the model of a validated robot (its design damping η, no joint friction).
    pub fn new(robot: &Robot) -> FeModel {
        let (elements, node_s, elbow_node) = mesh(robot);
        let n = node_s.len();
        // Position coefficients of every node: C_b = C_a + (l/2)(e_a + e_b); the elbow
        // outboard node sits where the inboard one does.
        let mut node_coeff = DMatrix::zeros(n, n);
        for el in &elements {
            let mut row = node_coeff.row(el.a).into_owned();
            row[el.a] += 0.5 * el.length;
            row[el.b] += 0.5 * el.length;
            node_coeff.set_row(el.b, &row);
            if el.b == elbow_node {
                node_coeff.set_row(elbow_node + 1, &row);
            }
        }
        let mut model = FeModel {
            n,
            elbow_node,
            elements,
            mass: DMatrix::zeros(n, n),
            stiffness: DMatrix::zeros(n, n),
            damping: robot.damping,
            joint_friction: [0.0; 2],
            tip_coeff: node_coeff.row(n - 1).transpose(),
            node_s,
            node_coeff,
            torque_matrix: DMatrix::zeros(n, 2),
        };
        model.assemble(robot);
        model
    }

    fn assemble(&mut self, robot: &Robot) {
        let n = self.n;
        let mut c = DVector::zeros(n);
        for el in self.elements.clone() {
            let l = el.length;
            for (x, w) in GAUSS3 {
                let xi = x * l;
                self.coefficients_in(&el, xi, &mut c);
                self.mass.ger(w * l * el.mass_per_length, &c, &c, 1.0);
            }
            let k = el.ei / l;
            self.stiffness[(el.a, el.a)] += k;
            self.stiffness[(el.b, el.b)] += k;
            self.stiffness[(el.a, el.b)] -= k;
            self.stiffness[(el.b, el.a)] -= k;
        }
        for pm in &robot.point_masses {
            let c = self.place_coefficients(pm.at);
            self.mass.ger(pm.mass, &c, &c, 1.0);
        }
        for ri in &robot.rotary_inertias {
            let k = self.place_node(ri.at);
            self.mass[(k, k)] += ri.inertia;
        }
        let j = self.elbow_node;
        self.torque_matrix[(0, 0)] = 1.0;
        self.torque_matrix[(j, 1)] = -1.0;
        self.torque_matrix[(j + 1, 1)] = 1.0;
    }

    /// Position coefficients c_n at distance `xi` into element `el`.
    fn coefficients_in(&self, el: &Element, xi: f64, out: &mut DVector<f64>) {
        let l = el.length;
        out.copy_from(&self.node_coeff.row(el.a).transpose());
        out[el.a] += xi - xi * xi / (2.0 * l);
        out[el.b] += xi * xi / (2.0 * l);
    }

    /// Position coefficients c_n(s) of a place on the arm: r = Σ c_n β_n.
    pub fn place_coefficients(&self, place: Place) -> DVector<f64> {
        match place {
            Place::Hub => DVector::zeros(self.n),
            Place::ElbowInboard | Place::ElbowOutboard => {
                self.node_coeff.row(self.elbow_node).transpose()
            }
            Place::Tip => self.tip_coeff.clone(),
            Place::ArcLength(s) => {
                let el = self
                    .elements
                    .iter()
                    .find(|e| s <= self.node_s[e.b] + 1e-12)
                    .unwrap_or_else(|| self.elements.last().expect("a model has elements"));
                let mut c = DVector::zeros(self.n);
                let xi = (s - self.node_s[el.a]).clamp(0.0, el.length);
                self.coefficients_in(el, xi, &mut c);
                c
            }
        }
    }

    /// The node a rotary inertia at `place` turns with (an arc length is lumped on the
    /// nearest node; at the elbow's arc length, the inboard node).
    pub fn place_node(&self, place: Place) -> usize {
        match place {
            Place::Hub => 0,
            Place::ElbowInboard => self.elbow_node,
            Place::ElbowOutboard => self.elbow_node + 1,
            Place::Tip => self.n - 1,
            Place::ArcLength(s) => {
                let mut best = 0;
                for (i, &si) in self.node_s.iter().enumerate() {
                    if (si - s).abs() < (self.node_s[best] - s).abs() {
                        best = i;
                    }
                }
                best
            }
        }
    }

    /// Generalized forces of unit joint torques: Q = B [τ1, τ2] (hub torque on node 0,
    /// elbow torque −τ2 on node j and +τ2 on node j+1).
    pub fn torque_matrix(&self) -> &DMatrix<f64> {
        &self.torque_matrix
    }

    /// Joint angles q1 = θ_0, q2 = θ_{j+1} − θ_j, rad.
    pub fn joint_angles(&self, theta: &DVector<f64>) -> [f64; 2] {
        [
            theta[0],
            theta[self.elbow_node + 1] - theta[self.elbow_node],
        ]
    }

    /// Joint rates q̇1, q̇2, rad/s (also joint accelerations, given nodal accelerations).
    pub fn joint_rates(&self, rate: &DVector<f64>) -> [f64; 2] {
        self.joint_angles(rate)
    }

    /// Nodal angles of the undeformed arm (straight links) at joint angles q.
    pub fn undeformed(&self, q: [f64; 2]) -> DVector<f64> {
        DVector::from_fn(self.n, |i, _| {
            if i <= self.elbow_node {
                q[0]
            } else {
                q[0] + q[1]
            }
        })
    }

    /// Tip position, m.
    pub fn tip(&self, theta: &DVector<f64>) -> [f64; 2] {
        combine(self.tip_coeff.iter(), theta)
    }

    /// Positions of all nodes, m.
    pub fn node_positions(&self, theta: &DVector<f64>) -> Vec<[f64; 2]> {
        (0..self.n)
            .map(|i| combine(self.node_coeff.row(i).iter(), theta))
            .collect()
    }

    /// Kinetic energy T = ½ Σ M_mn cos(θ_m − θ_n) θ̇_m θ̇_n, J.
    pub fn kinetic_energy(&self, theta: &DVector<f64>, rate: &DVector<f64>) -> f64 {
        self.kinetic_energy_trig(&residual::Trig::of(theta), rate)
    }

    /// Kinetic energy from cached trigonometry (no allocation): with cos(θ_m − θ_n) =
    /// c_m c_n + s_m s_n, T = ½ Σ_mn M_mn (c_m θ̇_m c_n θ̇_n + s_m θ̇_m s_n θ̇_n).
    pub fn kinetic_energy_trig(&self, trig: &residual::Trig, rate: &DVector<f64>) -> f64 {
        let n = self.n;
        let (c, s, v) = (
            &trig.cos.as_slice()[..n],
            &trig.sin.as_slice()[..n],
            &rate.as_slice()[..n],
        );
        let mass = self.mass.as_slice();
        if n <= 32 {
            // M is symmetric: the diagonal plus twice the strictly lower triangle.
            let mut xy = [[0.0f64; 2]; 32];
            for k in 0..n {
                xy[k] = [c[k] * v[k], s[k] * v[k]];
            }
            let xy = &xy[..n];
            let mut t = 0.0;
            for (m, col) in mass.chunks_exact(n).enumerate() {
                let [xm, ym] = xy[m];
                let (mut px, mut py) = (0.0, 0.0);
                for (&mk, &[xk, yk]) in col[m + 1..].iter().zip(&xy[m + 1..]) {
                    px += mk * xk;
                    py += mk * yk;
                }
                t += 0.5 * col[m] * (xm * xm + ym * ym) + xm * px + ym * py;
            }
            return t;
        }
        let mut t = 0.0;
        for (m, col) in mass.chunks_exact(n).enumerate() {
            let (mut px, mut py) = (0.0, 0.0);
            for (k, &mk) in col.iter().enumerate() {
                px += mk * c[k] * v[k];
                py += mk * s[k] * v[k];
            }
            t += v[m] * (c[m] * px + s[m] * py);
        }
        0.5 * t
    }

    /// Strain energy U = Σ_el (EI/l)(1 − cos(θ_b − θ_a)), J (as 2 sin²(Δθ/2), exact for small Δθ).
    pub fn strain_energy(&self, theta: &DVector<f64>) -> f64 {
        self.elements
            .iter()
            .map(|e| 2.0 * e.ei / e.length * (0.5 * (theta[e.b] - theta[e.a])).sin().powi(2))
            .sum()
    }

    /// Strain energy from cached trigonometry, J: 1 − cos Δθ = sin² Δθ / (1 + cos Δθ) with
    /// sin Δθ = s_b c_a − c_b s_a and cos Δθ = c_a c_b + s_a s_b (no cancellation for small Δθ).
    pub fn strain_energy_trig(&self, trig: &residual::Trig) -> f64 {
        let (c, s) = (trig.cos.as_slice(), trig.sin.as_slice());
        self.elements
            .iter()
            .map(|e| {
                let sd = s[e.b] * c[e.a] - c[e.b] * s[e.a];
                let cd = c[e.a] * c[e.b] + s[e.a] * s[e.b];
                let one_minus_cos = if cd > 0.0 {
                    sd * sd / (1.0 + cd)
                } else {
                    1.0 - cd
                };
                e.ei / e.length * one_minus_cos
            })
            .sum()
    }

    /// Tip position from cached trigonometry, m.
    pub fn tip_trig(&self, trig: &residual::Trig) -> [f64; 2] {
        let mut r = [0.0; 2];
        for ((k, c), s) in self
            .tip_coeff
            .iter()
            .zip(trig.cos.iter())
            .zip(trig.sin.iter())
        {
            r[0] += k * c;
            r[1] += k * s;
        }
        r
    }

    /// Dissipated power of bending damping and joint friction at rates θ̇, W.
    pub fn dissipated_power(&self, rate: &DVector<f64>) -> f64 {
        let bend: f64 = self
            .elements
            .iter()
            .map(|e| self.damping * e.ei / e.length * (rate[e.b] - rate[e.a]).powi(2))
            .sum();
        let q = self.joint_rates(rate);
        bend + self.joint_friction[0] * q[0] * q[0] + self.joint_friction[1] * q[1] * q[1]
    }
}

fn combine<'a>(coeff: impl Iterator<Item = &'a f64>, theta: &DVector<f64>) -> [f64; 2] {
    let mut r = [0.0; 2];
    for (c, th) in coeff.zip(theta.iter()) {
        r[0] += c * th.cos();
        r[1] += c * th.sin();
    }
    r
}

/// Cut the segments into elements; returns (elements, node arc lengths, elbow node j).
fn mesh(robot: &Robot) -> (Vec<Element>, Vec<f64>, usize) {
    let mut elements = Vec::new();
    let mut node_s = vec![0.0];
    let mut elbow_node = 0;
    for (i, seg) in robot.segments.iter().enumerate() {
        if i == robot.elbow {
            elbow_node = node_s.len() - 1;
            node_s.push(*node_s.last().expect("hub node"));
        }
        let l = seg.length / seg.elements as f64;
        for _ in 0..seg.elements {
            let a = node_s.len() - 1;
            node_s.push(node_s[a] + l);
            elements.push(Element {
                a,
                b: a + 1,
                length: l,
                ei: seg.ei,
                mass_per_length: seg.mass_per_length,
            });
        }
    }
    (elements, node_s, elbow_node)
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod trig_helper_tests {
    use super::residual::Trig;
    use super::FeModel;
    use crate::Robot;
    use nalgebra::DVector;

    /// The energy and tip helpers from cached trigonometry agree with the direct ones on a
    /// deformed, moving arm: strain energy within 1e-12 relative (its small angle differences
    /// are where 1 − cos would cancel), kinetic energy and tip within 1e-14.
    #[test]
    fn cached_trig_helpers_match_the_direct_ones() {
        let model = FeModel::new(&Robot::sandia());
        let theta = DVector::from_fn(model.n, |i, _| {
            -1.0 + 0.7 * i as f64 + 1e-4 * (i * i) as f64
        });
        let rate = DVector::from_fn(model.n, |i, _| 3.0 - 0.5 * i as f64);
        let trig = Trig::of(&theta);
        let (u, u_trig) = (model.strain_energy(&theta), model.strain_energy_trig(&trig));
        assert!((u - u_trig).abs() <= 1e-12 * u, "strain {u} vs {u_trig}");
        let mut t = 0.0;
        for m in 0..model.n {
            for k in 0..model.n {
                t += 0.5 * model.mass[(m, k)] * (theta[m] - theta[k]).cos() * rate[m] * rate[k];
            }
        }
        let t_trig = model.kinetic_energy_trig(&trig, &rate);
        assert!((t - t_trig).abs() <= 1e-14 * t, "kinetic {t} vs {t_trig}");
        let (p, p_trig) = (model.tip(&theta), model.tip_trig(&trig));
        assert!((p[0] - p_trig[0]).abs() < 1e-14 && (p[1] - p_trig[1]).abs() < 1e-14);
    }
}
