//! An adaptive octree over a cube, refined where points are, 2:1 balanced, with hanging corners
//! constrained so that trilinear interpolation of corner values is continuous.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::Error;

/// Deepest level supported (2^20 finest cells per axis).
pub const MAX_DEPTH: u32 = 20;

#[derive(Clone, Copy, Debug)]
struct Node {
    /// Integer origin at the finest resolution.
    origin: [u32; 3],
    level: u32,
    /// Index of the first of 8 children, 0 for a leaf.
    child: u32,
}

/// An adaptive octree with its corner vertices and hanging-corner constraints.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(try_from = "OctreeData", into = "OctreeData")]
pub struct Octree {
    origin: [f64; 3],
    size: f64,
    depth: u32,
    nodes: Vec<Node>,
    leaves: Vec<u32>,
    vertices: Vec<[u32; 3]>,
    leaf_corners: Vec<[u32; 8]>,
    /// Per vertex, its value as a combination of free dofs (CSR).
    vert_ptr: Vec<u32>,
    vert_dof: Vec<u32>,
    vert_w: Vec<f64>,
    dof_vertex: Vec<u32>,
}

/// Serialised form: the cube and the leaf list (level, i, j, k at the finest resolution).
#[derive(Serialize, Deserialize)]
struct OctreeData {
    origin: [f64; 3],
    size: f64,
    depth: u32,
    leaves: Vec<[u32; 4]>,
}

impl TryFrom<OctreeData> for Octree {
    type Error = Error;
    fn try_from(d: OctreeData) -> Result<Self, Error> {
        Octree::from_leaves(d.origin, d.size, d.depth, &d.leaves)
    }
}

impl From<Octree> for OctreeData {
    fn from(o: Octree) -> Self {
        let leaves = o
            .leaves
            .iter()
            .map(|&n| {
                let n = o.nodes[n as usize];
                [n.level, n.origin[0], n.origin[1], n.origin[2]]
            })
            .collect();
        OctreeData { origin: o.origin, size: o.size, depth: o.depth, leaves }
    }
}

/// The 8 corner offsets in the order bit 0 = x, bit 1 = y, bit 2 = z.
const CORNERS: [[u32; 3]; 8] =
    [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1]];

impl Octree {
    /// Builds the octree of the cube `(origin, size)` refined to `depth` wherever a cell holds at
    /// least `min_points` of `points`, then 2:1 balanced across faces, edges and corners.
    pub fn build(
        origin: [f64; 3],
        size: f64,
        depth: u32,
        points: &[[f64; 3]],
        min_points: usize,
    ) -> Result<Octree, Error> {
        Octree::build_graded(origin, size, points, &vec![depth; points.len()], min_points)
    }

    /// Builds the octree whose cell at level l is split while it holds at least `min_points` of
    /// the `points` whose own depth (in `depths`) exceeds l, then 2:1 balanced; the tree's depth is
    /// the largest of `depths`.
    pub fn build_graded(
        origin: [f64; 3],
        size: f64,
        points: &[[f64; 3]],
        depths: &[u32],
        min_points: usize,
    ) -> Result<Octree, Error> {
        let depth = depths.iter().copied().max().unwrap_or(0);
        check_cube(origin, size, depth)?;
        if depths.len() != points.len() {
            return Err(Error::Invalid(format!(
                "octree: {} points but {} depths",
                points.len(),
                depths.len()
            )));
        }
        let mut tree = Octree::empty(origin, size, depth);
        let res = (1u64 << depth) as f64;
        let ipts: Vec<([u32; 3], u32)> = points
            .iter()
            .zip(depths)
            .filter(|(p, _)| p.iter().all(|c| c.is_finite()))
            .map(|(p, &d)| {
                let mut q = [0u32; 3];
                for c in 0..3 {
                    let u = ((p[c] - origin[c]) / size * res).floor();
                    q[c] = u.clamp(0.0, res - 1.0) as u32;
                }
                (q, d)
            })
            .collect();
        let all: Vec<u32> = (0..ipts.len() as u32).collect();
        let mut stack = vec![(0u32, all)];
        while let Some((node, members)) = stack.pop() {
            let n = tree.nodes[node as usize];
            let deeper: Vec<u32> = members.into_iter().filter(|&m| ipts[m as usize].1 > n.level).collect();
            if n.level >= depth || deeper.len() < min_points.max(1) {
                continue;
            }
            let first = tree.split(node as usize);
            let half = 1u32 << (depth - n.level - 1);
            let mut parts: [Vec<u32>; 8] = Default::default();
            for m in deeper {
                let q = ipts[m as usize].0;
                let c = (0..3).map(|a| (((q[a] - n.origin[a]) >= half) as usize) << a).sum::<usize>();
                parts[c].push(m);
            }
            for (c, part) in parts.into_iter().enumerate() {
                stack.push((first + c as u32, part));
            }
        }
        tree.balance();
        tree.finish();
        Ok(tree)
    }

