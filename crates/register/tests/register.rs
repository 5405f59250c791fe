//! Acceptance tests: transforms recovered against ground truth this crate did not produce.

use meshmatch_field::{DistanceField, PointField, SurfaceField};
use meshmatch_mesh::Surface;
use meshmatch_register::{
    Composite, Init, LmOptions, MatchTerm, Options, Robust, Stage, Transform, apply_to_mesh, register,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A closed, asymmetric "potato": a sphere radially modulated, triangulated by latitude/longitude.
fn potato(n_lat: usize, n_lon: usize) -> Surface {
    let mut v = Vec::new();
    let mut t = Vec::new();
    // Asymmetric on purpose: no proper rotation maps it onto itself (cos θ breaks the flips).
    let r = |th: f64, ph: f64| {
        40.0 * (1.0 + 0.25 * (2.0 * th).cos() + 0.15 * (3.0 * ph).sin() * th.sin() + 0.12 * th.cos())
    };
    v.push([0.0, 0.0, r(0.0, 0.0) * 1.3]);
    for i in 1..n_lat {
        let th = std::f64::consts::PI * i as f64 / n_lat as f64;
        for j in 0..n_lon {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / n_lon as f64;
            let rr = r(th, ph);
            v.push([1.6 * rr * th.sin() * ph.cos(), rr * th.sin() * ph.sin(), 1.3 * rr * th.cos()]);
        }
    }
    v.push([0.0, 0.0, -r(std::f64::consts::PI, 0.0) * 1.3]);
    let last = v.len() - 1;
    let ring = |i: usize, j: usize| 1 + (i - 1) * n_lon + (j % n_lon);
    for j in 0..n_lon {
        t.push([0, ring(1, j), ring(1, j + 1)]);
        t.push([last, ring(n_lat - 1, j + 1), ring(n_lat - 1, j)]);
    }
    for i in 1..n_lat - 1 {
        for j in 0..n_lon {
            let (a, b, c, d) = (ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1));
            t.push([a, c, b]);
            t.push([b, c, d]);
        }
    }
    Surface { vertices: v, triangles: t, normals: None }
}

fn global_options(stages: Vec<Stage>) -> Options {
    Options {
        init: Init::None,
        stages,
        lm: LmOptions {
            max_iterations: 100,
            relative_decrease: 1e-14,
            gradient: 1e-14,
            ..LmOptions::default()
        },
        robust: Robust::None,
        ..Options::default()
    }
}

fn rel_err(fit: &Composite, truth: &dyn Fn([f64; 3]) -> [f64; 3], pts: &[[f64; 3]], size: f64) -> f64 {
    pts.iter()
        .map(|&p| {
            let (a, b) = (fit.apply(p), truth(p));
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
        / size
}

/// Random rotation of up to 60° about a random axis, plus a translation.
fn random_rigid(seed: u64) -> ([[f64; 3]; 3], [f64; 3]) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let axis: [f64; 3] =
        [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let angle = rng.random_range(30.0f64..60.0).to_radians();
    let r = meshmatch_synth::rotation_about([axis[0] / n, axis[1] / n, axis[2] / n], angle);
    let t = [rng.random_range(-30.0..30.0), rng.random_range(-30.0..30.0), rng.random_range(-30.0..30.0)];
    (r, t)
}

fn mv(m: &[[f64; 3]; 3], p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2])
}

/// Patient = the truth applied to a finer triangulation; atlas nodes = vertices of a coarser one.
fn case(truth: &dyn Fn([f64; 3]) -> [f64; 3]) -> (Vec<[f64; 3]>, SurfaceField, Vec<[f64; 3]>) {
    let atlas = potato(14, 28).vertices;
    let mut fine = potato(42, 84);
    fine.vertices = fine.vertices.iter().map(|&p| truth(p)).collect();
    let pts = fine.vertices.clone();
    (atlas, SurfaceField::new(&fine).unwrap(), pts)
}

