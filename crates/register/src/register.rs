//! The staged registration: initial alignment, rigid, similarity, affine, quadratic, spline levels.

use std::time::Instant;

use meshmatch_field::DistanceField;
use serde::{Deserialize, Serialize};

use crate::Error;
use crate::align::{principal_axes_candidates, umeyama};
use crate::global::Similarity;
use crate::global_fit::fit_global;
use crate::levenberg_marquardt::{LmOptions, StopReason};
use crate::octree::Octree;
use crate::spline::OctreeSpline;
use crate::spline_fit::{SplineSetup, fit_spline};
use crate::terms::{Context, Masks};
use crate::transform::Composite;
use crate::vec3::*;

/// One data term: atlas nodes matched to one patient surface or point set.
pub struct MatchTerm<'a> {
    /// Indices into the atlas points of the nodes to match.
    pub nodes: Vec<usize>,
    /// Distance to the patient data, in the patient's frame.
    pub field: &'a dyn DistanceField,
    /// Patient points (for the principal-axes alignment and the symmetric term; may be empty).
    pub patient_points: &'a [[f64; 3]],
    /// Weight of the term.
    pub weight: f64,
    /// Noise level σ in patient units; `None` takes 1% of the aligned atlas nodes' bounding-box diagonal.
    pub sigma: Option<f64>,
}

/// How the atlas is first placed in the patient's frame.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Init {
    /// Start from the identity.
    None,
    /// Centroids, principal axes (4 proper sign choices, all axis orders when ambiguous) and RMS radii.
    #[default]
    PrincipalAxes,
    /// Umeyama similarity from corresponding atlas and patient landmarks.
    Landmarks {
        /// Atlas landmarks.
        atlas: Vec<[f64; 3]>,
        /// Patient landmarks, same order.
        patient: Vec<[f64; 3]>,
    },
}

/// One stage of the schedule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// RT without scale (6 parameters).
    Rigid,
    /// RT with scale (7).
    Similarity,
    /// W affine (12).
    Affine,
    /// W quadratic (30).
    Quadratic,
    /// S on an octree refined to this depth (3 per free corner).
    Spline {
        /// Octree depth (level).
        depth: u32,
    },
}

/// The noise level of the patient data, for the discrepancy stop of the spline levels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Noise {
    /// No noise-aware stop: every spline stage of the schedule runs on the whole octree.
    Off,
    /// Estimated per match term from its patient points (local quadric fits).
    #[default]
    Auto,
    /// This σ (patient units; mm in the pipeline) for every match term.
    Sigma(f64),
}

/// Robust treatment of the data term.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Robust {
    /// Plain least squares.
    None,
    /// Huber loss with threshold `k` (in units of σ).
    Huber {
        /// Threshold in σ.
        k: f64,
    },
    /// Keep only the `keep` fraction of pairs with the smallest distances.
    Trim {
        /// Fraction kept, in (0, 1].
        keep: f64,
    },
    /// Reject pairs farther than median + k·1.4826·MAD (and at least σ) from the data.
    Mad {
        /// Multiple of the scaled MAD.
        k: f64,
    },
}