    /// Rebuilds an octree from its leaf list (level, i, j, k), checking that the leaves tile the cube.
    pub fn from_leaves(
        origin: [f64; 3],
        size: f64,
        depth: u32,
        leaves: &[[u32; 4]],
    ) -> Result<Octree, Error> {
        check_cube(origin, size, depth)?;
        let mut tree = Octree::empty(origin, size, depth);
        let res = 1u64 << depth;
        let mut volume: u128 = 0;
        for (i, &[level, x, y, z]) in leaves.iter().enumerate() {
            let bad = |what: &str| Error::Invalid(format!("octree leaf {i}: {what}"));
            if level > depth {
                return Err(bad("level deeper than the octree"));
            }
            let side = 1u64 << (depth - level);
            for c in [x, y, z] {
                if !(c as u64).is_multiple_of(side) || c as u64 + side > res {
                    return Err(bad("origin not aligned to its level or outside the cube"));
                }
            }
            volume += (side as u128).pow(3);
            let mut node = 0usize;
            loop {
                let n = tree.nodes[node];
                if n.level == level {
                    if n.child != 0 {
                        return Err(bad("overlaps a finer leaf"));
                    }
                    break;
                }
                let first = if n.child == 0 { tree.split(node) } else { n.child };
                let half = 1u32 << (depth - n.level - 1);
                let c = [x, y, z]
                    .iter()
                    .enumerate()
                    .map(|(a, &q)| (((q - n.origin[a]) >= half) as usize) << a)
                    .sum::<usize>();
                node = first as usize + c;
            }
        }
        tree.finish();
        if tree.leaves.len() != leaves.len() || volume != (res as u128).pow(3) {
            return Err(Error::Invalid(format!(
                "octree leaves do not tile the cube ({} leaves given, {} implied)",
                leaves.len(),
                tree.leaves.len()
            )));
        }
        Ok(tree)
    }

    fn empty(origin: [f64; 3], size: f64, depth: u32) -> Octree {
        Octree {
            origin,
            size,
            depth,
            nodes: vec![Node { origin: [0; 3], level: 0, child: 0 }],
            leaves: Vec::new(),
            vertices: Vec::new(),
            leaf_corners: Vec::new(),
            vert_ptr: Vec::new(),
            vert_dof: Vec::new(),
            vert_w: Vec::new(),
            dof_vertex: Vec::new(),
        }
    }

    fn split(&mut self, node: usize) -> u32 {
        let n = self.nodes[node];
        let first = self.nodes.len() as u32;
        let half = 1u32 << (self.depth - n.level - 1);
        for c in CORNERS {
            let o = [n.origin[0] + c[0] * half, n.origin[1] + c[1] * half, n.origin[2] + c[2] * half];
            self.nodes.push(Node { origin: o, level: n.level + 1, child: 0 });
        }
        self.nodes[node].child = first;
        first
    }

    /// The leaf node containing the finest cell (i, j, k).
    fn locate_cell(&self, q: [u32; 3]) -> usize {
        let mut node = 0usize;
        loop {
            let n = self.nodes[node];
            if n.child == 0 {
                return node;
            }
            let half = 1u32 << (self.depth - n.level - 1);
            let c = (0..3).map(|a| (((q[a] - n.origin[a]) >= half) as usize) << a).sum::<usize>();
            node = n.child as usize + c;
        }
    }

    fn side(&self, level: u32) -> u32 {
        1u32 << (self.depth - level)
    }

