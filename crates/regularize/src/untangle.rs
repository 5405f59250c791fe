//! The default strategy: foldover-free energy over the region near bad
//! elements, minimised by L-BFGS with decreasing ε, then a quality pass.

use crate::fast_hash::{IndexMap as HashMap, IndexSet as HashSet};
use std::cell::Cell;

use meshmatch_field::DistanceField;
use meshmatch_mesh::MAX_NODES;
use rayon::prelude::*;

use crate::corner_tets::{ideal_shape, mean_edge};
use crate::energy::{RestElement, chi, element_energy, min_bernstein, min_det, quality_deficit};
use crate::lbfgs::{LbfgsParams, minimize_until};
use crate::region::{Component, clusters, colour, components, grow};
use crate::setup::{ElementState, Setup, state_of};
use crate::{Error, Params, Regularized, Strategy, validity};

/// Largest number of ε rounds per solve.
const MAX_ROUNDS: usize = 40;
/// Region growth attempts in the validity phase.
const MAX_ATTEMPTS: usize = 4;
/// Passes of the quality phase.
const QUALITY_PASSES: usize = 3;
/// Elements whose smallest normalised Bernstein coefficient is below this carry the Bernstein barrier.
const BETA_ACTIVE: f64 = 0.5;
/// L-BFGS iterations a validity solve may spend on quality once everything is valid.
const VALID_EXTRA: usize = 20;
/// Relative energy change between ε rounds that counts as converged.
const CONVERGED: f64 = 1e-3;
/// Weight of the pull of a sliding surface node onto the patient surface.
const SLIDE_WEIGHT: f64 = 100.0;
/// Growth of the slide weight per continuation round (sliding only).
const SLIDE_GROWTH: f64 = 10.0;
/// Most continuation rounds on the slide weight.
const SLIDE_ROUNDS: usize = 4;
/// A sliding node this far off the surface (in units of h) ends the continuation.
const SLIDE_TOL: f64 = 1e-3;
/// Weight of the quality-deficit penalty (quality phase).
const DEFICIT_WEIGHT: f64 = 50.0;
/// How far above the target the penalty aims for a quality seed's corners.
const SEED_MARGIN: f64 = 0.05;
/// Weight of the penalty on the other elements (stiff: a seed gains only
/// what its neighbours can give without falling below their floors).
const OTHER_WEIGHT: f64 = 3000.0;
/// How far above its floor the penalty aims for the other elements' corners.
const OTHER_MARGIN: f64 = 0.03;
/// Weight of the pull of a surface node back to its matched position.
const SURFACE_WEIGHT: f64 = 0.5;

/// Runs `untangle`.
pub(crate) fn run(setup: &Setup, rest: Option<&[[f64; 3]]>, params: &Params) -> Result<Regularized, Error> {
    let mesh = setup.mesh;
    let mut points = mesh.points.clone();
    let mut touched = vec![false; mesh.n_cells()];
    // Current states of the elements that changed (the others are as before).
    let mut changed: HashMap<usize, ElementState> = HashMap::default();
    let state =
        |changed: &HashMap<usize, ElementState>, e: usize| *changed.get(&e).unwrap_or(&setup.before[e]);
    let mut iterations = 0;
    let mut solver_iterations = 0;
    let target = params.min_quality;
    let mut bad: Vec<usize> = (0..mesh.n_cells()).filter(|&e| !setup.before[e].valid).collect();
    let mut rings = params.rings.max(1);
    for attempt in 0..MAX_ATTEMPTS {
        if bad.is_empty() {
            break;
        }
        iterations += 1;
        let pass = solve_clusters(
            setup,
            rest,
            &bad,
            rings,
            &mut points,
            &mut touched,
            &mut changed,
            Goal::Validity,
            attempt > 0,
            target,
        );
        solver_iterations += pass.iterations;
        bad = pass.region.iter().copied().filter(|&e| !state(&changed, e).valid).collect();
        rings *= 2;
    }
    if bad.is_empty() {
        // Quality targets: elements below the target among those the matching
        // damaged (invalid before) or the repair moved, so the cost stays
        // proportional to the damage; the atlas's own poor elements are kept.
        let mut low: Vec<usize> = (0..mesh.n_cells())
            .filter(|&e| (touched[e] || !setup.before[e].valid) && state(&changed, e).quality < target)
            .collect();
        for _ in 0..QUALITY_PASSES {
            if low.is_empty() {
                break;
            }
            iterations += 1;
            let pass = solve_clusters(
                setup,
                rest,
                &low,
                params.rings.max(1),
                &mut points,
                &mut touched,
                &mut changed,
                Goal::Quality,
                false,
                target,
            );
            solver_iterations += pass.iterations;
            low.retain(|&e| state(&changed, e).quality < target);
            if !pass.improved {
                break;
            }
        }
    }
    let touched_list: Vec<usize> = (0..mesh.n_cells()).filter(|&e| touched[e]).collect();
    let after: Vec<ElementState> = touched_list.iter().map(|&e| state(&changed, e)).collect();
    let (mut report, invalid) =
        setup.report(Strategy::Untangle, &points, &touched_list, after, params.min_quality);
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
    /// All valid and the seeds' min scaled Jacobian higher.
    Quality,
}