/// Everything configurable about a registration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
pub struct Options {
    /// Initial alignment.
    pub init: Init,
    /// Stages in order.
    pub stages: Vec<Stage>,
    /// Solver tolerances of the global stages.
    pub lm: LmOptions,
    /// Solver tolerances of the spline stages (each iteration is a sparse Cholesky factorisation).
    pub spline_lm: LmOptions,
    /// Robust loss or rejection.
    pub robust: Robust,
    /// Weight of the symmetric term (patient points to the nearest deformed atlas node) relative to
    /// the atlas-to-patient term; 0 disables it.
    pub symmetric_weight: f64,
    /// λ of the membrane energy ∫|∇u|² in R(S) (dimensionless, see docs/registration.md).
    pub smoothness: f64,
    /// λ of the bending energy ∫|∇²u|² in R(S) (dimensionless, see docs/registration.md).
    pub bending: f64,
    /// Lower bound ε on det(∇W·∇S) (det ∇T over s³) at the fold samples; 0 disables the penalty.
    pub fold_bound: f64,
    /// Weight of the fold penalty.
    pub fold_weight: f64,
    /// Points inside the atlas elements where the fold penalty applies (see [`crate::fold_samples`]);
    /// empty takes every atlas node. Data, not a setting: never read from or written to a file.
    #[serde(skip)]
    pub fold_samples: Vec<[f64; 3]>,
    /// A cell is split when it holds at least this many matched atlas nodes.
    pub min_nodes_per_cell: usize,
    /// Rounds of re-estimating the robust inlier set per stage.
    pub robust_rounds: usize,
    /// Noise of the patient data: with it the spline levels stop once the residuals reach it, and
    /// each level refines only where they do not (see docs/registration.md).
    pub noise: Noise,
    /// τ of the discrepancy stop: done when the robust RMS of d/σ_noise is at most τ.
    pub discrepancy: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            init: Init::PrincipalAxes,
            stages: vec![
                Stage::Rigid,
                Stage::Similarity,
                Stage::Affine,
                Stage::Quadratic,
                Stage::Spline { depth: 2 },
                Stage::Spline { depth: 3 },
                Stage::Spline { depth: 4 },
                Stage::Spline { depth: 5 },
            ],
            lm: LmOptions { max_iterations: 30, relative_decrease: 1e-5, ..LmOptions::default() },
            spline_lm: LmOptions { max_iterations: 10, relative_decrease: 1e-3, ..LmOptions::default() },
            robust: Robust::Mad { k: 3.0 },
            symmetric_weight: 0.0,
            smoothness: 0.05,
            bending: 0.0,
            fold_bound: 0.2,
            fold_weight: 10.0,
            fold_samples: Vec::new(),
            min_nodes_per_cell: 1,
            robust_rounds: 3,
            noise: Noise::Auto,
            discrepancy: 1.0,
        }
    }
}

/// The record of one stage.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StageReport {
    /// Stage name ("init", "rigid", ..., "spline-4").
    pub name: String,
    /// Parameters fitted.
    pub params: usize,
    /// LM iterations over all robust rounds.
    pub iterations: usize,
    /// Cost after each iteration (all rounds concatenated).
    pub costs: Vec<f64>,
    /// RMS distance of all matched atlas nodes to their patient data (patient units).
    pub rms: f64,
    /// Mean distance of all matched nodes.
    pub mean: f64,
    /// Largest distance of any matched node.
    pub max: f64,
    /// Pairs kept by the robust rule in the last round.
    pub inliers: usize,
    /// Wall time in seconds.
    pub seconds: f64,
    /// Why the last LM round stopped.
    pub stop: StopReason,
    /// Smallest det(∇W·∇S) (det ∇T over the similarity's s³) over the fold samples (spline stages).
    pub min_det: Option<f64>,
    /// Octree leaves (spline stages).
    pub leaves: Option<usize>,
}

/// The fitted transform and the record of every stage.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Registration {
    /// T = RT∘W∘S.
    pub transform: Composite,
    /// One report per stage, the initial alignment first.
    pub stages: Vec<StageReport>,
    /// Noise σ per match term used by the discrepancy stop (empty when it is off).
    pub noise: Vec<f64>,
    /// Stages of the schedule the discrepancy stop skipped.
    pub skipped: Vec<String>,
}

