//! Shared fixtures: shapes and brute-force references.
#![allow(dead_code)]

use meshmatch_mesh::Surface;

/// A UV sphere of radius `r` centred at `c`, closed and outward-oriented.
pub fn sphere(c: [f64; 3], r: f64, n_theta: usize, n_phi: usize) -> Surface {
    let mut vertices = vec![[c[0], c[1], c[2] + r]];
    for i in 1..n_theta {
        let theta = std::f64::consts::PI * i as f64 / n_theta as f64;
        for j in 0..n_phi {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / n_phi as f64;
            vertices.push([
                c[0] + r * theta.sin() * phi.cos(),
                c[1] + r * theta.sin() * phi.sin(),
                c[2] + r * theta.cos(),
            ]);
        }
    }
    vertices.push([c[0], c[1], c[2] - r]);
    let south = vertices.len() - 1;
    let ring = |i: usize, j: usize| 1 + (i - 1) * n_phi + j % n_phi;
    let mut triangles = Vec::new();
    for j in 0..n_phi {
        triangles.push([0, ring(1, j), ring(1, j + 1)]);
    }
    for i in 1..n_theta - 1 {
        for j in 0..n_phi {
            let (a, b, c2, d) = (ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1));
            triangles.push([a, c2, d]);
            triangles.push([a, d, b]);
        }
    }
    for j in 0..n_phi {
        triangles.push([south, ring(n_theta - 1, j + 1), ring(n_theta - 1, j)]);
    }
    Surface { vertices, triangles, normals: None }
}

/// The unit cube [0,1]^3 as 12 outward-oriented triangles.
pub fn cube() -> Surface {
    let vertices = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
    ];
    let quads = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 4, 7, 3]];
    let mut triangles = Vec::new();
    for q in quads {
        triangles.push([q[0], q[1], q[2]]);
        triangles.push([q[0], q[2], q[3]]);
    }
    Surface { vertices, triangles, normals: None }
}

pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    dot(sub(a, b), sub(a, b)).sqrt()
}

/// Distance from p to segment (a, b), computed independently of the crate.
pub fn segment_distance(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(b, a);
    let l2 = dot(d, d);
    let t = if l2 > 0.0 { (dot(sub(p, a), d) / l2).clamp(0.0, 1.0) } else { 0.0 };
    dist(p, [a[0] + t * d[0], a[1] + t * d[1], a[2] + t * d[2]])
}

/// Distance from p to triangle (a, b, c) by projection onto the plane, else the edges: an
/// independent reference for the crate's Voronoi-region method.
pub fn triangle_distance(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let n = [ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]];
    let n2 = dot(n, n);
    let edges = segment_distance(p, a, b).min(segment_distance(p, b, c)).min(segment_distance(p, c, a));
    if n2 <= 1e-30 * dot(ab, ab).max(dot(ac, ac)).powi(2) {
        return edges;
    }
    // Barycentric coordinates of the projection through the Gram matrix.
    let ap = sub(p, a);
    let (d00, d01, d11) = (dot(ab, ab), dot(ab, ac), dot(ac, ac));
    let (d20, d21) = (dot(ap, ab), dot(ap, ac));
    let den = d00 * d11 - d01 * d01;
    let v = (d11 * d20 - d01 * d21) / den;
    let w = (d00 * d21 - d01 * d20) / den;
    if v >= 0.0 && w >= 0.0 && v + w <= 1.0 { (dot(ap, n) / n2.sqrt()).abs().min(edges) } else { edges }
}

/// Brute-force distance from p to the nearest of `points`.
pub fn nearest_point_distance(p: [f64; 3], points: &[[f64; 3]]) -> f64 {
    points.iter().map(|&q| dist(p, q)).fold(f64::INFINITY, f64::min)
}

/// Brute-force unsigned distance from p to a surface.
pub fn surface_distance(p: [f64; 3], s: &Surface) -> f64 {
    s.triangles
        .iter()
        .map(|t| triangle_distance(p, s.vertices[t[0]], s.vertices[t[1]], s.vertices[t[2]]))
        .fold(f64::INFINITY, f64::min)
}

/// A bumpy closed blob: the sphere's vertices moved radially by r(θ, φ) = r (1 + a sin 3θ cos 2φ).
pub fn blob(c: [f64; 3], r: f64, a: f64, n_theta: usize, n_phi: usize) -> Surface {
    let mut s = sphere([0.0; 3], 1.0, n_theta, n_phi);
    for v in s.vertices.iter_mut() {
        let theta = v[2].clamp(-1.0, 1.0).acos();
        let phi = v[1].atan2(v[0]);
        let rr = r * (1.0 + a * (3.0 * theta).sin() * (2.0 * phi).cos());
        *v = [c[0] + rr * v[0], c[1] + rr * v[1], c[2] + rr * v[2]];
    }
    s
}

/// `n` points within `band` of a sphere of radius `r` about the origin.
pub fn shell(n: usize, r: f64, band: f64, seed: u64) -> Vec<[f64; 3]> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let v: [f64; 3] =
                [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            let l = dot(v, v).sqrt().max(1e-9);
            let rr = r + rng.random_range(-band..=band);
            v.map(|c| rr * c / l)
        })
        .collect()
}
