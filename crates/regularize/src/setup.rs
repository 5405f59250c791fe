//! What both strategies share: surface nodes, the radius, whole-mesh scans
//! and the final report.

use meshmatch_field::DistanceField;
use meshmatch_mesh::certify::Validity;
use meshmatch_mesh::quality::ElementQuality;
use meshmatch_mesh::{CellType, MAX_NODES, Mesh};
use std::sync::atomic::{AtomicU8, Ordering};

use rayon::prelude::*;

use crate::corner_tets::{mean_edge, norm, sub};
use crate::region::{Adjacency, is_boundary_node};
use crate::{Error, Params, Report, Strategy, SurfaceNodes, validity};

/// State of one element.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ElementState {
    /// Some corner has detJ <= 0.
    pub irregular: bool,
    /// Certified valid (detJ > 0 everywhere).
    pub valid: bool,
    /// Scaled Jacobian.
    pub quality: f64,
}

/// Most nodes of a linear kind (hex8).
pub(crate) const MAX_LINEAR: usize = 8;

/// The kind of element `e` (of a linear kind), its node coordinates at `points` and their number:
/// the (at most 8) nodes instead of a whole `ElementCoords` (27 nodes).
pub(crate) fn gather(
    mesh: &Mesh,
    points: &[[f64; 3]],
    e: usize,
) -> (CellType, [[f64; 3]; MAX_LINEAR], usize) {
    let nodes = mesh.cell(e);
    let mut xyz = [[0.0; 3]; MAX_LINEAR];
    for (dst, &n) in xyz.iter_mut().zip(nodes) {
        *dst = points[n];
    }
    (mesh.cell_types[e], xyz, nodes.len().min(MAX_LINEAR))
}

/// The state of element `e` (of a linear kind) at `points`.
pub(crate) fn element_state(mesh: &Mesh, points: &[[f64; 3]], e: usize) -> ElementState {
    let (kind, xyz, n) = gather(mesh, points, e);
    state_of(kind, &xyz[..n])
}

/// The state of an element of this kind with these node coordinates.
///
/// Certified valid implies positive corners (the corner values are
/// Bernstein coefficients of `det J`), so the corners are only evaluated
/// for the elements `certify` does not prove valid.
pub(crate) fn state_of(kind: CellType, xyz: &[[f64; 3]]) -> ElementState {
    let quality = validity::scaled_jacobian(kind, xyz);
    if validity::certified(kind, xyz) {
        return ElementState { irregular: false, valid: true, quality };
    }
    let mut d = [0.0; MAX_NODES];
    let n = validity::corner_dets(kind, xyz, &mut d);
    let irregular = d[..n].iter().any(|&v| v.is_nan() || v <= 0.0);
    ElementState { irregular, valid: false, quality }
}

/// States of the listed elements, in parallel, in order.
pub(crate) fn states(mesh: &Mesh, points: &[[f64; 3]], elements: &[usize]) -> Vec<ElementState> {
    elements.par_iter().with_min_len(256).map(|&e| element_state(mesh, points, e)).collect()
}

/// Everything a strategy needs to know about the mesh.
pub(crate) struct Setup<'a> {
    /// The input mesh (its points are the matched positions).
    pub mesh: &'a Mesh,
    /// Node-to-element adjacency.
    pub adj: Adjacency,
    /// Explicit surface node mask, or `None` for the boundary.
    surface_mask: Option<Vec<bool>>,
    /// Surface radius in mesh units.
    pub radius: f64,
    /// The patient surface the surface nodes slide on (`untangle`), when given.
    pub surface: Option<&'a dyn DistanceField>,
    /// States of every element at the input positions.
    pub before: Vec<ElementState>,
    /// Per node: 0 not yet known, 1 interior, 2 on the boundary (filled on demand).
    boundary: Vec<AtomicU8>,
}