/// Registers the atlas (all nodes `atlas`; the terms say which are matched) onto the patient data.
pub fn register(atlas: &[[f64; 3]], terms: &[MatchTerm<'_>], opts: &Options) -> Result<Registration, Error> {
    validate(atlas, terms, opts)?;
    let matched: Vec<[f64; 3]> = terms.iter().flat_map(|t| t.nodes.iter().map(|&i| atlas[i])).collect();
    let (center, _) = crate::align::moments(&matched);
    let (lo, hi) = meshmatch_mesh::bounding_box(atlas);
    let diag = norm(sub(hi, lo)).max(1e-300);
    let (mlo, mhi) = meshmatch_mesh::bounding_box(&matched);
    let mdiag = norm(sub(mhi, mlo)).max(1e-12 * diag);
    let mut composite = Composite::identity(center, 0.5 * diag);
    let start = Instant::now();
    let mut ctx = Context::new(atlas, terms, opts);
    match &opts.init {
        Init::None => {}
        Init::Landmarks { atlas: a, patient: p } => {
            let s = umeyama(a, p)?;
            composite.rigid = recenter(&s, center);
        }
        Init::PrincipalAxes => {
            composite.rigid = principal_axes_init(atlas, terms, opts, &composite, &matched, center, mdiag)?;
        }
    }
    ctx.set_pairs(mdiag * composite.rigid.scale, opts.symmetric_weight)?;
    let mut reports =
        vec![report(&ctx, "init", 0, Vec::new(), StopReason::Nothing, &composite, start, None, None)];
    let noise = noise_levels(terms, opts)?;
    // Per matched pair, the depth the octree is refined to around it.
    let mut pair_depth: Vec<u32> = Vec::new();
    let mut skipped = Vec::new();
    for &stage in &opts.stages {
        if let Stage::Spline { depth } = stage
            && !noise.is_empty()
        {
            let refine = refinement(&ctx, &composite, &noise, opts)?;
            let deeper = match refine {
                Some(bad) if pair_depth.is_empty() => {
                    pair_depth = vec![depth; bad.len()];
                    true
                }
                Some(bad) => {
                    let mut any = false;
                    for (d, b) in pair_depth.iter_mut().zip(bad) {
                        if b && *d < depth {
                            *d = depth;
                            any = true;
                        }
                    }
                    any
                }
                None => false,
            };
            if !deeper {
                skipped.push(stage_name(stage));
                continue;
            }
        }
        let t0 = Instant::now();
        let mut costs = Vec::new();
        let mut iterations = 0;
        let mut stop = StopReason::Nothing;
        let mut inliers = 0;
        let mut extra = (None, None);
        let n_params = match stage {
            Stage::Rigid => 6,
            Stage::Similarity => 7,
            Stage::Affine => 12,
            Stage::Quadratic => 30,
            Stage::Spline { depth } => {
                let (origin, size) = cube(lo, hi);
                let tree = if pair_depth.is_empty() {
                    Octree::build(origin, size, depth, &matched, opts.min_nodes_per_cell)?
                } else {
                    Octree::build_graded(origin, size, &matched, &pair_depth, opts.min_nodes_per_cell)?
                };
                let spline = match &composite.spline {
                    Some(old) => old.resampled(tree),
                    None => OctreeSpline::zero(tree),
                };
                composite.spline = Some(spline);
                3 * composite.spline.as_ref().map_or(0, |s| s.displacements.len())
            }
        };
        let setup = match stage {
            Stage::Spline { .. } => Some(SplineSetup::new(&ctx, &composite)),
            _ => None,
        };
        let mut previous: Option<Masks> = None;
        for _round in 0..opts.robust_rounds.max(1) {
            let masks = ctx.masks(&composite, opts.robust)?;
            if previous.as_ref() == Some(&masks) {
                break;
            }
            inliers = masks.data.iter().filter(|&&m| m).count();
            let rep = match &setup {
                Some(setup) => fit_spline(&ctx, &mut composite, setup, &masks, &opts.spline_lm)?,
                None => fit_global(&ctx, &mut composite, stage, &masks, &opts.lm)?,
            };
            iterations += rep.iterations;
            costs.extend(rep.costs);
            stop = rep.stop;
            previous = Some(masks);
            if !matches!(opts.robust, Robust::Trim { .. } | Robust::Mad { .. }) {
                break;
            }
        }
        if let Some(setup) = &setup {
            let s = composite.spline.as_ref().expect("spline stage has a spline");
            extra = (Some(setup.min_det(&composite)), Some(s.octree.n_leaves()));
        }
        let name = stage_name(stage);
        let mut r = report(&ctx, &name, n_params, costs, stop, &composite, t0, extra.0, extra.1);
        r.iterations = iterations;
        r.inliers = inliers;
        reports.push(r);
    }
    Ok(Registration { transform: composite, stages: reports, noise, skipped })
}

fn stage_name(stage: Stage) -> String {
    match stage {
        Stage::Rigid => "rigid".to_string(),
        Stage::Similarity => "similarity".to_string(),
        Stage::Affine => "affine".to_string(),
        Stage::Quadratic => "quadratic".to_string(),
        Stage::Spline { depth } => format!("spline-{depth}"),
    }
}

/// The noise σ of every match term (empty when the stop is off or no term has an estimate).
fn noise_levels(terms: &[MatchTerm<'_>], opts: &Options) -> Result<Vec<f64>, Error> {
    let levels: Vec<Option<f64>> = match opts.noise {
        Noise::Off => return Ok(Vec::new()),
        Noise::Sigma(s) if !(s.is_finite() && s > 0.0) => {
            return Err(Error::Invalid(format!("noise sigma {s} must be finite and > 0")));
        }
        Noise::Sigma(s) => vec![Some(s); terms.len()],
        Noise::Auto => terms.iter().map(|t| crate::noise::estimate_noise(t.patient_points)).collect(),
    };
    // A term without an estimate (too few points) takes the largest of the others.
    let max = levels.iter().flatten().copied().fold(0.0f64, f64::max);
    if max <= 0.0 {
        return Ok(Vec::new());
    }
    Ok(levels.into_iter().map(|l| l.unwrap_or(max).max(1e-300)).collect())
}

/// Leaf RMS test of the discrepancy principle. `None` when the robust RMS of d/σ_noise over the
/// kept pairs is at most τ (the fit has reached the noise: stop); otherwise per pair whether the
/// leaf of the current spline holding it (the whole domain before the first spline level) has a
/// mean square of d/σ_noise above τ²·(1 + 2√(2/n)) over its n kept pairs, i.e. above the noise by
/// more than two standard deviations of a χ²_n/n.
fn refinement(
    ctx: &Context<'_>,
    c: &Composite,
    noise: &[f64],
    opts: &Options,
) -> Result<Option<Vec<bool>>, Error> {
    let d = ctx.distances(c);
    let keep = ctx.masks(c, opts.robust)?.data;
    let z2: Vec<f64> = d.iter().zip(&ctx.pairs).map(|(d, p)| (d / noise[p.term]).powi(2)).collect();
    let kept: Vec<f64> = z2.iter().zip(&keep).filter(|(_, k)| **k).map(|(z, _)| *z).collect();
    let tau2 = opts.discrepancy * opts.discrepancy;
    if kept.is_empty() || kept.iter().sum::<f64>() / (kept.len() as f64) <= tau2 {
        return Ok(None);
    }
    let Some(s) = &c.spline else {
        return Ok(Some(vec![true; d.len()]));
    };
    let leaf: Vec<usize> = ctx.pairs.iter().map(|p| s.octree.locate(ctx.atlas[p.node]).0).collect();
    let mut sum = vec![(0.0f64, 0usize); s.octree.n_leaves()];
    for ((&l, &z), &k) in leaf.iter().zip(&z2).zip(&keep) {
        if k {
            sum[l].0 += z;
            sum[l].1 += 1;
        }
    }
    let bad: Vec<bool> = sum
        .iter()
        .map(|&(z, n)| n > 0 && z / n as f64 > tau2 * (1.0 + 2.0 * (2.0 / n as f64).sqrt()))
        .collect();
    Ok(Some(leaf.iter().map(|&l| bad[l]).collect()))
}

/// Matched atlas nodes per term that the principal-axes screening and refinement use (a hashed
/// subsample, see [`subsample`]): enough to rank orientations, and the stages after refit on all.
const INIT_NODES: usize = 4_000;

/// The best principal-axes candidate after short similarity fits of both directions (the
/// symmetric term is always on here, so that no candidate can win by shrinking onto part of the
/// data). The moments take every node and point; the scores and fits take at most [`INIT_NODES`]
/// matched nodes per term (and the symmetric term's usual stride of the patient points).
fn principal_axes_init(
    atlas: &[[f64; 3]],
    terms: &[MatchTerm<'_>],
    opts: &Options,
    composite: &Composite,
    matched: &[[f64; 3]],
    center: [f64; 3],
    mdiag: f64,
) -> Result<Similarity, Error> {
    const KEEP: f64 = 0.8;
    const REFINED: usize = 6;
    // Candidates scoring above this multiple of the best as they stand are not refined: a wrong
    // orientation of a long shape scores ~10x the right one, near-symmetric ones within ~1.1x.
    const SCREEN: f64 = 3.0;
    let patient: Vec<[f64; 3]> = terms.iter().flat_map(|t| t.patient_points.iter().copied()).collect();
    if patient.is_empty() {
        return Err(Error::Invalid(
            "principal-axes alignment needs patient points in the match terms".into(),
        ));
    }
    let candidates = principal_axes_candidates(matched, &patient);
    drop(patient);
    let sub_terms: Vec<MatchTerm<'_>> = terms
        .iter()
        .map(|t| MatchTerm {
            nodes: subsample(t.nodes.len(), INIT_NODES).into_iter().map(|i| t.nodes[i]).collect(),
            field: t.field,
            patient_points: t.patient_points,
            weight: t.weight,
            sigma: t.sigma,
        })
        .collect();
    let mut ctx = Context::new(atlas, &sub_terms, opts);
    let short = LmOptions { max_iterations: 8, ..opts.lm.clone() };
    let sym_weight = opts.symmetric_weight.max(1.0);
    // Screen every candidate by its score as it stands, then refine the most promising few (at most
    // REFINED, within SCREEN times the best).
    let mut screened: Vec<(f64, usize, Composite)> = Vec::new();
    for (k, cand) in candidates.into_iter().enumerate() {
        let mut c = composite.clone();
        c.rigid = recenter(&cand, center);
        ctx.set_pairs(mdiag * c.rigid.scale, sym_weight)?;
        screened.push((ctx.score(&c, KEEP)?, k, c));
    }
    screened.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let bound = SCREEN * screened.first().map_or(0.0, |s| s.0);
    screened.retain(|s| s.0 <= bound);
    screened.truncate(REFINED);
    let mut best: Option<(f64, Similarity)> = None;
    for (_, _, mut c) in screened {
        ctx.set_pairs(mdiag * c.rigid.scale, sym_weight)?;
        for _ in 0..2 {
            let masks = ctx.masks(&c, Robust::Trim { keep: KEEP })?;
            fit_global(&ctx, &mut c, Stage::Similarity, &masks, &short)?;
        }
        let score = ctx.score(&c, KEEP)?;
        if best.as_ref().is_none_or(|(b, _)| score < *b) {
            best = Some((score, c.rigid.clone()));
        }
    }
    Ok(best.map_or_else(|| composite.rigid.clone(), |b| b.1))
}

/// At most `cap` of the indices `0..n`, in increasing order: all of them when `n <= cap`, else
/// those with the `cap` smallest SplitMix64 hashes of the index. Deterministic, and unlike a
/// stride it cannot alias with a structured numbering (every k-th node of a grid being one row).
fn subsample(n: usize, cap: usize) -> Vec<usize> {
    if n <= cap {
        return (0..n).collect();
    }
    let mut keyed: Vec<(u64, usize)> = (0..n).map(|i| (splitmix64(i as u64), i)).collect();
    keyed.select_nth_unstable(cap);
    let mut picked: Vec<usize> = keyed[..cap].iter().map(|&(_, i)| i).collect();
    picked.sort_unstable();
    picked
}

/// The SplitMix64 finaliser: a fixed bijective hash of `x`.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn validate(atlas: &[[f64; 3]], terms: &[MatchTerm<'_>], opts: &Options) -> Result<(), Error> {
    if atlas.is_empty() {
        return Err(Error::Invalid("the atlas has no nodes".into()));
    }
    if let Some(i) = atlas.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(Error::Invalid(format!("atlas node {i} has a non-finite coordinate {:?}", atlas[i])));
    }
    if terms.is_empty() || terms.iter().all(|t| t.nodes.is_empty()) {
        return Err(Error::Invalid("no atlas nodes to match (every match term is empty)".into()));
    }
    for (k, t) in terms.iter().enumerate() {
        if let Some(&i) = t.nodes.iter().find(|&&i| i >= atlas.len()) {
            return Err(Error::Invalid(format!(
                "match term {k}: atlas node index {i} is out of range (the atlas has {} nodes)",
                atlas.len()
            )));
        }
        if !(t.weight.is_finite() && t.weight >= 0.0) {
            return Err(Error::Invalid(format!(
                "match term {k}: weight {} is not a finite non-negative number",
                t.weight
            )));
        }
        if let Some(s) = t.sigma
            && !(s.is_finite() && s > 0.0)
        {
            return Err(Error::Invalid(format!("match term {k}: sigma {s} is not positive")));
        }
        if let Some(i) = t.patient_points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(Error::Invalid(format!("match term {k}: patient point {i} is not finite")));
        }
    }
    for (name, v) in [
        ("smoothness", opts.smoothness),
        ("bending", opts.bending),
        ("fold_bound", opts.fold_bound),
        ("fold_weight", opts.fold_weight),
        ("symmetric_weight", opts.symmetric_weight),
        ("discrepancy", opts.discrepancy),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::Invalid(format!("option {name} = {v} must be finite and >= 0")));
        }
    }
    for s in &opts.stages {
        if let Stage::Spline { depth } = s
            && *depth > 12
        {
            return Err(Error::Invalid(format!("spline depth {depth} is above the supported 12")));
        }
    }
    match opts.robust {
        Robust::Trim { keep } if !(keep > 0.0 && keep <= 1.0) => {
            Err(Error::Invalid(format!("trim fraction {keep} must be in (0, 1]")))
        }
        Robust::Huber { k } | Robust::Mad { k } if !(k.is_finite() && k > 0.0) => {
            Err(Error::Invalid(format!("robust threshold {k} must be positive")))
        }
        _ => Ok(()),
    }
}

