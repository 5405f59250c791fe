//! Sample points inside the atlas elements where the fold penalty checks det ∇T.

use meshmatch_mesh::Mesh;

/// Every element's centroid and, per corner with three or more edge neighbours, the centroid of
/// its corner tetrahedron (the corner and its edge neighbours), from the corner nodes only.
pub fn fold_samples(mesh: &Mesh) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(9 * mesh.n_cells());
    for (kind, nodes) in mesh.cells() {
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
        if n <= 4 {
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
