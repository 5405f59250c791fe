//! The real case: the shared face atlas with a generated displacement that
//! inverts about 5% of its elements, as the paper reports after matching.

mod support;

use std::path::{Path, PathBuf};
use std::time::Instant;

use meshmatch_mesh::{MAX_NODES, certify, jacobian, quality};
use meshmatch_regularize::{Params, Strategy, regularize_with_rest};

fn shared_data() -> PathBuf {
    std::env::var_os("MESHMATCH_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"))
}

#[test]
#[ignore = "full suite: needs the shared face atlas"]
fn untangle_makes_the_face_atlas_with_five_percent_inverted_valid() {
    face_atlas_becomes_valid(Strategy::Untangle);
}

#[test]
#[ignore = "full suite: needs the shared face atlas"]
fn paper_makes_the_face_atlas_with_five_percent_inverted_valid() {
    face_atlas_becomes_valid(Strategy::Paper);
}

fn face_atlas_becomes_valid(strategy: Strategy) {
    let path = shared_data().join("face-atlas/newface.node");
    assert!(path.exists(), "the face atlas is missing: {} (set MESHMATCH_SHARED_DATA)", path.display());
    let atlas = meshmatch_io::read_mesh(&path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    assert_eq!(atlas.n_cells(), 6342);
    let mut mesh = atlas.clone();
    let (lo, hi) = meshmatch_mesh::bounding_box(&mesh.points);
    let size = (0..3).map(|d| hi[d] - lo[d]).fold(0.0, f64::max);
    support::warp(&mut mesh, 0.02 * size, 7);
    let before_kicks = support::count_irregular(&mesh);
    // Interior kicks only: the face atlas is a few elements thick between two
    // matched surfaces, and inward kicks of surface nodes there (tried first)
    // left 5 elements that the radius r did not allow to repair. Most
    // inverted elements still touch the boundary.
    let inverted = support::invert(&mut mesh, 0.05, false, 11);
    println!(
        "face atlas: {} elements, {} irregular after the smooth field, {} after the kicks ({:.1}%)",
        mesh.n_cells(),
        before_kicks,
        inverted,
        100.0 * inverted as f64 / mesh.n_cells() as f64
    );
    assert!(inverted as f64 > 0.04 * mesh.n_cells() as f64);
    {
        let params = Params { strategy, ..Params::default() };
        let t = Instant::now();
        let result = regularize_with_rest(&mesh, Some(&atlas.points), &params);
        let elapsed = t.elapsed();
        match result {
            Ok(out) => {
                let r = &out.report;
                println!(
                    "{strategy}: valid in {:.3} s; invalid {} -> {}, min scaled Jacobian {:.3} -> {:.3}, \
                     largest surface move {:.3} mm (r = {:.3} mm), largest move {:.3} mm, {} iterations",
                    elapsed.as_secs_f64(),
                    r.invalid_before,
                    r.invalid_after,
                    r.min_scaled_jacobian_before,
                    r.min_scaled_jacobian_after,
                    r.max_surface_move,
                    r.surface_radius,
                    r.max_move,
                    r.solver_iterations
                );
                for e in 0..mesh.n_cells() {
                    let c = mesh.element_coords_in(e, &out.points);
                    let mut d = [0.0; MAX_NODES];
                    jacobian::corner_det_j(c.kind, c.as_slice(), &mut d);
                    assert!(d[..c.kind.corner_count()].iter().all(|&v| v > 0.0), "{strategy}: element {e}");
                    let cert = certify::certify(c.kind, c.as_slice(), &certify::CertifyParams::default());
                    assert_eq!(cert.validity, certify::Validity::Valid, "{strategy}: element {e}");
                }
                assert!(r.max_surface_move <= r.surface_radius * (1.0 + 1e-9));
                let sj = |pts: &[[f64; 3]], e: usize| {
                    let c = mesh.element_coords_in(e, pts);
                    quality::scaled_jacobian(c.kind, c.as_slice())
                };
                let atlas_min =
                    (0..mesh.n_cells()).map(|e| sj(&atlas.points, e)).fold(f64::INFINITY, f64::min);
                let damaged: Vec<usize> = (0..mesh.n_cells())
                    .filter(|&e| {
                        let c = mesh.element_coords(e);
                        certify::certify(c.kind, c.as_slice(), &certify::CertifyParams::default()).validity
                            != certify::Validity::Valid
                    })
                    .collect();
                let damaged_min = damaged.iter().map(|&e| sj(&out.points, e)).fold(f64::INFINITY, f64::min);
                let damaged_low =
                    damaged.iter().filter(|&&e| sj(&out.points, e) < params.min_quality).count();
                let worst = (0..mesh.n_cells())
                    .min_by(|&a, &b| sj(&out.points, a).total_cmp(&sj(&out.points, b)))
                    .unwrap();
                println!(
                    "{strategy}: atlas min scaled Jacobian {atlas_min:.3}; repaired elements: min {damaged_min:.3}, \
                     {damaged_low} of {} below {}; worst element {worst}: {:.3} (atlas {:.3}, matched {:.3}); {} below the target overall",
                    damaged.len(),
                    params.min_quality,
                    sj(&out.points, worst),
                    sj(&atlas.points, worst),
                    sj(&mesh.points, worst),
                    r.below_quality_after
                );
                assert!(r.min_scaled_jacobian_after > r.min_scaled_jacobian_before);
                if strategy == Strategy::Paper {
                    // The paper's method has no quality phase: it stops at
                    // certified validity, so only that is asserted (above).
                    return;
                }
                // Quality phase: every repaired element reaches the target
                // (the quality-deficit penalty; 18 of 319 stayed below it
                // before), and the mesh's min is no lower than the worst
                // element the matching left intact (an atlas element with
                // scaled Jacobian 0.009 that no move within r improves).
                let intact_min = (0..mesh.n_cells())
                    .filter(|e| damaged.binary_search(e).is_err())
                    .map(|e| sj(&mesh.points, e))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    damaged_min >= params.min_quality,
                    "{strategy}: a repaired element has scaled Jacobian {damaged_min}"
                );
                assert_eq!(damaged_low, 0, "{strategy}: {damaged_low} repaired elements below the target");
                assert!(
                    r.min_scaled_jacobian_after >= intact_min - 1e-12,
                    "{strategy}: min scaled Jacobian {} below the intact elements' {intact_min}",
                    r.min_scaled_jacobian_after
                );
            }
            Err(e) => panic!("{strategy} failed after {:.3} s: {e}", elapsed.as_secs_f64()),
        }
    }
}
