//! Bounding-volume hierarchy for nearest-triangle search: a binned surface-area-heuristic binary
//! build collapsed into an 8-wide tree whose nodes hold their children's boxes and bounding
//! cylinders in f32 (one coordinate of all eight children side by side, so one query bounds the
//! eight children in SIMD lanes: AVX when the CPU has it, else two SSE halves), leaves of up to
//! four triangles, and a stack-based traversal that never allocates.

use std::mem::MaybeUninit;

use crate::vec3::{add, cross, dot, normalize, sub};

/// Bins per axis of the surface-area heuristic.
const BINS: usize = 16;
/// Below this depth the build splits at the median, so the binary tree is at most 40 + 28 deep.
const SAH_DEPTH: usize = 40;
/// Children per node.
const WIDTH: usize = 8;
/// Traversal stack depth: at most 7 entries stay per level of a tree at most 68 deep, plus the 8
/// of the node being opened, so 477 at most; a power of two, so that indices masked by
/// `STACK - 1` need no bounds check.
const STACK: usize = 512;
const MASK: usize = STACK - 1;
/// Most primitives a leaf holds: leaf `l` owns slots `LEAF_SIZE * l..LEAF_SIZE * (l + 1)`, the
/// unused ones padding.
pub(crate) const LEAF_SIZE: usize = 4;
/// Marks a child reference as a leaf: `LEAF | (count − 1) << COUNT_SHIFT | leaf index`.
const LEAF: u32 = 1 << 31;
/// Where a leaf reference keeps its primitive count less one (two bits).
const COUNT_SHIFT: u32 = 28;
/// An unused child slot (its box is empty and it is never entered; no leaf has this reference,
/// as there are fewer than 2²⁸ − 1 leaves).
const NONE: u32 = u32::MAX;
/// Most primitives a tree holds.
pub(crate) const MAX_PRIMITIVES: usize = 1 << COUNT_SHIFT;
/// Query coordinates are clamped to ±this in f32 (a box distance from a clamped point never exceeds
/// the true one when the boxes lie within it; farther boxes are infinite either way).
const F32_CLAMP: f64 = 1e30;

/// An inner node: for up to eight children (lane `i` of each array), their box (f32, rounded
/// outward; `lo[axis][i]`), their bounding cylinder (centre c = (lo + hi)/2 in f32, the box's centre,
/// so not stored; axis `n`, radius `r`, half thickness `t`: every point p of the child has
/// |(p − c)·n| ≤ t and |(p − c)×n| ≤ r) and references to them; 384 bytes, six cache lines.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node {
    lo: [[f32; WIDTH]; 3],
    hi: [[f32; WIDTH]; 3],
    n: [[f32; WIDTH]; 3],
    r: [f32; WIDTH],
    t: [f32; WIDTH],
    child: [u32; WIDTH],
}

/// A node without children: NaN boxes and cylinders, whose distance is NaN and never within a bound.
const EMPTY_NODE: Node = Node {
    lo: [[f32::NAN; WIDTH]; 3],
    hi: [[f32::NAN; WIDTH]; 3],
    n: [[f32::NAN; WIDTH]; 3],
    r: [f32::NAN; WIDTH],
    t: [f32::NAN; WIDTH],
    child: [NONE; WIDTH],
};

/// What one query needs in f32: the point rounded down, up and to nearest, and the rounding
/// margin of the cylinder distance (`None`: coordinates too large, cylinders unused).
struct Query {
    pl: [f32; 3],
    ph: [f32; 3],
    x: [f32; 3],
    margin: Option<f32>,
}

