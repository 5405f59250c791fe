//! Adaptive octree distance map: trilinear cells refined until they interpolate the exact distance
//! within a tolerance, queried by descending the octree (no nearest-neighbour search).

use rayon::prelude::*;

use crate::vec3::{norm, sub};
use crate::{DistanceField, Error, Hit};

/// Marks an octree entry as a leaf; otherwise the entry is the first of its 8 children.
const LEAF: u32 = 1 << 31;
/// Levels flattened into the uniform top grid (2^TOP_LEVELS cells per axis at most).
const TOP_LEVELS: u32 = 4;
/// Cells are split when the sampled error exceeds this fraction of the tolerance (samples miss peaks).
const SAFETY: f64 = 0.6;

/// Parameters of [`OctreeMap::build`]; lengths in mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OctreeParams {
    /// Tolerance ε of the interpolated distance where |distance| <= `band`.
    pub eps: f64,
    /// Margin added around the field's bounding box.
    pub padding: f64,
    /// Distance from the surface within which the tolerance is `eps`.
    pub band: f64,
    /// Growth of the tolerance per mm beyond `band` (relative accuracy far away).
    pub far_slope: f64,
    /// Largest cell that may contain the surface (guards against features between samples).
    pub max_cell_near_surface: f64,
    /// Smallest cell; cells of this size are not split further even if above tolerance.
    pub min_cell: f64,
    /// Deepest octree level below the root cube.
    pub max_depth: u32,
}

impl Default for OctreeParams {
    fn default() -> Self {
        OctreeParams {
            eps: 0.05,
            padding: 10.0,
            band: 5.0,
            far_slope: 0.05,
            max_cell_near_surface: 2.0,
            min_cell: 0.01,
            max_depth: 16,
        }
    }
}

impl OctreeParams {
    /// Allowed interpolation error at distance `d` (>= 0) from the surface.
    pub fn tolerance(&self, d: f64) -> f64 {
        self.eps + self.far_slope * (d - self.band).max(0.0)
    }

    fn check(&self) -> Result<(), Error> {
        let positive = [
            ("eps", self.eps),
            ("max_cell_near_surface", self.max_cell_near_surface),
            ("min_cell", self.min_cell),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::Parameter { name, value, reason: "must be finite and > 0" });
            }
        }
        for (name, value) in [("padding", self.padding), ("band", self.band), ("far_slope", self.far_slope)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::Parameter { name, value, reason: "must be finite and >= 0" });
            }
        }
        if self.max_depth > 24 {
            return Err(Error::Parameter {
                name: "max_depth",
                value: self.max_depth as f64,
                reason: "at most 24",
            });
        }
        Ok(())
    }
}

/// One leaf: the distance at its 8 corners (index x + 2y + 4z) and the target index at its centre.
#[derive(Clone, Copy, Debug)]
struct Leaf {
    values: [f32; 8],
    index: u32,
}

/// What a build produced.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OctreeStats {
    /// Leaf cells.
    pub leaves: usize,
    /// Inner cells (each with 8 children).
    pub inner: usize,
    /// Deepest leaf level below the root cube.
    pub depth: u32,
    /// Leaves that stopped at `min_cell` or `max_depth` above tolerance.
    pub unresolved: usize,
    /// Exact distance queries made.
    pub exact_queries: usize,
    /// Bytes held by the map.
    pub bytes: usize,
    /// Edge of the smallest leaf, in mm.
    pub smallest_cell: f64,
}

/// Adaptive octree distance map over a padded bounding box.
#[derive(Clone, Debug)]
pub struct OctreeMap {
    origin: [f64; 3],
    /// Far corner of the cube.
    far: [f64; 3],
    /// Edge of a top-grid cell.
    top_h: f64,
    /// Top-grid cells per axis.
    n: usize,
    top: Vec<u32>,
    children: Vec<u32>,
    leaves: Vec<Leaf>,
    stats: OctreeStats,
}