/// What one pass over the clusters did.
struct Pass {
    /// L-BFGS iterations.
    iterations: usize,
    /// Whether any result was kept.
    improved: bool,
    /// Every element of every region, sorted.
    region: Vec<usize>,
}

/// Splits the seeds into node-connected clusters, grows each by `rings`
/// (in the validity phase without other clusters' invalid elements, so a
/// cluster never carries damage it cannot reach), and solves the clusters
/// colour by colour: clusters of one colour share no element, so they are
/// independent and solved in parallel, applied in order (deterministic).
/// `joint` solves all seeds as one region instead (split only into
/// independent components), for damage that neighbouring clusters must
/// repair together.
#[allow(clippy::too_many_arguments)]
fn solve_clusters(
    setup: &Setup,
    rest: Option<&[[f64; 3]]>,
    seeds: &[usize],
    rings: usize,
    points: &mut [[f64; 3]],
    touched: &mut [bool],
    changed: &mut HashMap<usize, ElementState>,
    goal: Goal,
    joint: bool,
    target: f64,
) -> Pass {
    let mesh = setup.mesh;
    let clusters = if joint {
        let mut all = seeds.to_vec();
        all.sort_unstable();
        vec![all]
    } else {
        clusters(mesh, &setup.adj, seeds)
    };
    let seed_set: HashSet<usize> = seeds.iter().copied().collect();
    let regions: Vec<Vec<usize>> = clusters
        .par_iter()
        .map(|c| {
            let own: HashSet<usize> = c.iter().copied().collect();
            grow(mesh, &setup.adj, c, rings, |e| {
                !joint && goal == Goal::Validity && seed_set.contains(&e) && !own.contains(&e)
            })
        })
        .collect();
    let colours = colour(&regions);
    let n_colours = colours.iter().copied().max().map_or(0, |c| c + 1);
    let mut pass = Pass { iterations: 0, improved: false, region: Vec::new() };
    for c in 0..n_colours {
        let members: Vec<usize> = (0..regions.len()).filter(|&i| colours[i] == c).collect();
        let frozen: &[[f64; 3]] = points;
        let now: &HashMap<usize, ElementState> = changed;
        let current = |e: usize| *now.get(&e).unwrap_or(&setup.before[e]);
        let results: Vec<Vec<(Component, Solved)>> = members
            .par_iter()
            .map(|&i| {
                let own: HashSet<usize> = clusters[i].iter().copied().collect();
                components(mesh, &setup.adj, &regions[i], |n| setup.is_pinned(n))
                    .into_iter()
                    .map(|comp| {
                        let solved =
                            solve_component(setup, rest, &comp, &own, frozen, &current, goal, target);
                        (comp, solved)
                    })
                    .collect()
            })
            .collect();
        for (comp, solved) in results.into_iter().flatten() {
            pass.iterations += solved.iterations;
            if solved.keep {
                pass.improved = true;
                for (&node, p) in comp.free.iter().zip(solved.positions) {
                    points[node] = p;
                }
                for (&e, st) in comp.elements.iter().zip(solved.states) {
                    touched[e] = true;
                    changed.insert(e, st);
                }
            }
        }
    }
    pass.region = regions.into_iter().flatten().collect();
    pass.region.sort_unstable();
    pass.region.dedup();
    pass
}

