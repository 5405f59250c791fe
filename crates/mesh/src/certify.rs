//! Certified sign of `det J` over a whole element, from the Bernstein
//! (Bézier) coefficients of `det J` with adaptive subdivision (Johnen,
//! Remacle & Geuzaine, J. Comput. Phys. 2013).
//!
//! `det J` of a linear element is a polynomial: tri-quadratic for hex8 (27
//! coefficients), linear-in-triangle x quadratic-in-t for wedge6 (9),
//! constant for tet4 (1). For pyramid5 `det J = (1 - t)^2 q(r, s)` and the
//! bi-quadratic `q` (9 coefficients) is certified. Bernstein polynomials are
//! non-negative and sum to one, so `min coefficient <= det J <= max
//! coefficient`, and the coefficients at the corners are values of `det J`.
//! Coefficient layouts are in `docs/mesh.md`.

use crate::jacobian::{cross, det_j, det_j_gradient, dot, sub};
use crate::{CellType, MAX_NODES};

/// Largest number of Bernstein coefficients of any supported kind.
pub const MAX_COEFFS: usize = 27;

/// Limits of the adaptive subdivision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CertifyParams {
    /// Deepest subdivision level (each level halves every direction).
    pub max_depth: usize,
    /// Most subdomains examined before giving up as undecided.
    pub max_subdivisions: usize,
}

impl Default for CertifyParams {
    fn default() -> Self {
        CertifyParams { max_depth: 8, max_subdivisions: 4096 }
    }
}

/// Verdict on the sign of `det J` over the element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Validity {
    /// `det J > 0` everywhere in the element (proved).
    Valid,
    /// `det J <= 0` at some point of the element (a point was found).
    Invalid,
    /// Neither could be shown within the subdivision limits.
    Undecided,
}

impl Validity {
    /// Lowercase name ("valid", "invalid", "undecided").
    pub const fn name(self) -> &'static str {
        match self {
            Validity::Valid => "valid",
            Validity::Invalid => "invalid",
            Validity::Undecided => "undecided",
        }
    }
}

/// Result of [`certify`]: `lower <= min det J <= upper` over the element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Certificate {
    /// The verdict.
    pub validity: Validity,
    /// A proved lower bound on `min det J` (for pyramid5: on `min q`).
    pub lower: f64,
    /// A value of `det J` actually taken in the element (an upper bound on the minimum).
    pub upper: f64,
    /// Number of subdomains split.
    pub subdivisions: usize,
}

/// Certifies the sign of `det J` over the element of `kind` with nodes `xyz`.
///
/// Quadratic kinds are not certified yet: they come back `Invalid` if `det J
/// <= 0` at a node or Gauss point, else `Undecided` with `lower = -inf`.
pub fn certify(kind: CellType, xyz: &[[f64; 3]], params: &CertifyParams) -> Certificate {
    match kind {
        CellType::Tet4 => {
            let d = crate::jacobian::det3(sub(xyz[1], xyz[0]), sub(xyz[2], xyz[0]), sub(xyz[3], xyz[0]));
            let validity = if d > 0.0 { Validity::Valid } else { Validity::Invalid };
            Certificate { validity, lower: d, upper: d, subdivisions: 0 }
        }
        CellType::Hex8 => {
            let mut b = hex8_values(xyz);
            let upper = min_of(&b);
            to_bernstein_grid(&mut b, 3, |a, h, c| 2.0 * h - 0.5 * (a + c));
            run::<Cube>(&b, upper, params)
        }
        CellType::Pyramid5 => {
            let mut b = pyramid5_values(xyz);
            let upper = min_of(&b[..9]);
            to_bernstein_grid(&mut b[..9], 2, |a, h, c| 2.0 * h - 0.5 * (a + c));
            let mut c = [0.0; 9];
            c.copy_from_slice(&b[..9]);
            run::<Square>(&c, upper, params)
        }
        CellType::Wedge6 => {
            let mut b = wedge6_values(xyz);
            let upper = min_of(&b);
            wedge_to_bernstein(&mut b, |a, h, c| 2.0 * h - 0.5 * (a + c));
            run::<Prism>(&b, upper, params)
        }
        _ => {
            let mut upper = f64::INFINITY;
            for &p in crate::shape::reference_nodes(kind)
                .iter()
                .chain(crate::quadrature::gauss_points(kind).iter().map(|(p, _)| p))
            {
                upper = upper.min(det_j(kind, xyz, p));
            }
            let validity =
                if upper.is_nan() || upper <= 0.0 { Validity::Invalid } else { Validity::Undecided };
            Certificate { validity, lower: f64::NEG_INFINITY, upper, subdivisions: 0 }
        }
    }
}

