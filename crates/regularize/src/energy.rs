//! The χ-regularised foldover-free energy of Garanzha et al. (2021) over the
//! corner tets of each element, plus the same barrier on the Bernstein
//! coefficients of detJ, whose positivity certifies the element.
//!
//! For a corner tet with physical edge matrix `D` and rest edge matrix `R`,
//! `J = D R⁻¹`, `d = det J` and
//! `E = tr(JᵀJ) / χ(d, ε)^{2/3} + λ (d² + 1) / χ(d, ε)` with
//! `χ(d, ε) = (d + sqrt(ε² + d²)) / 2`. A Bernstein coefficient `b`,
//! normalised by the rest element's mean coefficient to `β`, adds
//! `μ (β² + 1) / χ(β, ε)`. See docs/regularization.md.

use meshmatch_mesh::CellType;

use crate::bernstein;
use crate::corner_tets::{Mat3, corner_tets, cross, det, edge_matrix, inverse, mean_edge, mul};

/// Weight of the volume term of a corner tet.
const LAMBDA: f64 = 0.5;
/// Weight of the barrier on the Bernstein coefficients (per element).
const MU: f64 = 1.0;

/// The rest data of one element.
#[derive(Clone, Debug)]
pub(crate) struct RestElement {
    /// Kind of the element.
    pub kind: CellType,
    /// Inverse rest edge matrix of each corner tet (scaled to the current size).
    pub tet_inv: [Mat3; 8],
    /// 1 / (mean rest Bernstein coefficient), scaled to the current size.
    pub bern_scale: f64,
}

impl RestElement {
    /// Rest data from a rest shape, scaled so its mean edge matches `current`'s.
    ///
    /// Returns `None` when the rest shape is degenerate or inverted.
    pub(crate) fn new(kind: CellType, rest: &[[f64; 3]], current: &[[f64; 3]]) -> Option<Self> {
        let tets = corner_tets(kind)?;
        let l_rest = mean_edge(kind, rest);
        let l_cur = mean_edge(kind, current);
        if !(l_rest > 0.0 && l_cur > 0.0 && l_rest.is_finite() && l_cur.is_finite()) {
            return None;
        }
        let s = l_cur / l_rest;
        let mut tet_inv = [[[0.0; 3]; 3]; 8];
        for (inv, t) in tet_inv.iter_mut().zip(tets) {
            let mut r = edge_matrix(rest, t);
            if det(&r) <= 0.0 {
                return None;
            }
            for c in &mut r {
                for v in c.iter_mut() {
                    *v *= s;
                }
            }
            *inv = inverse(&r)?;
        }
        let mut b = [0.0; bernstein::MAX_POINTS];
        let m = bernstein::coefficients(kind, rest, &mut b);
        let coeffs = &b[..m];
        let mean = coeffs.iter().sum::<f64>() / m.max(1) as f64;
        if coeffs.iter().any(|&c| c <= 0.0) || mean <= 0.0 {
            return None;
        }
        Some(RestElement { kind, tet_inv, bern_scale: 1.0 / (mean * s * s * s) })
    }
}

/// χ(d, ε) and its derivative, in a form stable for d < 0.
pub(crate) fn chi(d: f64, eps: f64) -> (f64, f64) {
    let r = (eps * eps + d * d).sqrt();
    let c = if d >= 0.0 { 0.5 * (d + r) } else { 0.5 * eps * eps / (r - d) };
    let dc = if r > 0.0 { 0.5 * (1.0 + d / r) } else { 0.5 };
    (c, dc)
}

/// Cube root of `x`, for `x > 0` (χ is positive): a bit-level first guess
/// (about 3% off) and three Halley steps (the error cubes each time), to a
/// few ulp; libm's `cbrt` is the fallback outside the normal range. Five
/// times cheaper than libm's (callgrind), and as deterministic.
#[inline]
pub(crate) fn cbrt(x: f64) -> f64 {
    if !(1e-290..=1e290).contains(&x) {
        return x.cbrt();
    }
    let mut y = f64::from_bits(x.to_bits() / 3 + 0x2a9f_7893_782d_a1ce);
    for _ in 0..3 {
        let y3 = y * y * y;
        y *= (y3 + 2.0 * x) / (2.0 * y3 + x);
    }
    y
}

