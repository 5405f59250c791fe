//! The atlases are valid FE meshes: every corner detJ > 0, sets in range,
//! the documented sizes; the patient sampler is deterministic and honest.

use meshmatch_mesh::jacobian::min_corner_det_j;
use meshmatch_mesh::{CellType, Mesh};
use meshmatch_synth::*;

/// Corner triple products of a hex8 (VTK order), written here independently
/// of meshmatch-mesh: edges to the three neighbours along the reference axes.
fn hex_corner_dets(x: &[[f64; 3]]) -> Vec<f64> {
    const STENCIL: [(usize, [usize; 3]); 8] = [
        (0, [1, 3, 4]),
        (1, [2, 0, 5]),
        (2, [3, 1, 6]),
        (3, [0, 2, 7]),
        (4, [7, 5, 0]),
        (5, [4, 6, 1]),
        (6, [5, 7, 2]),
        (7, [6, 4, 3]),
    ];
    STENCIL
        .iter()
        .map(|&(c, [a, b, d])| {
            let e = |n: usize| [x[n][0] - x[c][0], x[n][1] - x[c][1], x[n][2] - x[c][2]];
            let (u, v, w) = (e(a), e(b), e(d));
            let cr = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            cr[0] * w[0] + cr[1] * w[1] + cr[2] * w[2]
        })
        .collect()
}

/// Smallest corner detJ over the mesh (meshmatch-mesh's definition), and where.
fn min_corner_det(mesh: &Mesh) -> (f64, usize) {
    let mut worst = (f64::INFINITY, 0);
    for i in 0..mesh.n_cells() {
        let c = mesh.element_coords(i);
        let d = min_corner_det_j(c.kind, c.as_slice());
        if c.kind == CellType::Hex8 {
            // Cross-check the sign with the independent formula.
            let own = hex_corner_dets(c.as_slice()).into_iter().fold(f64::INFINITY, f64::min);
            assert_eq!(own > 0.0, d > 0.0, "element {i}: {own} vs {d}");
        }
        if d < worst.0 {
            worst = (d, i);
        }
    }
    worst
}

#[test]
fn corner_formula_signs_reference_elements() {
    let cube = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
    ];
    assert!(hex_corner_dets(&cube).iter().all(|&d| (d - 1.0).abs() < 1e-12));
    let mut mirrored = cube;
    mirrored.swap(1, 3);
    mirrored.swap(5, 7);
    assert!(hex_corner_dets(&mirrored).iter().all(|&d| d < 0.0));
    // Wedge: 0-1-2 counter-clockwise seen from 3-4-5 is valid.
    let wedge = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [0.0, 1.0, 1.0],
    ];
    assert!(min_corner_det_j(CellType::Wedge6, &wedge) > 0.0);
}

#[test]
fn femur_default_is_valid_hex8_with_its_sets() {
    let m = femur(&FemurParams::default());
    m.validate().unwrap();
    assert_eq!(m.n_cells(), 3072);
    assert!(m.cell_types.iter().all(|&k| k == CellType::Hex8));
    let (worst, at) = min_corner_det(&m);
    assert!(worst > 0.0, "element {at} has corner detJ {worst}");
    for set in ["surface", "distal_end", "head_end"] {
        assert!(!m.node_sets[set].is_empty(), "{set}");
    }
    for set in ["cortical", "cancellous", "distal", "shaft", "proximal", "neck", "head"] {
        assert!(!m.element_sets[set].is_empty(), "{set}");
    }
    assert_eq!(m.element_sets["cortical"].len() + m.element_sets["cancellous"].len(), m.n_cells());
    // "surface" is exactly the nodes of the boundary faces.
    let mut on_boundary: Vec<usize> = boundary_faces(&m).into_iter().flatten().collect();
    on_boundary.sort_unstable();
    on_boundary.dedup();
    assert_eq!(on_boundary, m.node_sets["surface"]);
    // Roughly a femur: 45-50 cm long, head wider than the shaft.
    let (lo, hi) = meshmatch_mesh::bounding_box(&m.points);
    let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    assert!(extent[2] > 420.0 && extent[2] < 500.0, "{extent:?}");
    assert!(extent[0] > 60.0 && extent[0] < 130.0, "{extent:?}");
}

#[test]
fn femur_sizes_stay_valid() {
    for n in [500, 30_000] {
        let p = FemurParams::with_elements(n);
        let m = femur(&p);
        assert_eq!(m.n_cells(), p.element_count());
        let (worst, at) = min_corner_det(&m);
        assert!(worst > 0.0, "{n}: element {at} has corner detJ {worst}");
    }
}