/// A built hierarchy over primitives given by their boxes.
#[derive(Clone, Debug)]
pub(crate) struct Bvh {
    nodes: Vec<Node>,
    root: u32,
    bounds: [[f64; 3]; 2],
    /// Largest absolute vertex coordinate.
    coord: f64,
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

/// `v` rounded down and up to f32 (after clamping to ±`F32_CLAMP`).
fn round_f32(v: f64) -> (f32, f32) {
    let v = v.clamp(-F32_CLAMP, F32_CLAMP);
    let f = v as f32;
    let back = f64::from(f);
    if back > v {
        (f.next_down(), f)
    } else if back < v {
        (f, f.next_up())
    } else {
        (f, f)
    }
}

/// The pruning bound in f32: at least `b (1 + 4e-6)`, which covers the rounding of the f32 box
/// distance (at most 5 roundings of 2^-24 each, all of which can only lower it relative to the
/// true one, see `lower_bounds`), plus an absolute 1e-37 for underflow.
#[inline(always)]
fn bound_f32(b: f64) -> f32 {
    f32_up(b * (1.0 + 4e-6) + 1e-37)
}

/// The least f32 at or above `v` (infinite above f32's range, NaN for NaN).
#[inline(always)]
pub(crate) fn f32_up(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) < v { f.next_up() } else { f }
}

/// A pruning bound: a squared distance, and in f32 for the lane kernels (see `bound_f32`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bound {
    /// The squared distance at or below which a primitive is still of interest.
    pub(crate) f64: f64,
    /// At least `f64 (1 + 4e-6)`, rounded up to f32.
    pub(crate) f32: f32,
}

impl Bound {
    /// The bound `b` (a squared distance).
    #[inline(always)]
    pub(crate) fn new(b: f64) -> Bound {
        Bound { f64: b, f32: bound_f32(b) }
    }
}

/// Which lane kernel a traversal uses (a const generic, so each is compiled into its own loop).
#[cfg_attr(target_arch = "x86_64", allow(dead_code))] // on x86_64 only the tests use it
const PORTABLE: u8 = 0;
#[cfg(target_arch = "x86_64")]
const SSE: u8 = 1;
#[cfg(target_arch = "x86_64")]
const AVX: u8 = 2;

/// One node visit: lower bounds `d` of the squared distances from the query to the eight children
/// of `n` (the larger of the box and the cylinder distance, each at most (1 + 2^-24)^5 times the
/// true one), the lanes whose bound is at most `b` (never a NaN, i.e. unused, lane) and the lanes
/// that are leaves (or unused).
///
/// Box: the differences use the rounded coordinate that makes them smaller, and each operation
/// after them rounds by at most one relative ulp. Cylinder: (|h| − t − m)₊² + (ρ − r − m)₊² with
/// h = (c − x)·n and ρ = |(c − x)×n|, where the margin m bounds the rounding of x, h and ρ.
/// All kernels do the same f32 operations in the same order, so they give the same bits.
#[inline(always)]
fn visit<const ISA: u8>(n: &Node, q: &Query, b: f32) -> ([f32; WIDTH], u32, u32) {
    #[cfg(target_arch = "x86_64")]
    {
        if ISA == AVX {
            // SAFETY: `ISA == AVX` only in the traversal that `nearest` runs after detecting AVX.
            return unsafe { x86::visit_avx(n, q, b) };
        }
        if ISA == SSE {
            return x86::visit_sse(n, q, b);
        }
    }
    visit_portable(n, q, b)
}

