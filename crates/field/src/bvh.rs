//! Bounding-volume hierarchy (AABB tree) for nearest-primitive search: binned surface-area-heuristic
//! build, inner nodes holding both children's boxes in one cache line, and a stack-based traversal
//! that never allocates.

/// Most primitives in one leaf.
pub(crate) const LEAF_SIZE: usize = 4;
/// Bins per axis of the surface-area heuristic.
const BINS: usize = 16;
/// Below this depth the build splits at the median, so the tree is never deeper than `STACK`.
const SAH_DEPTH: usize = 40;
/// Traversal stack depth (one entry per level at most).
const STACK: usize = 72;
/// Marks a child reference as a leaf: `LEAF | first << 3 | count`.
const LEAF: u32 = 1 << 31;
/// Most primitives a tree holds (the leaf reference keeps `first` in 28 bits).
pub(crate) const MAX_PRIMITIVES: usize = 1 << 28;

/// An inner node: the boxes of its two children (f32, rounded outward) and references to them.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node {
    min: [[f32; 3]; 2],
    max: [[f32; 3]; 2],
    child: [u32; 2],
}

/// A built hierarchy over primitives given by their boxes.
#[derive(Clone, Debug)]
pub(crate) struct Bvh {
    nodes: Vec<Node>,
    root: u32,
    bounds: [[f64; 3]; 2],
}

type Aabb = [[f64; 3]; 2];

/// Widens a box so that rounding in the primitives' closest points (about 1e-16 relative) can never
/// fall outside it, then rounds it outward to f32: pruning stays exact.
fn to_f32(b: &Aabb) -> ([f32; 3], [f32; 3]) {
    let mut lo = [0f32; 3];
    let mut hi = [0f32; 3];
    for k in 0..3 {
        let pad = 1e-12 * b[0][k].abs().max(b[1][k].abs()) + f64::MIN_POSITIVE;
        let (l, h) = (b[0][k] - pad, b[1][k] + pad);
        let (mut lf, mut hf) = (l as f32, h as f32);
        if f64::from(lf) > l {
            lf = lf.next_down();
        }
        if f64::from(hf) < h {
            hf = hf.next_up();
        }
        lo[k] = lf;
        hi[k] = hf;
    }
    (lo, hi)
}

fn union(a: &Aabb, b: &Aabb) -> Aabb {
    let mut u = *a;
    for k in 0..3 {
        u[0][k] = u[0][k].min(b[0][k]);
        u[1][k] = u[1][k].max(b[1][k]);
    }
    u
}

const EMPTY: Aabb = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];

fn half_area(b: &Aabb) -> f64 {
    let e = [b[1][0] - b[0][0], b[1][1] - b[0][1], b[1][2] - b[0][2]];
    if e[0] < 0.0 { 0.0 } else { e[0] * e[1] + e[1] * e[2] + e[2] * e[0] }
}

/// The larger of `a` and `b` (one `maxsd`; `f64::max` also orders NaNs, which queries never hold).
#[inline(always)]
fn max(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// Squared distance from `p` to the box [lo, hi].
#[inline(always)]
fn box_dist2(p: [f64; 3], lo: &[f32; 3], hi: &[f32; 3]) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let d = max(max(f64::from(lo[k]) - p[k], p[k] - f64::from(hi[k])), 0.0);
        d2 += d * d;
    }
    d2
}

struct Build<'a> {
    boxes: &'a [Aabb],
    centroids: &'a [[f64; 3]],
    nodes: Vec<Node>,
}