#[test]
fn face_default_is_valid_hex8_and_wedge6() {
    let m = face(&FaceParams::default());
    m.validate().unwrap();
    let wedges = m.cell_types.iter().filter(|&&k| k == CellType::Wedge6).count();
    let hexes = m.cell_types.iter().filter(|&&k| k == CellType::Hex8).count();
    assert_eq!(wedges + hexes, m.n_cells());
    assert!(wedges > 300 && hexes > 1800, "{hexes} hex8, {wedges} wedge6");
    assert!((2700..=3100).contains(&m.n_cells()), "{}", m.n_cells());
    let (worst, at) = min_corner_det(&m);
    assert!(worst > 0.0, "element {at} has corner detJ {worst}");
    let ext = &m.node_sets["external"];
    let int = &m.node_sets["internal"];
    assert_eq!(ext.len(), int.len());
    assert!(ext.iter().all(|n| int.binary_search(n).is_err()));
    // Every skin node lies outside the bone side: farther from the centre.
    let r = |n: usize| m.points[n].iter().map(|c| c * c).sum::<f64>().sqrt();
    let grid = int.len();
    assert!((0..grid).all(|i| r(ext[i]) > r(int[i]) + 5.0));
    assert_eq!(faces_in_node_set(&m, "external").unwrap().len(), 24 * 20 + split_cells(&m));
}

fn split_cells(m: &Mesh) -> usize {
    m.cell_types.iter().filter(|&&k| k == CellType::Wedge6).count() / 2 / FaceParams::default().layers
}

#[test]
fn patient_is_deterministic_noisy_and_has_a_hole() {
    let m = femur(&FemurParams::default());
    let truth = Deformation::Translate { offset: [10.0, 0.0, 0.0] };
    let centre = [13.0, 0.0, 200.0];
    let params = PatientParams {
        seed: 3,
        n_points: 4000,
        noise_sigma: 0.0,
        missing_radius: 20.0,
        missing_centre: Some(centre),
    };
    let a = sample_patient(&m, "surface", &truth, &params).unwrap();
    let b = sample_patient(&m, "surface", &truth, &params).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.vertices.len(), 4000);
    let moved = truth.apply(centre);
    let dist = |p: &[f64; 3], q: [f64; 3]| {
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
    };
    assert!(a.vertices.iter().all(|p| dist(p, moved) >= 20.0));
    // Noise-free points lie on the shaft surface where it is a cylinder of radius 13.
    let shaft: Vec<_> = a.vertices.iter().filter(|p| p[2] > 100.0 && p[2] < 300.0).collect();
    assert!(shaft.len() > 1000);
    for p in &shaft {
        let r = (p[0] - 10.0).hypot(p[1]);
        assert!(r <= 13.0 + 1e-9 && r > 12.7, "{r}");
    }
    // With noise: the per-coordinate spread around the clean points is sigma.
    let noisy =
        sample_patient(&m, "surface", &truth, &PatientParams { noise_sigma: 0.5, ..params.clone() }).unwrap();
    let other = sample_patient(&m, "surface", &truth, &PatientParams { seed: 4, ..params.clone() }).unwrap();
    assert_ne!(other, a);
    let var: f64 = noisy.vertices.iter().zip(&a.vertices).map(|(n, c)| dist(n, *c).powi(2)).sum::<f64>()
        / (3.0 * a.vertices.len() as f64);
    assert!((var.sqrt() - 0.5).abs() < 0.03, "{}", var.sqrt());
}

#[test]
fn bad_sampler_input_is_an_error() {
    let m = face(&FaceParams::default());
    let id = Deformation::chain(vec![]);
    assert_eq!(
        sample_patient(&m, "nope", &id, &PatientParams::default()),
        Err(Error::UnknownNodeSet("nope".into()))
    );
    let p = PatientParams { noise_sigma: f64::NAN, ..PatientParams::default() };
    assert!(matches!(sample_patient(&m, "external", &id, &p), Err(Error::Parameter { .. })));
    let p = PatientParams { missing_radius: 1e6, ..PatientParams::default() };
    assert!(matches!(sample_patient(&m, "external", &id, &p), Err(Error::Parameter { .. })));
}

#[test]
fn demo_cases_are_valid_after_the_truth() {
    for case in [femur_case(), face_case()] {
        let truth = case.true_mesh();
        let (worst, at) = min_corner_det(&truth);
        assert!(worst > 0.0, "{}: element {at} has corner detJ {worst}", case.name);
        for p in &case.patients {
            assert!(case.atlas.node_sets.contains_key(&p.set));
            assert!(p.points.vertices.len() >= 4000);
        }
    }
}
