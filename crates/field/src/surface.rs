//! Exact distance to a triangle surface: a bounding-volume hierarchy over the triangles, signed by
//! angle-weighted pseudonormals when the surface is closed and oriented.

use meshmatch_mesh::Surface;
use rayon::prelude::*;

use crate::bvh::{Bound, Bvh, LEAF_SIZE, MAX_PRIMITIVES, nearest_lane};
use crate::error::check_finite;
use crate::triangle::{Feature, LANES, Prisms, Triangle};
use crate::vec3::{add, cross, dot, normalize, scale, sub};
use crate::{DistanceField, Error, Hit};

const _: () = assert!(LANES == LEAF_SIZE, "one Prisms per leaf");

/// Relative slack on the pruning bound: boxes within it are still searched, so rounding in the box
/// distance can never hide a triangle that ties or beats the best one.
const SLACK: f64 = 1.0 + 1e-12;

/// Exact point-to-triangle distance field of a surface, signed when the surface is closed and oriented.
#[derive(Clone, Debug)]
pub struct SurfaceField {
    bvh: Bvh,
    /// Triangles in leaf order, `LEAF_SIZE` slots per leaf (unused slots repeat its last triangle).
    tris: Vec<Triangle>,
    /// Per leaf: its triangles' bounding planes, for a cheap lower bound before the exact test.
    prisms: Vec<Prisms>,
    /// Largest absolute vertex coordinate (scales the rounding margin of the planes).
    coord: f64,
    /// Per original triangle: its slot in `tris`.
    slots: Vec<u32>,
    /// Per original triangle: vertex indices.
    faces: Vec<[u32; 3]>,
    /// Per original triangle: unit face normal (zero when degenerate).
    face_normals: Vec<[f64; 3]>,
    /// Per original triangle and edge (v0–v1, v1–v2, v2–v0): unit edge pseudonormal.
    edge_normals: Vec<[[f64; 3]; 3]>,
    /// Per vertex: unit angle-weighted pseudonormal.
    vertex_normals: Vec<[f64; 3]>,
    signed: bool,
    n_degenerate: usize,
}

impl SurfaceField {
    /// Builds the field; fails on no triangles, non-finite vertices or out-of-range indices.
    pub fn new(surface: &Surface) -> Result<SurfaceField, Error> {
        let vertices = &surface.vertices;
        if surface.triangles.is_empty() {
            return Err(Error::Empty("the surface has no triangles (use PointField for a point set)"));
        }
        check_finite("vertex", vertices)?;
        let n_vertices = vertices.len();
        if surface.triangles.len() >= MAX_PRIMITIVES || n_vertices > u32::MAX as usize {
            return Err(Error::TooMany {
                what: "triangles",
                count: surface.triangles.len(),
                limit: MAX_PRIMITIVES - 1,
            });
        }
        for (triangle, t) in surface.triangles.iter().enumerate() {
            if let Some(&vertex) = t.iter().find(|&&v| v >= n_vertices) {
                return Err(Error::TriangleIndex { triangle, vertex, n_vertices });
            }
        }
        let faces: Vec<[u32; 3]> =
            surface.triangles.iter().map(|t| [t[0] as u32, t[1] as u32, t[2] as u32]).collect();
        let prepared: Vec<Triangle> = surface
            .triangles
            .iter()
            .enumerate()
            .map(|(i, t)| Triangle::new(vertices[t[0]], vertices[t[1]], vertices[t[2]], i as u32))
            .collect();
        let n_degenerate = prepared.iter().filter(|t| t.is_degenerate()).count();

        let (face_normals, edge_normals, vertex_normals, signed) = pseudonormals(vertices, &faces, &prepared);
        let corners: Vec<[[f64; 3]; 3]> = faces.iter().map(|f| f.map(|i| vertices[i as usize])).collect();
        let (bvh, order) = Bvh::build(&corners);
        let mut slots = vec![0u32; faces.len()];
        let mut tris = Vec::with_capacity(order.len());
        let mut prisms = Vec::with_capacity(order.len() / LEAF_SIZE);
        for (leaf, members) in order.chunks(LEAF_SIZE).enumerate() {
            let used: Vec<Triangle> = members.iter().flatten().map(|&i| prepared[i as usize]).collect();
            for (lane, &i) in members.iter().flatten().enumerate() {
                slots[i as usize] = (LEAF_SIZE * leaf + lane) as u32;
            }
            prisms.push(Prisms::new(&used));
            tris.extend((0..LEAF_SIZE).map(|lane| used[lane.min(used.len() - 1)]));
        }
        let coord = vertices.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        Ok(SurfaceField {
            bvh,
            tris,
            prisms,
            coord,
            slots,
            faces,
            face_normals,
            edge_normals,
            vertex_normals,
            signed,
            n_degenerate,
        })
    }

    /// Whether distances are signed (the surface is closed, manifold and consistently oriented).
    pub fn is_signed(&self) -> bool {
        self.signed
    }