/// Portable `visit` (used off x86_64, and by the tests to check the SIMD kernels).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane i of several arrays
fn visit_portable(n: &Node, q: &Query, b: f32) -> ([f32; WIDTH], u32, u32) {
    let keep_nan_max = |a: f32, b: f32| if a > b { a } else { b };
    let mut d2 = [0f32; WIDTH];
    for i in 0..WIDTH {
        for k in 0..3 {
            let m = keep_nan_max(0.0, keep_nan_max(n.lo[k][i] - q.ph[k], q.pl[k] - n.hi[k][i]));
            d2[i] += m * m;
        }
        if let Some(margin) = q.margin {
            let w: [f32; 3] = std::array::from_fn(|k| (n.lo[k][i] + n.hi[k][i]) * 0.5 - q.x[k]);
            let a = [n.n[0][i], n.n[1][i], n.n[2][i]];
            let h = w[0] * a[0] + w[1] * a[1] + w[2] * a[2];
            let c = [w[1] * a[2] - w[2] * a[1], w[2] * a[0] - w[0] * a[2], w[0] * a[1] - w[1] * a[0]];
            let rho = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            let dh = keep_nan_max(0.0, h.abs() - (n.t[i] + margin));
            let dr = keep_nan_max(0.0, rho - (n.r[i] + margin));
            d2[i] = keep_nan_max(d2[i], dh * dh + dr * dr);
        }
    }
    let within = (0..WIDTH).filter(|&i| d2[i] <= b).fold(0, |m, i| m | 1 << i);
    let leaves = (0..WIDTH).filter(|&i| n.child[i] & LEAF != 0).fold(0, |m, i| m | 1 << i);
    (d2, within, leaves)
}

/// The SSE and AVX kernels of `visit`.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::{Node, Query, WIDTH};

    /// The lower bounds of `visit` on SIMD registers, written once for both kernels so that they
    /// do the same operations in the same order: `$ld` loads the lanes of an eight-lane array,
    /// the other arguments name the register type's intrinsics.
    macro_rules! lane_bounds {
        ($n:expr, $q:expr, $ld:expr, $zero:ident, $set1:ident, $add:ident, $sub:ident, $mul:ident,
         $max:ident, $sqrt:ident, $andnot:ident) => {{
            let (n, q, ld) = ($n, $q, $ld);
            let zero = $zero();
            let mut d2 = zero;
            for k in 0..3 {
                // NaN only in empty slots: the query is finite, and an infinite box side meets a finite one.
                let a = $sub(ld(&n.lo[k]), $set1(q.ph[k]));
                let b = $sub($set1(q.pl[k]), ld(&n.hi[k]));
                // max(0, ·) keeps the NaN of an empty slot (maxps returns its second operand on NaN).
                let m = $max(zero, $max(a, b));
                d2 = $add(d2, $mul(m, m));
            }
            if let Some(margin) = q.margin {
                // The centre as `box_centre` computes it: (lo + hi) * 0.5 in f32.
                let mut w = [zero; 3];
                for (k, w) in w.iter_mut().enumerate() {
                    let c = $mul($add(ld(&n.lo[k]), ld(&n.hi[k])), $set1(0.5));
                    *w = $sub(c, $set1(q.x[k]));
                }
                let a = [ld(&n.n[0]), ld(&n.n[1]), ld(&n.n[2])];
                let h = $add($add($mul(w[0], a[0]), $mul(w[1], a[1])), $mul(w[2], a[2]));
                let c0 = $sub($mul(w[1], a[2]), $mul(w[2], a[1]));
                let c1 = $sub($mul(w[2], a[0]), $mul(w[0], a[2]));
                let c2 = $sub($mul(w[0], a[1]), $mul(w[1], a[0]));
                let rho = $sqrt($add($add($mul(c0, c0), $mul(c1, c1)), $mul(c2, c2)));
                let m = $set1(margin);
                let abs_h = $andnot($set1(-0.0), h);
                let dh = $max(zero, $sub(abs_h, $add(ld(&n.t), m)));
                let dr = $max(zero, $sub(rho, $add(ld(&n.r), m)));
                d2 = $max(d2, $add($mul(dh, dh), $mul(dr, dr)));
            }
            d2
        }};
    }

    /// `visit` in two SSE halves (SSE is part of the x86_64 baseline).
    #[inline(always)]
    pub(super) fn visit_sse(n: &Node, q: &Query, b: f32) -> ([f32; WIDTH], u32, u32) {
        let mut out = [[0f32; 4]; 2];
        let (mut within, mut leaves) = (0u32, 0u32);
        let child: [[u32; 4]; 2] = bytemuck::cast(n.child);
        for h in 0..2 {
            // Four lanes of an eight-lane array.
            let ld =
                |a: &[f32; WIDTH]| -> __m128 { bytemuck::cast(bytemuck::cast_ref::<_, [[f32; 4]; 2]>(a)[h]) };
            // SAFETY: SSE is part of the x86_64 baseline; value-only intrinsics.
            unsafe {
                let d2 = lane_bounds!(
                    n,
                    q,
                    ld,
                    _mm_setzero_ps,
                    _mm_set1_ps,
                    _mm_add_ps,
                    _mm_sub_ps,
                    _mm_mul_ps,
                    _mm_max_ps,
                    _mm_sqrt_ps,
                    _mm_andnot_ps
                );
                out[h] = bytemuck::cast(d2);
                within |= (_mm_movemask_ps(_mm_cmple_ps(d2, _mm_set1_ps(b))) as u32) << (4 * h);
                // `LEAF` is the sign bit.
                leaves |= (_mm_movemask_ps(bytemuck::cast(child[h])) as u32) << (4 * h);
            }
        }
        (bytemuck::cast(out), within, leaves)
    }

    /// `visit` in one pass of AVX (eight f32 lanes).
    ///
    /// # Safety
    /// The CPU must support AVX.
    #[target_feature(enable = "avx")]
    #[inline]
    pub(super) unsafe fn visit_avx(n: &Node, q: &Query, b: f32) -> ([f32; WIDTH], u32, u32) {
        let ld = |a: &[f32; WIDTH]| -> __m256 { bytemuck::cast(*a) };
        let d2 = lane_bounds!(
            n,
            q,
            ld,
            _mm256_setzero_ps,
            _mm256_set1_ps,
            _mm256_add_ps,
            _mm256_sub_ps,
            _mm256_mul_ps,
            _mm256_max_ps,
            _mm256_sqrt_ps,
            _mm256_andnot_ps
        );
        let within = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(d2, _mm256_set1_ps(b))) as u32;
        // `LEAF` is the sign bit.
        let leaves = _mm256_movemask_ps(bytemuck::cast(n.child)) as u32;
        (bytemuck::cast(d2), within, leaves)
    }
}