/// The outcome of one component's solve.
struct Solved {
    positions: Vec<[f64; 3]>,
    /// States of the component's elements at `positions`.
    states: Vec<ElementState>,
    iterations: usize,
    keep: bool,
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
struct Problem<'a> {
    rest: Vec<RestElement>,
    /// Per element node: `Ok(free index)` or `Err(fixed position)`.
    slots: Vec<[Result<usize, [f64; 3]>; MAX_NODES]>,
    dofs: Vec<Dof>,
    h: f64,
    /// Radius of the ball a surface node moves in: `r`, or `max(r, h)` when sliding.
    r: f64,
    /// The patient surface the surface nodes slide on, when given.
    slide: Option<&'a dyn DistanceField>,
    /// Weight of the pull onto it (raised by the continuation).
    slide_weight: Cell<f64>,
    /// Per element: whether it is one of the cluster's seeds.
    seed: Vec<bool>,
    /// Per element: the scaled Jacobian it must reach (seeds) or keep (others).
    floor: Vec<f64>,
    /// Per element: the corner scaled Jacobian the quality-deficit penalty
    /// aims at (quality phase only: above the floor, with a margin for the seeds).
    aim: Vec<Option<(f64, f64)>>,
    /// Per element: its scaled Jacobian at the start of the solve.
    start_quality: Vec<f64>,
    /// The target min scaled Jacobian.
    target: f64,
}

/// The state of a component's elements at some positions.
struct Judgement {
    /// Elements not certified valid.
    invalid: usize,
    /// Sum over the seeds of how far each is below the target.
    seeds_deficit: f64,
    /// Every seed at or above the lower of its start value and the target.
    seeds_kept: bool,
    /// Min scaled Jacobian over all elements.
    min: f64,
    /// Every element other than the seeds at or above its floor.
    others_ok: bool,
    /// Every element at or above its floor.
    floors_met: bool,
}

