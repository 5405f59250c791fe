//! The Bernstein coefficients of detJ of the linear kinds, with the
//! gradient of a function of them by the adjoint of the (linear) Lagrange →
//! Bernstein transform: one pass for the values, one for the gradient, no
//! per-coefficient gradient is ever stored.
//!
//! The coefficients equal those of `meshmatch_mesh::certify` (same points,
//! same transform); a unit test checks it.

use std::sync::OnceLock;

use meshmatch_mesh::{CellType, MAX_NODES, shape};

use crate::corner_tets::cross;

/// Largest number of Lagrange points (hex8).
pub(crate) const MAX_POINTS: usize = 27;
/// Largest number of nodes of a linear kind.
const MAX_LINEAR: usize = 8;

/// Shape-function derivatives of one kind at its Lagrange points.
struct Table {
    points: usize,
    nodes: usize,
    /// `dn[p][j]` = dN_j/d(r,s,t) at point p.
    dn: [[[f64; 3]; MAX_LINEAR]; MAX_POINTS],
}

fn lagrange_points(kind: CellType) -> Vec<[f64; 3]> {
    match kind {
        CellType::Hex8 => (0..27)
            .map(|i| [(i % 3) as f64 * 0.5, ((i / 3) % 3) as f64 * 0.5, (i / 9) as f64 * 0.5])
            .collect(),
        CellType::Wedge6 => {
            let tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
            (0..9).map(|i| [tri[i / 3][0], tri[i / 3][1], (i % 3) as f64 * 0.5]).collect()
        }
        CellType::Pyramid5 => (0..9).map(|i| [(i % 3) as f64 * 0.5, (i / 3) as f64 * 0.5, 0.0]).collect(),
        _ => vec![[0.25, 0.25, 0.25]],
    }
}

fn table(kind: CellType) -> &'static Table {
    static TABLES: [OnceLock<Table>; 4] =
        [OnceLock::new(), OnceLock::new(), OnceLock::new(), OnceLock::new()];
    let slot = match kind {
        CellType::Hex8 => 0,
        CellType::Wedge6 => 1,
        CellType::Pyramid5 => 2,
        _ => 3,
    };
    TABLES[slot].get_or_init(|| {
        let pts = lagrange_points(kind);
        let mut t =
            Table { points: pts.len(), nodes: kind.node_count(), dn: [[[0.0; 3]; MAX_LINEAR]; MAX_POINTS] };
        for (p, &rst) in pts.iter().enumerate() {
            let (mut n, mut dn) = ([0.0; MAX_NODES], [[0.0; 3]; MAX_NODES]);
            shape::shape_functions(kind, rst, &mut n, &mut dn);
            t.dn[p][..t.nodes].copy_from_slice(&dn[..t.nodes]);
        }
        t
    })
}

/// The lines `(start, stride)` of a degree-2 grid along which the 1-D transform runs.
const HEX_LINES: [(usize, usize); 27] = {
    let mut out = [(0, 0); 27];
    let mut n = 0;
    let strides = [1, 3, 9];
    let mut a = 0;
    while a < 3 {
        let stride = strides[a];
        let mut b = 0;
        while b < 27 {
            if (b / stride) % 3 == 0 {
                out[n] = (b, stride);
                n += 1;
            }
            b += 1;
        }
        a += 1;
    }
    out
};
const QUAD_LINES: [(usize, usize); 6] = [(0, 1), (3, 1), (6, 1), (0, 3), (1, 3), (2, 3)];
const WEDGE_LINES: [(usize, usize); 3] = [(0, 1), (3, 1), (6, 1)];

fn lines(kind: CellType) -> &'static [(usize, usize)] {
    match kind {
        CellType::Hex8 => &HEX_LINES,
        CellType::Pyramid5 => &QUAD_LINES,
        CellType::Wedge6 => &WEDGE_LINES,
        _ => &[],
    }
}

/// Lagrange → Bernstein in place (`b1 = 2 f(1/2) - (f0 + f1)/2` along each quadratic direction).
fn forward(kind: CellType, v: &mut [f64]) {
    for &(a, st) in lines(kind) {
        v[a + st] = 2.0 * v[a + st] - 0.5 * (v[a] + v[a + 2 * st]);
    }
}

/// The transpose of [`forward`], in place (the 1-D steps commute, so their order does not matter).
fn adjoint(kind: CellType, v: &mut [f64]) {
    for &(a, st) in lines(kind) {
        let g = v[a + st];
        v[a] -= 0.5 * g;
        v[a + 2 * st] -= 0.5 * g;
        v[a + st] = 2.0 * g;
    }
}

/// detJ and `d detJ / d J[a][b]` (stored `[a][b]`) from the columns of J.
#[inline(always)]
fn det_cof_columns(c: &[[f64; 3]; 3]) -> (f64, [[f64; 3]; 3]) {
    let (k0, k1, k2) = (cross(c[1], c[2]), cross(c[2], c[0]), cross(c[0], c[1]));
    let d = c[0][0] * k0[0] + c[0][1] * k0[1] + c[0][2] * k0[2];
    (d, [[k0[0], k1[0], k2[0]], [k0[1], k1[1], k2[1]], [k0[2], k1[2], k2[2]]])
}

/// J (rows x, y, z; columns r, s, t) at Lagrange point `p`.
#[inline(always)]
fn jacobian(t: &Table, p: usize, xyz: &[[f64; 3]]) -> [[f64; 3]; 3] {
    let mut j = [[0.0; 3]; 3];
    for (x, d) in xyz[..t.nodes].iter().zip(&t.dn[p]) {
        for a in 0..3 {
            for b in 0..3 {
                j[a][b] += x[a] * d[b];
            }
        }
    }
    j
}