    /// Splits leaves until face, edge and corner neighbours differ by at most one level.
    fn balance(&mut self) {
        let res = 1i64 << self.depth;
        loop {
            let mut to_split = Vec::new();
            let leaves: Vec<usize> = (0..self.nodes.len()).filter(|&i| self.nodes[i].child == 0).collect();
            for &leaf in &leaves {
                let n = self.nodes[leaf];
                if n.level < 2 {
                    continue;
                }
                let s = self.side(n.level) as i64;
                for dz in -1i64..=1 {
                    for dy in -1i64..=1 {
                        for dx in -1i64..=1 {
                            if dx == 0 && dy == 0 && dz == 0 {
                                continue;
                            }
                            let mut q = [0u32; 3];
                            let mut inside = true;
                            for (a, d) in [dx, dy, dz].into_iter().enumerate() {
                                let o = n.origin[a] as i64;
                                let v = match d {
                                    -1 => o - 1,
                                    0 => o,
                                    _ => o + s,
                                };
                                if v < 0 || v >= res {
                                    inside = false;
                                }
                                q[a] = v.max(0) as u32;
                            }
                            if !inside {
                                continue;
                            }
                            let nb = self.locate_cell(q);
                            if self.nodes[nb].level + 1 < n.level {
                                to_split.push(nb);
                            }
                        }
                    }
                }
            }
            if to_split.is_empty() {
                break;
            }
            to_split.sort_unstable();
            to_split.dedup();
            for nb in to_split {
                self.split(nb);
            }
        }
    }

    /// Derives leaves, vertices and resolved hanging-corner constraints.
    fn finish(&mut self) {
        self.leaves = (0..self.nodes.len() as u32).filter(|&i| self.nodes[i as usize].child == 0).collect();
        let mut index: HashMap<[u32; 3], u32> = HashMap::new();
        self.vertices.clear();
        self.leaf_corners = Vec::with_capacity(self.leaves.len());
        for &leaf in &self.leaves {
            let n = self.nodes[leaf as usize];
            let s = self.side(n.level);
            let mut corners = [0u32; 8];
            for (k, c) in CORNERS.iter().enumerate() {
                let v = [n.origin[0] + c[0] * s, n.origin[1] + c[1] * s, n.origin[2] + c[2] * s];
                let next = self.vertices.len() as u32;
                let id = *index.entry(v).or_insert(next);
                if id == next {
                    self.vertices.push(v);
                }
                corners[k] = id;
            }
            self.leaf_corners.push(corners);
        }
        // Direct constraints: a vertex inside an edge or face of a (larger) leaf takes that leaf's
        // trilinear interpolant; the largest such leaf wins.
        let res = 1u64 << self.depth;
        let nv = self.vertices.len();
        let mut direct: Vec<Option<Vec<(u32, f64)>>> = vec![None; nv];
        for (vid, &v) in self.vertices.iter().enumerate() {
            let mut best: Option<usize> = None;
            for d in CORNERS {
                let mut q = [0u32; 3];
                let mut ok = true;
                for a in 0..3 {
                    let c = v[a] as i64 - 1 + d[a] as i64;
                    if c < 0 || c >= res as i64 {
                        ok = false;
                    }
                    q[a] = c.max(0) as u32;
                }
                if !ok {
                    continue;
                }
                let leaf = self.locate_cell(q);
                let n = self.nodes[leaf];
                let s = self.side(n.level);
                let is_corner = (0..3).all(|a| v[a] == n.origin[a] || v[a] == n.origin[a] + s);
                if !is_corner && best.is_none_or(|b| self.nodes[b].level > n.level) {
                    best = Some(leaf);
                }
            }
            if let Some(leaf) = best {
                let n = self.nodes[leaf];
                let s = self.side(n.level) as f64;
                let t = [0, 1, 2].map(|a| (v[a] - n.origin[a]) as f64 / s);
                let corner_ids = self.leaf_corners[self.leaves.binary_search(&(leaf as u32)).unwrap_or(0)];
                let w = trilinear(t);
                let list: Vec<(u32, f64)> =
                    (0..8).filter(|&k| w[k].abs() > 1e-15).map(|k| (corner_ids[k], w[k])).collect();
                direct[vid] = Some(list);
            }
        }
        // Free vertices are the dofs, in vertex order.
        let mut dof_of = vec![u32::MAX; nv];
        self.dof_vertex.clear();
        for v in 0..nv {
            if direct[v].is_none() {
                dof_of[v] = self.dof_vertex.len() as u32;
                self.dof_vertex.push(v as u32);
            }
        }
        // Resolve chains of constraints (a constraining corner may itself hang on a larger leaf).
        let mut resolved: Vec<Option<Vec<(u32, f64)>>> = vec![None; nv];
        for v in 0..nv {
            resolve(v, &direct, &dof_of, &mut resolved, 0);
        }
        self.vert_ptr = Vec::with_capacity(nv + 1);
        self.vert_ptr.push(0);
        self.vert_dof.clear();
        self.vert_w.clear();
        for r in resolved {
            for (d, w) in r.unwrap_or_default() {
                self.vert_dof.push(d);
                self.vert_w.push(w);
            }
            self.vert_ptr.push(self.vert_dof.len() as u32);
        }
    }

