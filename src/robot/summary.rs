//! A short description of a robot: what `flexslew robot check` prints.

use super::*;

/// Counts and totals of a robot's model (node numbering of [`crate::fem`]: node 0 at the hub,
/// elbow nodes j and j+1, the last node at the tip).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSummary {
    pub name: String,
    /// Segments, links, brackets.
    pub segments: usize,
    pub links: usize,
    pub brackets: usize,
    /// Beam elements in all.
    pub elements: usize,
    /// Nodes: 1 + Σ elements + 1 (the elbow is two collocated nodes).
    pub nodes: usize,
    /// The elbow nodes j (inboard) and j+1 (outboard).
    pub elbow_nodes: [usize; 2],
    /// Arm length, hub to elbow, elbow to tip, m.
    pub length: f64,
    pub inboard_length: f64,
    pub outboard_length: f64,
    /// Segments' mass plus point masses, kg.
    pub total_mass: f64,
    /// Hub and elbow torque limits, N·m.
    pub torque_max: [f64; 2],
    /// The torque limits the optimizer plans with, τ_max × planning_fraction, N·m.
    pub planning_torque: [f64; 2],
}

impl Robot {
    /// Counts and totals for messages and `robot check`.
    pub fn summary(&self) -> RobotSummary {
        let count = |k| self.segments.iter().filter(|s| s.kind == k).count();
        let elements: usize = self.segments.iter().map(|s| s.elements).sum();
        let j: usize = self.segments[..self.elbow].iter().map(|s| s.elements).sum();
        let segment_mass: f64 = self
            .segments
            .iter()
            .map(|s| s.mass_per_length * s.length)
            .sum();
        let point_mass: f64 = self.point_masses.iter().map(|p| p.mass).sum();
        RobotSummary {
            name: self.name.clone(),
            segments: self.segments.len(),
            links: count(SegmentKind::Link),
            brackets: count(SegmentKind::Bracket),
            elements,
            nodes: elements + 2,
            elbow_nodes: [j, j + 1],
            length: self.length(),
            inboard_length: self.inboard_length(),
            outboard_length: self.outboard_length(),
            total_mass: segment_mass + point_mass,
            torque_max: [self.motors[0].torque_max, self.motors[1].torque_max],
            planning_torque: [
                self.motors[0].planning_torque(),
                self.motors[1].planning_torque(),
            ],
        }
    }
}
