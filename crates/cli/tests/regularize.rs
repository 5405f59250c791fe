//! `meshmatch regularize` end to end: the atlas as rest shape, surface nodes sliding on the patient.

use std::process::Command;

use meshmatch_mesh::certify::{CertifyParams, Validity};
use meshmatch_mesh::quality::mesh_quality;
use meshmatch_mesh::{CellType, Mesh};

fn meshmatch() -> Command {
    Command::new(env!("CARGO_BIN_EXE_meshmatch"))
}

/// A 6 × 6 × 6 block of 2 mm hex8.
fn block(n: [usize; 3]) -> Mesh {
    let (points, cubes) = meshmatch_synth::cube_grid(n, 2.0);
    let mut mesh = Mesh::new(points);
    for c in &cubes {
        mesh.push_cell(CellType::Hex8, c);
    }
    mesh
}

/// Distance of `p` to the boundary of the cube [0, 12]³.
fn to_cube_surface(p: [f64; 3]) -> f64 {
    p.iter().map(|&c| c.abs().min((12.0 - c).abs())).fold(f64::INFINITY, f64::min)
}

#[test]
fn regularize_slides_surface_nodes_on_the_patient_and_pulls_towards_the_atlas() {
    let dir = tempfile::tempdir().unwrap();
    let atlas = block([6, 6, 6]);
    // The patient: points every 0.25 mm on the cube's faces.
    let mut xyz = String::new();
    for a in 0..=48 {
        for b in 0..=48 {
            let (u, v) = (0.25 * a as f64, 0.25 * b as f64);
            for p in [[0.0, u, v], [12.0, u, v], [u, 0.0, v], [u, 12.0, v], [u, v, 0.0], [u, v, 12.0]] {
                xyz.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
            }
        }
    }
    // The matched mesh: a node next to the x = 0 face pushed just through it folds its elements, and a
    // face node slid 0.6 mm along the face.
    let mut matched = atlas.clone();
    let id = |i: usize, j: usize, k: usize| (k * 7 + j) * 7 + i;
    matched.points[id(1, 3, 3)][0] = -0.5;
    matched.points[id(0, 2, 4)][1] += 0.6;
    let before = mesh_quality(&matched, &matched.points, &CertifyParams::default()).unwrap();
    let invalid_before = before.iter().filter(|q| q.certified != Validity::Valid).count();
    assert!(invalid_before >= 4, "{invalid_before} invalid elements before");

    let [a, m, p, out] = ["atlas.vtu", "matched.vtu", "patient.xyz", "out.vtu"].map(|n| dir.path().join(n));
    meshmatch_io::write_mesh(&atlas, &a).unwrap();
    meshmatch_io::write_mesh(&matched, &m).unwrap();
    std::fs::write(&p, xyz).unwrap();
    let run = meshmatch()
        .args(["regularize".as_ref(), m.as_os_str(), "-o".as_ref(), out.as_os_str()])
        .arg("--rest")
        .arg(&a)
        .arg("--patient")
        .arg(&p)
        .arg("--surface-radius")
        .arg("1.0")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains(&format!("invalid elements {invalid_before} -> 0")), "{stderr}");

    let result = meshmatch_io::read_mesh(&out).unwrap();
    assert_eq!(
        (result.cell_types.clone(), result.connectivity.clone()),
        (atlas.cell_types.clone(), atlas.connectivity.clone())
    );
    let after = mesh_quality(&result, &result.points, &CertifyParams::default()).unwrap();
    assert!(after.iter().all(|q| q.certified == Validity::Valid && q.min_corner_det_j > 0.0));
    // Boundary nodes stay on the patient's surface (within the points' spacing) and within the radius.
    for (i, (r, s)) in result.points.iter().zip(&matched.points).enumerate() {
        if to_cube_surface(atlas.points[i]) == 0.0 {
            assert!(to_cube_surface(*r) < 0.2, "node {i} at {r:?} left the surface");
            let moved = (0..3).map(|k| (r[k] - s[k]).powi(2)).sum::<f64>().sqrt();
            assert!(moved <= 1.0 + 1e-9, "node {i} moved {moved}");
        }
    }
}

#[test]
fn regularize_rejects_a_rest_mesh_with_other_elements() {
    let dir = tempfile::tempdir().unwrap();
    let [m, r, out] = ["m.vtu", "rest.vtu", "out.vtu"].map(|n| dir.path().join(n));
    meshmatch_io::write_mesh(&block([3, 3, 3]), &m).unwrap();
    meshmatch_io::write_mesh(&block([3, 3, 2]), &r).unwrap();
    let run =
        meshmatch().arg("regularize").arg(&m).arg("-o").arg(&out).arg("--rest").arg(&r).output().unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(stderr.contains("rest.vtu") && stderr.contains("does not hold the elements"), "{stderr}");
    assert!(!out.exists());
}