    /// Number of free corner vertices (each carries one displacement vector).
    pub fn n_dofs(&self) -> usize {
        self.dof_vertex.len()
    }

    /// Number of leaves.
    pub fn n_leaves(&self) -> usize {
        self.leaves.len()
    }

    /// Number of corner vertices, free and hanging.
    pub fn n_vertices(&self) -> usize {
        self.vertices.len()
    }

    /// Depth (finest level).
    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// Level of each leaf.
    pub fn leaf_levels(&self) -> Vec<u32> {
        self.leaves.iter().map(|&n| self.nodes[n as usize].level).collect()
    }

    /// Position of free vertex (dof) `d` in space.
    pub fn dof_position(&self, d: usize) -> [f64; 3] {
        self.vertex_position(self.dof_vertex[d] as usize)
    }

    /// Integer coordinates (finest resolution) of free vertex `d`.
    pub(crate) fn dof_key(&self, d: usize) -> [u32; 3] {
        self.vertices[self.dof_vertex[d] as usize]
    }

    fn vertex_position(&self, v: usize) -> [f64; 3] {
        let h = self.size / (1u64 << self.depth) as f64;
        let q = self.vertices[v];
        [0, 1, 2].map(|a| self.origin[a] + q[a] as f64 * h)
    }

    /// Centre of leaf `l` and its side length.
    pub fn leaf_cell(&self, l: usize) -> ([f64; 3], f64) {
        let n = self.nodes[self.leaves[l] as usize];
        let h = self.size / (1u64 << n.level) as f64;
        let f = self.size / (1u64 << self.depth) as f64;
        ([0, 1, 2].map(|a| self.origin[a] + n.origin[a] as f64 * f + 0.5 * h), h)
    }

    /// Free dofs of the 8 corners of leaf `l` as (corner, dof, weight) triples.
    pub(crate) fn leaf_corner_dofs(&self, l: usize) -> Vec<(usize, u32, f64)> {
        let mut out = Vec::new();
        for (k, &v) in self.leaf_corners[l].iter().enumerate() {
            let (a, b) = (self.vert_ptr[v as usize] as usize, self.vert_ptr[v as usize + 1] as usize);
            for i in a..b {
                out.push((k, self.vert_dof[i], self.vert_w[i]));
            }
        }
        out
    }

    /// Leaf containing `p` (clamped into the cube) and the local coordinates in [0, 1]³.
    pub fn locate(&self, p: [f64; 3]) -> (usize, [f64; 3]) {
        let res = (1u64 << self.depth) as f64;
        let mut u = [0.0; 3];
        let mut q = [0u32; 3];
        for a in 0..3 {
            let x = (p[a] - self.origin[a]) / self.size * res;
            let x = if x.is_finite() { x.clamp(0.0, res) } else { 0.0 };
            u[a] = x;
            q[a] = (x.floor() as u32).min((res as u32).saturating_sub(1));
        }
        let node = self.locate_cell(q);
        let n = self.nodes[node];
        let s = self.side(n.level) as f64;
        let t = [0, 1, 2].map(|a| ((u[a] - n.origin[a] as f64) / s).clamp(0.0, 1.0));
        let l = self.leaves.binary_search(&(node as u32)).unwrap_or(0);
        (l, t)
    }