    /// Number of triangles.
    pub fn n_triangles(&self) -> usize {
        self.faces.len()
    }

    /// Number of degenerate (zero-area) triangles, handled through their edges.
    pub fn n_degenerate(&self) -> usize {
        self.n_degenerate
    }

    /// Bytes held by the field.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.bvh.memory_bytes()
            + self.tris.len() * size_of::<Triangle>()
            + self.prisms.len() * size_of::<Prisms>()
            + self.faces.len() * (4 + 12 + 24 + 72)
            + self.vertex_normals.len() * 24
    }

    /// Closest point to `x` by brute force over all triangles, as (squared distance, point, triangle); for tests.
    #[doc(hidden)]
    pub fn brute_force(&self, x: [f64; 3]) -> (f64, [f64; 3], usize) {
        let mut best = (f64::INFINITY, [0.0; 3], usize::MAX);
        for t in self.slots.iter().map(|&slot| &self.tris[slot as usize]) {
            let (c, _) = t.closest(x);
            let d2 = dist2(x, c);
            let id = t.id as usize;
            if d2 < best.0 || (d2 == best.0 && id < best.2) {
                best = (d2, c, id);
            }
        }
        best
    }

    /// Pseudonormal of the feature `f` of triangle `t`.
    fn pseudonormal(&self, t: usize, f: Feature) -> [f64; 3] {
        match f {
            Feature::Face => self.face_normals[t],
            Feature::Edge(e) => self.edge_normals[t][e as usize],
            Feature::Vertex(v) => self.vertex_normals[self.faces[t][v as usize] as usize],
        }
    }
}

/// The closest triangle found so far.
struct Best {
    d2: f64,
    c: [f64; 3],
    f: Feature,
    id: u32,
}

impl Best {
    /// Examines triangle `t`; returns the new pruning bound (`bound` when `t` is not closer).
    #[inline(always)]
    fn test(&mut self, t: &Triangle, x: [f64; 3], bound: Bound) -> Bound {
        let (c, f) = t.closest(x);
        let d2 = dist2(x, c);
        if d2 < self.d2 || (d2 == self.d2 && t.id < self.id) {
            *self = Best { d2, c, f, id: t.id };
            return Bound::new(d2 * SLACK);
        }
        bound
    }
}

/// Whether a lower bound does not exclude a triangle: not above the bound (a NaN bound is no
/// reason to skip).
#[inline(always)]
fn not_beyond(lower: f32, bound: f32) -> bool {
    lower.partial_cmp(&bound) != Some(std::cmp::Ordering::Greater)
}

#[inline(always)]
fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}

impl DistanceField for SurfaceField {
    #[inline]
    fn query(&self, x: [f64; 3]) -> Hit {
        self.query_near(x, usize::MAX)
    }

    fn query_batch_near(&self, xs: &[[f64; 3]], hints: &mut [usize], out: &mut [Hit]) {
        assert_eq!(xs.len(), hints.len(), "query_batch_near: {} points but {} hints", xs.len(), hints.len());
        assert_eq!(
            xs.len(),
            out.len(),
            "query_batch_near: {} points but {} output slots",
            xs.len(),
            out.len()
        );
        out.par_iter_mut().zip(xs).zip(hints).with_min_len(256).for_each(|((o, &x), h)| {
            *o = self.query_near(x, *h);
            *h = o.index;
        });
    }

    #[inline]
    fn query_near(&self, x: [f64; 3], hint: usize) -> Hit {
        if !(x[0].is_finite() && x[1].is_finite() && x[2].is_finite()) {
            return Hit { distance: f64::NAN, closest: x, gradient: [0.0; 3], index: 0 };
        }
        let mut best = Best { d2: f64::INFINITY, c: [0.0; 3], f: Feature::Face, id: u32::MAX };
        // The hint's triangle first: its distance bounds the search from the start. Every triangle
        // within the bound is still examined, so the result does not depend on the hint.
        let (bound, hinted) = match self.slots.get(hint) {
            Some(&slot) => {
                (best.test(&self.tris[slot as usize], x, Bound::new(f64::INFINITY)).f64, slot as usize)
            }
            None => (f64::INFINITY, usize::MAX),
        };
        // A triangle whose planes put it beyond the bound is skipped before the exact test; the
        // margin covers the rounding of the planes, of their f32 evaluation and of closest points
        // (infinite, i.e. no skipping, where coordinates are too large to square in f32).
        let big = x.iter().fold(self.coord, |m, v| m.max(v.abs()));
        let (x32, margin) = (x.map(|v| v as f32), Prisms::margin(big));
        // The hint's triangle is already in `best`: measuring it again could change nothing.
        self.bvh.nearest(
            x,
            bound,
            #[inline(always)]
            |leaf, count, mut bound| {
                let lower = self.prisms[leaf].lower_bounds(x32, margin);
                // The used lanes not provably beyond the bound, but not the hint's triangle;
                // nearest first.
                let mut todo = 0u32;
                for (lane, &lower) in lower.iter().enumerate() {
                    todo |= u32::from(not_beyond(lower, bound.f32)) << lane;
                }
                todo &= (1 << count) - 1;
                let h = hinted.wrapping_sub(LEAF_SIZE * leaf);
                if h < LEAF_SIZE {
                    todo &= !(1 << h);
                }
                while todo != 0 {
                    let lane = nearest_lane(todo, &lower);
                    todo &= !(1 << lane);
                    if not_beyond(lower[lane], bound.f32) {
                        bound = best.test(&self.tris[LEAF_SIZE * leaf + lane], x, bound);
                    }
                }
                bound
            },
        );
        self.finish(x, best.d2, best.c, best.id as usize, best.f)
    }