/// The quality-deficit penalty `w Σ_c max(0, goal - q_c)²` over the corner
/// tets `c` of an element, `q_c = det(e₁, e₂, e₃) / (|e₁| |e₂| |e₃|)` the
/// corner's scaled Jacobian, times `2/√3` for wedge6 (then the min over the
/// corners is Verdict's scaled Jacobian for hex8 and wedge6, as
/// `meshmatch_mesh::quality` computes it; a close stand-in for tet4 and
/// pyramid5); adds its gradient to `grad` (per node) and returns it. Only
/// corners below `goal` contribute, so it acts on the worst corners alone.
pub(crate) fn quality_deficit(
    kind: CellType,
    xyz: &[[f64; 3]],
    goal: f64,
    w: f64,
    grad: &mut [[f64; 3]],
) -> f64 {
    let tets = corner_tets(kind).expect("rest elements exist only for linear kinds");
    let norm = if kind == CellType::Wedge6 { 2.0 / 3f64.sqrt() } else { 1.0 };
    let mut sum = 0.0;
    for t in tets {
        let e = edge_matrix(xyz, t);
        let l2 = e.map(|v| v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        let l = l2[0].sqrt() * l2[1].sqrt() * l2[2].sqrt() / norm;
        if l.is_nan() || l <= 0.0 {
            continue;
        }
        let c = [cross(e[1], e[2]), cross(e[2], e[0]), cross(e[0], e[1])];
        let q = (e[0][0] * c[0][0] + e[0][1] * c[0][1] + e[0][2] * c[0][2]) / l;
        if q.is_nan() || q >= goal {
            continue;
        }
        let s = goal - q;
        sum += w * s * s;
        // dq/de_i = c_i / l - q e_i / |e_i|²; d penalty / dq = -2 w s.
        let dp = -2.0 * w * s;
        let mut base = [0.0; 3];
        for i in 0..3 {
            let node = &mut grad[t[i + 1]];
            for r in 0..3 {
                let g = dp * (c[i][r] / l - q * e[i][r] / l2[i]);
                node[r] += g;
                base[r] += g;
            }
        }
        for r in 0..3 {
            grad[t[0]][r] -= base[r];
        }
    }
    sum
}

/// Smallest normalised Bernstein coefficient of an element.
pub(crate) fn min_bernstein(rest: &RestElement, xyz: &[[f64; 3]]) -> f64 {
    let mut b = [0.0; bernstein::MAX_POINTS];
    let n = bernstein::coefficients(rest.kind, xyz, &mut b);
    b[..n].iter().fold(f64::INFINITY, |m, &c| m.min(c * rest.bern_scale))
}

/// The min normalised det over the corner tets, and over the Bernstein
/// coefficients when `bernstein` is set.
pub(crate) fn min_det(rest: &RestElement, xyz: &[[f64; 3]], bernstein: bool) -> f64 {
    let tets = corner_tets(rest.kind).expect("rest elements exist only for linear kinds");
    let mut m = f64::INFINITY;
    for (t, rinv) in tets.iter().zip(&rest.tet_inv) {
        m = m.min(det(&mul(&edge_matrix(xyz, t), rinv)));
    }
    if bernstein { m.min(min_bernstein(rest, xyz)) } else { m }
}

/// Energy of one element, adding its gradient to `grad` (per node); the
/// Bernstein barrier only when `bernstein` is set.
///
/// Returns `(energy, min normalised det)` over corner tets and Bernstein
/// coefficients.
pub(crate) fn element_energy(
    rest: &RestElement,
    xyz: &[[f64; 3]],
    eps: f64,
    bernstein: bool,
    grad: &mut [[f64; 3]],
) -> (f64, f64) {
    let tets = corner_tets(rest.kind).expect("rest elements exist only for linear kinds");
    let wt = 1.0 / tets.len() as f64;
    let mut energy = 0.0;
    let mut dmin = f64::INFINITY;
    for (t, rinv) in tets.iter().zip(&rest.tet_inv) {
        let j = mul(&edge_matrix(xyz, t), rinv);
        // Cofactor columns: d det / d J column i = cross(J_{i+1}, J_{i+2}).
        let b = [cross(j[1], j[2]), cross(j[2], j[0]), cross(j[0], j[1])];
        let d = j[0][0] * b[0][0] + j[0][1] * b[0][1] + j[0][2] * b[0][2];
        dmin = dmin.min(d);
        let (c, dc) = chi(d, eps);
        let c13 = cbrt(c);
        let inv_c23 = 1.0 / (c13 * c13);
        let inv_c = 1.0 / c;
        let tr = j.iter().map(|col| col[0] * col[0] + col[1] * col[1] + col[2] * col[2]).sum::<f64>();
        let f = tr * inv_c23;
        let g = (d * d + 1.0) * inv_c;
        energy += wt * (f + LAMBDA * g);
        // dE/dJ = 2 J / χ^{2/3} - (1/χ)(2/3 f χ' - 2 λ d + λ g χ') cof(J)
        let k = (2.0 / 3.0 * f * dc - 2.0 * LAMBDA * d + LAMBDA * g * dc) * inv_c;
        let (a2, kw) = (wt * 2.0 * inv_c23, wt * k);
        let mut gj: Mat3 = [[0.0; 3]; 3];
        for i in 0..3 {
            for r in 0..3 {
                gj[i][r] = a2 * j[i][r] - kw * b[i][r];
            }
        }
        // J = D R⁻¹, so dE/dD column m = Σ_i gj_i R⁻¹[i][m].
        let mut base = [0.0; 3];
        for m in 0..3 {
            let (w0, w1, w2) = (rinv[0][m], rinv[1][m], rinv[2][m]);
            let gd = [
                gj[0][0] * w0 + gj[1][0] * w1 + gj[2][0] * w2,
                gj[0][1] * w0 + gj[1][1] * w1 + gj[2][1] * w2,
                gj[0][2] * w0 + gj[1][2] * w1 + gj[2][2] * w2,
            ];
            let node = &mut grad[t[m + 1]];
            for r in 0..3 {
                node[r] += gd[r];
                base[r] += gd[r];
            }
        }
        let corner = &mut grad[t[0]];
        for r in 0..3 {
            corner[r] -= base[r];
        }
    }
    if bernstein {
        let wb = MU / bernstein::coefficient_count(rest.kind) as f64;
        let scale = rest.bern_scale;
        let (e, bmin) = bernstein::accumulate(
            rest.kind,
            xyz,
            |c| {
                let b = c * scale;
                let (x, dx) = chi(b, eps);
                let g = (b * b + 1.0) / x;
                (wb * g, wb * (2.0 * b - g * dx) / x * scale)
            },
            grad,
        );
        energy += e;
        dmin = dmin.min(bmin * scale);
    }
    (energy, dmin)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corner_tets::{ideal_shape, perturbed};

    #[test]
    fn gradient_matches_finite_differences() {
        for kind in [CellType::Tet4, CellType::Pyramid5, CellType::Wedge6, CellType::Hex8] {
            let rest = RestElement::new(kind, ideal_shape(kind), ideal_shape(kind)).unwrap();
            let mut x = perturbed(kind, 0.13);
            // Fold one node through its neighbours so that some dets are negative.
            x[0][2] += 0.9;
            for eps in [1e-1, 1e-3] {
                let mut g = vec![[0.0; 3]; x.len()];
                let (e0, _) = element_energy(&rest, &x, eps, true, &mut g);
                for n in 0..x.len() {
                    for r in 0..3 {
                        let h = 1e-6;
                        let mut xp = x.clone();
                        xp[n][r] += h;
                        let mut xm = x.clone();
                        xm[n][r] -= h;
                        let mut dummy = vec![[0.0; 3]; x.len()];
                        let (ep, _) = element_energy(&rest, &xp, eps, true, &mut dummy);
                        let (em, _) = element_energy(&rest, &xm, eps, true, &mut dummy);
                        let fd = (ep - em) / (2.0 * h);
                        let tol = 1e-5 * (1.0 + fd.abs().max(e0.abs()));
                        assert!(
                            (fd - g[n][r]).abs() < tol,
                            "{kind} eps {eps} node {n} dim {r}: fd {fd} vs {}",
                            g[n][r]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn quality_deficit_gradient_matches_finite_differences_and_the_mesh_crates_quality() {
        for kind in [CellType::Tet4, CellType::Pyramid5, CellType::Wedge6, CellType::Hex8] {
            let mut x = perturbed(kind, 0.13);
            x[0][2] += 0.3;
            let q = meshmatch_mesh::quality::scaled_jacobian(kind, &x);
            let mut g = vec![[0.0; 3]; x.len()];
            // The corners' min is the mesh crate's scaled Jacobian (its pyramid5
            // and tet4 definitions differ): the penalty is zero at goals up to it.
            if matches!(kind, CellType::Hex8 | CellType::Wedge6) {
                assert_eq!(quality_deficit(kind, &x, q - 1e-9, 3.0, &mut g), 0.0, "{kind}: q {q}");
                assert!(quality_deficit(kind, &x, q + 1e-6, 3.0, &mut g) > 0.0, "{kind}: q {q}");
            }
            let goal = q + 0.3;
            let mut g = vec![[0.0; 3]; x.len()];
            let p0 = quality_deficit(kind, &x, goal, 3.0, &mut g);
            assert!(p0 > 0.0, "{kind}");
            for n in 0..x.len() {
                for r in 0..3 {
                    let h = 1e-6;
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[n][r] += h;
                    xm[n][r] -= h;
                    let mut dummy = vec![[0.0; 3]; x.len()];
                    let fd = (quality_deficit(kind, &xp, goal, 3.0, &mut dummy)
                        - quality_deficit(kind, &xm, goal, 3.0, &mut dummy))
                        / (2.0 * h);
                    assert!(
                        (fd - g[n][r]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "{kind} node {n}: {fd} vs {}",
                        g[n][r]
                    );
                }
            }
        }
    }

    #[test]
    fn the_rest_shape_has_unit_dets() {
        for kind in [CellType::Tet4, CellType::Wedge6, CellType::Hex8] {
            let rest = RestElement::new(kind, ideal_shape(kind), ideal_shape(kind)).unwrap();
            let mut g = vec![[0.0; 3]; kind.node_count()];
            let (_, dmin) = element_energy(&rest, ideal_shape(kind), 1e-10, true, &mut g);
            assert!((dmin - 1.0).abs() < 1e-9, "{kind}: {dmin}");
        }
    }

    #[test]
    fn cbrt_matches_libm() {
        let mut x = 1e-300;
        while x < 1e300 {
            for m in [1.0, 1.37, 2.9, 7.77] {
                let v = x * m;
                let (got, want) = (cbrt(v), v.cbrt());
                assert!((got - want).abs() <= 4.0 * f64::EPSILON * want, "{v}: {got} vs {want}");
            }
            x *= 13.0;
        }
        assert_eq!(cbrt(0.0), 0.0);
        assert!((cbrt(8.0) - 2.0).abs() <= 4.0 * f64::EPSILON);
    }

    #[test]
    fn chi_is_stable_for_negative_values() {
        let (c, dc) = chi(-1e6, 1e-10);
        assert!(c > 0.0 && c.is_finite() && dc >= 0.0);
        let (c, _) = chi(2.0, 0.0);
        assert_eq!(c, 2.0);
    }
}
