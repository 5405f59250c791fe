//! Boundary faces of the atlas (from `meshmatch_mesh::topology`) and the face lists of match terms.

use meshmatch_mesh::{Mesh, topology};

/// Boundary faces (corner nodes, wound outward), ordered by element then local face.
pub(crate) fn boundary_faces(mesh: &Mesh) -> Result<Vec<Vec<usize>>, meshmatch_mesh::Error> {
    Ok(topology::boundary_faces(mesh)?.iter().map(|f| f.nodes().to_vec()).collect())
}

/// Sorted unique nodes of some faces.
pub(crate) fn face_nodes(faces: &[Vec<usize>]) -> Vec<usize> {
    let mut n: Vec<usize> = faces.iter().flatten().copied().collect();
    n.sort_unstable();
    n.dedup();
    n
}

/// The faces whose corners are all in `nodes` (sorted).
pub(crate) fn faces_within(faces: &[Vec<usize>], nodes: &[usize]) -> Vec<Vec<usize>> {
    faces.iter().filter(|f| f.iter().all(|n| nodes.binary_search(n).is_ok())).cloned().collect()
}

/// Fan triangulation of faces.
pub(crate) fn triangles(faces: &[Vec<usize>]) -> Vec<[usize; 3]> {
    let mut t = Vec::new();
    for f in faces {
        for k in 1..f.len().saturating_sub(1) {
            t.push([f[0], f[k], f[k + 1]]);
        }
    }
    t
}