#[test]
fn rigid_motion_is_recovered_to_1e_6() {
    for seed in [1, 2, 3] {
        let (r, t) = random_rigid(seed);
        let truth = move |p: [f64; 3]| {
            let q = mv(&r, p);
            [q[0] + t[0], q[1] + t[1], q[2] + t[2]]
        };
        // Noise-free samples: the atlas nodes lie exactly on a surface whose vertices are a
        // different (finer) sampling of the same shape, both latitude/longitude grids sharing
        // every 3rd ring, so the truth puts every atlas node exactly on the patient surface.
        let (atlas, field, pts) = case(&truth);
        let terms = [MatchTerm {
            nodes: (0..atlas.len()).collect(),
            field: &field,
            patient_points: &pts,
            weight: 1.0,
            sigma: Some(1.0),
        }];
        let opts =
            Options { init: Init::PrincipalAxes, ..global_options(vec![Stage::Similarity, Stage::Rigid]) };
        let reg = register(&atlas, &terms, &opts).unwrap();
        let err = rel_err(&reg.transform, &truth, &atlas, 130.0);
        assert!(err < 1e-6, "seed {seed}: relative error {err:e}, stages {:?}", reg.stages);
        assert!(reg.stages[2].rms < 1e-5);
        assert!((reg.transform.rigid.scale - 1.0).abs() < 1e-9, "scale {}", reg.transform.rigid.scale);
    }
}

#[test]
fn affine_and_quadratic_warps_are_recovered() {
    let a = [[1.1, 0.12, -0.05], [0.04, 0.93, 0.1], [-0.08, 0.06, 1.04]];
    let affine = move |p: [f64; 3]| {
        let q = mv(&a, p);
        [q[0] + 3.0, q[1] - 2.0, q[2] + 1.0]
    };
    let (atlas, field, pts) = case(&affine);
    let terms = [MatchTerm {
        nodes: (0..atlas.len()).collect(),
        field: &field,
        patient_points: &pts,
        weight: 1.0,
        sigma: Some(1.0),
    }];
    let reg = register(&atlas, &terms, &global_options(vec![Stage::Rigid, Stage::Similarity, Stage::Affine]))
        .unwrap();
    let err = rel_err(&reg.transform, &affine, &atlas, 130.0);
    assert!(err < 1e-6, "affine: {err:e} {:?}", reg.stages);

    let quad = move |p: [f64; 3]| {
        let (x, y, z) = (p[0] / 60.0, p[1] / 60.0, p[2] / 60.0);
        [
            p[0] + 4.0 * y * y - 3.0 * x * z,
            p[1] + 5.0 * x * x + 2.0 * y * z,
            p[2] - 3.0 * x * y + 4.0 * z * z + 1.0,
        ]
    };
    let (atlas, field, pts) = case(&quad);
    let terms = [MatchTerm {
        nodes: (0..atlas.len()).collect(),
        field: &field,
        patient_points: &pts,
        weight: 1.0,
        sigma: Some(1.0),
    }];
    let reg = register(&atlas, &terms, &global_options(vec![Stage::Rigid, Stage::Affine, Stage::Quadratic]))
        .unwrap();
    let err = rel_err(&reg.transform, &quad, &atlas, 130.0);
    assert!(err < 1e-6, "quadratic: {err:e} {:?}", reg.stages);
    assert_eq!(reg.stages.last().unwrap().params, 30);
}

/// RMS distance between corresponding points.
fn node_rms(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
        .sum();
    (sum / b.len().max(1) as f64).sqrt()
}

fn femur_truth(atlas: &meshmatch_mesh::Mesh) -> meshmatch_synth::Deformation {
    use meshmatch_synth::Deformation;
    let head = atlas.node_sets["head_end"].iter().fold([0.0; 3], |a, &i| {
        let p = atlas.points[i];
        [a[0] + p[0], a[1] + p[1], a[2] + p[2]]
    });
    let n = atlas.node_sets["head_end"].len() as f64;
    let head = head.map(|c| c / n);
    Deformation::chain(vec![
        // Bend: 5e-4/mm over ~400 mm deflects the head end by about 40 mm (10% of the length).
        Deformation::Bend {
            origin: [0.0; 3],
            axis: [0.0, 0.0, 1.0],
            towards: [0.0, 1.0, 0.0],
            curvature: 5e-4,
        },
        Deformation::Bulge { centre: head, radius: 30.0, amplitude: 8.0 },
    ])
}