/// Per top cell: its entry, children and leaves with local indices, and counters.
struct Local {
    entry: u32,
    children: Vec<u32>,
    leaves: Vec<Leaf>,
    unresolved: usize,
    queries: usize,
    depth: u32,
}

/// Trilinear interpolation of corner values at local coordinates f in [0,1]^3.
#[inline(always)]
fn trilinear(c: &[f64; 8], f: [f64; 3]) -> f64 {
    let x00 = c[0] + f[0] * (c[1] - c[0]);
    let x10 = c[2] + f[0] * (c[3] - c[2]);
    let x01 = c[4] + f[0] * (c[5] - c[4]);
    let x11 = c[6] + f[0] * (c[7] - c[6]);
    let y0 = x00 + f[1] * (x10 - x00);
    let y1 = x01 + f[1] * (x11 - x01);
    y0 + f[2] * (y1 - y0)
}

struct Builder<'a> {
    field: &'a dyn DistanceField,
    params: OctreeParams,
    /// Corner of the root cube and the deepest cell's half edge: lattice point q is at root + q unit.
    root: [f64; 3],
    unit: f64,
    /// Lattice samples by integer position, shared by neighbouring splits in any top cell.
    cache: std::sync::Mutex<std::collections::HashMap<[u32; 3], Sample>>,
}

/// One exact sample: distance, gradient and target index.
#[derive(Clone, Copy, Debug)]
struct Sample {
    d: f64,
    g: [f64; 3],
    index: u32,
}

impl From<Hit> for Sample {
    fn from(h: Hit) -> Sample {
        Sample { d: h.distance, g: h.gradient, index: h.index as u32 }
    }
}

/// A cell's exact samples: its 8 corners (index x + 2y + 4z) and its centre.
#[derive(Clone, Copy, Debug)]
struct Cell {
    corners: [Sample; 8],
    centre: Sample,
}

/// Estimated largest error of the trilinear interpolation of a cell's corner values.
///
/// The larger of two estimates: the error at the centre (sampled), and the Hermite estimate from
/// the corner gradients: along an edge of length h in direction k, linear interpolation misses
/// h (∂ₖd(b) − ∂ₖd(a)) / 8 at the midpoint, and the trilinear error at the centre of a quadratic is
/// the sum over the axes of these edge errors (the largest of the 4 parallel edges is taken).
fn error_estimate(cell: &Cell, h: f64) -> f64 {
    let c = &cell.corners;
    let values = c.map(|s| s.d);
    let centre = (trilinear(&values, [0.5; 3]) - cell.centre.d).abs();
    let mut edges = 0.0;
    for k in 0..3 {
        let bit = 1 << k;
        let mut worst = 0.0f64;
        for a in (0..8).filter(|a| a & bit == 0) {
            worst = worst.max((c[a | bit].g[k] - c[a].g[k]).abs());
        }
        edges += worst;
    }
    centre.max(0.125 * h * edges)
}

