//! Initial alignment: centroid and principal axes with scale from RMS radii, or landmarks (Umeyama).

use crate::Error;
use crate::global::Similarity;
use crate::vec3::*;

/// Centroid and covariance of a point set.
pub(crate) fn moments(points: &[[f64; 3]]) -> ([f64; 3], M3) {
    let n = points.len().max(1) as f64;
    let mut c = [0.0; 3];
    for p in points {
        c = add(c, *p);
    }
    c = scale(c, 1.0 / n);
    let mut cov = [[0.0; 3]; 3];
    for p in points {
        let d = sub(*p, c);
        for i in 0..3 {
            for j in 0..3 {
                cov[i][j] += d[i] * d[j] / n;
            }
        }
    }
    (c, cov)
}

/// Weighted centroid and covariance.
fn weighted_moments(points: &[[f64; 3]], w: &[f64]) -> ([f64; 3], M3) {
    let total: f64 = w.iter().sum::<f64>().max(1e-300);
    let mut c = [0.0; 3];
    for (p, &wi) in points.iter().zip(w) {
        c = add(c, scale(*p, wi / total));
    }
    let mut cov = [[0.0; 3]; 3];
    for (p, &wi) in points.iter().zip(w) {
        let d = sub(*p, c);
        for i in 0..3 {
            for j in 0..3 {
                cov[i][j] += wi * d[i] * d[j] / total;
            }
        }
    }
    (c, cov)
}

/// Weights that undo the sampling density: the points are binned in a grid of cells 1/32 of their
/// bounding-box diagonal, and each occupied cell shares a weight of 1 among its points. A surface
/// sampled densely in one place and sparsely in another then has moments close to its area's.
pub(crate) fn density_weights(points: &[[f64; 3]]) -> Vec<f64> {
    let (lo, hi) = meshmatch_mesh::bounding_box(points);
    let h = norm(sub(hi, lo)) / 32.0;
    if !(h > 0.0 && h.is_finite()) {
        return vec![1.0; points.len()];
    }
    let key = |p: &[f64; 3]| [0, 1, 2].map(|a| ((p[a] - lo[a]) / h).floor() as i64);
    let mut count: std::collections::HashMap<[i64; 3], usize> = std::collections::HashMap::new();
    for p in points {
        *count.entry(key(p)).or_insert(0) += 1;
    }
    points.iter().map(|p| 1.0 / count[&key(p)] as f64).collect()
}

/// The candidate similarities of the principal-axes alignment mapping `atlas` onto `patient`,
/// all about the atlas centroid: the 4 proper sign choices of the axes, and when two principal
/// variances are within 20% of each other (axes ill-defined), every proper axis permutation too.
/// Moments are density-weighted ([`density_weights`]), so the scale (ratio of RMS radii) does not
/// depend on how unevenly the atlas nodes or the patient points sample the surface.
pub(crate) fn principal_axes_candidates(atlas: &[[f64; 3]], patient: &[[f64; 3]]) -> Vec<Similarity> {
    let (ca, cov_a) = weighted_moments(atlas, &density_weights(atlas));
    let (cp, cov_p) = weighted_moments(patient, &density_weights(patient));
    let (la, va) = sym_eigen(&cov_a);
    let (lp, vp) = sym_eigen(&cov_p);
    let ra = (la[0] + la[1] + la[2]).max(1e-300).sqrt();
    let rp = (lp[0] + lp[1] + lp[2]).max(0.0).sqrt();
    let s = rp / ra;
    let close = |l: V3| (0..2).any(|i| l[i + 1] > 0.8 * l[i]);
    let mut perms: Vec<[usize; 3]> = vec![[0, 1, 2]];
    if close(la) || close(lp) {
        perms = vec![[0, 1, 2], [1, 2, 0], [2, 0, 1], [0, 2, 1], [2, 1, 0], [1, 0, 2]];
    }
    let signs = [[1.0, 1.0, 1.0], [-1.0, -1.0, 1.0], [-1.0, 1.0, -1.0], [1.0, -1.0, -1.0]];
    let mut out = Vec::new();
    for perm in &perms {
        for sg in &signs {
            // R maps atlas axis perm[k] onto patient axis k with sign sg[k]: R = Σ sg_k vp_k va_{perm k}ᵀ.
            let mut r = [[0.0; 3]; 3];
            for k in 0..3 {
                for i in 0..3 {
                    for j in 0..3 {
                        r[i][j] += sg[k] * vp[i][k] * va[j][perm[k]];
                    }
                }
            }
            if det(&r) < 0.0 {
                // Make it proper by flipping the least significant axis.
                for k in 2..3 {
                    for i in 0..3 {
                        for j in 0..3 {
                            r[i][j] -= 2.0 * sg[k] * vp[i][k] * va[j][perm[k]];
                        }
                    }
                }
            }
            out.push(Similarity {
                scale: s,
                rotation: rotation_vector(&r),
                translation: sub(cp, ca),
                center: ca,
            });
        }
    }
    out
}

