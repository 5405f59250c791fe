//! The octree spline S(x) = x + Σₖ wₖ(x) dₖ: trilinear displacement vectors at the free octree corners.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::Error;
use crate::octree::Octree;

/// A displacement field on an octree: one vector per free corner, trilinear in each leaf.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(try_from = "SplineData", into = "SplineData")]
pub struct OctreeSpline {
    /// The octree.
    pub octree: Octree,
    /// Displacement of each free corner (dof order).
    pub displacements: Vec<[f64; 3]>,
}

#[derive(Serialize, Deserialize)]
struct SplineData {
    octree: Octree,
    /// Integer corner coordinates (finest resolution) of each displacement.
    corners: Vec<[u32; 3]>,
    displacements: Vec<[f64; 3]>,
}

impl TryFrom<SplineData> for OctreeSpline {
    type Error = Error;
    fn try_from(d: SplineData) -> Result<Self, Error> {
        if d.corners.len() != d.displacements.len() {
            return Err(Error::Invalid(format!(
                "octree spline: {} corners but {} displacements",
                d.corners.len(),
                d.displacements.len()
            )));
        }
        let map: HashMap<[u32; 3], [f64; 3]> = d.corners.iter().copied().zip(d.displacements).collect();
        let mut displacements = Vec::with_capacity(d.octree.n_dofs());
        for k in 0..d.octree.n_dofs() {
            let key = d.octree.dof_key(k);
            match map.get(&key) {
                Some(v) if v.iter().all(|c| c.is_finite()) => displacements.push(*v),
                Some(v) => {
                    return Err(Error::Invalid(format!(
                        "octree spline: corner {key:?} has displacement {v:?}"
                    )));
                }
                None => {
                    return Err(Error::Invalid(format!(
                        "octree spline: no displacement for free corner {key:?}"
                    )));
                }
            }
        }
        Ok(OctreeSpline { octree: d.octree, displacements })
    }
}

impl From<OctreeSpline> for SplineData {
    fn from(s: OctreeSpline) -> Self {
        let corners = (0..s.octree.n_dofs()).map(|k| s.octree.dof_key(k)).collect();
        SplineData { octree: s.octree, corners, displacements: s.displacements }
    }
}

impl OctreeSpline {
    /// The zero displacement on `octree`.
    pub fn zero(octree: Octree) -> Self {
        let n = octree.n_dofs();
        OctreeSpline { octree, displacements: vec![[0.0; 3]; n] }
    }

    /// The displacement u(p).
    pub fn displacement(&self, p: [f64; 3]) -> [f64; 3] {
        let mut w = Vec::with_capacity(32);
        self.octree.weights(p, &mut w);
        let mut u = [0.0; 3];
        for &(d, wk, _) in &w {
            let v = self.displacements[d as usize];
            for a in 0..3 {
                u[a] += wk * v[a];
            }
        }
        u
    }

    /// S(p) = p + u(p).
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let u = self.displacement(p);
        [p[0] + u[0], p[1] + u[1], p[2] + u[2]]
    }

    /// Spatial Jacobian ∇S(p) = I + ∇u(p) (one-sided on leaf faces).
    pub fn jacobian(&self, p: [f64; 3]) -> [[f64; 3]; 3] {
        let mut w = Vec::with_capacity(32);
        self.octree.weights(p, &mut w);
        let mut j = crate::vec3::IDENTITY;
        for &(d, _, g) in &w {
            let v = self.displacements[d as usize];
            for a in 0..3 {
                for b in 0..3 {
                    j[a][b] += v[a] * g[b];
                }
            }
        }
        j
    }

    /// Parameters: the displacements flattened (dof-major, 3 per dof).
    pub fn params(&self) -> Vec<f64> {
        self.displacements.iter().flatten().copied().collect()
    }

    /// Sets the parameters (dof-major, 3 per dof).
    pub fn set_params(&mut self, p: &[f64]) {
        for (d, v) in self.displacements.iter_mut().enumerate() {
            *v = [p[3 * d], p[3 * d + 1], p[3 * d + 2]];
        }
    }

    /// ∂S(p)/∂θ as sparse (parameter index, derivative vector) pairs.
    pub fn param_derivatives(&self, p: [f64; 3]) -> Vec<(usize, [f64; 3])> {
        let mut w = Vec::with_capacity(32);
        self.octree.weights(p, &mut w);
        let mut out = Vec::with_capacity(3 * w.len());
        for &(d, wk, _) in &w {
            for a in 0..3 {
                let mut e = [0.0; 3];
                e[a] = wk;
                out.push((3 * d as usize + a, e));
            }
        }
        out
    }

    /// The same displacement field resampled on another octree (exact when it refines this one).
    pub fn resampled(&self, octree: Octree) -> OctreeSpline {
        let displacements = (0..octree.n_dofs()).map(|d| self.displacement(octree.dof_position(d))).collect();
        OctreeSpline { octree, displacements }
    }
}