/// The Bernstein coefficients of `det J` (of `q` for pyramid5) into `out`
/// (cleared first). Empty for kinds not supported yet (quadratic ones).
pub fn bernstein_coefficients(kind: CellType, xyz: &[[f64; 3]], out: &mut Vec<f64>) {
    out.clear();
    let pts = lagrange_points(kind);
    out.extend(pts.iter().map(|&p| det_j(kind, xyz, p)));
    transform(kind, out, |a, h, c| 2.0 * h - 0.5 * (a + c));
}

/// The Bernstein coefficients (as [`bernstein_coefficients`]) and, for each,
/// its gradient with respect to the node coordinates (`grads[k][j]` =
/// `d coeff_k / d x_j`; entries past `kind.node_count()` are zero).
pub fn bernstein_gradients(
    kind: CellType,
    xyz: &[[f64; 3]],
    coeffs: &mut Vec<f64>,
    grads: &mut Vec<[[f64; 3]; MAX_NODES]>,
) {
    coeffs.clear();
    grads.clear();
    for &p in lagrange_points(kind) {
        let mut g = [[0.0; 3]; MAX_NODES];
        coeffs.push(det_j_gradient(kind, xyz, p, &mut g));
        grads.push(g);
    }
    transform(kind, coeffs, |a, h, c| 2.0 * h - 0.5 * (a + c));
    transform(kind, grads, |a, h, c| {
        let mut o = [[0.0; 3]; MAX_NODES];
        for j in 0..MAX_NODES {
            for k in 0..3 {
                o[j][k] = 2.0 * h[j][k] - 0.5 * (a[j][k] + c[j][k]);
            }
        }
        o
    });
}

/// Points where `det J` is sampled before conversion, in coefficient order.
fn lagrange_points(kind: CellType) -> &'static [[f64; 3]] {
    match kind {
        CellType::Tet4 => &[[0.25, 0.25, 0.25]],
        CellType::Hex8 => &HEX_GRID,
        CellType::Wedge6 => &WEDGE_GRID,
        CellType::Pyramid5 => &PYR_GRID,
        _ => &[],
    }
}

const fn grid<const N: usize>(dims: usize) -> [[f64; 3]; N] {
    let mut out = [[0.0; 3]; N];
    let mut i = 0;
    while i < N {
        let (a, b, c) = (i % 3, (i / 3) % 3, i / 9);
        out[i] = [a as f64 * 0.5, b as f64 * 0.5, if dims == 3 { c as f64 * 0.5 } else { 0.0 }];
        i += 1;
    }
    out
}
const HEX_GRID: [[f64; 3]; 27] = grid::<27>(3);
const PYR_GRID: [[f64; 3]; 9] = grid::<9>(2);
const TRI_VERTS: [[f64; 2]; 3] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
const fn wedge_grid() -> [[f64; 3]; 9] {
    let mut out = [[0.0; 3]; 9];
    let mut i = 0;
    while i < 9 {
        let (v, k) = (i / 3, i % 3);
        out[i] = [TRI_VERTS[v][0], TRI_VERTS[v][1], k as f64 * 0.5];
        i += 1;
    }
    out
}
const WEDGE_GRID: [[f64; 3]; 9] = wedge_grid();

/// Converts values at the Lagrange points of `kind` to Bernstein coefficients in place.
fn transform<T: Copy>(kind: CellType, v: &mut [T], mid: impl Fn(&T, &T, &T) -> T + Copy) {
    match kind {
        CellType::Hex8 => to_bernstein_grid(v, 3, mid),
        CellType::Pyramid5 => to_bernstein_grid(v, 2, mid),
        CellType::Wedge6 => wedge_to_bernstein(v, mid),
        _ => {}
    }
}

/// Degree-2 tensor grid (`dims` axes of 3 values, index `i + 3j + 9k`):
/// Lagrange values at 0, 1/2, 1 -> Bernstein, `b1 = 2 f(1/2) - (f0 + f1)/2`.
#[inline(always)]
fn to_bernstein_grid<T: Copy>(v: &mut [T], dims: usize, mid: impl Fn(&T, &T, &T) -> T) {
    let n = v.len();
    for axis in 0..dims {
        let stride = [1, 3, 9][axis];
        for base in 0..n {
            if !(base / stride).is_multiple_of(3) {
                continue;
            }
            let (a, h, c) = (base, base + stride, base + 2 * stride);
            v[h] = mid(&v[a], &v[h], &v[c]);
        }
    }
}