impl Problem<'_> {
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

    /// Validity and quality of the elements at free-node positions `pos`.
    fn judge(&self, pos: &[[f64; 3]]) -> (Judgement, Vec<ElementState>) {
        let mut xyz = [[0.0; 3]; MAX_NODES];
        let states: Vec<ElementState> = (0..self.rest.len())
            .map(|k| {
                let n = self.element_xyz(k, pos, &mut xyz);
                state_of(self.rest[k].kind, &xyz[..n])
            })
            .collect();
        (self.summarise(states.iter().copied()), states)
    }

    /// The judgement of the elements' states (in element order).
    fn summarise(&self, states: impl Iterator<Item = ElementState>) -> Judgement {
        let mut j = Judgement {
            invalid: 0,
            seeds_deficit: 0.0,
            seeds_kept: true,
            min: f64::INFINITY,
            others_ok: true,
            floors_met: true,
        };
        for (k, s) in states.enumerate() {
            j.invalid += usize::from(!s.valid);
            j.min = j.min.min(s.quality);
            if self.seed[k] {
                j.seeds_deficit += (self.target - s.quality).max(0.0);
                j.seeds_kept &= s.quality >= self.start_quality[k].min(self.target);
                j.floors_met &= s.quality >= self.floor[k];
            } else {
                j.others_ok &= s.quality >= self.floor[k];
            }
        }
        j.floors_met &= j.others_ok;
        j
    }

    /// Switches the Bernstein barrier on for elements whose smallest
    /// normalised coefficient is below [`BETA_ACTIVE`]; returns whether any
    /// was switched on, and the smallest coefficient of the others.
    fn refresh_active(&self, pos: &[[f64; 3]], active: &mut [bool]) -> (bool, f64) {
        let mut xyz = [[0.0; 3]; MAX_NODES];
        let mut changed = false;
        let mut min_inactive = f64::INFINITY;
        for (k, rest) in self.rest.iter().enumerate() {
            if active[k] {
                continue;
            }
            let n = self.element_xyz(k, pos, &mut xyz);
            let b = min_bernstein(rest, &xyz[..n]);
            if b < BETA_ACTIVE {
                active[k] = true;
                changed = true;
            } else {
                min_inactive = min_inactive.min(b);
            }
        }
        (changed, min_inactive)
    }

    /// Sets the Bernstein barrier of every element as [`Self::refresh_active`]
    /// does and returns the min normalised det over corner tets and active
    /// Bernstein coefficients, in one pass (each element's coefficients once).
    fn start_activity(&self, pos: &[[f64; 3]], active: &mut [bool]) -> f64 {
        let mut xyz = [[0.0; 3]; MAX_NODES];
        let mut m = f64::INFINITY;
        for (k, rest) in self.rest.iter().enumerate() {
            let n = self.element_xyz(k, pos, &mut xyz);
            let b = min_bernstein(rest, &xyz[..n]);
            active[k] = b < BETA_ACTIVE;
            m = m.min(min_det(rest, &xyz[..n], false));
            if active[k] {
                m = m.min(b);
            }
        }
        m
    }

    /// The largest distance of a sliding node at `pos` to the surface.
    fn off_surface(&self, field: &dyn DistanceField, pos: &[[f64; 3]]) -> f64 {
        self.dofs
            .iter()
            .zip(pos)
            .filter(|(d, _)| matches!(d, Dof::Surface { .. }))
            .map(|(_, &p)| field.query(p).distance.abs())
            .fold(0.0, f64::max)
    }

    /// Energy and gradient (with respect to the variables), and the min det.
    fn evaluate(
        &self,
        x: &[f64],
        eps: f64,
        active: &[bool],
        grad: &mut [f64],
        pos: &mut [[f64; 3]],
        gpos: &mut [[f64; 3]],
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
            let (e, d) = element_energy(rest, &xyz[..n], eps, active[k], &mut g[..n]);
            energy += e;
            if let Some((aim, w)) = self.aim[k] {
                energy += quality_deficit(rest.kind, &xyz[..n], aim, w, &mut g[..n]);
            }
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
                    let s2 = 1.0 + v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                    let s = s2.sqrt();
                    let mut gp = gp;
                    // Sliding: w (d / h)² pulls the node onto the surface;
                    // else w |p - x0|² / r² = w |q|² (q = u / s) back to x0.
                    let pull = match self.slide {
                        Some(field) => {
                            let hit = field.query(pos[i]);
                            if hit.distance.is_finite() {
                                let d = hit.distance / self.h;
                                let w = self.slide_weight.get();
                                energy += w * d * d;
                                for (g, n) in gp.iter_mut().zip(hit.gradient) {
                                    *g += 2.0 * w * d / self.h * n;
                                }
                            }
                            0.0
                        }
                        None => {
                            energy += SURFACE_WEIGHT * (s2 - 1.0) / s2;
                            SURFACE_WEIGHT
                        }
                    };
                    // d|q|²/du = 2 u / s⁴.
                    let udg = v[0] * gp[0] + v[1] * gp[1] + v[2] * gp[2];
                    for r in 0..3 {
                        grad[3 * i + r] =
                            self.r * (gp[r] / s - v[r] * udg / (s2 * s)) + pull * 2.0 * v[r] / (s2 * s2);
                    }
                }
            }
        }
        (energy, dmin)
    }
}