#[inline(always)]
fn det_cof(j: &[[f64; 3]; 3]) -> (f64, [[f64; 3]; 3]) {
    let c = [
        [
            j[1][1] * j[2][2] - j[1][2] * j[2][1],
            j[1][2] * j[2][0] - j[1][0] * j[2][2],
            j[1][0] * j[2][1] - j[1][1] * j[2][0],
        ],
        [
            j[0][2] * j[2][1] - j[0][1] * j[2][2],
            j[0][0] * j[2][2] - j[0][2] * j[2][0],
            j[0][1] * j[2][0] - j[0][0] * j[2][1],
        ],
        [
            j[0][1] * j[1][2] - j[0][2] * j[1][1],
            j[0][2] * j[1][0] - j[0][0] * j[1][2],
            j[0][0] * j[1][1] - j[0][1] * j[1][0],
        ],
    ];
    (j[0][0] * c[0][0] + j[0][1] * c[0][1] + j[0][2] * c[0][2], c)
}

/// Number of Bernstein coefficients of detJ of a linear kind.
pub(crate) fn coefficient_count(kind: CellType) -> usize {
    table(kind).points
}

/// The Bernstein coefficients of detJ into `out`; returns their count.
pub(crate) fn coefficients(kind: CellType, xyz: &[[f64; 3]], out: &mut [f64; MAX_POINTS]) -> usize {
    let t = table(kind);
    if kind == CellType::Hex8 {
        let cols = meshmatch_mesh::certify::hex8_jacobian_columns(xyz);
        for (o, c) in out.iter_mut().zip(&cols) {
            *o = c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1])
                + c[0][1] * (c[1][2] * c[2][0] - c[1][0] * c[2][2])
                + c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0]);
        }
    } else {
        for (p, o) in out[..t.points].iter_mut().enumerate() {
            *o = det_cof(&jacobian(t, p, xyz)).0;
        }
    }
    forward(kind, &mut out[..t.points]);
    t.points
}

/// Evaluates `Σ_m φ(b_m)` over the Bernstein coefficients `b_m` of detJ and
/// adds its gradient to `grad` (per node): `phi(b)` returns `(φ(b), φ'(b))`.
/// Returns the sum and the smallest coefficient.
pub(crate) fn accumulate(
    kind: CellType,
    xyz: &[[f64; 3]],
    mut phi: impl FnMut(f64) -> (f64, f64),
    grad: &mut [[f64; 3]],
) -> (f64, f64) {
    let t = table(kind);
    let mut cof = [[[0.0; 3]; 3]; MAX_POINTS];
    let mut b = [0.0; MAX_POINTS];
    if kind == CellType::Hex8 {
        let cols = meshmatch_mesh::certify::hex8_jacobian_columns(xyz);
        for p in 0..27 {
            (b[p], cof[p]) = det_cof_columns(&cols[p]);
        }
    } else {
        for p in 0..t.points {
            (b[p], cof[p]) = det_cof(&jacobian(t, p, xyz));
        }
    }
    forward(kind, &mut b[..t.points]);
    let mut sum = 0.0;
    let mut min = f64::INFINITY;
    for v in &mut b[..t.points] {
        min = min.min(*v);
        let (f, df) = phi(*v);
        sum += f;
        *v = df;
    }
    adjoint(kind, &mut b[..t.points]);
    // d detJ_p / d x_j[a] = Σ_c cof_p[a][c] dN_j/dc.
    for p in 0..t.points {
        let w = b[p];
        if w == 0.0 {
            continue;
        }
        let c = &cof[p];
        for (g, d) in grad[..t.nodes].iter_mut().zip(&t.dn[p]) {
            for a in 0..3 {
                g[a] += w * (c[a][0] * d[0] + c[a][1] * d[1] + c[a][2] * d[2]);
            }
        }
    }
    (sum, min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corner_tets::perturbed;
    use meshmatch_mesh::certify;

    #[test]
    fn coefficients_equal_the_mesh_crates_and_the_gradient_its() {
        for kind in [CellType::Tet4, CellType::Pyramid5, CellType::Wedge6, CellType::Hex8] {
            let x = perturbed(kind, 0.23);
            let (mut want, mut wg) = (Vec::new(), Vec::new());
            certify::bernstein_gradients(kind, &x, &mut want, &mut wg);
            let mut got = [0.0; MAX_POINTS];
            let n = coefficients(kind, &x, &mut got);
            assert_eq!(n, want.len(), "{kind}");
            for (a, b) in got[..n].iter().zip(&want) {
                assert!((a - b).abs() < 1e-12 * (1.0 + b.abs()), "{kind}: {a} vs {b}");
            }
            // φ(b) = b³ + 2b: the adjoint gradient against the stored one.
            let mut g = vec![[0.0; 3]; x.len()];
            let (sum, min) = accumulate(kind, &x, |b| (b * b * b + 2.0 * b, 3.0 * b * b + 2.0), &mut g);
            let want_sum: f64 = want.iter().map(|b| b * b * b + 2.0 * b).sum();
            assert!((sum - want_sum).abs() < 1e-10 * (1.0 + want_sum.abs()), "{kind}");
            let want_min = want.iter().copied().fold(f64::INFINITY, f64::min);
            assert!((min - want_min).abs() < 1e-12 * (1.0 + want_min.abs()), "{kind}: {min} vs {want_min}");
            for (j, gj) in g.iter().enumerate() {
                for a in 0..3 {
                    let w: f64 = want.iter().zip(&wg).map(|(b, gb)| (3.0 * b * b + 2.0) * gb[j][a]).sum();
                    assert!((gj[a] - w).abs() < 1e-10 * (1.0 + w.abs()), "{kind} node {j}: {} vs {w}", gj[a]);
                }
            }
        }
    }
}