/// Wedge layout `3 v + k` (triangle vertex v, t index k): convert along t.
#[inline(always)]
fn wedge_to_bernstein<T: Copy>(v: &mut [T], mid: impl Fn(&T, &T, &T) -> T) {
    for tri in 0..3 {
        let b = 3 * tri;
        v[b + 1] = mid(&v[b], &v[b + 1], &v[b + 2]);
    }
}

fn min_of(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

/// The columns `(dx/dr, dx/ds, dx/dt)` of a hex8's Jacobian at the 27 points `(i, j, k) / 2`,
/// index `i + 3j + 9k` (each edge vector interpolated bilinearly over the other two directions).
#[inline]
pub fn hex8_jacobian_columns(x: &[[f64; 3]]) -> [[[f64; 3]; 3]; 27] {
    let avg = |a: [f64; 3], b: [f64; 3]| [(a[0] + b[0]) * 0.5, (a[1] + b[1]) * 0.5, (a[2] + b[2]) * 0.5];
    // Bilinear edge-vector fields on a 3x3 grid of the two other directions.
    let field = |e00: [f64; 3], e10: [f64; 3], e01: [f64; 3], e11: [f64; 3]| {
        let (m0, m1) = (avg(e00, e10), avg(e01, e11));
        let (n0, n1, mm) = (avg(e00, e01), avg(e10, e11), avg(m0, m1));
        // index a + 3b (a along the first, b along the second direction).
        [e00, m0, e10, n0, mm, n1, e01, m1, e11]
    };
    // dx/dr over (s, t); dx/ds over (r, t); dx/dt over (r, s).
    let xr = field(sub(x[1], x[0]), sub(x[2], x[3]), sub(x[5], x[4]), sub(x[6], x[7]));
    let xs = field(sub(x[3], x[0]), sub(x[2], x[1]), sub(x[7], x[4]), sub(x[6], x[5]));
    let xt = field(sub(x[4], x[0]), sub(x[5], x[1]), sub(x[7], x[3]), sub(x[6], x[2]));
    let mut out = [[[0.0; 3]; 3]; 27];
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..3 {
                out[i + 3 * j + 9 * k] = [xr[j + 3 * k], xs[i + 3 * k], xt[i + 3 * j]];
            }
        }
    }
    out
}

/// `det J` of a hex8 at the 27 points `(i, j, k) / 2`, index `i + 3j + 9k`.
#[inline]
pub(crate) fn hex8_values(x: &[[f64; 3]]) -> [f64; 27] {
    hex8_jacobian_columns(x).map(|[r, s, t]| dot(r, cross(s, t)))
}

/// `det J` of a wedge6 at triangle vertex v and t = k/2, index `3v + k`.
#[inline]
pub(crate) fn wedge6_values(x: &[[f64; 3]]) -> [f64; 9] {
    let lerp = |a: [f64; 3], b: [f64; 3], t: f64| {
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])]
    };
    let (r0, r1) = (sub(x[1], x[0]), sub(x[4], x[3]));
    let (s0, s1) = (sub(x[2], x[0]), sub(x[5], x[3]));
    let xt = [sub(x[3], x[0]), sub(x[4], x[1]), sub(x[5], x[2])];
    let mut out = [0.0; 9];
    for k in 0..3 {
        let t = k as f64 * 0.5;
        let n = cross(lerp(r0, r1, t), lerp(s0, s1, t));
        for v in 0..3 {
            out[3 * v + k] = dot(n, xt[v]);
        }
    }
    out
}

/// `q = detJ / (1 - t)^2` of a pyramid5 at `(i, j) / 2`, index `i + 3j`.
#[inline]
pub(crate) fn pyramid5_values(x: &[[f64; 3]]) -> [f64; 27] {
    let mut out = [0.0; 27];
    for j in 0..3 {
        let s = j as f64 * 0.5;
        for i in 0..3 {
            let r = i as f64 * 0.5;
            let w = [(1.0 - r) * (1.0 - s), r * (1.0 - s), r * s, (1.0 - r) * s];
            let mut br = [0.0; 3];
            let mut bs = [0.0; 3];
            let mut b = [0.0; 3];
            for k in 0..3 {
                br[k] = (1.0 - s) * (x[1][k] - x[0][k]) + s * (x[2][k] - x[3][k]);
                bs[k] = (1.0 - r) * (x[3][k] - x[0][k]) + r * (x[2][k] - x[1][k]);
                b[k] = w[0] * x[0][k] + w[1] * x[1][k] + w[2] * x[2][k] + w[3] * x[3][k];
            }
            out[i + 3 * j] = dot(br, cross(bs, sub(x[4], b)));
        }
    }
    out
}

