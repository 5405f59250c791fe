//! Mesh regularisation: moves nodes (never connectivity) until every element
//! is certified valid (detJ > 0 everywhere, by the Bernstein bounds of
//! `meshmatch-mesh`), keeping surface nodes near their matched positions,
//! then raises the min scaled Jacobian.
//!
//! Two strategies: [`Strategy::Paper`], the paper's gradient method
//! (eq. 4–6), and [`Strategy::Untangle`] (the default), the foldover-free
//! energy of Garanzha et al. (2021) on the region near bad elements. The
//! maths is in `docs/regularization.md`.
//!
//! ```
//! use meshmatch_mesh::{CellType, Mesh};
//! use meshmatch_regularize::{Params, regularize};
//!
//! // Two unit cubes side by side; a shared node is pushed through the far face.
//! let mut mesh = Mesh::new(vec![]);
//! for k in 0..2 {
//!     for j in 0..2 {
//!         for i in 0..3 {
//!             mesh.points.push([i as f64, j as f64, k as f64]);
//!         }
//!     }
//! }
//! let id = |i: usize, j: usize, k: usize| (k * 2 + j) * 3 + i;
//! for i in 0..2 {
//!     let c = [id(i, 0, 0), id(i + 1, 0, 0), id(i + 1, 1, 0), id(i, 1, 0),
//!              id(i, 0, 1), id(i + 1, 0, 1), id(i + 1, 1, 1), id(i, 1, 1)];
//!     mesh.push_cell(CellType::Hex8, &c);
//! }
//! // Every node is on the boundary here, so let surface nodes move up to 1.5.
//! mesh.points[id(1, 0, 0)][0] = 2.3;
//! let params = Params { surface_radius: Some(1.5), ..Params::default() };
//! let out = regularize(&mesh, &params).unwrap();
//! assert!(out.report.invalid_before > 0);
//! assert_eq!(out.report.invalid_after, 0);
//! assert!(out.report.max_surface_move <= 1.5);
//! ```
#![warn(missing_docs)]

mod bernstein;
mod corner_tets;
mod energy;
mod error;
mod fast_hash;
mod lbfgs;
mod paper;
mod params;
mod region;
mod report;
mod setup;
mod untangle;
mod validity;

pub use error::Error;
pub use params::{Params, Strategy, SurfaceNodes};
pub use report::{Regularized, Report};

use meshmatch_field::DistanceField;
use meshmatch_mesh::Mesh;
use meshmatch_mesh::quality::ElementQuality;

/// Regularises `mesh` with `params`; the mesh's points are the matched positions.
pub fn regularize(mesh: &Mesh, params: &Params) -> Result<Regularized, Error> {
    regularize_with_rest(mesh, None, params)
}

/// Regularises `mesh`, using `rest` (for example the atlas positions, one per
/// node) as the rest shape of the `untangle` energy.
pub fn regularize_with_rest(
    mesh: &Mesh,
    rest: Option<&[[f64; 3]]>,
    params: &Params,
) -> Result<Regularized, Error> {
    regularize_with_quality(mesh, rest, None, params)
}

/// As [`regularize_with_rest`], with the quality of every element at the
/// mesh's points already known (`meshmatch_mesh::quality::mesh_quality` with
/// default certify parameters), so the whole-mesh certification scan is not
/// repeated and the cost follows the damage.
pub fn regularize_with_quality(
    mesh: &Mesh,
    rest: Option<&[[f64; 3]]>,
    quality: Option<&[ElementQuality]>,
    params: &Params,
) -> Result<Regularized, Error> {
    run(mesh, rest, quality, None, params)
}

/// As [`regularize_with_quality`], with the surface nodes sliding on the
/// patient surface `surface` (within `max(r, local edge)` of their matched
/// positions) instead of being pulled back to them; `paper` ignores it.
pub fn regularize_sliding(
    mesh: &Mesh,
    rest: Option<&[[f64; 3]]>,
    quality: Option<&[ElementQuality]>,
    surface: &dyn DistanceField,
    params: &Params,
) -> Result<Regularized, Error> {
    run(mesh, rest, quality, Some(surface), params)
}

fn run(
    mesh: &Mesh,
    rest: Option<&[[f64; 3]]>,
    quality: Option<&[ElementQuality]>,
    surface: Option<&dyn DistanceField>,
    params: &Params,
) -> Result<Regularized, Error> {
    if let Some(r) = rest {
        if r.len() != mesh.n_points() {
            return Err(Error::Param(format!(
                "rest positions: expected {} (one per node), found {}",
                mesh.n_points(),
                r.len()
            )));
        }
        if let Some(node) = r.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(Error::Param(format!("rest position of node {node} is not finite: {:?}", r[node])));
        }
    }
    let setup = setup::Setup::new(mesh, params, quality, surface)?;
    match params.strategy {
        Strategy::Paper => paper::run(&setup, params),
        Strategy::Untangle => untangle::run(&setup, rest, params),
    }
}
