//! Validity and quality of one element, through the mesh crate.

use meshmatch_mesh::{CellType, MAX_NODES, certify, jacobian, quality};

/// Writes the corner detJ of each corner into `out`; returns the corner count.
pub(crate) fn corner_dets(kind: CellType, xyz: &[[f64; 3]], out: &mut [f64; MAX_NODES]) -> usize {
    jacobian::corner_det_j(kind, xyz, out);
    kind.corner_count()
}

/// Whether the element is certified valid (detJ > 0 everywhere, proved).
pub(crate) fn certified(kind: CellType, xyz: &[[f64; 3]]) -> bool {
    certify::certify(kind, xyz, &certify::CertifyParams::default()).validity == certify::Validity::Valid
}

/// Verdict's scaled Jacobian of the element.
pub(crate) fn scaled_jacobian(kind: CellType, xyz: &[[f64; 3]]) -> f64 {
    quality::scaled_jacobian(kind, xyz)
}
