//! Regularisation speed against baselines measured in the same run:
//! - a face-size mixed block (6,912 elements, 5% irregular): untangle, paper,
//!   and the same block undamaged (the whole-mesh certification scan alone);
//! - a 1M-element hex block with 1% irregular elements against the same
//!   block undamaged;
//! - 100k and 1M hex blocks with the same 2,000 irregular elements: the cost
//!   follows the damage, not the mesh.

#[path = "../tests/support/mod.rs"]
mod support;

use criterion::{Criterion, criterion_group, criterion_main};
use meshmatch_mesh::Mesh;
use meshmatch_regularize::{Params, Strategy, regularize};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use support::{Fill, block, corner_irregular, warp};

/// Kicks interior lattice nodes of an `n³` hex block (no two within one
/// cube of each other) until `target` elements are irregular.
fn kick_block(mesh: &mut Mesh, n: usize, target: usize, seed: u64) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let id = |i: usize, j: usize, k: usize| (k * (n + 1) + j) * (n + 1) + i;
    let cell = |i: usize, j: usize, k: usize| (k * n + j) * n + i;
    let mut kicked = vec![false; mesh.n_points()];
    let mut count = 0;
    while count < target {
        let (i, j, k) = (rng.random_range(2..n - 1), rng.random_range(2..n - 1), rng.random_range(2..n - 1));
        let near =
            (i - 2..=i + 2).any(|a| (j - 2..=j + 2).any(|b| (k - 2..=k + 2).any(|c| kicked[id(a, b, c)])));
        if near {
            continue;
        }
        let v = id(i, j, k);
        kicked[v] = true;
        let d: [f64; 3] = [0, 1, 2].map(|_| rng.random_range(-1.0..1.0));
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-3);
        let m = rng.random_range(1.0..1.6);
        for (p, da) in mesh.points[v].iter_mut().zip(d) {
            *p += m * da / l;
        }
        for (a, b, c) in
            [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 0, 1), (1, 0, 1), (0, 1, 1), (1, 1, 1)]
        {
            if corner_irregular(mesh, cell(i - a, j - b, k - c)) {
                count += 1;
            }
        }
    }
    count
}

fn bench_face_size(c: &mut Criterion) {
    let mesh = support::face_size_case();
    let mut clean = block(Fill::Mixed, [24, 24, 10], 1.0);
    warp(&mut clean, 1.0, 3);
    let mut group = c.benchmark_group("face_size_5pct");
    group.sample_size(10);
    let params = Params::default();
    group.bench_function("clean_scan_only", |b| b.iter(|| regularize(&clean, &params).map(|o| o.report)));
    for strategy in [Strategy::Untangle, Strategy::Paper] {
        let params = Params { strategy, ..Params::default() };
        group.bench_function(strategy.name(), |b| b.iter(|| regularize(&mesh, &params).map(|o| o.report)));
    }
    group.finish();
}

fn bench_million(c: &mut Criterion) {
    let n = 100;
    let clean = block(Fill::Hex, [n, n, n], 1.0);
    let mut damaged = clean.clone();
    let irregular = kick_block(&mut damaged, n, n * n * n / 100, 9);
    eprintln!("hex block: {} elements, {} irregular", damaged.n_cells(), irregular);
    let params = Params::default();
    let mut group = c.benchmark_group("hex_1m");
    group.sample_size(10);
    group.bench_function("clean_scan_only", |b| b.iter(|| regularize(&clean, &params).map(|o| o.report)));
    group.bench_function("untangle_1pct", |b| b.iter(|| regularize(&damaged, &params).map(|o| o.report)));
    group.finish();
}

fn bench_scaling(c: &mut Criterion) {
    let params = Params::default();
    let mut group = c.benchmark_group("same_damage_2000");
    group.sample_size(10);
    for n in [46, 100] {
        let mut mesh = block(Fill::Hex, [n, n, n], 1.0);
        let irregular = kick_block(&mut mesh, n, 2000, 13);
        eprintln!("hex block: {} elements, {} irregular", mesh.n_cells(), irregular);
        group.bench_function(format!("hex_{}k", mesh.n_cells() / 1000), |b| {
            b.iter(|| regularize(&mesh, &params).map(|o| o.report))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_face_size, bench_million, bench_scaling);
criterion_main!(benches);
