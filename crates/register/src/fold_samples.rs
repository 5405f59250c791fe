//! Sample points inside the atlas elements where the fold penalty checks det ∇T.

use meshmatch_mesh::Mesh;

/// Most samples [`fold_samples`] returns: det ∇T is a low-order polynomial on each spline leaf
/// (at most a few thousand leaves), so more samples only cost time (9 per hex of a 1 M-element
/// atlas would be 9 M det ∇T and Jacobian rows per LM iteration).
pub const MAX_FOLD_SAMPLES: usize = 60_000;

/// Every element's centroid and, per corner with three or more edge neighbours, the centroid of
/// its corner tetrahedron (the corner and its edge neighbours), from the corner nodes only; for
/// atlases that would give more than [`MAX_FOLD_SAMPLES`], the centroids of every k-th element.
pub fn fold_samples(mesh: &Mesh) -> Vec<[f64; 3]> {
    let full = 9 * mesh.n_cells();
    let (stride, centroids_only) =
        if full <= MAX_FOLD_SAMPLES { (1, false) } else { (mesh.n_cells().div_ceil(MAX_FOLD_SAMPLES), true) };
    let mut out = Vec::with_capacity(full.min(MAX_FOLD_SAMPLES));
    for (kind, nodes) in mesh.cells().step_by(stride) {
        let n = kind.corner_count().min(nodes.len());
        if n == 0 || nodes[..n].iter().any(|&v| v >= mesh.points.len()) {
            continue;
        }
        let corner = |k: usize| mesh.points[nodes[k]];
        let mut c = [0.0; 3];
        for k in 0..n {
            for a in 0..3 {
                c[a] += corner(k)[a] / n as f64;
            }
        }
        out.push(c);
        if n <= 4 || centroids_only {
            continue;
        }
        for k in 0..n {
            let mut s = corner(k);
            let mut m = 1.0;
            for e in kind.edges() {
                let other = if e[0] == k {
                    e[1]
                } else if e[1] == k {
                    e[0]
                } else {
                    continue;
                };
                for a in 0..3 {
                    s[a] += corner(other)[a];
                }
                m += 1.0;
            }
            if m >= 4.0 {
                out.push(s.map(|v| v / m));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{MAX_FOLD_SAMPLES, fold_samples};
    use meshmatch_mesh::{CellType, Mesh};

    fn hexes(n: usize) -> Mesh {
        let (points, cubes) = meshmatch_synth::cube_grid([n, n, n], 1.0);
        let mut mesh = Mesh::new(points);
        for c in &cubes {
            mesh.push_cell(CellType::Hex8, c);
        }
        mesh
    }

    #[test]
    fn a_hex_gives_its_centroid_and_eight_corner_tet_centroids() {
        let s = fold_samples(&hexes(1));
        assert_eq!(s.len(), 9);
        assert_eq!(s[0], [0.5, 0.5, 0.5]);
        // Corner 0 and its three edge neighbours (1,0,0), (0,1,0), (0,0,1).
        assert_eq!(s[1], [0.25, 0.25, 0.25]);
    }

    #[test]
    fn a_large_atlas_is_sampled_by_element_centroids_up_to_the_cap() {
        let mesh = hexes(40); // 64,000 hex8: 576,000 full samples
        let s = fold_samples(&mesh);
        assert!(s.len() <= MAX_FOLD_SAMPLES && s.len() >= MAX_FOLD_SAMPLES / 2, "{} samples", s.len());
        assert_eq!(s[0], [0.5, 0.5, 0.5]);
        assert_eq!(s[1], [2.5, 0.5, 0.5]); // every second element
    }
}
