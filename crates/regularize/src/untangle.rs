//! The default strategy: foldover-free energy over the region near bad
//! elements, minimised by L-BFGS with decreasing ε, then a quality pass.

use std::collections::HashMap;

use meshmatch_mesh::MAX_NODES;
use rayon::prelude::*;

use crate::corner_tets::{ideal_shape, mean_edge};
use crate::energy::{RestElement, Scratch, chi, element_energy, min_bernstein};
use crate::lbfgs::{LbfgsParams, minimize};
use crate::region::{Component, components, grow};
use crate::setup::{Setup, element_state, state_of};
use crate::{Error, Params, Regularized, Strategy};

/// Largest number of ε rounds per solve.
const MAX_ROUNDS: usize = 40;
/// Region growth attempts in the validity phase.
const MAX_ATTEMPTS: usize = 4;
/// Passes of the quality phase.
const QUALITY_PASSES: usize = 3;
/// Elements whose smallest normalised Bernstein coefficient is below this carry the Bernstein barrier.
const BETA_ACTIVE: f64 = 0.5;
/// Relative energy change between ε rounds that counts as converged.
const CONVERGED: f64 = 1e-3;
/// Weight of the pull of a surface node back to its matched position.
const SURFACE_WEIGHT: f64 = 0.5;

/// Runs `untangle`.
pub(crate) fn run(setup: &Setup, rest: Option<&[[f64; 3]]>, params: &Params) -> Result<Regularized, Error> {
    let mesh = setup.mesh;
    let mut points = mesh.points.clone();
    let mut touched = vec![false; mesh.n_cells()];
    let mut iterations = 0;
    let mut solver_iterations = 0;
    let mut bad: Vec<usize> = (0..mesh.n_cells()).filter(|&e| !setup.before[e].valid).collect();
    let mut rings = params.rings.max(1);
    for _ in 0..MAX_ATTEMPTS {
        if bad.is_empty() {
            break;
        }
        iterations += 1;
        let region = grow(mesh, &setup.adj, &bad, rings);
        let (its, _) = solve_region(setup, rest, &region, &mut points, &mut touched, Goal::Validity);
        solver_iterations += its;
        bad = region.iter().copied().filter(|&e| !element_state(mesh, &points, e).valid).collect();
        rings *= 2;
    }
    if bad.is_empty() {
        // Quality targets: elements below the target among those the matching
        // damaged (invalid before) or the repair moved, so the cost stays
        // proportional to the damage; the atlas's own poor elements are kept.
        let mut low: Vec<usize> = (0..mesh.n_cells())
            .filter(|&e| touched[e] || !setup.before[e].valid)
            .filter(|&e| element_state(mesh, &points, e).quality < params.min_quality)
            .collect();
        low.sort_unstable();
        for _ in 0..QUALITY_PASSES {
            if low.is_empty() {
                break;
            }
            iterations += 1;
            let region = grow(mesh, &setup.adj, &low, params.rings.max(1));
            let (its, improved) =
                solve_region(setup, rest, &region, &mut points, &mut touched, Goal::Quality);
            solver_iterations += its;
            low = region
                .iter()
                .copied()
                .filter(|&e| element_state(mesh, &points, e).quality < params.min_quality)
                .collect();
            if !improved {
                break;
            }
        }
    }
    let touched_list: Vec<usize> = (0..mesh.n_cells()).filter(|&e| touched[e]).collect();
    let (mut report, invalid) = setup.report(Strategy::Untangle, &points, &touched_list, params.min_quality);
    report.iterations = iterations;
    report.solver_iterations = solver_iterations;
    report.region_elements = touched_list.len();
    let result = Regularized { points, report };
    if invalid.is_empty() {
        Ok(result)
    } else {
        Err(Error::NotValid { strategy: Strategy::Untangle, elements: invalid, partial: Box::new(result) })
    }
}

/// What a solve must achieve to be kept.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Goal {
    /// Fewer invalid elements.
    Validity,
    /// All valid and a higher min scaled Jacobian.
    Quality,
}

