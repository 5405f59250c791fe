//! Exact closest point on one triangle (Ericson's Voronoi-region method), with the feature hit.

use crate::bvh::f32_up;
use crate::vec3::{axpy, cross, dot, norm2, normalize, sub};

/// The part of a triangle that holds the closest point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Feature {
    /// Vertex 0, 1 or 2.
    Vertex(u8),
    /// Edge 0 (v0–v1), 1 (v1–v2) or 2 (v2–v0).
    Edge(u8),
    /// The interior.
    Face,
}

/// A triangle for repeated closest-point queries: its vertices (edge vectors and their products are
/// recomputed per query, which is cheaper than loading them).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Triangle {
    a: [f64; 3],
    b: [f64; 3],
    c: [f64; 3],
    degenerate: bool,
    /// Index of the triangle in its surface.
    pub(crate) id: u32,
}

impl Triangle {
    /// Prepares the triangle (a, b, c); flags it degenerate when its area vanishes against its edges.
    pub(crate) fn new(a: [f64; 3], b: [f64; 3], c: [f64; 3], id: u32) -> Triangle {
        let ab = sub(b, a);
        let ac = sub(c, a);
        let bc = sub(c, b);
        let n2 = norm2(cross(ab, ac));
        let longest = norm2(ab).max(norm2(ac)).max(norm2(bc));
        // sin²(angle) below ~1e-24: Ericson's face-region division would lose all precision.
        // Also true when n2 is NaN, which cannot happen for finite vertices.
        let degenerate = n2.partial_cmp(&(1e-24 * longest * longest)) != Some(std::cmp::Ordering::Greater);
        Triangle { a, b, c, degenerate, id }
    }

    /// Whether the triangle has (numerically) no area; its closest point is then found on its edges.
    pub(crate) fn is_degenerate(&self) -> bool {
        self.degenerate
    }

    /// Closest point to `p` and the feature it lies on.
    #[inline(always)]
    pub(crate) fn closest(&self, p: [f64; 3]) -> ([f64; 3], Feature) {
        if self.degenerate {
            return self.closest_degenerate(p);
        }
        let a = self.a;
        let ab = sub(self.b, a);
        let ac = sub(self.c, a);
        let (ab_ab, ab_ac, ac_ac) = (dot(ab, ab), dot(ab, ac), dot(ac, ac));
        let ap = sub(p, a);
        let d1 = dot(ab, ap);
        let d2 = dot(ac, ap);
        if d1 <= 0.0 && d2 <= 0.0 {
            return (a, Feature::Vertex(0));
        }
        // bp = ap - ab, cp = ap - ac.
        let d3 = d1 - ab_ab;
        let d4 = d2 - ab_ac;
        if d3 >= 0.0 && d4 <= d3 {
            return (self.b, Feature::Vertex(1));
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let v = d1 / (d1 - d3);
            return (axpy(a, v, ab), Feature::Edge(0));
        }
        let d5 = d1 - ab_ac;
        let d6 = d2 - ac_ac;
        if d6 >= 0.0 && d5 <= d6 {
            return (self.c, Feature::Vertex(2));
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let w = d2 / (d2 - d6);
            return (axpy(a, w, ac), Feature::Edge(2));
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            return (axpy(self.b, w, sub(self.c, self.b)), Feature::Edge(1));
        }
        let denom = 1.0 / (va + vb + vc);
        let v = vb * denom;
        let w = vc * denom;
        (axpy(axpy(a, v, ab), w, ac), Feature::Face)
    }

    /// Closest point of a degenerate triangle: the best of its three edges.
    fn closest_degenerate(&self, p: [f64; 3]) -> ([f64; 3], Feature) {
        let (a, b, c) = (self.a, self.b, self.c);
        let mut best = (f64::INFINITY, a, Feature::Vertex(0));
        for (edge, (s, e)) in [(a, b), (b, c), (c, a)].into_iter().enumerate() {
            let (q, f) = closest_on_segment(p, s, e, edge as u8);
            let d = norm2(sub(p, q));
            if d < best.0 {
                best = (d, q, f);
            }
        }
        (best.1, best.2)
    }
}