/// The true deformed boundary as a triangle surface (independent of the fit).
fn true_surface(atlas: &meshmatch_mesh::Mesh, truth: &meshmatch_synth::Deformation) -> SurfaceField {
    let faces = meshmatch_synth::faces_in_node_set(atlas, "surface").unwrap();
    let mut tris = Vec::new();
    for f in &faces {
        for k in 1..f.len() - 1 {
            tris.push([f[0], f[k], f[k + 1]]);
        }
    }
    let s = Surface { vertices: truth.apply_all(&atlas.points), triangles: tris, normals: None };
    SurfaceField::new(&s).unwrap()
}

#[test]
fn bend_and_bulge_of_a_femur_are_recovered() {
    let atlas = meshmatch_synth::femur(&meshmatch_synth::FemurParams::default());
    let truth = femur_truth(&atlas);
    let diag = meshmatch_mesh::bounding_box_diagonal(&atlas.points);
    let noise = 0.005 * diag;
    let params = meshmatch_synth::PatientParams {
        seed: 11,
        n_points: 20_000,
        noise_sigma: noise,
        ..Default::default()
    };
    let patient = meshmatch_synth::sample_patient(&atlas, "surface", &truth, &params).unwrap();
    let field = PointField::with_estimated_normals(patient.vertices.clone(), 16).unwrap();
    let nodes = atlas.node_sets["surface"].clone();
    let terms = [MatchTerm {
        nodes: nodes.clone(),
        field: &field,
        patient_points: &patient.vertices,
        weight: 1.0,
        sigma: Some(noise),
    }];
    // Noisy points: the bending energy keeps the fine spline levels from chasing the noise.
    let opts = Options { bending: 1.0, ..Options::default() };
    let reg = register(&atlas.points, &terms, &opts).unwrap();
    let mut fitted = atlas.clone();
    apply_to_mesh(&Transform::Composite(reg.transform.clone()), &mut fitted);
    let surf = true_surface(&atlas, &truth);
    let d: Vec<f64> = nodes.iter().map(|&i| surf.query(fitted.points[i]).distance).collect();
    let rms_surface = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    let rms_nodes = node_rms(&fitted.points, &truth.apply_all(&atlas.points));
    let report: Vec<String> = reg
        .stages
        .iter()
        .map(|s| format!("{} rms {:.3} it {} {:?}", s.name, s.rms, s.iterations, s.stop))
        .collect();
    eprintln!(
        "femur: diag {diag:.1} noise {noise:.3} surface rms {rms_surface:.3} node rms {rms_nodes:.3}\n{report:#?}"
    );
    assert!(rms_surface < 1.5 * noise, "surface RMS {rms_surface} vs noise {noise}: {report:#?}");
    assert!(rms_nodes < 0.01 * diag, "node RMS {rms_nodes} vs 1% of {diag}: {report:#?}");
    // The displacement array is what moved.
    let disp = fitted.point_array("displacement").unwrap();
    assert_eq!(disp.entities(), atlas.n_points());
    assert_eq!(fitted.connectivity, atlas.connectivity);
}

fn small_spline_case() -> (Vec<[f64; 3]>, SurfaceField, Vec<[f64; 3]>) {
    let bulge = |p: [f64; 3]| {
        let d2 = (p[0] - 50.0).powi(2) + p[1].powi(2) + p[2].powi(2);
        let w = 8.0 * (-d2 / (2.0 * 25.0f64.powi(2))).exp();
        [p[0] + w, p[1] + 0.3 * w, p[2]]
    };
    case(&bulge)
}