impl Builder<'_> {
    /// The exact sample at lattice position `key`, queried once however many cells need it; its
    /// position depends on `key` only, so the result does not depend on which cell asks first.
    fn sample(&self, key: [u32; 3], hint: u32, queries: &mut usize) -> Sample {
        let lock = || self.cache.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(s) = lock().get(&key) {
            return *s;
        }
        let x = [0, 1, 2].map(|k| self.root[k] + self.unit * key[k] as f64);
        let s: Sample = self.field.query_near(x, hint as usize).into();
        if lock().insert(key, s).is_none() {
            *queries += 1;
        }
        s
    }

    /// Builds the subtree of a cell from its samples; returns its entry (local indices).
    /// `q` is the cell's first corner in units of the deepest possible cell's half edge.
    fn build(&self, origin: [f64; 3], q: [u32; 3], h: f64, depth: u32, cell: &Cell, out: &mut Local) -> u32 {
        let err = error_estimate(cell, h);
        let dmin = cell.corners.iter().map(|s| s.d.abs()).fold(cell.centre.d.abs(), f64::min);
        let half_diagonal = 0.5 * 3f64.sqrt() * h;
        // The distance is 1-Lipschitz: no point of the cell is closer to the surface than this.
        let tol = SAFETY * self.params.tolerance((dmin - half_diagonal).max(0.0));
        let may_hold_surface = cell.centre.d.abs() <= half_diagonal;
        let wants_split = err > tol || (may_hold_surface && h > self.params.max_cell_near_surface);
        let can_split = depth < self.params.max_depth && 0.5 * h >= self.params.min_cell;
        if !(wants_split && can_split) {
            if err > tol {
                out.unresolved += 1;
            }
            out.depth = out.depth.max(depth);
            let values = cell.corners.map(|s| s.d as f32);
            out.leaves.push(Leaf { values, index: cell.centre.index });
            return LEAF | (out.leaves.len() - 1) as u32;
        }
        // The children's corners form a 3×3×3 lattice (index i + 3j + 9k): the cell's corners and
        // centre are known, the 12 edge midpoints and 6 face centres are new unless a neighbour
        // that split already sampled them.
        let half = 1u32 << (self.params.max_depth - depth);
        let mut queries = 0;
        let mut lattice = [cell.centre; 27];
        for k in 0..3 {
            for j in 0..3 {
                for i in 0..3 {
                    let l = i + 3 * j + 9 * k;
                    if i % 2 == 0 && j % 2 == 0 && k % 2 == 0 {
                        lattice[l] = cell.corners[i / 2 + j + 2 * k];
                    } else if l != 13 {
                        let key = [q[0] + half * i as u32, q[1] + half * j as u32, q[2] + half * k as u32];
                        lattice[l] = self.sample(key, cell.centre.index, &mut queries);
                    }
                }
            }
        }
        out.queries += queries;
        let first = out.children.len();
        out.children.extend_from_slice(&[0; 8]);
        for oct in 0..8 {
            let (ox, oy, oz) = (oct & 1, (oct >> 1) & 1, (oct >> 2) & 1);
            let corners: [Sample; 8] = std::array::from_fn(|m| {
                lattice[(ox + (m & 1)) + 3 * (oy + ((m >> 1) & 1)) + 9 * (oz + ((m >> 2) & 1))]
            });
            let o = [
                origin[0] + 0.5 * h * ox as f64,
                origin[1] + 0.5 * h * oy as f64,
                origin[2] + 0.5 * h * oz as f64,
            ];
            let centre = self.field.query_near(o.map(|c| c + 0.25 * h), cell.centre.index as usize).into();
            out.queries += 1;
            let qc = [q[0] + half * ox as u32, q[1] + half * oy as u32, q[2] + half * oz as u32];
            let entry = self.build(o, qc, 0.5 * h, depth + 1, &Cell { corners, centre }, out);
            out.children[first + oct] = entry;
        }
        first as u32
    }
}

impl OctreeMap {
    /// Builds the map of `field` over its bounding box padded by `params.padding`.
    pub fn build(field: &dyn DistanceField, params: &OctreeParams) -> Result<OctreeMap, Error> {
        let bounds =
            field.bounds().ok_or(Error::Empty("the field has no bounding box; use OctreeMap::build_in"))?;
        OctreeMap::build_in(field, bounds, params)
    }

    /// Builds the map of `field` over the box `bounds` = [min, max] padded by `params.padding`.
    pub fn build_in(
        field: &dyn DistanceField,
        bounds: [[f64; 3]; 2],
        params: &OctreeParams,
    ) -> Result<OctreeMap, Error> {
        params.check()?;
        crate::error::check_finite("bounding box corner", &bounds)?;
        let [lo, hi] = bounds;
        let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0f64, f64::max);
        let side = extent.max(params.min_cell) + 2.0 * params.padding;
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
        let origin = centre.map(|c| c - 0.5 * side);
        let levels = TOP_LEVELS.min(params.max_depth);
        let n = 1usize << levels;
        let top_h = side / n as f64;