/// Closest point on segment (s, e), which is edge `edge` of its triangle (s = vertex `edge`).
fn closest_on_segment(p: [f64; 3], s: [f64; 3], e: [f64; 3], edge: u8) -> ([f64; 3], Feature) {
    let d = sub(e, s);
    let len2 = dot(d, d);
    let t = if len2 > 0.0 { dot(sub(p, s), d) / len2 } else { 0.0 };
    if t <= 0.0 {
        (s, Feature::Vertex(edge))
    } else if t >= 1.0 {
        (e, Feature::Vertex((edge + 1) % 3))
    } else {
        (axpy(s, t, d), Feature::Edge(edge))
    }
}

/// Four planes of each triangle of a leaf (up to `LANES`) for a cheap lower bound of their
/// distances: its own plane (unit normal n) and, per edge, the plane through the edge
/// perpendicular to it (unit outward normal mₑ = normalize(edge × n)). Coefficients
/// `w[j][k][lane]` (j: plane, edge 0, 1, 2; k: x, y, z, offset), computed in f64 and rounded to
/// f32, so that ℓⱼ(p) = w₀ p₀ + w₁ p₁ + w₂ p₂ + w₃ vanishes on plane j; the triangle lies where
/// ℓ₀ = 0 and every ℓₑ ≤ 0 (up to rounding, covered by the margin). The lanes side by side, so
/// that the four bounds are computed together in SIMD; 256 bytes, four cache lines.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(crate) struct Prisms {
    w: [[[f32; LANES]; 4]; 4],
}

/// Triangles per [`Prisms`].
pub(crate) const LANES: usize = 4;

/// The f32 evaluation of a plane errs by at most this many units of 2⁻²⁴ of the largest
/// coordinate (query or vertex) against the f64 plane at the unrounded query (see
/// [`Prisms::margin`]).
const F32_ERROR: f64 = 32.0;

impl Prisms {
    /// The planes of up to `LANES` triangles; a degenerate triangle's (and an unused lane's) are all
    /// zero: lower bound 0, never pruning.
    pub(crate) fn new(tris: &[Triangle]) -> Prisms {
        debug_assert!(tris.len() <= LANES);
        let mut w = [[[0.0; LANES]; 4]; 4];
        for (lane, t) in tris.iter().enumerate() {
            for (j, plane) in planes(t).iter().enumerate() {
                for k in 0..4 {
                    w[j][k][lane] = plane[k] as f32;
                }
            }
        }
        Prisms { w }
    }

    /// The margin of [`Prisms::lower_bounds`] for a query whose largest absolute coordinate,
    /// or the surface's if larger, is `big`: the f64 margin 1e-12 `big` (the rounding of the f64
    /// planes at the vertices and of closest points, see docs/field.md) plus the error of the
    /// f32 evaluation, rounded up; infinite (no pruning) from 1e18, where f32 squares could
    /// overflow.
    pub(crate) fn margin(big: f64) -> f32 {
        if big >= 1e18 {
            return f32::INFINITY;
        }
        f32_up((1e-12 + F32_ERROR * f64::from(f32::EPSILON) / 2.0) * big + 1e-30)
    }

    /// A lower bound of the squared distance from `p` (`p32`: `p` rounded to f32) to each lane's
    /// triangle: (|ℓ₀| − m)₊² + (maxₑ ℓₑ − m)₊² in f32, the squared distance to the slab |ℓ₀| ≤ m cut
    /// by the half-space ℓₑ ≤ m (the planes are perpendicular), which holds the triangle and its
    /// rounded closest points when `margin` m is [`Prisms::margin`]; the f32 rounding of the
    /// squares and their sum raises it by at most (1 + 2⁻²⁴)⁴ (see docs/field.md). An infinite
    /// margin gives 0; so does a NaN ℓ, except through `max` where it could hide a larger ℓₑ,
    /// which cannot happen: NaN needs an overflow, and the margin is infinite before that.
    #[inline(always)]
    pub(crate) fn lower_bounds(&self, p32: [f32; 3], margin: f32) -> [f32; LANES] {
        let w = &self.w;
        let p = p32;
        let l: [[f32; LANES]; 4] = std::array::from_fn(|j| {
            std::array::from_fn(|i| w[j][0][i] * p[0] + w[j][1][i] * p[1] + w[j][2][i] * p[2] + w[j][3][i])
        });
        // Plain comparisons (one `maxps` each): a NaN operand gives the smaller, i.e. safe, bound.
        let pos = |v: f32| if v > 0.0 { v } else { 0.0 };
        let max = |a: f32, b: f32| if a > b { a } else { b };
        std::array::from_fn(|i| {
            let h = pos(l[0][i].abs() - margin);
            let s = pos(max(max(l[1][i], l[2][i]), l[3][i]) - margin);
            h * h + s * s
        })
    }
}