/// The centre of an f32 box, computed as `lower_bounds` computes it.
fn box_centre(lo: [f32; 3], hi: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|k| (lo[k] + hi[k]) * 0.5)
}

/// The bounding cylinder (axis, radius, half thickness; f32, rounded up) of triangles about the
/// centre `c`: the axis is their area-weighted normal (or z when it vanishes), padded like the
/// boxes (1e-12 of the largest coordinate) for rounded closest points.
fn cylinder(tris: &[[[f64; 3]; 3]], slots: &[u32], c: [f32; 3]) -> ([f32; 3], f32, f32) {
    let mut sum = [0.0; 3];
    for &s in slots {
        let [p, q, r] = tris[s as usize];
        sum = add(sum, cross(sub(q, p), sub(r, p)));
    }
    let axis = normalize(sum);
    let axis = if axis == [0.0; 3] { [0.0, 0.0, 1.0] } else { axis };
    let n = axis.map(|a| a as f32);
    let (nd, cd) = (n.map(f64::from), c.map(f64::from));
    let (mut r, mut t, mut coord) = (0.0f64, 0.0f64, 0.0f64);
    for &s in slots {
        for v in tris[s as usize] {
            let w = sub(v, cd);
            t = t.max(dot(w, nd).abs());
            r = r.max(dot(cross(w, nd), cross(w, nd)).sqrt());
            coord = v.iter().fold(coord, |m, x| m.max(x.abs()));
        }
    }
    // The f64 values are within ~1e-15 relative of exact; the padding covers that too.
    let pad = 1e-12 * (coord + r + t) + f64::MIN_POSITIVE;
    (n, f32_up(r + pad), f32_up(t + pad))
}