/// Solves every component of a region in parallel and applies the accepted
/// results. Returns the L-BFGS iterations and whether any result was kept.
fn solve_region(
    setup: &Setup,
    rest: Option<&[[f64; 3]]>,
    region: &[usize],
    points: &mut [[f64; 3]],
    touched: &mut [bool],
    goal: Goal,
) -> (usize, bool) {
    let comps = components(setup.mesh, &setup.adj, region, |n| setup.is_pinned(n));
    let frozen: &[[f64; 3]] = points;
    let results: Vec<(Vec<[f64; 3]>, usize, bool)> =
        comps.par_iter().map(|c| solve_component(setup, rest, c, frozen, goal)).collect();
    let mut its = 0;
    let mut any = false;
    for (c, (pos, n, keep)) in comps.iter().zip(results) {
        its += n;
        if keep {
            any = true;
            for (&node, p) in c.free.iter().zip(pos) {
                points[node] = p;
            }
            for &e in &c.elements {
                touched[e] = true;
            }
        }
    }
    (its, any)
}

/// How a free node's position comes from its variables.
#[derive(Clone, Copy)]
enum Dof {
    /// `p = start + h v`.
    Interior { start: [f64; 3] },
    /// `p = x0 + r u / sqrt(1 + |u|²)`: never farther than `r` from `x0`.
    Surface { x0: [f64; 3] },
}

/// One component's problem.
struct Problem {
    rest: Vec<RestElement>,
    /// Per element node: `Ok(free index)` or `Err(fixed position)`.
    slots: Vec<[Result<usize, [f64; 3]>; MAX_NODES]>,
    dofs: Vec<Dof>,
    h: f64,
    r: f64,
}

impl Problem {
    fn positions(&self, x: &[f64], out: &mut [[f64; 3]]) {
        for (i, dof) in self.dofs.iter().enumerate() {
            let v = [x[3 * i], x[3 * i + 1], x[3 * i + 2]];
            out[i] = match *dof {
                Dof::Interior { start } => {
                    [start[0] + self.h * v[0], start[1] + self.h * v[1], start[2] + self.h * v[2]]
                }
                Dof::Surface { x0 } => {
                    let s = (1.0 + v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                    [x0[0] + self.r * v[0] / s, x0[1] + self.r * v[1] / s, x0[2] + self.r * v[2] / s]
                }
            };
        }
    }

    /// Node coordinates of element `k` at free-node positions `pos`.
    fn element_xyz(&self, k: usize, pos: &[[f64; 3]], xyz: &mut [[f64; 3]; MAX_NODES]) -> usize {
        let n = self.rest[k].kind.node_count();
        for (dst, slot) in xyz.iter_mut().zip(&self.slots[k][..n]) {
            *dst = match slot {
                Ok(i) => pos[*i],
                Err(p) => *p,
            };
        }
        n
    }

    /// Elements not certified valid, and the min scaled Jacobian, at free-node positions `pos`.
    fn judge(&self, pos: &[[f64; 3]]) -> (usize, f64) {
        let mut invalid = 0;
        let mut min_q = f64::INFINITY;
        let mut xyz = [[0.0; 3]; MAX_NODES];
        for (k, rest) in self.rest.iter().enumerate() {
            let n = self.element_xyz(k, pos, &mut xyz);
            let s = state_of(rest.kind, &xyz[..n]);
            invalid += usize::from(!s.valid);
            min_q = min_q.min(s.quality);
        }
        (invalid, min_q)
    }

    /// Switches the Bernstein barrier on for elements whose smallest
    /// normalised coefficient is below [`BETA_ACTIVE`]; returns whether any
    /// was switched on, and the smallest coefficient of the others.
    fn refresh_active(&self, pos: &[[f64; 3]], active: &mut [bool], scratch: &mut Scratch) -> (bool, f64) {
        let mut xyz = [[0.0; 3]; MAX_NODES];
        let mut changed = false;
        let mut min_inactive = f64::INFINITY;
        for (k, rest) in self.rest.iter().enumerate() {
            if active[k] {
                continue;
            }
            let n = self.element_xyz(k, pos, &mut xyz);
            let b = min_bernstein(rest, &xyz[..n], scratch);
            if b < BETA_ACTIVE {
                active[k] = true;
                changed = true;
            } else {
                min_inactive = min_inactive.min(b);
            }
        }
        (changed, min_inactive)
    }

    /// Energy and gradient (with respect to the variables), and the min det.
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &self,
        x: &[f64],
        eps: f64,
        active: &[bool],
        grad: &mut [f64],
        pos: &mut [[f64; 3]],
        gpos: &mut [[f64; 3]],
        scratch: &mut Scratch,
    ) -> (f64, f64) {
        self.positions(x, pos);
        gpos.iter_mut().for_each(|g| *g = [0.0; 3]);
        let mut energy = 0.0;
        let mut dmin = f64::INFINITY;
        let mut xyz = [[0.0; 3]; MAX_NODES];
        let mut g = [[0.0; 3]; MAX_NODES];
        for (k, rest) in self.rest.iter().enumerate() {
            let n = self.element_xyz(k, pos, &mut xyz);
            g[..n].iter_mut().for_each(|v| *v = [0.0; 3]);
            let (e, d) = element_energy(rest, &xyz[..n], eps, active[k], &mut g[..n], scratch);
            energy += e;
            dmin = dmin.min(d);
            for (slot, gn) in self.slots[k][..n].iter().zip(&g[..n]) {
                if let Ok(i) = slot {
                    for r in 0..3 {
                        gpos[*i][r] += gn[r];
                    }
                }
            }
        }
        for (i, dof) in self.dofs.iter().enumerate() {
            let v = [x[3 * i], x[3 * i + 1], x[3 * i + 2]];
            let gp = gpos[i];
            match *dof {
                Dof::Interior { .. } => {
                    for r in 0..3 {
                        grad[3 * i + r] = self.h * gp[r];
                    }
                }
                Dof::Surface { .. } => {
                    // Pull back to x0: w |p - x0|² / r² = w |q|², q = u / s.
                    let s2 = 1.0 + v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                    let s = s2.sqrt();
                    let q2 = (s2 - 1.0) / s2;
                    energy += SURFACE_WEIGHT * q2;
                    // d|q|²/du = 2 u / s⁴.
                    let udg = v[0] * gp[0] + v[1] * gp[1] + v[2] * gp[2];
                    for r in 0..3 {
                        grad[3 * i + r] = self.r * (gp[r] / s - v[r] * udg / (s2 * s))
                            + SURFACE_WEIGHT * 2.0 * v[r] / (s2 * s2);
                    }
                }
            }
        }
        (energy, dmin)
    }
}