#[test]
fn results_are_bit_identical_at_1_and_2_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let (atlas, field, pts) = small_spline_case();
            let terms = [MatchTerm {
                nodes: (0..atlas.len()).collect(),
                field: &field,
                patient_points: &pts,
                weight: 1.0,
                sigma: None,
            }];
            let opts = Options {
                stages: vec![
                    Stage::Rigid,
                    Stage::Affine,
                    Stage::Spline { depth: 3 },
                    Stage::Spline { depth: 4 },
                ],
                ..Options::default()
            };
            let reg = register(&atlas, &terms, &opts).unwrap();
            let t = Transform::Composite(reg.transform);
            let moved = t.apply_all(&atlas);
            (
                t.params().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                moved.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>(),
            )
        })
    };
    let (p1, m1) = run(1);
    let (p2, m2) = run(2);
    assert!(p1.len() > 100, "a spline was fitted");
    assert_eq!(p1, p2);
    assert_eq!(m1, m2);
}

#[test]
fn transforms_round_trip_through_json() {
    let (atlas, field, pts) = small_spline_case();
    let terms = [MatchTerm {
        nodes: (0..atlas.len()).collect(),
        field: &field,
        patient_points: &pts,
        weight: 1.0,
        sigma: None,
    }];
    let opts = Options {
        stages: vec![Stage::Rigid, Stage::Quadratic, Stage::Spline { depth: 3 }],
        ..Options::default()
    };
    let reg = register(&atlas, &terms, &opts).unwrap();
    let t = Transform::Composite(reg.transform);
    let json = serde_json::to_string(&t).unwrap();
    let back: Transform = serde_json::from_str(&json).unwrap();
    for p in atlas.iter().step_by(7) {
        let (a, b) = (t.apply(*p), back.apply(*p));
        assert_eq!(a, b);
    }
    // The spatial Jacobian agrees with finite differences.
    let p = [10.0, 5.0, -3.0];
    let j = t.jacobian(p);
    for c in 0..3 {
        let mut a = p;
        let mut b = p;
        a[c] += 1e-5;
        b[c] -= 1e-5;
        let (fa, fb) = (t.apply(a), t.apply(b));
        for i in 0..3 {
            assert!(((fa[i] - fb[i]) / 2e-5 - j[i][c]).abs() < 1e-5, "{i},{c}");
        }
    }
    // Damaged JSON is an error, not a panic.
    assert!(serde_json::from_str::<Transform>(&json.replace("\"leaves\"", "\"leafs\"")).is_err());
    assert!(serde_json::from_str::<Transform>(&json[..json.len() / 2]).is_err());
}

#[test]
fn bad_input_is_an_error() {
    let (atlas, field, pts) = small_spline_case();
    let bad = [MatchTerm {
        nodes: vec![atlas.len()],
        field: &field,
        patient_points: &pts,
        weight: 1.0,
        sigma: None,
    }];
    assert!(register(&atlas, &bad, &Options::default()).is_err());
    let none: [MatchTerm; 0] = [];
    assert!(register(&atlas, &none, &Options::default()).is_err());
    let mut nan = atlas.clone();
    nan[3][1] = f64::NAN;
    let ok =
        [MatchTerm { nodes: vec![0, 1, 2], field: &field, patient_points: &pts, weight: 1.0, sigma: None }];
    assert!(register(&nan, &ok, &Options::default()).is_err());
    assert!(register(&[], &ok, &Options::default()).is_err());
}

/// A slab of `n[0] × n[1] × n[2]` hex8 cubes of edge `h`, with node sets "top" and "bottom".
fn slab(n: [usize; 3], h: f64) -> meshmatch_mesh::Mesh {
    use meshmatch_mesh::{CellType, Mesh};
    let (points, cubes) = meshmatch_synth::cube_grid(n, h);
    let mut mesh = Mesh::new(points);
    for c in &cubes {
        mesh.push_cell(CellType::Hex8, c);
    }
    let per_layer = (n[0] + 1) * (n[1] + 1);
    let layer = |k: usize| (k * per_layer..(k + 1) * per_layer).collect::<Vec<_>>();
    mesh.node_sets.insert("bottom".into(), layer(0));
    mesh.node_sets.insert("top".into(), layer(n[2]));
    mesh
}

