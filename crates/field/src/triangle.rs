//! Exact closest point on one triangle (Ericson's Voronoi-region method), with the feature hit.

use crate::vec3::{axpy, cross, dot, norm2, sub};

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
