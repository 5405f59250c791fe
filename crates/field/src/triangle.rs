//! Exact closest point on one triangle (Ericson's Voronoi-region method), with the feature hit.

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
    #[inline]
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

/// Four planes of a triangle for a cheap lower bound of its distance: its own plane (unit normal
/// n) and, per edge, the plane through the edge perpendicular to it (unit outward normal
/// mₑ = normalize(edge × n)). Coefficients `w[k][j]` (k: x, y, z, offset; j: plane, edge 0, 1, 2)
/// so that ℓⱼ(p) = w₀ⱼ p₀ + w₁ⱼ p₁ + w₂ⱼ p₂ + w₃ⱼ vanishes on plane j; the triangle lies where
/// ℓ₀ = 0 and every ℓₑ ≤ 0 (up to rounding, covered by the margin). 128 bytes, two cache lines.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(crate) struct Prism {
    w: [[f64; 4]; 4],
}

impl Prism {
    /// The planes of `t`; all zero (lower bound 0, never pruning) when `t` is degenerate.
    pub(crate) fn new(t: &Triangle) -> Prism {
        let mut w = [[0.0; 4]; 4];
        if t.degenerate {
            return Prism { w };
        }
        let n = normalize(cross(sub(t.b, t.a), sub(t.c, t.a)));
        let planes = [
            (n, t.a),
            (normalize(cross(sub(t.b, t.a), n)), t.a),
            (normalize(cross(sub(t.c, t.b), n)), t.b),
            (normalize(cross(sub(t.a, t.c), n)), t.c),
        ];
        for (j, (m, v)) in planes.into_iter().enumerate() {
            for k in 0..3 {
                w[k][j] = m[k];
            }
            w[3][j] = -dot(m, v);
        }
        // The vertices must lie on the planes' inner side to within 1e-14 of their coordinates
        // (a hundredth of the query margin); a nearly degenerate triangle's normal may miss that
        // (its direction errs by ~1e-16 / sin of the smallest angle), and then it is never skipped.
        let prism = Prism { w };
        let scale = [t.a, t.b, t.c].iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let tol = 1e-14 * scale + f64::MIN_POSITIVE;
        let fits = [t.a, t.b, t.c].iter().all(|&v| {
            let l = prism.planes(v);
            l[0].abs() <= tol && l[1] <= tol && l[2] <= tol && l[3] <= tol
        });
        if fits { prism } else { Prism { w: [[0.0; 4]; 4] } }
    }

    /// The four ℓⱼ(p).
    #[inline(always)]
    fn planes(&self, p: [f64; 3]) -> [f64; 4] {
        let w = &self.w;
        std::array::from_fn(|j| w[0][j] * p[0] + w[1][j] * p[1] + w[2][j] * p[2] + w[3][j])
    }

    /// A lower bound of the squared distance from `p` to the triangle: (|ℓ₀| − m)₊² + (maxₑ ℓₑ − m)₊²,
    /// the squared distance to the slab |ℓ₀| ≤ m cut by the half-space ℓₑ ≤ m (the planes are
    /// perpendicular), which holds the triangle and its rounded closest points when `margin` m
    /// exceeds the rounding of ℓ at the vertices and at `p` (see docs/field.md). An infinite
    /// margin gives 0; so does a NaN ℓ, except through `max` where it could hide a larger ℓₑ,
    /// which cannot happen: NaN needs an overflow, and the margin is infinite before that.
    #[inline(always)]
    pub(crate) fn lower_bound(&self, p: [f64; 3], margin: f64) -> f64 {
        let l = self.planes(p);
        // Plain comparisons (one `maxsd` each): a NaN operand gives the smaller, i.e. safe, bound.
        let pos = |v: f64| if v > 0.0 { v } else { 0.0 };
        let max = |a: f64, b: f64| if a > b { a } else { b };
        let h = pos(l[0].abs() - margin);
        let s = pos(max(max(l[1], l[2]), l[3]) - margin);
        h * h + s * s
    }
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
            let prism = Prism::new(t);
            let scale = [t.a, t.b, t.c].iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..2000 {
                let f = k as f64;
                let p = [
                    t.a[0] + 3.0 * (0.37 * f).sin(),
                    t.a[1] + 3.0 * (0.23 * f + 1.0).cos(),
                    t.a[2] + 2.0 * (0.11 * f).sin() * (0.05 * f).cos(),
                ];
                let margin = 1e-12 * p.iter().fold(scale, |m, v| m.max(v.abs()));
                let (lb, d2) = (prism.lower_bound(p, margin), exact2(t, p));
                assert!(lb <= d2 * (1.0 + 1e-12), "triangle {i}, {p:?}: bound {lb} above {d2}");
                if i == 4 {
                    assert_eq!(lb, 0.0);
                }
                if (d2 - lb).abs() <= 1e-9 * d2 {
                    tight += 1;
                }
            }
        }
        // Off the vertex regions the bound is the distance itself.
        assert!(tight > 2000, "{tight}");
    }
}