/// The height field z(x, y) over [−6, 66]² triangulated on a 1 mm grid.
fn height_surface(z: &dyn Fn(f64, f64) -> f64) -> Surface {
    let m = 72;
    let mut vertices = Vec::new();
    for j in 0..=m {
        for i in 0..=m {
            let (x, y) = (-6.0 + i as f64, -6.0 + j as f64);
            vertices.push([x, y, z(x, y)]);
        }
    }
    let mut triangles = Vec::new();
    for j in 0..m {
        for i in 0..m {
            let v = j * (m + 1) + i;
            triangles.push([v, v + 1, v + m + 2]);
            triangles.push([v, v + m + 2, v + m + 1]);
        }
    }
    Surface { vertices, triangles, normals: None }
}

#[test]
fn fold_prevention_keeps_det_positive_where_the_unconstrained_fit_folds() {
    // An 18 mm slab of 3 mm hex8 whose top gets a dent 7 mm deep with a 4 mm radius (Gaussian)
    // while the bottom stays flat. Fitted at spline depths 3–5 (2 mm leaves at the finest) the
    // displacement chases the dent just under the top and the layer below it folds; a fold-free
    // fit exists (compress the column under the dent through the whole thickness: det ≥ 0.6).
    let mesh = slab([14, 14, 6], 3.0);
    let dent = |x: f64, y: f64| 7.0 * (-((x - 21.0).powi(2) + (y - 21.0).powi(2)) / (2.0 * 16.0)).exp();
    let top = height_surface(&|x, y| 18.0 - dent(x, y));
    let bottom = height_surface(&|_, _| 0.0);
    let (top_field, bottom_field) = (SurfaceField::new(&top).unwrap(), SurfaceField::new(&bottom).unwrap());
    let terms = [
        MatchTerm {
            nodes: mesh.node_sets["top"].clone(),
            field: &top_field,
            patient_points: &top.vertices,
            weight: 1.0,
            sigma: Some(0.1),
        },
        MatchTerm {
            nodes: mesh.node_sets["bottom"].clone(),
            field: &bottom_field,
            patient_points: &bottom.vertices,
            weight: 1.0,
            sigma: Some(0.1),
        },
    ];
    let samples = meshmatch_register::fold_samples(&mesh);
    assert_eq!(samples.len(), 9 * mesh.n_cells());
    let bound = 0.2;
    let fit = |fold_bound: f64| {
        let opts = Options {
            init: Init::None,
            stages: vec![Stage::Spline { depth: 3 }, Stage::Spline { depth: 4 }, Stage::Spline { depth: 5 }],
            robust: Robust::None,
            fold_bound,
            fold_samples: samples.clone(),
            ..Options::default()
        };
        let reg = register(&mesh.points, &terms, &opts).unwrap();
        let t = Transform::Composite(reg.transform.clone());
        let dets: Vec<f64> = samples.iter().map(|&p| det3(&t.jacobian(p))).collect();
        let below = dets.iter().filter(|&&d| d < bound).count();
        let folded = dets.iter().filter(|&&d| d <= 0.0).count();
        let min = dets.iter().copied().fold(f64::INFINITY, f64::min);
        let moved = t.apply_all(&mesh.points);
        let inverted = (0..mesh.n_cells())
            .filter(|&e| {
                let xyz: Vec<[f64; 3]> = mesh.cell(e).iter().map(|&v| moved[v]).collect();
                meshmatch_mesh::jacobian::min_corner_det_j(mesh.cell_type(e), &xyz) <= 0.0
            })
            .count();
        let d: Vec<f64> = mesh.node_sets["top"].iter().map(|&v| top_field.query(moved[v]).distance).collect();
        let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
        (below, folded, min, inverted, rms)
    };
    // (samples with det ∇T below the bound, samples with det ∇T ≤ 0, min det ∇T, inverted
    // elements (a corner detJ ≤ 0), RMS distance of the top nodes to the dented surface).
    let off = fit(0.0);
    let on = fit(bound);
    eprintln!("fold penalty off (below {bound}, folded, min det, inverted elements, top rms): {off:?}");
    eprintln!("fold penalty on: {on:?}");
    // Measured: off (23, 5, −0.34, 4, 9.9e-6 mm), on (3, 0, 0.198, 0, 3.0e-5 mm). The penalty is
    // a hinge, so samples settle just below the bound instead of below zero.
    assert!(off.1 >= 3 && off.2 < -0.2 && off.3 >= 3, "without the penalty the fit folds: {off:?}");
    assert_eq!(on.1, 0, "no sample folds with the penalty: {on:?}");
    assert!(on.2 > 0.5 * bound, "det ∇T stays near the bound: {on:?}");
    assert_eq!(on.3, 0, "no element is inverted: {on:?} vs {off:?}");
    assert!(on.4 < 1e-3, "the surface fit is kept (RMS below 1 µm): {on:?} vs {off:?}");
}

