//! Threat field, Eq. 1 (SPEC §2). Temporary direct-sum stand-in with the final API; the fast
//! evaluator lands from the `field` branch.

use crate::geom::Vec2;
use crate::scenario::Threat;

/// Relative error bound guaranteed by [`ThreatField`].
pub const FIELD_REL_TOL: f64 = 1e-6;

/// Eq. 1 by direct summation.
pub fn threat_cost_direct(threats: &[Threat], p: Vec2) -> f64 {
    threats.iter().map(|t| { let d2 = t.position.dist2(p); t.strength / (d2 * d2) }).sum()
}

/// The threat field.
#[derive(Clone, Debug, Default)]
pub struct ThreatField { threats: Vec<Threat> }

impl ThreatField {
    /// Build.
    pub fn new(threats: &[Threat]) -> Self { ThreatField { threats: threats.to_vec() } }
    /// J(p).
    pub fn cost(&self, p: Vec2) -> f64 { threat_cost_direct(&self.threats, p) }
    /// Batch.
    pub fn costs(&self, points: &[Vec2], out: &mut [f64]) {
        use rayon::prelude::*;
        out.par_iter_mut().zip(points.par_iter()).for_each(|(o, &p)| *o = self.cost(p));
    }
    /// Insert.
    pub fn insert(&mut self, t: Threat) { self.threats.push(t) }
    /// Threats.
    pub fn threats(&self) -> &[Threat] { &self.threats }
    /// Count.
    pub fn len(&self) -> usize { self.threats.len() }
    /// Empty.
    pub fn is_empty(&self) -> bool { self.threats.is_empty() }
}