/// A reference domain whose Bernstein coefficients can be split.
trait Domain {
    /// Number of coefficients.
    const N: usize;
    /// Number of children of one split.
    const CHILDREN: usize;
    /// Coefficients that are values at the domain's corners.
    const CORNERS: &'static [usize];
    /// Splits `b` into its children.
    fn split(b: &[f64; MAX_COEFFS], out: &mut [[f64; MAX_COEFFS]; 8]);
}

/// de Casteljau at 1/2 of a quadratic along `stride`: (left, right) for
/// coefficients at `base`.
#[inline(always)]
fn split_axis(
    src: &[f64; MAX_COEFFS],
    n: usize,
    stride: usize,
    lo: &mut [f64; MAX_COEFFS],
    hi: &mut [f64; MAX_COEFFS],
) {
    for base in 0..n {
        if !(base / stride).is_multiple_of(3) {
            continue;
        }
        let (b0, b1, b2) = (src[base], src[base + stride], src[base + 2 * stride]);
        let (l1, r1) = (0.5 * (b0 + b1), 0.5 * (b1 + b2));
        let m = 0.5 * (l1 + r1);
        lo[base] = b0;
        lo[base + stride] = l1;
        lo[base + 2 * stride] = m;
        hi[base] = m;
        hi[base + stride] = r1;
        hi[base + 2 * stride] = b2;
    }
}

struct Cube;
impl Domain for Cube {
    const N: usize = 27;
    const CHILDREN: usize = 8;
    const CORNERS: &'static [usize] = &[0, 2, 6, 8, 18, 20, 24, 26];
    fn split(b: &[f64; MAX_COEFFS], out: &mut [[f64; MAX_COEFFS]; 8]) {
        let mut r = [[0.0; MAX_COEFFS]; 2];
        let [r0, r1] = &mut r;
        split_axis(b, 27, 1, r0, r1);
        let mut s = [[0.0; MAX_COEFFS]; 4];
        for (i, src) in r.iter().enumerate() {
            let (a, rest) = s[2 * i..].split_at_mut(1);
            split_axis(src, 27, 3, &mut a[0], &mut rest[0]);
        }
        for (i, src) in s.iter().enumerate() {
            let (a, rest) = out[2 * i..].split_at_mut(1);
            split_axis(src, 27, 9, &mut a[0], &mut rest[0]);
        }
    }
}

struct Square;
impl Domain for Square {
    const N: usize = 9;
    const CHILDREN: usize = 4;
    const CORNERS: &'static [usize] = &[0, 2, 6, 8];
    fn split(b: &[f64; MAX_COEFFS], out: &mut [[f64; MAX_COEFFS]; 8]) {
        let mut r = [[0.0; MAX_COEFFS]; 2];
        let [r0, r1] = &mut r;
        split_axis(b, 9, 1, r0, r1);
        for (i, src) in r.iter().enumerate() {
            let (a, rest) = out[2 * i..].split_at_mut(1);
            split_axis(src, 9, 3, &mut a[0], &mut rest[0]);
        }
    }
}

struct Prism;
impl Domain for Prism {
    const N: usize = 9;
    const CHILDREN: usize = 8;
    const CORNERS: &'static [usize] = &[0, 2, 3, 5, 6, 8];
    fn split(b: &[f64; MAX_COEFFS], out: &mut [[f64; MAX_COEFFS]; 8]) {
        // Triangle: linear, 4 children by midpoints; each vertex carries a quadratic in t.
        let row = |v: usize| [b[3 * v], b[3 * v + 1], b[3 * v + 2]];
        let avg = |p: [f64; 3], q: [f64; 3]| [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * (p[2] + q[2])];
        let (v0, v1, v2) = (row(0), row(1), row(2));
        let (m01, m12, m20) = (avg(v0, v1), avg(v1, v2), avg(v2, v0));
        let tris = [[v0, m01, m20], [m01, v1, m12], [m20, m12, v2], [m12, m20, m01]];
        for (c, tri) in tris.iter().enumerate() {
            for (v, q) in tri.iter().enumerate() {
                let (l1, r1) = (0.5 * (q[0] + q[1]), 0.5 * (q[1] + q[2]));
                let m = 0.5 * (l1 + r1);
                out[2 * c][3 * v..3 * v + 3].copy_from_slice(&[q[0], l1, m]);
                out[2 * c + 1][3 * v..3 * v + 3].copy_from_slice(&[m, r1, q[2]]);
            }
        }
    }
}