    fn query_batch(&self, xs: &[[f64; 3]], out: &mut [Hit]) {
        crate::field::query_batch_sorted(self, xs, out);
    }

    fn bounds(&self) -> Option<[[f64; 3]; 2]> {
        Some(self.bvh.bounds())
    }
}

impl SurfaceField {
    /// Turns the closest point into a signed hit.
    #[inline]
    fn finish(&self, x: [f64; 3], d2: f64, c: [f64; 3], t: usize, f: Feature) -> Hit {
        let dist = d2.sqrt();
        let v = sub(x, c);
        let pn = self.pseudonormal(t, f);
        let sign = if self.signed && dot(v, pn) < 0.0 { -1.0 } else { 1.0 };
        let gradient = if dist > 0.0 {
            {
                let sd = sign * dist;
                [v[0] / sd, v[1] / sd, v[2] / sd]
            }
        } else {
            pn
        };
        Hit { distance: sign * dist, closest: c, gradient, index: t }
    }
}

type Pseudonormals = (Vec<[f64; 3]>, Vec<[[f64; 3]; 3]>, Vec<[f64; 3]>, bool);

/// Face, edge and vertex pseudonormals, and whether the surface is closed and consistently oriented.
fn pseudonormals(vertices: &[[f64; 3]], faces: &[[u32; 3]], tris: &[Triangle]) -> Pseudonormals {
    let face_normals: Vec<[f64; 3]> = faces
        .iter()
        .zip(tris)
        .map(|(f, t)| {
            if t.is_degenerate() {
                return [0.0; 3];
            }
            let [a, b, c] = f.map(|i| vertices[i as usize]);
            normalize(cross(sub(b, a), sub(c, a)))
        })
        .collect();

    // Directed edges of triangles with three distinct indices, sorted; each must meet its reverse once.
    let mut directed: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(faces.len() * 3);
    for (t, f) in faces.iter().enumerate() {
        if f[0] == f[1] || f[1] == f[2] || f[2] == f[0] {
            continue;
        }
        for e in 0..3u8 {
            directed.push((f[e as usize], f[(e as usize + 1) % 3], t as u32, e));
        }
    }
    directed.sort_unstable();
    let mut closed = !directed.is_empty();
    let mut edge_normals = vec![[[0.0; 3]; 3]; faces.len()];
    for w in directed.windows(2) {
        if (w[0].0, w[0].1) == (w[1].0, w[1].1) {
            closed = false; // the same directed edge twice: non-manifold or inconsistently oriented
        }
    }
    // Group by undirected edge: sum the unit normals of all faces on it.
    let mut undirected: Vec<(u32, u32, u32, u8)> =
        directed.iter().map(|&(a, b, t, e)| (a.min(b), a.max(b), t, e)).collect();
    undirected.sort_unstable();
    let mut i = 0;
    while i < undirected.len() {
        let mut j = i;
        let mut sum = [0.0; 3];
        while j < undirected.len() && (undirected[j].0, undirected[j].1) == (undirected[i].0, undirected[i].1)
        {
            sum = add(sum, face_normals[undirected[j].2 as usize]);
            j += 1;
        }
        if j - i != 2 {
            closed = false; // a boundary or non-manifold edge
        }
        let n = normalize(sum);
        for k in i..j {
            edge_normals[undirected[k].2 as usize][undirected[k].3 as usize] = n;
        }
        i = j;
    }
    let mut vertex_sum = vec![[0.0; 3]; vertices.len()];
    for (f, &n) in faces.iter().zip(&face_normals) {
        if n == [0.0; 3] {
            continue;
        }
        for k in 0..3 {
            let p = vertices[f[k] as usize];
            let u = normalize(sub(vertices[f[(k + 1) % 3] as usize], p));
            let v = normalize(sub(vertices[f[(k + 2) % 3] as usize], p));
            let angle = dot(u, v).clamp(-1.0, 1.0).acos();
            vertex_sum[f[k] as usize] = add(vertex_sum[f[k] as usize], scale(n, angle));
        }
    }
    let vertex_normals = vertex_sum.into_iter().map(normalize).collect();
    (face_normals, edge_normals, vertex_normals, closed)
}
