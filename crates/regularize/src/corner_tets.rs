//! Corner tetrahedra of the linear kinds, small 3x3 algebra, and ideal shapes.
//!
//! The corner tet of corner `i` is `(i, a, b, c)` where `a, b, c` are the
//! corner's neighbours along the three reference directions, ordered so that
//! `det(x_a - x_i, x_b - x_i, x_c - x_i) > 0` on a valid element. For the
//! linear kinds this determinant is the corner Jacobian up to a constant
//! factor of the kind.

use meshmatch_mesh::CellType;

/// A 3x3 matrix stored by columns.
pub(crate) type Mat3 = [[f64; 3]; 3];

const HEX: &[[usize; 4]] = &[
    [0, 1, 3, 4],
    [1, 2, 0, 5],
    [2, 3, 1, 6],
    [3, 0, 2, 7],
    [4, 7, 5, 0],
    [5, 4, 6, 1],
    [6, 5, 7, 2],
    [7, 6, 4, 3],
];
const WEDGE: &[[usize; 4]] =
    &[[0, 1, 2, 3], [1, 2, 0, 4], [2, 0, 1, 5], [3, 5, 4, 0], [4, 3, 5, 1], [5, 4, 3, 2]];
const TET: &[[usize; 4]] = &[[0, 1, 2, 3]];
const PYRAMID: &[[usize; 4]] = &[[0, 1, 3, 4], [1, 2, 0, 4], [2, 3, 1, 4], [3, 0, 2, 4]];

/// The corner tets `(corner, a, b, c)` of a linear kind; `None` for quadratic kinds.
pub(crate) fn corner_tets(kind: CellType) -> Option<&'static [[usize; 4]]> {
    match kind {
        CellType::Hex8 => Some(HEX),
        CellType::Wedge6 => Some(WEDGE),
        CellType::Tet4 => Some(TET),
        CellType::Pyramid5 => Some(PYRAMID),
        _ => None,
    }
}

/// A well-shaped element of the kind with unit edges (regular tet,
/// equilateral prism, cube, pyramid with equilateral triangles).
pub(crate) fn ideal_shape(kind: CellType) -> &'static [[f64; 3]] {
    const S3: f64 = 0.866_025_403_784_438_6; // sqrt(3)/2
    const H: f64 = std::f64::consts::FRAC_1_SQRT_2;
    const TH: f64 = 0.816_496_580_927_726; // sqrt(2/3)
    match kind {
        CellType::Hex8 => &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
            [0.0, 1.0, 1.0],
        ],
        CellType::Wedge6 => &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.5, S3, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [0.5, S3, 1.0],
        ],
        CellType::Pyramid5 => {
            &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, H]]
        }
        _ => &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, S3, 0.0], [0.5, S3 / 3.0, TH]],
    }
}

/// The ideal shape of the kind with its nodes moved by smooth offsets of
/// about `a` (a fixed, valid but irregular test element).
#[cfg(test)]
pub(crate) fn perturbed(kind: CellType, a: f64) -> Vec<[f64; 3]> {
    ideal_shape(kind)
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let s = i as f64;
            [
                p[0] + a * (s * 1.7).sin(),
                p[1] + (a - 0.02) * (s * 2.3).cos(),
                p[2] - (a - 0.04) * (s * 0.7).sin(),
            ]
        })
        .collect()
}

/// Edge matrix `[x_a - x_i, x_b - x_i, x_c - x_i]` of a corner tet.
#[inline(always)]
pub(crate) fn edge_matrix(xyz: &[[f64; 3]], t: &[usize; 4]) -> Mat3 {
    let o = xyz[t[0]];
    [sub(xyz[t[1]], o), sub(xyz[t[2]], o), sub(xyz[t[3]], o)]
}

/// Determinant of a matrix given by columns.
pub(crate) fn det(m: &Mat3) -> f64 {
    dot(m[0], cross(m[1], m[2]))
}

/// Inverse of a matrix given by columns, or `None` when singular.
pub(crate) fn inverse(m: &Mat3) -> Option<Mat3> {
    let d = det(m);
    if d.abs() < f64::MIN_POSITIVE || !d.is_finite() {
        return None;
    }
    // Rows of the inverse are the cofactor vectors divided by det.
    let r0 = scale(cross(m[1], m[2]), 1.0 / d);
    let r1 = scale(cross(m[2], m[0]), 1.0 / d);
    let r2 = scale(cross(m[0], m[1]), 1.0 / d);
    Some([[r0[0], r1[0], r2[0]], [r0[1], r1[1], r2[1]], [r0[2], r1[2], r2[2]]])
}

/// Product `a * b` of matrices given by columns.
#[inline(always)]
pub(crate) fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (j, col) in out.iter_mut().enumerate() {
        for (i, v) in col.iter_mut().enumerate() {
            *v = a[0][i] * b[j][0] + a[1][i] * b[j][1] + a[2][i] * b[j][2];
        }
    }
    out
}

/// `a - b`.
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a + b`.
pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `s a`.
pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Dot product.
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product.
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Euclidean norm.
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Mean edge length of an element.
pub(crate) fn mean_edge(kind: CellType, xyz: &[[f64; 3]]) -> f64 {
    let edges = kind.edges();
    edges.iter().map(|e| norm(sub(xyz[e[1]], xyz[e[0]]))).sum::<f64>() / edges.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_shapes_have_positive_corner_tets_and_unit_edges() {
        for kind in [CellType::Tet4, CellType::Pyramid5, CellType::Wedge6, CellType::Hex8] {
            let xyz = ideal_shape(kind);
            assert_eq!(xyz.len(), kind.node_count());
            for t in corner_tets(kind).unwrap() {
                let d = det(&edge_matrix(xyz, t));
                assert!(d > 0.1, "{kind} corner {}: det {d}", t[0]);
            }
            for e in kind.edges() {
                let l = norm(sub(xyz[e[1]], xyz[e[0]]));
                assert!((l - 1.0).abs() < 1e-12, "{kind} edge {e:?}: length {l}");
            }
        }
    }

    #[test]
    fn corner_tets_use_edges_of_the_element() {
        for kind in [CellType::Tet4, CellType::Pyramid5, CellType::Wedge6, CellType::Hex8] {
            let edges = kind.edges();
            for t in corner_tets(kind).unwrap() {
                for &n in &t[1..] {
                    let on_edge =
                        edges.iter().any(|e| (e[0] == t[0] && e[1] == n) || (e[1] == t[0] && e[0] == n));
                    assert!(on_edge, "{kind}: ({}, {n}) is not an edge", t[0]);
                }
            }
        }
    }

    #[test]
    fn inverse_times_matrix_is_identity() {
        let m = [[2.0, 0.5, 0.1], [0.3, 1.5, -0.2], [0.0, 0.4, 3.0]];
        let p = mul(&m, &inverse(&m).unwrap());
        for (j, col) in p.iter().enumerate() {
            for (i, v) in col.iter().enumerate() {
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(inverse(&[[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).is_none());
    }
}