    /// Trilinear weights and gradients of every free dof at `p`, merged by dof, sorted by dof.
    pub fn weights(&self, p: [f64; 3], out: &mut Vec<(u32, f64, [f64; 3])>) {
        out.clear();
        let (l, t) = self.locate(p);
        let n = self.nodes[self.leaves[l] as usize];
        let h = self.size / (1u64 << n.level) as f64;
        let w = trilinear(t);
        let g = trilinear_gradient(t);
        for (k, &v) in self.leaf_corners[l].iter().enumerate() {
            let (a, b) = (self.vert_ptr[v as usize] as usize, self.vert_ptr[v as usize + 1] as usize);
            for i in a..b {
                let (d, c) = (self.vert_dof[i], self.vert_w[i]);
                let gw = [g[k][0] * c / h, g[k][1] * c / h, g[k][2] * c / h];
                match out.iter_mut().find(|e| e.0 == d) {
                    Some(e) => {
                        e.1 += w[k] * c;
                        for a in 0..3 {
                            e.2[a] += gw[a];
                        }
                    }
                    None => out.push((d, w[k] * c, gw)),
                }
            }
        }
        out.sort_unstable_by_key(|e| e.0);
    }

    /// The cube's origin.
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }

    /// The cube's side length.
    pub fn size(&self) -> f64 {
        self.size
    }
}

fn check_cube(origin: [f64; 3], size: f64, depth: u32) -> Result<(), Error> {
    if !(size.is_finite() && size > 0.0 && origin.iter().all(|c| c.is_finite())) {
        return Err(Error::Invalid(format!(
            "octree cube origin {origin:?} size {size} is not a finite cube"
        )));
    }
    if depth > MAX_DEPTH {
        return Err(Error::Invalid(format!("octree depth {depth} exceeds the maximum {MAX_DEPTH}")));
    }
    Ok(())
}

fn resolve(
    v: usize,
    direct: &[Option<Vec<(u32, f64)>>],
    dof_of: &[u32],
    resolved: &mut Vec<Option<Vec<(u32, f64)>>>,
    guard: u32,
) {
    if resolved[v].is_some() {
        return;
    }
    let list = match &direct[v] {
        None => vec![(dof_of[v], 1.0)],
        Some(parents) => {
            let mut acc: Vec<(u32, f64)> = Vec::new();
            for &(p, w) in parents.clone().iter() {
                if guard < 64 {
                    resolve(p as usize, direct, dof_of, resolved, guard + 1);
                }
                for &(d, wd) in resolved[p as usize].as_deref().unwrap_or(&[]) {
                    match acc.iter_mut().find(|e| e.0 == d) {
                        Some(e) => e.1 += w * wd,
                        None => acc.push((d, w * wd)),
                    }
                }
            }
            acc.sort_unstable_by_key(|e| e.0);
            acc
        }
    };
    resolved[v] = Some(list);
}

/// Trilinear weights of the 8 corners at local coordinates t.
pub(crate) fn trilinear(t: [f64; 3]) -> [f64; 8] {
    let mut w = [0.0; 8];
    for (k, c) in CORNERS.iter().enumerate() {
        let f = |a: usize| if c[a] == 1 { t[a] } else { 1.0 - t[a] };
        w[k] = f(0) * f(1) * f(2);
    }
    w
}