/// Minimises the energy of one component; returns the free nodes' new
/// positions, the L-BFGS iterations and whether to keep them.
fn solve_component(
    setup: &Setup,
    rest_points: Option<&[[f64; 3]]>,
    comp: &Component,
    points: &[[f64; 3]],
    goal: Goal,
) -> (Vec<[f64; 3]>, usize, bool) {
    let mesh = setup.mesh;
    let index: HashMap<usize, usize> = comp.free.iter().enumerate().map(|(i, &n)| (n, i)).collect();
    let mut rest = Vec::with_capacity(comp.elements.len());
    let mut slots = Vec::with_capacity(comp.elements.len());
    let mut h = 0.0;
    let mut start_min_q = f64::INFINITY;
    let mut start_invalid = 0;
    for &e in &comp.elements {
        let cur = mesh.element_coords_in(e, points);
        let kind = cur.kind;
        let state = element_state(mesh, points, e);
        start_min_q = start_min_q.min(state.quality);
        start_invalid += usize::from(!state.valid);
        h += mean_edge(kind, cur.as_slice());
        let from_rest = rest_points.and_then(|rp| {
            let r = mesh.element_coords_in(e, rp);
            RestElement::new(kind, r.as_slice(), cur.as_slice())
        });
        let from_input = || {
            let input = mesh.element_coords(e);
            let s = setup.before[e];
            if s.valid && s.quality > 0.3 {
                RestElement::new(kind, input.as_slice(), cur.as_slice())
            } else {
                None
            }
        };
        let r = from_rest
            .or_else(from_input)
            .or_else(|| RestElement::new(kind, ideal_shape(kind), cur.as_slice()))
            .expect("ideal shapes are valid");
        rest.push(r);
        let mut s = [Err([0.0; 3]); MAX_NODES];
        for (slot, &n) in s.iter_mut().zip(mesh.cell(e)) {
            *slot = index.get(&n).copied().ok_or(points[n]);
        }
        slots.push(s);
    }
    h /= comp.elements.len().max(1) as f64;
    let dofs: Vec<Dof> = comp
        .free
        .iter()
        .map(|&n| {
            if setup.is_surface(n) {
                Dof::Surface { x0: mesh.points[n] }
            } else {
                Dof::Interior { start: points[n] }
            }
        })
        .collect();
    let problem = Problem { rest, slots, dofs, h, r: setup.radius };
    // Starting variables.
    let mut x = vec![0.0; 3 * comp.free.len()];
    for (i, dof) in problem.dofs.iter().enumerate() {
        if let Dof::Surface { x0 } = *dof {
            let p = points[comp.free[i]];
            let q: Vec<f64> = (0..3).map(|k| (p[k] - x0[k]) / problem.r).collect();
            let q2 = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).min(0.98);
            let qn = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
            let f = if qn > 0.0 { q2.sqrt() / qn / (1.0 - q2).sqrt() } else { 0.0 };
            for k in 0..3 {
                x[3 * i + k] = q[k] * f;
            }
        }
    }
    let n = comp.free.len();
    let mut pos = vec![[0.0; 3]; n];
    let mut gpos = vec![[0.0; 3]; n];
    let mut grad = vec![0.0; 3 * n];
    let mut scratch = Scratch::default();
    let mut active = vec![false; problem.rest.len()];
    problem.positions(&x, &mut pos);
    problem.refresh_active(&pos, &mut active, &mut scratch);
    let (_, mut dmin) = problem.evaluate(&x, 1.0, &active, &mut grad, &mut pos, &mut gpos, &mut scratch);
    let mut eps = if dmin > 0.0 { 1e-10 } else { (1e-12 + 0.04 * dmin * dmin).sqrt() };
    let (mut e_prev, _) = problem.evaluate(&x, eps, &active, &mut grad, &mut pos, &mut gpos, &mut scratch);
    let lp = LbfgsParams {
        max_iterations: 60,
        gradient_tolerance: 1e-5,
        value_tolerance: 1e-8,
        ..Default::default()
    };
    let mut its = 0;
    let (mut p_buf, mut g_buf) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
    let mut s_buf = Scratch::default();
    for _ in 0..MAX_ROUNDS {
        let info = minimize(&mut x, &lp, |x, g| {
            problem.evaluate(x, eps, &active, g, &mut p_buf, &mut g_buf, &mut s_buf).0
        });
        its += info.iterations;
        let (e, d) = problem.evaluate(&x, eps, &active, &mut grad, &mut pos, &mut gpos, &mut scratch);
        let (activated, min_inactive) = problem.refresh_active(&pos, &mut active, &mut scratch);
        dmin = d.min(min_inactive);
        // ε update of Garanzha et al. (2021).
        let sigma = (1.0 - e / e_prev).max(0.1);
        let mu = (1.0 - sigma) * chi(dmin, eps).0;
        let converged = !activated && dmin > 0.0 && (e_prev - e).abs() <= CONVERGED * e.abs();
        eps = if dmin < mu { 2.0 * (mu * (mu - dmin)).sqrt() } else { 1e-10 };
        // The validity phase is done as soon as every element is certified;
        // raising quality further is the quality phase's job.
        if converged || (goal == Goal::Validity && dmin > 0.0 && problem.judge(&pos).0 == 0) {
            break;
        }
        e_prev = problem.evaluate(&x, eps, &active, &mut grad, &mut pos, &mut gpos, &mut scratch).0;
    }
    problem.positions(&x, &mut pos);
    // Judge the result on the real validity test.
    let (invalid, min_q) = problem.judge(&pos);
    let keep = match goal {
        Goal::Validity => {
            invalid < start_invalid || (invalid == start_invalid && invalid > 0 && min_q > start_min_q)
        }
        Goal::Quality => invalid == 0 && min_q > start_min_q,
    };
    (pos, its, keep)
}