struct State {
    lower: f64,
    upper: f64,
    subdivisions: usize,
    undecided: bool,
    invalid: bool,
}

fn run<D: Domain>(coeffs: &[f64], upper: f64, params: &CertifyParams) -> Certificate {
    let mut b = [0.0; MAX_COEFFS];
    b[..D::N].copy_from_slice(&coeffs[..D::N]);
    let min = min_of(&b[..D::N]);
    if upper.is_nan() || min.is_nan() {
        return Certificate {
            validity: Validity::Invalid,
            lower: f64::NAN,
            upper: f64::NAN,
            subdivisions: 0,
        };
    }
    if upper <= 0.0 {
        return Certificate { validity: Validity::Invalid, lower: min, upper, subdivisions: 0 };
    }
    if min > 0.0 {
        return Certificate { validity: Validity::Valid, lower: min, upper, subdivisions: 0 };
    }
    let mut st = State { lower: f64::INFINITY, upper, subdivisions: 0, undecided: false, invalid: false };
    refine::<D>(&b, 0, params, &mut st);
    let validity = if st.invalid {
        Validity::Invalid
    } else if st.undecided {
        Validity::Undecided
    } else {
        Validity::Valid
    };
    Certificate { validity, lower: st.lower.min(st.upper), upper: st.upper, subdivisions: st.subdivisions }
}