/// The lane of `mask` (not empty) whose `d` is smallest (by `<`, scanning the lanes upward).
#[inline(always)]
pub(crate) fn nearest_lane<T: PartialOrd + Copy, const N: usize>(mask: u32, d: &[T; N]) -> usize {
    let mut i = mask.trailing_zeros() as usize % N;
    let mut m = mask & (mask - 1);
    while m != 0 {
        let l = m.trailing_zeros() as usize % N;
        m &= m - 1;
        if d[l] < d[i] {
            i = l;
        }
    }
    i
}

/// The leaf index and primitive count of a leaf reference.
#[inline(always)]
fn split_leaf(r: u32) -> (usize, usize) {
    ((r & ((1 << COUNT_SHIFT) - 1)) as usize, ((r >> COUNT_SHIFT) & 3) as usize + 1)
}

/// Asks the cache for the six lines of `node` before the traversal needs them.
#[inline(always)]
fn prefetch(node: &Node) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = (node as *const Node).cast::<i8>();
        // SAFETY: a prefetch is only a hint (it never faults); the six addresses lie inside `node`.
        unsafe {
            for line in 0..std::mem::size_of::<Node>() / 64 {
                _mm_prefetch::<_MM_HINT_T0>(p.add(64 * line));
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = node;
}

/// A node of the binary build over `order[first..first + count]`; `left == NONE` marks a node
/// that is not split (at most `LEAF_SIZE` primitives).
#[derive(Clone, Copy)]
struct BinNode {
    bounds: Aabb,
    left: u32,
    right: u32,
    first: u32,
    count: u32,
}

struct Build<'a> {
    boxes: &'a [Aabb],
    centroids: &'a [[f64; 3]],
    bin: Vec<BinNode>,
}

impl Build<'_> {
    /// Builds the binary subtree over `order` (`order[offset..]` of the whole); returns its index.
    fn node(&mut self, order: &mut [u32], offset: usize, depth: usize) -> u32 {
        let mut bounds = EMPTY;
        let mut cb = EMPTY;
        for &t in order.iter() {
            bounds = union(&bounds, &self.boxes[t as usize]);
            let c = self.centroids[t as usize];
            cb = union(&cb, &[c, c]);
        }
        let me = self.bin.len();
        self.bin.push(BinNode {
            bounds,
            left: NONE,
            right: NONE,
            first: offset as u32,
            count: order.len() as u32,
        });
        if order.len() > LEAF_SIZE {
            let mid = self.split(order, &cb, depth);
            let (left, right) = order.split_at_mut(mid);
            let l = self.node(left, offset, depth + 1);
            let r = self.node(right, offset + mid, depth + 1);
            self.bin[me].left = l;
            self.bin[me].right = r;
        }
        me as u32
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

    /// Collapses the binary subtree at `i` into 8-wide nodes (the largest inner child is opened
    /// until a node has eight children); returns its reference. Leaves append their primitives to
    /// `slots`, padded to `LEAF_SIZE` with `None`.
    fn collapse(
        &self,
        i: u32,
        tris: &[[[f64; 3]; 3]],
        order: &[u32],
        nodes: &mut Vec<Node>,
        slots: &mut Vec<Option<u32>>,
    ) -> u32 {
        let b = self.bin[i as usize];
        if b.left == NONE {
            let leaf = slots.len() / LEAF_SIZE;
            slots.extend(order[b.first as usize..(b.first + b.count) as usize].iter().map(|&t| Some(t)));
            slots.resize(LEAF_SIZE * (leaf + 1), None);
            return LEAF | (b.count - 1) << COUNT_SHIFT | leaf as u32;
        }
        let mut kids = [NONE; WIDTH];
        (kids[0], kids[1]) = (b.left, b.right);
        let mut count = 2;
        while count < WIDTH {
            let mut open = None;
            let mut area = -1.0;
            for (j, &kid) in kids[..count].iter().enumerate() {
                let k = &self.bin[kid as usize];
                if k.left != NONE && half_area(&k.bounds) > area {
                    open = Some(j);
                    area = half_area(&k.bounds);
                }
            }
            let Some(j) = open else { break };
            let k = self.bin[kids[j] as usize];
            kids[j] = k.left;
            kids[count] = k.right;
            count += 1;
        }
        let me = nodes.len();
        nodes.push(EMPTY_NODE);
        let mut node = EMPTY_NODE;
        for (j, &kid) in kids[..count].iter().enumerate() {
            let k = &self.bin[kid as usize];
            let (lo, hi) = to_f32(&k.bounds);
            let members = &order[k.first as usize..(k.first + k.count) as usize];
            let (n, r, t) = cylinder(tris, members, box_centre(lo, hi));
            for a in 0..3 {
                node.lo[a][j] = lo[a];
                node.hi[a][j] = hi[a];
                node.n[a][j] = n[a];
            }
            node.r[j] = r;
            node.t[j] = t;
            node.child[j] = self.collapse(kid, tris, order, nodes, slots);
        }
        nodes[me] = node;
        me as u32
    }
}