fn det3(j: &[[f64; 3]; 3]) -> f64 {
    j[0][0] * (j[1][1] * j[2][2] - j[1][2] * j[2][1]) - j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0])
        + j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0])
}

/// The synthetic face case (meshmatch-synth's demo: 0.3 mm noise, a hole in the skin) fitted the
/// way the pipeline does, with the given options; (node RMS error against the true deformation,
/// spline parameters of the last stage, stages run, noise used).
fn face_fit(opts: &Options) -> (f64, usize, Vec<String>, Vec<f64>) {
    let case = meshmatch_synth::face_case();
    let fields: Vec<PointField> = case
        .patients
        .iter()
        .map(|p| PointField::with_estimated_normals(p.points.vertices.clone(), 12).unwrap())
        .collect();
    let terms: Vec<MatchTerm<'_>> = case
        .patients
        .iter()
        .zip(&fields)
        .map(|(p, f)| MatchTerm {
            nodes: case.atlas.node_sets[&p.set].clone(),
            field: f,
            patient_points: &p.points.vertices,
            weight: 1.0,
            sigma: None,
        })
        .collect();
    let reg = register(&case.atlas.points, &terms, opts).unwrap();
    let truth = case.truth.apply_all(&case.atlas.points);
    let fit = Transform::Composite(reg.transform.clone()).apply_all(&case.atlas.points);
    let rms = node_rms(&fit, &truth);
    for s in &reg.stages {
        eprintln!(
            "  {:<12} {:>6} params {:>3} it rms {:.3} mean {:.3} {:.2}s leaves {:?}",
            s.name, s.params, s.iterations, s.rms, s.mean, s.seconds, s.leaves
        );
    }
    let last = reg.stages.last().unwrap().params;
    (rms, last, reg.stages.iter().map(|s| s.name.clone()).collect(), reg.noise)
}

#[test]
#[ignore = "full suite: slow (about 20 s in the dev profile; the full depth-5 schedule is the baseline)"]
fn noise_stop_is_no_worse_against_the_truth_and_fits_fewer_parameters() {
    use meshmatch_register::Noise;
    let t0 = std::time::Instant::now();
    let full = face_fit(&Options { noise: Noise::Off, ..Options::default() });
    let t_full = t0.elapsed().as_secs_f64();
    let t0 = std::time::Instant::now();
    let auto = face_fit(&Options { noise: Noise::Auto, ..Options::default() });
    let t_auto = t0.elapsed().as_secs_f64();
    eprintln!("face (node RMS vs truth, params, stages, noise): full schedule {full:?} {t_full:.1} s");
    eprintln!("  noise-aware stop {auto:?} {t_auto:.1} s");
    // Measured: full 2.761 mm with 14,127 parameters at spline-5; stop 2.681 mm with 396 at
    // spline-3 (noise estimated 0.298 and 0.299 mm against the true 0.3).
    assert_eq!(auto.3.len(), 2);
    for s in &auto.3 {
        assert!((s - 0.3).abs() < 0.015, "estimated noise {s} vs the true 0.3 mm");
    }
    assert!(auto.0 <= full.0, "no worse against the truth: {} vs {} mm", auto.0, full.0);
    assert!(10 * auto.1 < full.1, "far fewer parameters: {} vs {}", auto.1, full.1);
    assert!(auto.2.len() < full.2.len(), "fewer stages: {:?} vs {:?}", auto.2, full.2);
}