fn refine<D: Domain>(b: &[f64; MAX_COEFFS], depth: usize, params: &CertifyParams, st: &mut State) {
    if st.invalid {
        return;
    }
    if depth >= params.max_depth || st.subdivisions >= params.max_subdivisions {
        st.undecided = true;
        st.lower = st.lower.min(min_of(&b[..D::N]));
        return;
    }
    st.subdivisions += 1;
    let mut kids = [[0.0; MAX_COEFFS]; 8];
    D::split(b, &mut kids);
    for kid in &kids[..D::CHILDREN] {
        let corner_min = D::CORNERS.iter().map(|&i| kid[i]).fold(f64::INFINITY, f64::min);
        st.upper = st.upper.min(corner_min);
        if corner_min <= 0.0 {
            st.invalid = true;
            st.lower = st.lower.min(min_of(&kid[..D::N]));
            return;
        }
        let m = min_of(&kid[..D::N]);
        if m > 0.0 {
            st.lower = st.lower.min(m);
        } else {
            refine::<D>(kid, depth + 1, params, st);
            if st.invalid {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::reference_nodes;

    fn unit(kind: CellType) -> Vec<[f64; 3]> {
        reference_nodes(kind).to_vec()
    }

    #[test]
    fn fast_values_match_det_j() {
        let mut x = unit(CellType::Hex8);
        for (i, p) in x.iter_mut().enumerate() {
            p[0] += 0.1 * (i as f64).sin();
            p[1] += 0.2 * (i as f64 * 1.7).cos();
            p[2] -= 0.15 * (i as f64 * 0.3).sin();
        }
        let v = hex8_values(&x);
        for (i, p) in HEX_GRID.iter().enumerate() {
            assert!((v[i] - det_j(CellType::Hex8, &x, *p)).abs() < 1e-13);
        }
        let w: Vec<[f64; 3]> = x[..6].to_vec();
        let v = wedge6_values(&w);
        for (i, p) in WEDGE_GRID.iter().enumerate() {
            assert!((v[i] - det_j(CellType::Wedge6, &w, *p)).abs() < 1e-13);
        }
        let y: Vec<[f64; 3]> = x[..5].to_vec();
        let v = pyramid5_values(&y);
        for (i, p) in PYR_GRID.iter().enumerate() {
            assert!((v[i] - det_j(CellType::Pyramid5, &y, *p)).abs() < 1e-13);
        }
    }

    #[test]
    fn reference_elements_are_valid_with_exact_bounds() {
        for kind in [CellType::Tet4, CellType::Hex8, CellType::Wedge6, CellType::Pyramid5] {
            let c = certify(kind, &unit(kind), &CertifyParams::default());
            assert_eq!(c.validity, Validity::Valid, "{kind}");
            assert!((c.lower - 1.0).abs() < 1e-14 && (c.upper - 1.0).abs() < 1e-14, "{kind}: {c:?}");
            let mut b = Vec::new();
            bernstein_coefficients(kind, &unit(kind), &mut b);
            assert!(b.iter().all(|&v| (v - 1.0).abs() < 1e-14), "{kind}: {b:?}");
        }
    }

    #[test]
    fn hex_negative_inside_with_positive_corners_is_invalid() {
        // Found by random search: every corner detJ >= 0.12, detJ < 0 inside.
        let x = [
            [-0.38, 0.24, 0.31],
            [1.52, 0.63, -0.22],
            [0.36, 0.71, 0.6],
            [-0.45, 0.38, -0.59],
            [-0.59, 0.32, 0.65],
            [0.72, 0.51, 1.42],
            [1.4, 0.66, 0.23],
            [0.16, 1.79, 0.84],
        ];
        let mut corners = [0.0; 8];
        crate::jacobian::corner_det_j(CellType::Hex8, &x, &mut corners);
        assert!(corners.iter().all(|&d| d > 0.1), "{corners:?}");
        assert!(!crate::jacobian::is_irregular(CellType::Hex8, &x));
        let c = certify(CellType::Hex8, &x, &CertifyParams::default());
        assert_eq!(c.validity, Validity::Invalid, "{c:?}");
        assert!(c.upper <= 0.0 && c.lower <= c.upper, "{c:?}");
    }

    #[test]
    fn twisted_hex_needs_subdivision_to_be_proved_valid() {
        // Top face turned 170 degrees: detJ > 0 everywhere (min 0.0076 on the
        // axis at t = 1/2), but some Bernstein coefficients are negative.
        let mut x = unit(CellType::Hex8);
        let a = 170f64.to_radians();
        for p in &mut x[4..] {
            let (u, v) = (p[0] - 0.5, p[1] - 0.5);
            p[0] = 0.5 + u * a.cos() - v * a.sin();
            p[1] = 0.5 + u * a.sin() + v * a.cos();
        }
        let mut b = Vec::new();
        bernstein_coefficients(CellType::Hex8, &x, &mut b);
        assert!(b.iter().any(|&v| v < 0.0));
        let c = certify(CellType::Hex8, &x, &CertifyParams::default());
        assert_eq!(c.validity, Validity::Valid, "{c:?}");
        assert!(c.subdivisions >= 1 && c.lower > 0.0 && c.lower <= c.upper);
        // The true minimum (1 - t + t cos a)^2 + (t sin a)^2 at t = 1/2.
        let want = ((1.0 + a.cos()) / 2.0).powi(2) + (a.sin() / 2.0).powi(2);
        assert!((det_j(CellType::Hex8, &x, [0.5, 0.5, 0.5]) - want).abs() < 1e-12);
        assert!(c.upper >= want - 1e-12);
        let capped = certify(CellType::Hex8, &x, &CertifyParams { max_depth: 0, ..Default::default() });
        assert_eq!(capped.validity, Validity::Undecided);
        assert!(capped.lower < 0.0);
    }

    #[test]
    fn gradients_match_finite_differences() {
        let mut x = unit(CellType::Hex8);
        x[6] = [1.3, 1.1, 0.9];
        x[1] = [1.1, -0.1, 0.05];
        for kind in [CellType::Tet4, CellType::Hex8, CellType::Wedge6, CellType::Pyramid5] {
            let xs: Vec<[f64; 3]> = x[..kind.node_count()].to_vec();
            let (mut c, mut g) = (Vec::new(), Vec::new());
            bernstein_gradients(kind, &xs, &mut c, &mut g);
            let mut b = Vec::new();
            bernstein_coefficients(kind, &xs, &mut b);
            assert_eq!(b.len(), c.len());
            for (u, v) in b.iter().zip(&c) {
                assert!((u - v).abs() < 1e-13);
            }
            let h = 1e-6;
            for j in 0..kind.node_count() {
                for k in 0..3 {
                    let (mut xp, mut xm) = (xs.clone(), xs.clone());
                    xp[j][k] += h;
                    xm[j][k] -= h;
                    let (mut bp, mut bm) = (Vec::new(), Vec::new());
                    bernstein_coefficients(kind, &xp, &mut bp);
                    bernstein_coefficients(kind, &xm, &mut bm);
                    for q in 0..b.len() {
                        let fd = (bp[q] - bm[q]) / (2.0 * h);
                        assert!((fd - g[q][j][k]).abs() < 1e-7, "{kind} coeff {q} node {j} axis {k}");
                    }
                }
            }
        }
    }
}