impl Bvh {
    /// Builds the tree over triangles; returns it and the triangle in each slot (`None`: padding
    /// of a leaf with fewer than `LEAF_SIZE`). `tris` must be non-empty, finite and hold fewer
    /// than `MAX_PRIMITIVES` triangles.
    pub(crate) fn build(tris: &[[[f64; 3]; 3]]) -> (Bvh, Vec<Option<u32>>) {
        debug_assert!(!tris.is_empty() && tris.len() < MAX_PRIMITIVES);
        let boxes: Vec<Aabb> = tris.iter().map(|t| crate::vec3::bounds(t)).collect();
        let boxes = &boxes[..];
        let centroids: Vec<[f64; 3]> = boxes
            .iter()
            .map(|b| [0.5 * (b[0][0] + b[1][0]), 0.5 * (b[0][1] + b[1][1]), 0.5 * (b[0][2] + b[1][2])])
            .collect();
        let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
        let mut build = Build { boxes, centroids: &centroids, bin: Vec::with_capacity(2 * boxes.len()) };
        let top = build.node(&mut order, 0, 0);
        let (mut nodes, mut slots) = (Vec::new(), Vec::with_capacity(2 * boxes.len()));
        let root = build.collapse(top, tris, &order, &mut nodes, &mut slots);
        let bounds = build.bin[top as usize].bounds;
        let coord = bounds.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        (Bvh { nodes, root, bounds, coord }, slots)
    }

    /// Bounding box of all primitives.
    pub(crate) fn bounds(&self) -> [[f64; 3]; 2] {
        self.bounds
    }