        // Exact samples at the top cells' corners and centres, in parallel.
        let m = n + 1;
        let mut points: Vec<[f64; 3]> = (0..m * m * m)
            .map(|l| {
                let (i, j, k) = (l % m, (l / m) % m, l / (m * m));
                [origin[0] + top_h * i as f64, origin[1] + top_h * j as f64, origin[2] + top_h * k as f64]
            })
            .collect();
        points.extend((0..n * n * n).map(|l| {
            let (i, j, k) = (l % n, (l / n) % n, l / (n * n));
            [
                origin[0] + top_h * (i as f64 + 0.5),
                origin[1] + top_h * (j as f64 + 0.5),
                origin[2] + top_h * (k as f64 + 0.5),
            ]
        }));
        let hits = field.query_vec(&points);

        let unit_cells = 2u32 << (params.max_depth - levels);
        let builder = Builder {
            field,
            params: *params,
            root: origin,
            unit: top_h / unit_cells as f64,
            cache: Default::default(),
        };
        let locals: Vec<Local> = (0..n * n * n)
            .into_par_iter()
            .with_max_len(1)
            .map(|cell| {
                let (i, j, k) = (cell % n, (cell / n) % n, cell / (n * n));
                let corners: [Sample; 8] = std::array::from_fn(|c| {
                    let (a, b, e) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
                    hits[(i + a) + m * ((j + b) + m * (k + e))].into()
                });
                let cell_samples = Cell { corners, centre: hits[m * m * m + cell].into() };
                let o = [
                    origin[0] + top_h * i as f64,
                    origin[1] + top_h * j as f64,
                    origin[2] + top_h * k as f64,
                ];
                let mut local = Local {
                    entry: 0,
                    children: Vec::new(),
                    leaves: Vec::new(),
                    unresolved: 0,
                    queries: 0,
                    depth: levels,
                };
                let q = [i as u32 * unit_cells, j as u32 * unit_cells, k as u32 * unit_cells];
                local.entry = builder.build(o, q, top_h, levels, &cell_samples, &mut local);
                local
            })
            .collect();