/// Minimises the energy of one component (`own`: the cluster's seeds) and
/// says whether to keep the result; `current(e)` is the state of element `e`
/// at `points` (cached, so no element is certified again before it moves).
#[allow(clippy::too_many_arguments)]
fn solve_component(
    setup: &Setup,
    rest_points: Option<&[[f64; 3]]>,
    comp: &Component,
    own: &HashSet<usize>,
    points: &[[f64; 3]],
    current: &(dyn Fn(usize) -> ElementState + Sync),
    goal: Goal,
    target: f64,
) -> Solved {
    let mesh = setup.mesh;
    let index: HashMap<usize, usize> = comp.free.iter().enumerate().map(|(i, &n)| (n, i)).collect();
    let mut rest = Vec::with_capacity(comp.elements.len());
    let mut slots = Vec::with_capacity(comp.elements.len());
    let mut seed = Vec::with_capacity(comp.elements.len());
    let mut floor = Vec::with_capacity(comp.elements.len());
    let mut start_states = Vec::with_capacity(comp.elements.len());
    let mut h = 0.0;
    for &e in &comp.elements {
        let cur = mesh.element_coords_in(e, points);
        let kind = cur.kind;
        let state = current(e);
        start_states.push(state);
        let is_seed = own.contains(&e);
        seed.push(is_seed);
        floor.push(if is_seed { target } else { state.quality.min(target) });
        h += mean_edge(kind, cur.as_slice());
        // A quality seed whose rest shape is itself below the target is
        // pulled towards the ideal element instead (mean-ratio shape energy).
        let shape_ok = |xyz: &[[f64; 3]]| {
            goal != Goal::Quality || !is_seed || validity::scaled_jacobian(kind, xyz) >= target
        };
        let from_rest = rest_points.and_then(|rp| {
            let r = mesh.element_coords_in(e, rp);
            if shape_ok(r.as_slice()) { RestElement::new(kind, r.as_slice(), cur.as_slice()) } else { None }
        });
        let from_input = || {
            let input = mesh.element_coords(e);
            let s = setup.before[e];
            if s.valid && s.quality > 0.3 && shape_ok(input.as_slice()) {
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
    let r = if setup.surface.is_some() { setup.radius.max(h) } else { setup.radius };
    let aim = seed
        .iter()
        .zip(&floor)
        .map(|(&s, &f)| {
            (goal == Goal::Quality).then_some(if s {
                (f + SEED_MARGIN, DEFICIT_WEIGHT)
            } else {
                (f + OTHER_MARGIN, OTHER_WEIGHT)
            })
        })
        .collect();
    let problem = Problem {
        rest,
        slots,
        dofs,
        h,
        r,
        slide: setup.surface,
        slide_weight: Cell::new(SLIDE_WEIGHT),
        seed,
        floor,
        aim,
        start_quality: start_states.iter().map(|s| s.quality).collect(),
        target,
    };
    // Starting variables.
    let mut x = vec![0.0; 3 * comp.free.len()];
    for (i, dof) in problem.dofs.iter().enumerate() {
        if let Dof::Surface { x0 } = *dof {
            let p = points[comp.free[i]];
            let q: [f64; 3] = std::array::from_fn(|k| (p[k] - x0[k]) / problem.r);
            let qn2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
            let q2 = qn2.min(0.98);
            let f = if qn2 > 0.0 { q2.sqrt() / qn2.sqrt() / (1.0 - q2).sqrt() } else { 0.0 };
            for k in 0..3 {
                x[3 * i + k] = q[k] * f;
            }
        }
    }
    let n = comp.free.len();
    let mut pos = vec![[0.0; 3]; n];
    let mut active = vec![false; problem.rest.len()];
    problem.positions(&x, &mut pos);
    let start = problem.summarise(start_states.into_iter());
    let dmin = problem.start_activity(&pos, &mut active);
    let mut eps = if dmin > 0.0 { 1e-10 } else { (1e-12 + 0.04 * dmin * dmin).sqrt() };
    let lp = LbfgsParams {
        max_iterations: 60,
        gradient_tolerance: 1e-5,
        value_tolerance: 1e-8,
        ..Default::default()
    };
    let mut its = 0;
    let (mut p_buf, mut g_buf) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
    // Iterations since every element was first seen valid (validity phase).
    let valid_since: Cell<Option<usize>> = Cell::new(None);
    let done: Cell<Option<(Judgement, Vec<ElementState>)>> = Cell::new(None);
    for _ in 0..MAX_ROUNDS {
        // (energy, min det) at the round's start and at the last accepted point.
        let first: Cell<Option<(f64, f64)>> = Cell::new(None);
        let last = Cell::new((f64::NAN, f64::NEG_INFINITY));
        let accepted = Cell::new(None);
        let step = Cell::new(0usize);
        let p_ref = std::cell::RefCell::new(&mut p_buf);
        let info = minimize_until(
            &mut x,
            &lp,
            |x, g| {
                let ed = problem.evaluate(x, eps, &active, g, &mut p_ref.borrow_mut(), &mut g_buf);
                last.set(ed);
                if first.get().is_none() {
                    first.set(Some(ed));
                }
                ed.0
            },
            || {
                // The accepted point is the last one evaluated: its positions are in p_buf.
                step.set(step.get() + 1);
                accepted.set(Some(last.get()));
                if last.get().1 <= 0.0 {
                    return false;
                }
                let (j, st) = problem.judge(&p_ref.borrow());
                if j.invalid > 0 {
                    return false;
                }
                let since = valid_since.get().unwrap_or(its + step.get());
                valid_since.set(Some(since));
                let stop =
                    j.floors_met || (goal == Goal::Validity && its + step.get() >= since + VALID_EXTRA);
                if stop {
                    done.set(Some((j, st)));
                }
                stop
            },
        );
        its += info.iterations;
        if info.stopped {
            break;
        }
        let Some((e_prev, d_prev)) = first.get() else { break };
        let (e, d) = accepted.get().unwrap_or((e_prev, d_prev));
        problem.positions(&x, &mut pos);
        let (activated, min_inactive) = problem.refresh_active(&pos, &mut active);
        let dmin = d.min(min_inactive);
        // ε update of Garanzha et al. (2021).
        let sigma = (1.0 - e / e_prev).max(0.1);
        let mu = (1.0 - sigma) * chi(dmin, eps).0;
        let converged = !activated && dmin > 0.0 && (e_prev - e).abs() <= CONVERGED * e.abs();
        eps = if dmin < mu { 2.0 * (mu * (mu - dmin)).sqrt() } else { 1e-10 };
        if converged {
            break;
        }
    }
    problem.positions(&x, &mut pos);
    // Judge the result on the real validity test (done when the stop test judged these positions).
    let (mut end, mut end_states) = done.into_inner().unwrap_or_else(|| problem.judge(&pos));
    if let Some(field) = problem.slide {
        // Continuation: the pull onto the surface is a penalty, so a solve
        // stopped at validity can leave a sliding node off the surface; raise
        // its weight and re-solve with the pure barrier (ε = 1e-10) while
        // that keeps what was reached.
        for _ in 0..SLIDE_ROUNDS {
            if end.invalid > 0 || problem.off_surface(field, &pos) <= SLIDE_TOL * problem.h {
                break;
            }
            problem.slide_weight.set(problem.slide_weight.get() * SLIDE_GROWTH);
            problem.refresh_active(&pos, &mut active);
            let saved = x.clone();
            let info = minimize_until(
                &mut x,
                &lp,
                |x, g| problem.evaluate(x, 1e-10, &active, g, &mut p_buf, &mut g_buf).0,
                || false,
            );
            its += info.iterations;
            problem.positions(&x, &mut pos);
            let (j, st) = problem.judge(&pos);
            if j.invalid <= end.invalid && (j.others_ok || !end.others_ok) {
                (end, end_states) = (j, st);
            } else {
                x = saved;
                problem.positions(&x, &mut pos);
                break;
            }
        }
        // Put sliding nodes exactly on the surface when that keeps what was reached.
        let mut on = pos.clone();
        for (p, dof) in on.iter_mut().zip(&problem.dofs) {
            if let Dof::Surface { x0 } = *dof {
                let c = field.query(*p).closest;
                let off = [c[0] - x0[0], c[1] - x0[1], c[2] - x0[2]];
                if c.iter().all(|v| v.is_finite())
                    && (off[0] * off[0] + off[1] * off[1] + off[2] * off[2]).sqrt() <= r
                {
                    *p = c;
                }
            }
        }
        let (j, st) = problem.judge(&on);
        if j.invalid <= end.invalid && (j.invalid > 0 || j.others_ok || !end.others_ok) {
            (pos, end, end_states) = (on, j, st);
        }
    }
    let keep = match goal {
        Goal::Validity => {
            end.invalid < start.invalid
                || (end.invalid == start.invalid && end.invalid > 0 && end.min > start.min)
        }
        // Kept when no seed loses (below the target) and their total deficit
        // shrinks: one seed that no move within reach improves does not
        // block its cluster's others.
        Goal::Quality => {
            end.invalid == 0
                && end.others_ok
                && end.seeds_kept
                && end.seeds_deficit < start.seeds_deficit - 1e-9
        }
    };
    Solved { positions: pos, iterations: its, keep, states: end_states }
}