impl<'a> Setup<'a> {
    /// Checks the mesh and parameters and scans every element.
    pub(crate) fn new(
        mesh: &'a Mesh,
        params: &Params,
        known: Option<&[ElementQuality]>,
        surface: Option<&'a dyn DistanceField>,
    ) -> Result<Self, Error> {
        mesh.validate()?;
        for (element, kind) in mesh.cell_types.iter().enumerate() {
            if !kind.is_linear() {
                return Err(Error::Unsupported { element, kind: *kind });
            }
        }
        if !(params.min_quality.is_finite() && params.min_quality <= 1.0) {
            return Err(Error::Param(format!("min quality {} is not a number <= 1", params.min_quality)));
        }
        let surface_mask = match &params.surface {
            SurfaceNodes::Boundary => None,
            SurfaceNodes::Set(name) => {
                let set = mesh.node_sets.get(name).ok_or_else(|| {
                    let names: Vec<&str> = mesh.node_sets.keys().map(String::as_str).collect();
                    Error::Param(format!("the mesh has no node set '{name}' (it has: {})", names.join(", ")))
                })?;
                Some(mask(set, mesh.n_points(), name)?)
            }
            SurfaceNodes::Nodes(nodes) => Some(mask(nodes, mesh.n_points(), "surface nodes")?),
        };
        let radius = match params.surface_radius {
            Some(r) if r.is_finite() && r >= 0.0 => r,
            Some(r) => return Err(Error::Param(format!("surface radius {r} is not a finite number >= 0"))),
            None => {
                let sum: f64 = (0..mesh.n_cells())
                    .into_par_iter()
                    .with_min_len(1024)
                    .map(|e| {
                        let c = mesh.element_coords(e);
                        mean_edge(c.kind, c.as_slice())
                    })
                    .sum();
                0.25 * sum / mesh.n_cells() as f64
            }
        };
        let before = match known {
            Some(q) if q.len() != mesh.n_cells() => {
                return Err(Error::Param(format!(
                    "element quality: expected {} (one per element), found {}",
                    mesh.n_cells(),
                    q.len()
                )));
            }
            Some(q) => q
                .par_iter()
                .with_min_len(4096)
                .map(|q| {
                    let irregular = q.is_irregular();
                    ElementState {
                        irregular,
                        valid: !irregular && q.certified == Validity::Valid,
                        quality: q.scaled_jacobian,
                    }
                })
                .collect(),
            None => {
                let all: Vec<usize> = (0..mesh.n_cells()).collect();
                states(mesh, &mesh.points, &all)
            }
        };
        let boundary = if surface_mask.is_none() {
            (0..mesh.n_points()).map(|_| AtomicU8::new(0)).collect()
        } else {
            Vec::new()
        };
        Ok(Setup { mesh, adj: Adjacency::new(mesh), surface_mask, radius, surface, before, boundary })
    }

    /// Whether `node` is a surface node.
    pub(crate) fn is_surface(&self, node: usize) -> bool {
        match &self.surface_mask {
            Some(m) => m[node],
            None => match self.boundary[node].load(Ordering::Relaxed) {
                0 => {
                    let on = is_boundary_node(self.mesh, &self.adj, node);
                    self.boundary[node].store(if on { 2 } else { 1 }, Ordering::Relaxed);
                    on
                }
                v => v == 2,
            },
        }
    }

    /// Whether `node` may not move at all.
    pub(crate) fn is_pinned(&self, node: usize) -> bool {
        self.radius == 0.0 && self.is_surface(node)
    }

    /// The report of a run that ended at `points`, with `touched` the
    /// elements that may have changed and `after` their states there.
    pub(crate) fn report(
        &self,
        strategy: Strategy,
        points: &[[f64; 3]],
        touched: &[usize],
        after: Vec<ElementState>,
        min_quality: f64,
    ) -> (Report, Vec<usize>) {
        let mut state: Vec<ElementState> = self.before.clone();
        for (&e, s) in touched.iter().zip(after) {
            state[e] = s;
        }
        let moves: Vec<(usize, f64)> = points
            .par_iter()
            .zip(self.mesh.points.par_iter())
            .enumerate()
            .filter_map(|(i, (p, q))| (p != q).then(|| (i, norm(sub(*p, *q)))))
            .collect();
        let mut report = Report {
            strategy,
            irregular_before: self.before.iter().filter(|s| s.irregular).count(),
            irregular_after: state.iter().filter(|s| s.irregular).count(),
            invalid_before: self.before.iter().filter(|s| !s.valid).count(),
            invalid_after: state.iter().filter(|s| !s.valid).count(),
            iterations: 0,
            solver_iterations: 0,
            region_elements: 0,
            nodes_moved: moves.len(),
            max_move: moves.iter().map(|m| m.1).fold(0.0, f64::max),
            surface_nodes_moved: 0,
            max_surface_move: 0.0,
            surface_radius: self.radius,
            min_scaled_jacobian_before: self.before.iter().map(|s| s.quality).fold(f64::INFINITY, f64::min),
            min_scaled_jacobian_after: state.iter().map(|s| s.quality).fold(f64::INFINITY, f64::min),
            below_quality_after: state.iter().filter(|s| s.quality < min_quality).count(),
        };
        for &(i, m) in &moves {
            if self.is_surface(i) {
                report.surface_nodes_moved += 1;
                report.max_surface_move = report.max_surface_move.max(m);
            }
        }
        let invalid = (0..state.len()).filter(|&e| !state[e].valid).collect();
        (report, invalid)
    }
}

fn mask(nodes: &[usize], n: usize, what: &str) -> Result<Vec<bool>, Error> {
    let mut m = vec![false; n];
    for &i in nodes {
        if i >= n {
            return Err(Error::Param(format!(
                "{what}: node index {i} is out of range (the mesh has {n} nodes)"
            )));
        }
        m[i] = true;
    }
    Ok(m)
}
