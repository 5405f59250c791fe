//! The real case: the shared face atlas (mm) fitted onto a real speaker's skin (metres, permuted axes).

use std::path::PathBuf;

use meshmatch_field::{DistanceField, SurfaceField};
use meshmatch_register::{MatchTerm, Options, register};

fn shared_data() -> PathBuf {
    let dir = std::env::var_os("MESHMATCH_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")));
    assert!(
        dir.join("face-atlas/newface.node").is_file(),
        "full suite: shared data not found at {}",
        dir.display()
    );
    dir
}

#[test]
#[ignore = "full suite: needs ../shared/data/face-atlas"]
fn face_atlas_fits_the_real_skin_automatically() {
    let dir = shared_data().join("face-atlas");
    let atlas = meshmatch_io::read_mesh(&dir.join("newface.node")).expect("reading the face atlas");
    let labels =
        meshmatch_io::read_node_labels(&dir.join("atlas_external.node")).expect("reading the skin node set");
    let mut nodes =
        meshmatch_io::node_indices(&atlas, "external", &labels).expect("skin labels are atlas nodes");
    nodes.sort_unstable();
    nodes.dedup();
    let skin = meshmatch_io::read_surface(&dir.join("badinface_skin.obj")).expect("reading the skin");
    let field = SurfaceField::new(&skin).unwrap();
    let terms = [MatchTerm {
        nodes: nodes.clone(),
        field: &field,
        patient_points: &skin.vertices,
        weight: 1.0,
        sigma: None,
    }];
    // No units, no landmarks: the scale and the axes are found automatically.
    let t0 = std::time::Instant::now();
    let reg = register(&atlas.points, &terms, &Options::default()).unwrap();
    let secs = t0.elapsed().as_secs_f64();
    eprintln!("noise used by the discrepancy stop: {:?}, skipped {:?}", reg.noise, reg.skipped);
    let d: Vec<f64> = nodes
        .iter()
        .map(|&i| 1000.0 * field.query(reg.transform.apply(atlas.points[i])).distance.abs())
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let mut sorted = d.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let p90 = sorted[sorted.len() * 9 / 10];
    for s in &reg.stages {
        eprintln!(
            "{:<12} {:>6} params {:>3} it rms {:.3} mm mean {:.3} mm max {:.2} mm inliers {} {:.2}s {:?}",
            s.name,
            s.params,
            s.iterations,
            1e3 * s.rms,
            1e3 * s.mean,
            1e3 * s.max,
            s.inliers,
            s.seconds,
            s.stop
        );
    }
    eprintln!(
        "face: {} skin nodes, scale {:.6}, mean {mean:.3} mm, median {median:.3} mm, p90 {p90:.3} mm, max {:.2} mm, {secs:.2} s",
        nodes.len(),
        reg.transform.rigid.scale,
        sorted[sorted.len() - 1]
    );
    assert!(
        (reg.transform.rigid.scale - 0.001).abs() < 0.0003,
        "metres found: scale {}",
        reg.transform.rigid.scale
    );
    assert!(mean < 0.5, "mean skin distance {mean:.3} mm");
}