    /// Bytes held by the tree.
    pub(crate) fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>()
    }

    /// Visits every leaf that can lie within the current bound of `x`, nearer boxes first.
    ///
    /// `bound` is a squared distance; `test(leaf, count, bound)` examines the `count` primitives of
    /// leaf `leaf` (slots `LEAF_SIZE * leaf..`) and returns the new bound. A box is skipped only
    /// when its true squared distance to `x` exceeds the bound.
    #[inline(always)]
    pub(crate) fn nearest(&self, x: [f64; 3], bound: f64, test: impl FnMut(usize, usize, Bound) -> Bound) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU supports AVX (detected just above).
                unsafe { self.nearest_avx(x, bound, test) };
            } else {
                self.traverse::<SSE>(x, bound, test);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.traverse::<PORTABLE>(x, bound, test);
    }

    /// `nearest` with the AVX kernel, the whole traversal compiled for AVX.
    ///
    /// # Safety
    /// The CPU must support AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn nearest_avx(&self, x: [f64; 3], bound: f64, test: impl FnMut(usize, usize, Bound) -> Bound) {
        self.traverse::<AVX>(x, bound, test);
    }

    /// What the lane kernels need of the query point `x`.
    #[inline(always)]
    fn query(&self, x: [f64; 3]) -> Query {
        let mut q = Query { pl: [0.0; 3], ph: [0.0; 3], x: [0.0; 3], margin: None };
        for (k, &v) in x.iter().enumerate() {
            (q.pl[k], q.ph[k]) = round_f32(v);
        }
        let big = x.iter().fold(self.coord, |m, v| m.max(v.abs()));
        if big < 1e18 {
            // Rounding x to f32 and computing h and ρ in f32 errs by well under 64 ulps of the
            // largest coordinate involved (query or vertex).
            q.x = x.map(|v| v as f32);
            q.margin = Some((64.0 * f64::from(f32::EPSILON) * 2.0 * big + 1e-30) as f32);
        }
        q
    }

    /// The traversal of `nearest` with the lane kernel `ISA` (see `visit`).
    #[inline(always)]
    fn traverse<const ISA: u8>(
        &self,
        x: [f64; 3],
        bound: f64,
        mut test: impl FnMut(usize, usize, Bound) -> Bound,
    ) {
        if self.root & LEAF != 0 {
            let (leaf, count) = split_leaf(self.root);
            test(leaf, count, Bound::new(bound));
            return;
        }
        let q = self.query(x);
        let mut bound = Bound::new(bound);
        // Entries 0..top are always initialised (pushes write at most at `top` before it grows),
        // and top stays below STACK (see its bound), so the mask never wraps.
        let mut stack = [MaybeUninit::<(u32, f32)>::uninit(); STACK];
        let read = |stack: &[MaybeUninit<(u32, f32)>; STACK], j: usize| {
            // SAFETY: only called with j < top, and every entry below top was written (see above).
            unsafe { stack[j & MASK].assume_init() }
        };
        let mut top = 0usize;
        let mut r = self.root;
        loop {
            let n = &self.nodes[r as usize];
            let (d, hits, leaves) = visit::<ISA>(n, &q, bound.f32);
            // Inner children are pushed, the nearest on top; leaves are tested at once, nearest first.
            let mut inner = hits & !leaves;
            if inner != 0 {
                let nearest = nearest_lane(inner, &d);
                inner &= !(1 << nearest);
                let mut push = |i: usize| {
                    let c = n.child[i];
                    prefetch(&self.nodes[c as usize]);
                    stack[top & MASK].write((c, d[i]));
                    top += 1;
                };
                while inner != 0 {
                    let i = inner.trailing_zeros() as usize & (WIDTH - 1);
                    inner &= inner - 1;
                    push(i);
                }
                push(nearest);
            }
            let mut leaves = hits & leaves;
            while leaves != 0 {
                let i = nearest_lane(leaves, &d);
                leaves &= !(1 << i);
                if d[i] <= bound.f32 {
                    let (leaf, count) = split_leaf(n.child[i]);
                    bound = test(leaf, count, bound);
                }
            }
            loop {
                if top == 0 {
                    return;
                }
                top -= 1;
                let (c, dist) = read(&stack, top);
                if dist <= bound.f32 {
                    r = c;
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::triangle::Triangle;

    /// A deterministic soup: small triangles scattered over a cube, a few large and thin ones,
    /// one degenerate.
    fn soup() -> Vec<[[f64; 3]; 3]> {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut tris = Vec::new();
        for i in 0..700 {
            let c = [next() * 20.0 - 10.0, next() * 20.0 - 10.0, next() * 20.0 - 10.0];
            let size = if i % 50 == 0 { 8.0 } else { 0.7 };
            let v = |next: &mut dyn FnMut() -> f64| {
                [c[0] + size * (next() - 0.5), c[1] + size * (next() - 0.5), c[2] + size * (next() - 0.5)]
            };
            tris.push([v(&mut next), v(&mut next), v(&mut next)]);
        }
        tris.push([[1.0, 1.0, 1.0], [2.0, 2.0, 2.0], [3.0, 3.0, 3.0]]);
        tris
    }

    fn points() -> Vec<[f64; 3]> {
        (0..300)
            .map(|i| {
                let t = i as f64;
                [14.0 * (0.37 * t).sin(), 13.0 * (0.23 * t).cos(), 15.0 * (0.11 * t + 0.5).sin()]
            })
            .collect()
    }

    #[test]
    fn lane_kernels_agree_bit_for_bit() {
        let (bvh, _) = Bvh::build(&soup());
        assert!(bvh.nodes.len() > 50);
        for x in points() {
            let q = bvh.query(x);
            for n in &bvh.nodes {
                for b in [0.0, 0.5, 4.0, 60.0, f32::INFINITY] {
                    let (d, within, leaves) = visit_portable(n, &q, b);
                    let bits = d.map(f32::to_bits);
                    #[cfg(target_arch = "x86_64")]
                    {
                        let (ds, ws, ls) = x86::visit_sse(n, &q, b);
                        assert_eq!((ds.map(f32::to_bits), ws, ls), (bits, within, leaves));
                        if std::is_x86_feature_detected!("avx") {
                            // SAFETY: AVX was detected just above.
                            let (da, wa, la) = unsafe { x86::visit_avx(n, &q, b) };
                            assert_eq!((da.map(f32::to_bits), wa, la), (bits, within, leaves));
                        }
                    }
                    // Unused slots are NaN, never within, and count as leaves (so never pushed).
                    for (i, &di) in d.iter().enumerate() {
                        if n.child[i] == NONE {
                            assert!(di.is_nan() && within & 1 << i == 0 && leaves & 1 << i != 0);
                        }
                    }
                }
            }
        }
    }

    /// The nearest triangle through `traverse::<ISA>`: (squared distance, slot).
    fn nearest<const ISA: u8>(bvh: &Bvh, tris: &[Option<Triangle>], x: [f64; 3]) -> (f64, usize) {
        let mut best = (f64::INFINITY, usize::MAX);
        bvh.traverse::<ISA>(x, f64::INFINITY, |leaf, count, mut bound| {
            for (slot, t) in tris.iter().enumerate().skip(LEAF_SIZE * leaf).take(count) {
                let (c, _) = t.unwrap().closest(x);
                let d2 = (0..3).map(|k| (x[k] - c[k]) * (x[k] - c[k])).sum::<f64>();
                if d2 < best.0 || (d2 == best.0 && slot < best.1) {
                    best = (d2, slot);
                    bound = Bound::new(d2 * (1.0 + 1e-12));
                }
            }
            bound
        });
        best
    }

    #[test]
    fn every_kernel_finds_the_brute_force_nearest() {
        let corners = soup();
        let (bvh, order) = Bvh::build(&corners);
        let tris: Vec<Option<Triangle>> = order
            .iter()
            .map(|i| {
                i.map(|i| {
                    let [a, b, c] = corners[i as usize];
                    Triangle::new(a, b, c, i)
                })
            })
            .collect();
        assert_eq!(tris.iter().flatten().count(), corners.len());
        for x in points() {
            let mut want = (f64::INFINITY, usize::MAX);
            for (slot, t) in tris.iter().enumerate().filter_map(|(s, t)| Some((s, t.as_ref()?))) {
                let (c, _) = t.closest(x);
                let d2 = (0..3).map(|k| (x[k] - c[k]) * (x[k] - c[k])).sum::<f64>();
                if d2 < want.0 {
                    want = (d2, slot);
                }
            }
            assert_eq!(nearest::<PORTABLE>(&bvh, &tris, x), want);
            #[cfg(target_arch = "x86_64")]
            {
                assert_eq!(nearest::<SSE>(&bvh, &tris, x), want);
                if std::is_x86_feature_detected!("avx") {
                    assert_eq!(nearest::<AVX>(&bvh, &tris, x), want);
                }
            }
        }
    }
}