/// The octree cube: the atlas bounding box's centre, side 1.1 × its largest extent.
fn cube(lo: [f64; 3], hi: [f64; 3]) -> ([f64; 3], f64) {
    let ext = (0..3).map(|a| hi[a] - lo[a]).fold(0.0f64, f64::max).max(1e-9);
    let size = 1.1 * ext;
    let c = scale(add(lo, hi), 0.5);
    (sub(c, [0.5 * size; 3]), size)
}

/// The same similarity expressed about another centre.
fn recenter(s: &Similarity, center: [f64; 3]) -> Similarity {
    // s R (x - c) + c + t = s R (x - c') + c' + t', t' = s R (c' - c) + c + t - c'
    let a = s.matrix();
    let t = sub(add(add(mat_vec(&a, sub(center, s.center)), s.center), s.translation), center);
    Similarity { scale: s.scale, rotation: s.rotation, translation: t, center }
}

#[allow(clippy::too_many_arguments)]
fn report(
    ctx: &Context<'_>,
    name: &str,
    params: usize,
    costs: Vec<f64>,
    stop: StopReason,
    c: &Composite,
    t0: Instant,
    min_det: Option<f64>,
    leaves: Option<usize>,
) -> StageReport {
    let d = ctx.distances(c);
    let n = d.len().max(1) as f64;
    StageReport {
        name: name.to_string(),
        params,
        iterations: 0,
        costs,
        rms: (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        mean: d.iter().sum::<f64>() / n,
        max: d.iter().fold(0.0f64, |m, x| m.max(*x)),
        inliers: d.len(),
        seconds: t0.elapsed().as_secs_f64(),
        stop,
        min_det,
        leaves,
    }
}

#[cfg(test)]
mod tests {
    use super::subsample;

    #[test]
    fn subsample_keeps_all_below_the_cap_and_spreads_over_a_grid_numbering() {
        assert_eq!(subsample(5, 8), vec![0, 1, 2, 3, 4]);
        // A 100 × 100 grid numbered row by row: a stride of 100 would take one column only.
        let picked = subsample(10_000, 100);
        assert_eq!(picked.len(), 100);
        assert!(picked.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(picked, subsample(10_000, 100));
        let mut columns: Vec<usize> = picked.iter().map(|i| i % 100).collect();
        columns.sort_unstable();
        columns.dedup();
        assert!(columns.len() > 50, "{} distinct columns", columns.len());
    }
}
