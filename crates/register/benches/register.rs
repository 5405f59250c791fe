//! Registration speed: a face-size case (synthetic face, 5 k patient points) and a femur with 50 k
//! patient points; the full schedule, and the full schedule with the noise-aware stop (patients
//! have σ = 0.3 mm), against the global stages only (the baseline) in the same run.

use criterion::{Criterion, criterion_group, criterion_main};
use meshmatch_field::PointField;
use meshmatch_register::{MatchTerm, Noise, Options, Stage, register};
use meshmatch_synth::{Deformation, FemurParams, PatientParams, face, femur, sample_patient};

struct Case {
    atlas: Vec<[f64; 3]>,
    nodes: Vec<usize>,
    points: Vec<[f64; 3]>,
    field: PointField,
}

fn case(mesh: meshmatch_mesh::Mesh, set: &str, n_points: usize) -> Case {
    let truth = Deformation::chain(vec![
        Deformation::Bend {
            origin: [0.0; 3],
            axis: [0.0, 0.0, 1.0],
            towards: [0.0, 1.0, 0.0],
            curvature: 3e-4,
        },
        Deformation::Scale { centre: [0.0; 3], factor: 1.05 },
        Deformation::Rotate {
            centre: [0.0; 3],
            matrix: meshmatch_synth::rotation_about([1.0, 0.3, 0.2], 0.3),
        },
    ]);
    let params = PatientParams { seed: 5, n_points, noise_sigma: 0.3, ..Default::default() };
    let patient = sample_patient(&mesh, set, &truth, &params).unwrap();
    let field = PointField::with_estimated_normals(patient.vertices.clone(), 12).unwrap();
    Case { nodes: mesh.node_sets[set].clone(), atlas: mesh.points, points: patient.vertices, field }
}

fn run(c: &Case, stages: Option<Vec<Stage>>, noise: Noise) -> f64 {
    let terms = [MatchTerm {
        nodes: c.nodes.clone(),
        field: &c.field,
        patient_points: &c.points,
        weight: 1.0,
        sigma: None,
    }];
    let mut opts = Options { noise, ..Options::default() };
    if let Some(s) = stages {
        opts.stages = s;
    }
    register(&c.atlas, &terms, &opts).unwrap().stages.last().unwrap().rms
}

fn bench(cr: &mut Criterion) {
    let global = vec![Stage::Rigid, Stage::Similarity, Stage::Affine, Stage::Quadratic];
    let face_case = case(face(&Default::default()), "external", 5_000);
    eprintln!(
        "face-size case: {} matched nodes, {} patient points",
        face_case.nodes.len(),
        face_case.points.len()
    );
    let femur_case = case(femur(&FemurParams::default()), "surface", 50_000);
    eprintln!(
        "femur case: {} matched nodes, {} patient points",
        femur_case.nodes.len(),
        femur_case.points.len()
    );
    let mut g = cr.benchmark_group("register");
    g.sample_size(10);
    let (off, sigma) = (Noise::Off, Noise::Sigma(0.3));
    g.bench_function("face_global_baseline", |b| b.iter(|| run(&face_case, Some(global.clone()), off)));
    g.bench_function("face_full", |b| b.iter(|| run(&face_case, None, off)));
    g.bench_function("face_full_noise_stop", |b| b.iter(|| run(&face_case, None, sigma)));
    g.bench_function("femur50k_global_baseline", |b| b.iter(|| run(&femur_case, Some(global.clone()), off)));
    g.bench_function("femur50k_full", |b| b.iter(|| run(&femur_case, None, off)));
    g.bench_function("femur50k_full_noise_stop", |b| b.iter(|| run(&femur_case, None, sigma)));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
