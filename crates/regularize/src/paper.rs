//! The paper's method (eq. 4–6): move the nodes of irregular elements along
//! the normalised sum of the gradients of their negative corner detJ.

use std::collections::BTreeMap;

use meshmatch_mesh::MAX_NODES;

use crate::corner_tets::{add, mean_edge, norm, scale, sub};
use crate::setup::{Setup, element_state, states};
use crate::{Error, Params, Regularized, Strategy, validity};

/// First step, as a fraction of the local edge length.
const W_START: f64 = 0.1;
/// Largest step, as a fraction of the local edge length.
const W_MAX: f64 = 0.2;
/// A node whose step fell below this fraction stops moving.
const W_MIN: f64 = 1e-4;

/// Runs `paper`.
pub(crate) fn run(setup: &Setup, params: &Params) -> Result<Regularized, Error> {
    let mesh = setup.mesh;
    let mut points = mesh.points.clone();
    let mut irregular: Vec<bool> = setup.before.iter().map(|s| s.irregular).collect();
    let mut touched = vec![false; mesh.n_cells()];
    // Per-node step as a fraction of its local edge length.
    let mut weight: BTreeMap<usize, f64> = BTreeMap::new();
    let mut iterations = 0;
    let mut current: Vec<usize> = (0..mesh.n_cells()).filter(|&e| irregular[e]).collect();
    while !current.is_empty() && iterations < params.max_iterations {
        iterations += 1;
        // Eq. 4–5: Disp_j = Σ_k Σ_{i: detJ_i <= 0} ∇_j detJ_i, then normalised.
        let mut disp: BTreeMap<usize, [f64; 3]> = BTreeMap::new();
        for &k in &current {
            let c = mesh.element_coords_in(k, &points);
            let mut dets = [0.0; MAX_NODES];
            let n = validity::corner_dets(c.kind, c.as_slice(), &mut dets);
            let nodes = mesh.cell(k);
            for (i, &d) in dets[..n].iter().enumerate() {
                if d > 0.0 {
                    continue;
                }
                let mut g = [[0.0; 3]; MAX_NODES];
                validity::corner_det_gradient(c.kind, c.as_slice(), i, &mut g);
                for (j, &node) in nodes.iter().enumerate() {
                    let slot = disp.entry(node).or_insert([0.0; 3]);
                    *slot = add(*slot, g[j]);
                }
            }
        }
        // Eq. 6: P_j' = P_j + Disp_j W_j, surface nodes kept within r.
        let mut moves: Vec<(usize, [f64; 3])> = Vec::new();
        for (&j, &d) in &disp {
            let l = norm(d);
            if l.is_nan() || l <= 0.0 || setup.is_pinned(j) {
                continue;
            }
            let w = *weight.entry(j).or_insert(W_START);
            if w < W_MIN {
                continue;
            }
            let step = w * local_edge(setup, &points, j);
            let mut p = add(points[j], scale(d, step / l));
            if setup.is_surface(j) {
                let off = sub(p, mesh.points[j]);
                let o = norm(off);
                if o > setup.radius {
                    p = add(mesh.points[j], scale(off, setup.radius / o));
                }
            }
            moves.push((j, p));
        }
        if moves.is_empty() {
            break;
        }
        // W_j is reduced where the move made things worse.
        let before: Vec<f64> = moves.iter().map(|&(j, _)| badness(setup, &points, j)).collect();
        let old: Vec<[f64; 3]> = moves.iter().map(|&(j, _)| points[j]).collect();
        for &(j, p) in &moves {
            points[j] = p;
        }
        let worse: Vec<bool> =
            moves.iter().zip(&before).map(|(&(j, _), &b)| badness(setup, &points, j) > b + 1e-15).collect();
        for ((&(j, _), o), &w) in moves.iter().zip(&old).zip(&worse) {
            let slot = weight.get_mut(&j).expect("weights exist for moved nodes");
            if w {
                points[j] = *o;
                *slot *= 0.5;
            } else {
                *slot = (*slot * 1.5).min(W_MAX);
            }
        }
        // Refresh the irregular flags around the moved nodes.
        let mut next = Vec::new();
        for &(j, _) in &moves {
            for &e in setup.adj.of(j) {
                touched[e] = true;
                irregular[e] = element_state(mesh, &points, e).irregular;
            }
        }
        for e in
            current.iter().copied().chain(moves.iter().flat_map(|&(j, _)| setup.adj.of(j).iter().copied()))
        {
            if irregular[e] {
                next.push(e);
            }
        }
        next.sort_unstable();
        next.dedup();
        current = next;
    }
    let touched_list: Vec<usize> = (0..mesh.n_cells()).filter(|&e| touched[e]).collect();
    let after = states(mesh, &points, &touched_list);
    let (mut report, invalid) =
        setup.report(Strategy::Paper, &points, &touched_list, after, params.min_quality);
    report.iterations = iterations;
    report.solver_iterations = iterations;
    report.region_elements = touched_list.len();
    let result = Regularized { points, report };
    if invalid.is_empty() {
        Ok(result)
    } else {
        Err(Error::NotValid { strategy: Strategy::Paper, elements: invalid, partial: Box::new(result) })
    }
}

/// Mean edge length of the elements around `node`.
fn local_edge(setup: &Setup, points: &[[f64; 3]], node: usize) -> f64 {
    let elems = setup.adj.of(node);
    let sum: f64 = elems
        .iter()
        .map(|&e| {
            let c = setup.mesh.element_coords_in(e, points);
            mean_edge(c.kind, c.as_slice())
        })
        .sum();
    sum / elems.len().max(1) as f64
}

/// How bad the elements around `node` are: the number of irregular ones
/// plus the sum of their negative corner detJ, each scaled by its edge³.
fn badness(setup: &Setup, points: &[[f64; 3]], node: usize) -> f64 {
    let mut b = 0.0;
    for &e in setup.adj.of(node) {
        let c = setup.mesh.element_coords_in(e, points);
        let mut dets = [0.0; MAX_NODES];
        let n = validity::corner_dets(c.kind, c.as_slice(), &mut dets);
        let h = mean_edge(c.kind, c.as_slice()).max(f64::MIN_POSITIVE);
        let neg: f64 = dets[..n].iter().filter(|&&d| d <= 0.0).map(|&d| -d).sum();
        if neg > 0.0 || dets[..n].contains(&0.0) {
            b += 1.0 + neg / (h * h * h);
        }
    }
    b
}