/// Umeyama's least-squares similarity mapping landmarks `a` onto `b` (at least 3, not collinear).
pub fn umeyama(a: &[[f64; 3]], b: &[[f64; 3]]) -> Result<Similarity, Error> {
    if a.len() != b.len() {
        return Err(Error::Invalid(format!("{} atlas landmarks but {} patient landmarks", a.len(), b.len())));
    }
    if a.len() < 3 {
        return Err(Error::Invalid(format!("{} landmarks given, at least 3 are needed", a.len())));
    }
    if !a.iter().chain(b).all(|p| p.iter().all(|c| c.is_finite())) {
        return Err(Error::Invalid("a landmark has a non-finite coordinate".into()));
    }
    let (ca, cov_a) = moments(a);
    let (cb, _) = moments(b);
    let n = a.len() as f64;
    let mut sigma = [[0.0; 3]; 3];
    for (p, q) in a.iter().zip(b) {
        let (dp, dq) = (sub(*p, ca), sub(*q, cb));
        for i in 0..3 {
            for j in 0..3 {
                sigma[i][j] += dq[i] * dp[j] / n;
            }
        }
    }
    let (u, d, v) = svd(&sigma);
    let var_a = cov_a[0][0] + cov_a[1][1] + cov_a[2][2];
    if var_a <= 0.0 || d[1] <= 1e-12 * d[0].max(1e-300) {
        return Err(Error::Invalid("landmarks are coincident or collinear".into()));
    }
    let mut sgn = [1.0, 1.0, 1.0];
    if det(&u) * det(&v) < 0.0 {
        sgn[2] = -1.0;
    }
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                r[i][j] += u[i][k] * sgn[k] * v[j][k];
            }
        }
    }
    let s = (d[0] * sgn[0] + d[1] * sgn[1] + d[2] * sgn[2]) / var_a;
    Ok(Similarity { scale: s, rotation: rotation_vector(&r), translation: sub(cb, ca), center: ca })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn umeyama_recovers_a_similarity() {
        let truth = Similarity {
            scale: 0.001,
            rotation: [0.4, -1.2, 0.7],
            translation: [3.0, -1.0, 2.0],
            center: [0.0; 3],
        };
        let a =
            vec![[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 50.0, 0.0], [0.0, 0.0, 30.0], [20.0, 40.0, 10.0]];
        let b: Vec<_> = a.iter().map(|&p| truth.apply(p)).collect();
        let s = umeyama(&a, &b).unwrap();
        for p in &a {
            let (x, y) = (s.apply(*p), truth.apply(*p));
            assert!(norm(sub(x, y)) < 1e-12);
        }
        assert!((s.scale - 0.001).abs() < 1e-12);
        assert!(umeyama(&a[..2], &b[..2]).is_err());
        let line = vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        assert!(umeyama(&line, &line).is_err());
    }
}