impl Build<'_> {
    /// Builds the subtree over `order` (primitive slots `offset..`); returns its reference and box.
    fn node(&mut self, order: &mut [u32], offset: usize, depth: usize) -> (u32, Aabb) {
        let mut bounds = EMPTY;
        let mut cb = EMPTY;
        for &t in order.iter() {
            bounds = union(&bounds, &self.boxes[t as usize]);
            let c = self.centroids[t as usize];
            cb = union(&cb, &[c, c]);
        }
        if order.len() <= LEAF_SIZE {
            return (LEAF | (offset as u32) << 3 | order.len() as u32, bounds);
        }
        let mid = self.split(order, &cb, depth);
        let me = self.nodes.len();
        self.nodes.push(Node { min: [[0.0; 3]; 2], max: [[0.0; 3]; 2], child: [0; 2] });
        let (left, right) = order.split_at_mut(mid);
        let (rl, bl) = self.node(left, offset, depth + 1);
        let (rr, br) = self.node(right, offset + mid, depth + 1);
        let ((l0, h0), (l1, h1)) = (to_f32(&bl), to_f32(&br));
        self.nodes[me] = Node { min: [l0, l1], max: [h0, h1], child: [rl, rr] };
        (me as u32, bounds)
    }

    /// Reorders `order` into two non-empty parts and returns the size of the first.
    fn split(&self, order: &mut [u32], cb: &Aabb, depth: usize) -> usize {
        let n = order.len();
        let ext = [cb[1][0] - cb[0][0], cb[1][1] - cb[0][1], cb[1][2] - cb[0][2]];
        let longest = if ext[0] >= ext[1] && ext[0] >= ext[2] {
            0
        } else if ext[1] >= ext[2] {
            1
        } else {
            2
        };
        if depth < SAH_DEPTH && ext[longest] > 0.0 {
            // Binned SAH: cost of a split = |L| area(L) + |R| area(R).
            let mut best = (f64::INFINITY, 0usize, 0usize);
            for (axis, &e) in ext.iter().enumerate() {
                if e <= 0.0 {
                    continue;
                }
                let scale = BINS as f64 / e;
                let bin = |c: f64| (((c - cb[0][axis]) * scale) as usize).min(BINS - 1);
                let mut counts = [0usize; BINS];
                let mut boxes = [EMPTY; BINS];
                for &t in order.iter() {
                    let b = bin(self.centroids[t as usize][axis]);
                    counts[b] += 1;
                    boxes[b] = union(&boxes[b], &self.boxes[t as usize]);
                }
                let mut right_cost = [0.0; BINS];
                let (mut acc, mut count) = (EMPTY, 0usize);
                for b in (1..BINS).rev() {
                    acc = union(&acc, &boxes[b]);
                    count += counts[b];
                    right_cost[b] = count as f64 * half_area(&acc);
                }
                let (mut acc, mut count) = (EMPTY, 0usize);
                for b in 0..BINS - 1 {
                    acc = union(&acc, &boxes[b]);
                    count += counts[b];
                    if count == 0 || count == n {
                        continue;
                    }
                    let cost = count as f64 * half_area(&acc) + right_cost[b + 1];
                    if cost < best.0 {
                        best = (cost, axis, b);
                    }
                }
            }
            if best.0.is_finite() {
                let (_, axis, b) = best;
                let scale = BINS as f64 / ext[axis];
                let left = |t: &u32| {
                    ((((self.centroids[*t as usize][axis] - cb[0][axis]) * scale) as usize).min(BINS - 1))
                        <= b
                };
                let mut i = 0;
                for j in 0..n {
                    if left(&order[j]) {
                        order.swap(i, j);
                        i += 1;
                    }
                }
                if i > 0 && i < n {
                    return i;
                }
            }
        }
        // Median split along the longest axis (also when all centroids coincide).
        let mid = n / 2;
        order.select_nth_unstable_by(mid, |&p, &q| {
            self.centroids[p as usize][longest]
                .total_cmp(&self.centroids[q as usize][longest])
                .then(p.cmp(&q))
        });
        mid
    }
}

impl Bvh {
    /// Builds the tree over primitive boxes; returns it and the slot order (slot -> primitive).
    /// `boxes` must be non-empty, finite and hold fewer than `MAX_PRIMITIVES` boxes.
    pub(crate) fn build(boxes: &[Aabb]) -> (Bvh, Vec<u32>) {
        debug_assert!(!boxes.is_empty() && boxes.len() < MAX_PRIMITIVES);
        let centroids: Vec<[f64; 3]> = boxes
            .iter()
            .map(|b| [0.5 * (b[0][0] + b[1][0]), 0.5 * (b[0][1] + b[1][1]), 0.5 * (b[0][2] + b[1][2])])
            .collect();
        let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
        let mut build = Build {
            boxes,
            centroids: &centroids,
            nodes: Vec::with_capacity(2 * boxes.len() / LEAF_SIZE + 1),
        };
        let (root, bounds) = build.node(&mut order, 0, 0);
        (Bvh { nodes: build.nodes, root, bounds }, order)
    }

    /// Bounding box of all primitives.
    pub(crate) fn bounds(&self) -> [[f64; 3]; 2] {
        self.bounds
    }

    /// Bytes held by the tree.
    pub(crate) fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>()
    }

    /// Visits every leaf that can hold a primitive within the current bound of `x`, nearest box first.
    ///
    /// `test(slot, bound)` examines one primitive slot and returns the new bound: the squared
    /// distance below or at which a primitive is still of interest (starts at `bound`).
    #[inline(always)]
    pub(crate) fn nearest(&self, x: [f64; 3], mut bound: f64, mut test: impl FnMut(usize, f64) -> f64) {
        let mut stack = [(0u32, 0.0f64); STACK];
        let mut top = 0usize;
        let mut r = self.root;
        loop {
            if r & LEAF != 0 {
                let first = ((r & !LEAF) >> 3) as usize;
                for slot in first..first + (r & 7) as usize {
                    bound = test(slot, bound);
                }
            } else {
                let n = &self.nodes[r as usize];
                let d0 = box_dist2(x, &n.min[0], &n.max[0]);
                let d1 = box_dist2(x, &n.min[1], &n.max[1]);
                let (near, dn, far, df) = if d0 <= d1 {
                    (n.child[0], d0, n.child[1], d1)
                } else {
                    (n.child[1], d1, n.child[0], d0)
                };
                if dn <= bound {
                    if df <= bound {
                        stack[top] = (far, df);
                        top += 1;
                    }
                    r = near;
                    continue;
                }
            }
            loop {
                if top == 0 {
                    return;
                }
                top -= 1;
                let (n, d) = stack[top];
                if d <= bound {
                    r = n;
                    break;
                }
            }
        }
    }
}