/// Gradients of the trilinear weights with respect to t.
pub(crate) fn trilinear_gradient(t: [f64; 3]) -> [[f64; 3]; 8] {
    let mut g = [[0.0; 3]; 8];
    for (k, c) in CORNERS.iter().enumerate() {
        let f = |a: usize| if c[a] == 1 { t[a] } else { 1.0 - t[a] };
        let df = |a: usize| if c[a] == 1 { 1.0 } else { -1.0 };
        g[k] = [df(0) * f(1) * f(2), f(0) * df(1) * f(2), f(0) * f(1) * df(2)];
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_tree() -> Octree {
        // Points on a sphere-ish shell refine one side of the cube.
        let pts: Vec<[f64; 3]> = (0..400)
            .map(|i| {
                let a = i as f64 * 0.37;
                let b = i as f64 * 0.11;
                [0.3 + 0.25 * a.cos() * b.sin(), 0.3 + 0.25 * a.sin() * b.sin(), 0.3 + 0.25 * b.cos()]
            })
            .collect();
        Octree::build([0.0; 3], 1.0, 5, &pts, 1).unwrap()
    }

    #[test]
    fn refines_adaptively_and_balances() {
        let t = sample_tree();
        let levels = t.leaf_levels();
        let (min, max) = (*levels.iter().min().unwrap(), *levels.iter().max().unwrap());
        assert_eq!(max, 5);
        assert!(min <= 2, "coarse leaves far from the points, found min level {min}");
        // Far fewer leaves than the uniform grid of the same depth.
        assert!(t.n_leaves() < 32 * 32 * 32 / 4, "{} leaves", t.n_leaves());
        // Leaves tile the cube.
        let vol: f64 = (0..t.n_leaves()).map(|l| t.leaf_cell(l).1.powi(3)).sum();
        assert!((vol - 1.0).abs() < 1e-12);
        // Some vertices hang (the tree is graded), so dofs < vertices.
        assert!(t.n_dofs() < t.n_vertices());
    }

    #[test]
    fn interpolation_is_continuous_across_hanging_faces() {
        let t = sample_tree();
        // A nonlinear field sampled at the free vertices.
        let f = |p: [f64; 3]| (3.0 * p[0]).sin() + p[1] * p[2] * 2.0 + p[2].powi(2);
        let vals: Vec<f64> = (0..t.n_dofs()).map(|d| f(t.dof_position(d))).collect();
        let eval = |p: [f64; 3], w: &mut Vec<(u32, f64, [f64; 3])>| {
            t.weights(p, w);
            w.iter().map(|e| e.1 * vals[e.0 as usize]).sum::<f64>()
        };
        let mut w = Vec::new();
        // Evaluate on both sides of many leaf faces: the jump must vanish.
        let mut worst: f64 = 0.0;
        for l in 0..t.n_leaves() {
            let (c, h) = t.leaf_cell(l);
            for a in 0..3 {
                for s in [-1.0, 1.0] {
                    let mut p = c;
                    p[a] += s * 0.5 * h;
                    p[(a + 1) % 3] += 0.17 * h;
                    p[(a + 2) % 3] -= 0.23 * h;
                    if p[a] <= 0.0 || p[a] >= 1.0 {
                        continue;
                    }
                    let mut lo = p;
                    let mut hi = p;
                    lo[a] -= 1e-9;
                    hi[a] += 1e-9;
                    worst = worst.max((eval(lo, &mut w) - eval(hi, &mut w)).abs());
                }
            }
        }
        assert!(worst < 1e-7, "jump across a face {worst}");
        // Partition of unity, and linear fields reproduced exactly.
        for i in 0..50 {
            let p = [(i as f64 * 0.137) % 1.0, (i as f64 * 0.291) % 1.0, (i as f64 * 0.533) % 1.0];
            t.weights(p, &mut w);
            let s: f64 = w.iter().map(|e| e.1).sum();
            assert!((s - 1.0).abs() < 1e-12);
            let lin: f64 = w.iter().map(|e| e.1 * (2.0 * t.dof_position(e.0 as usize)[1] + 1.0)).sum();
            assert!((lin - (2.0 * p[1] + 1.0)).abs() < 1e-12);
            let grad: f64 = w.iter().map(|e| e.2[1] * t.dof_position(e.0 as usize)[1]).sum();
            assert!((grad - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn leaves_round_trip_and_bad_leaves_are_rejected() {
        let t = sample_tree();
        let data = OctreeData::from(t.clone());
        let back = Octree::from_leaves(data.origin, data.size, data.depth, &data.leaves).unwrap();
        assert_eq!(back.n_leaves(), t.n_leaves());
        assert_eq!(back.n_dofs(), t.n_dofs());
        let mut leaves = data.leaves.clone();
        leaves.pop();
        assert!(Octree::from_leaves(data.origin, data.size, data.depth, &leaves).is_err());
        assert!(Octree::from_leaves(data.origin, data.size, data.depth, &[[9, 0, 0, 0]]).is_err());
        assert!(Octree::from_leaves(data.origin, f64::NAN, data.depth, &data.leaves).is_err());
    }
}