        // Concatenate the subtrees in cell order, relocating their indices.
        let n_children: usize = locals.iter().map(|l| l.children.len()).sum();
        let n_leaves: usize = locals.iter().map(|l| l.leaves.len()).sum();
        if n_leaves >= LEAF as usize || n_children >= LEAF as usize {
            return Err(Error::TooMany {
                what: "octree cells",
                count: n_leaves.max(n_children),
                limit: LEAF as usize,
            });
        }
        let mut top = Vec::with_capacity(n * n * n);
        let mut children = Vec::with_capacity(n_children);
        let mut leaves = Vec::with_capacity(n_leaves);
        let mut stats = OctreeStats { exact_queries: points.len(), ..OctreeStats::default() };
        for local in locals {
            let (co, lo) = (children.len() as u32, leaves.len() as u32);
            let relocate = |e: u32| if e & LEAF != 0 { e + lo } else { e + co };
            top.push(relocate(local.entry));
            children.extend(local.children.iter().map(|&e| relocate(e)));
            leaves.extend_from_slice(&local.leaves);
            stats.unresolved += local.unresolved;
            stats.exact_queries += local.queries;
            stats.depth = stats.depth.max(local.depth);
        }
        stats.leaves = leaves.len();
        stats.inner = children.len() / 8;
        stats.smallest_cell = side / (1u64 << stats.depth) as f64;
        let far = origin.map(|o| o + side);
        let mut map = OctreeMap { origin, far, top_h, n, top, children, leaves, stats };
        map.stats.bytes = map.memory_bytes();
        Ok(map)
    }

    /// What the build produced: cell counts, depth, exact queries, memory.
    pub fn stats(&self) -> OctreeStats {
        self.stats
    }

    /// Bytes held by the map.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.top.capacity() * 4
            + self.children.capacity() * 4
            + self.leaves.capacity() * std::mem::size_of::<Leaf>()
    }

    /// The cube the map covers, as [min, max].
    pub fn cube(&self) -> [[f64; 3]; 2] {
        [self.origin, self.far]
    }

    /// Interpolated distance and its (non-normalised) gradient at a point inside the cube, and the leaf.
    #[inline(always)]
    fn interpolate(&self, x: [f64; 3]) -> (f64, [f64; 3], u32) {
        let inv = 1.0 / self.top_h;
        let top_max = self.n as f64;
        let mut f = [0.0; 3];
        let mut cell = [0usize; 3];
        for k in 0..3 {
            let u = ((x[k] - self.origin[k]) * inv).clamp(0.0, top_max);
            let i = (u as usize).min(self.n - 1);
            cell[k] = i;
            f[k] = u - i as f64;
        }
        let mut entry = self.top[cell[0] + self.n * (cell[1] + self.n * cell[2])];
        let mut h = self.top_h;
        while entry & LEAF == 0 {
            let mut oct = 0u32;
            for (k, fk) in f.iter_mut().enumerate() {
                if *fk >= 0.5 {
                    oct |= 1 << k;
                    *fk = 2.0 * *fk - 1.0;
                } else {
                    *fk *= 2.0;
                }
            }
            h *= 0.5;
            entry = self.children[(entry + oct) as usize];
        }
        let leaf = &self.leaves[(entry & !LEAF) as usize];
        let c = leaf.values.map(f64::from);
        let value = trilinear(&c, f);
        let (fx, fy, fz) = (f[0], f[1], f[2]);
        let (gx, gy, gz) = (1.0 - fx, 1.0 - fy, 1.0 - fz);
        let dx = gy * gz * (c[1] - c[0])
            + fy * gz * (c[3] - c[2])
            + gy * fz * (c[5] - c[4])
            + fy * fz * (c[7] - c[6]);
        let dy = gx * gz * (c[2] - c[0])
            + fx * gz * (c[3] - c[1])
            + gx * fz * (c[6] - c[4])
            + fx * fz * (c[7] - c[5]);
        let dz = gx * gy * (c[4] - c[0])
            + fx * gy * (c[5] - c[1])
            + gx * fy * (c[6] - c[2])
            + fx * fy * (c[7] - c[3]);
        let s = 1.0 / h;
        (value, [dx * s, dy * s, dz * s], leaf.index)
    }
}

impl DistanceField for OctreeMap {
    /// Interpolated distance; outside the cube, the distance to the closest point estimated at the cube's face.
    #[inline]
    fn query(&self, x: [f64; 3]) -> Hit {
        if !(x[0].is_finite() && x[1].is_finite() && x[2].is_finite()) {
            return Hit { distance: f64::NAN, closest: x, gradient: [0.0; 3], index: 0 };
        }
        let (lo, hi) = (self.origin, self.far);
        let inside = (0..3).all(|k| x[k] >= lo[k] && x[k] <= hi[k]);
        let xc = if inside { x } else { [0, 1, 2].map(|k| x[k].clamp(lo[k], hi[k])) };
        let (value, g, index) = self.interpolate(xc);
        let gn = norm(g);
        let unit = if gn > 0.0 { [g[0] / gn, g[1] / gn, g[2] / gn] } else { [0.0; 3] };
        let closest = [xc[0] - value * unit[0], xc[1] - value * unit[1], xc[2] - value * unit[2]];
        if inside {
            return Hit { distance: value, closest, gradient: unit, index: index as usize };
        }
        let d = sub(x, closest);
        let distance = norm(d);
        let gradient =
            if distance > 0.0 { [d[0] / distance, d[1] / distance, d[2] / distance] } else { unit };
        Hit { distance, closest, gradient, index: index as usize }
    }

    fn bounds(&self) -> Option<[[f64; 3]; 2]> {
        Some(self.cube())
    }
}
