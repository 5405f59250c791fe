//! The noise level of a patient point set, from local quadric fits.

use meshmatch_field::PointField;
use rayon::prelude::*;

use crate::vec3::*;

/// Neighbours per local fit, and for the check of curvature bias.
const K: usize = 16;
const K_WIDE: usize = 40;
/// Largest ratio of the wide to the narrow estimate for the estimate to be noise, not curvature.
const MAX_RATIO: f64 = 1.25;
/// Points at which the noise is estimated, at most (a stride subsample).
const SAMPLES: usize = 2_000;

/// Estimated standard deviation of the points' offsets normal to their surface: per sample point,
/// the residual of a least-squares quadric height field over its K nearest neighbours (in their
/// principal frame) with K − 6 degrees of freedom; the median over the samples, debiased to a mean.
/// `None` for fewer than `K_WIDE` points, or when the estimate over `K_WIDE` neighbours exceeds it by
/// more than `MAX_RATIO` (the residual is then the surface's own shape at the sampling scale, not noise).
pub(crate) fn estimate_noise(points: &[[f64; 3]]) -> Option<f64> {
    if points.len() < K_WIDE {
        return None;
    }
    let field = PointField::new(points.to_vec()).ok()?;
    let narrow = estimate_with(points, &field, K)?;
    let wide = estimate_with(points, &field, K_WIDE)?;
    (wide <= MAX_RATIO * narrow).then_some(narrow)
}

fn estimate_with(points: &[[f64; 3]], field: &PointField, k: usize) -> Option<f64> {
    let stride = points.len().div_ceil(SAMPLES).max(1);
    let idx: Vec<usize> = (0..points.len()).step_by(stride).collect();
    let mut var: Vec<f64> =
        idx.par_iter().filter_map(|&i| local_variance(points, &field.nearest_n(points[i], k))).collect();
    if var.is_empty() {
        return None;
    }
    var.sort_by(f64::total_cmp);
    // Median of σ²·χ²_ν/ν, ν = K − 6: about σ²·(1 − 2/(9ν))³ (Wilson–Hilferty).
    let nu = (k - 6) as f64;
    let median = var[var.len() / 2] / (1.0 - 2.0 / (9.0 * nu)).powi(3);
    Some(median.sqrt())
}

/// Residual variance of the quadric height field h = a + b·u + c·v + d·u² + e·uv + f·v² fitted to
/// the neighbours in their principal frame (h along the least principal axis).
fn local_variance(points: &[[f64; 3]], near: &[usize]) -> Option<f64> {
    if near.len() < 7 {
        return None;
    }
    let n = near.len() as f64;
    let mut c = [0.0; 3];
    for &j in near {
        c = add(c, scale(points[j], 1.0 / n));
    }
    let mut cov = [[0.0; 3]; 3];
    for &j in near {
        let d = sub(points[j], c);
        for a in 0..3 {
            for b in 0..3 {
                cov[a][b] += d[a] * d[b] / n;
            }
        }
    }
    let (vals, vecs) = sym_eigen(&cov);
    // Axes by decreasing variance; the last is the normal.
    let mut order = [0, 1, 2];
    order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
    let axis = |k: usize| [vecs[0][order[k]], vecs[1][order[k]], vecs[2][order[k]]];
    let (eu, ev, en) = (axis(0), axis(1), axis(2));
    let spread = vals[order[0]].max(1e-300).sqrt();
    let mut ata = [[0.0f64; 6]; 6];
    let mut atb = [0.0f64; 6];
    let mut rows = Vec::with_capacity(near.len());
    for &j in near {
        let d = sub(points[j], c);
        let (u, v, h) = (dot(d, eu) / spread, dot(d, ev) / spread, dot(d, en));
        let row = [1.0, u, v, u * u, u * v, v * v];
        for a in 0..6 {
            atb[a] += row[a] * h;
            for b in 0..6 {
                ata[a][b] += row[a] * row[b];
            }
        }
        rows.push((row, h));
    }
    let coef = solve6(ata, atb)?;
    let rss: f64 = rows
        .iter()
        .map(|(row, h)| {
            let fit: f64 = row.iter().zip(&coef).map(|(r, c)| r * c).sum();
            (h - fit).powi(2)
        })
        .sum();
    Some(rss / (n - 6.0))
}

/// Gaussian elimination with partial pivoting of a 6×6 system; `None` when singular.
fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> Option<[f64; 6]> {
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    for col in 0..6 {
        let piv = (col..6).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for r in col + 1..6 {
            let f = a[r][col] / a[col][col];
            for k in col..6 {
                a[r][k] -= f * a[col][k];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0; 6];
    for r in (0..6).rev() {
        let s: f64 = (r + 1..6).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    use super::*;

    #[test]
    fn noise_of_a_curved_sheet_is_recovered() {
        // A sphere of radius 40 sampled on a ~1.5 mm grid, with σ = 0.3 per coordinate.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let noise = Normal::new(0.0, 0.3).unwrap();
        let mut pts = Vec::new();
        let n = 80;
        for i in 1..n {
            let th = std::f64::consts::PI * i as f64 / n as f64;
            let m = (2.0 * n as f64 * th.sin()).ceil() as usize;
            for j in 0..m {
                let ph = 2.0 * std::f64::consts::PI * j as f64 / m as f64;
                let p = [40.0 * th.sin() * ph.cos(), 40.0 * th.sin() * ph.sin(), 40.0 * th.cos()];
                pts.push(p.map(|c| c + noise.sample(&mut rng)));
            }
        }
        let s = estimate_noise(&pts).unwrap();
        assert!((s - 0.3).abs() < 0.05, "estimated {s}");
        let clean: Vec<[f64; 3]> = pts.iter().map(|p| scale(*p, 40.0 / norm(*p))).collect();
        // Noise-free: the residual is the sphere's shape beyond the quadric, tiny or no estimate.
        let s0 = estimate_noise(&clean);
        assert!(s0.is_none_or(|s| s < 0.05), "clean sphere {s0:?}");
        // A coarse, wavy sheet: the residual is shape, not noise, and no estimate is given.
        let wavy: Vec<[f64; 3]> = (0..1600)
            .map(|i| {
                let (x, y) = ((i % 40) as f64 * 3.0, (i / 40) as f64 * 3.0);
                [x, y, 6.0 * (x / 7.0).sin() * (y / 9.0).cos()]
            })
            .collect();
        assert_eq!(estimate_noise(&wavy), None);
        assert!(estimate_noise(&pts[..5]).is_none());
    }
}