/// The four planes of `t` (`[j][k]` as in [`Prisms`]); all zero when `t` is degenerate or its
/// vertices miss its planes (see below).
fn planes(t: &Triangle) -> [[f64; 4]; 4] {
    let mut w = [[0.0; 4]; 4];
    if t.degenerate {
        return w;
    }
    let n = normalize(cross(sub(t.b, t.a), sub(t.c, t.a)));
    let planes = [
        (n, t.a),
        (normalize(cross(sub(t.b, t.a), n)), t.a),
        (normalize(cross(sub(t.c, t.b), n)), t.b),
        (normalize(cross(sub(t.a, t.c), n)), t.c),
    ];
    for (j, (m, v)) in planes.into_iter().enumerate() {
        w[j] = [m[0], m[1], m[2], -dot(m, v)];
    }
    // The vertices must lie on the planes' inner side to within 1e-14 of their coordinates
    // (a hundredth of the query margin); a nearly degenerate triangle's normal may miss that
    // (its direction errs by ~1e-16 / sin of the smallest angle), and then it is never skipped.
    let scale = [t.a, t.b, t.c].iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = 1e-14 * scale + f64::MIN_POSITIVE;
    let fits = [t.a, t.b, t.c].iter().all(|&v| {
        let l = w.map(|c| c[0] * v[0] + c[1] * v[1] + c[2] * v[2] + c[3]);
        l[0].abs() <= tol && l[1] <= tol && l[2] <= tol && l[3] <= tol
    });
    if fits { w } else { [[0.0; 4]; 4] }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Squared distance from `p` to the triangle by the exact method.
    fn exact2(t: &Triangle, p: [f64; 3]) -> f64 {
        norm2(sub(p, t.closest(p).0))
    }

    #[test]
    fn prism_bound_is_below_the_distance_and_tight_off_the_vertices() {
        let tris = [
            Triangle::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0),
            Triangle::new([10.0, -3.0, 2.0], [11.5, -2.0, 2.5], [10.2, -1.0, 4.0], 1),
            // A sliver (smallest angle ~1e-9: its normal is kept), a needle and a degenerate one.
            Triangle::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 1e-9, 1e-9], 2),
            Triangle::new([1e3, 1e3, 1e3], [1e3 + 1e-6, 1e3, 1e3], [1e3, 1e3 + 4.0, 1e3 + 1.0], 3),
            Triangle::new([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0], 4),
        ];
        assert!(tris[4].is_degenerate());
        let mut tight = 0;
        for (i, t) in tris.iter().enumerate() {
            // The triangle in lane i % LANES, after other triangles.
            let mut leaf = vec![tris[(i + 1) % tris.len()]; i % LANES];
            leaf.push(*t);
            let lane = leaf.len() - 1;
            let prism = Prisms::new(&leaf);
            let scale = [t.a, t.b, t.c].iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..2000 {
                let f = k as f64;
                let p = [
                    t.a[0] + 3.0 * (0.37 * f).sin(),
                    t.a[1] + 3.0 * (0.23 * f + 1.0).cos(),
                    t.a[2] + 2.0 * (0.11 * f).sin() * (0.05 * f).cos(),
                ];
                let margin = Prisms::margin(p.iter().fold(scale, |m, v| m.max(v.abs())));
                let lb = f64::from(prism.lower_bounds(p.map(|v| v as f32), margin)[lane]);
                let d2 = exact2(t, p);
                assert!(lb <= d2 * (1.0 + 1e-6), "triangle {i}, {p:?}: bound {lb} above {d2}");
                if i == 4 {
                    assert_eq!(lb, 0.0);
                }
                // Tight: the distance less the margin and the f32 rounding (at most the margin).
                if d2.sqrt() - lb.sqrt() <= 2.0 * f64::from(margin) + 1e-6 * d2.sqrt() {
                    tight += 1;
                }
            }
        }
        // Off the vertex regions the bound is the distance itself, less the margin.
        assert!(tight > 2000, "{tight}");
    }
}
