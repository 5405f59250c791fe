//! Reading and writing 1 M hex8 in .vtu (zlib), .inp, .msh (4.1 ASCII) and legacy .vtk (ASCII),
//! against a baseline in the same run: the same arrays as raw little-endian bytes.
//!
//! `cargo bench -p meshmatch-io --bench formats -- --warm-up-time 1 --measurement-time 3`
//! (env `MESHMATCH_BENCH_N` = cells per side, default 100 -> 1,000,000 hex8).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use meshmatch_mesh::{CellType, Mesh};

fn grid(n: usize) -> Mesh {
    let p = n + 1;
    let (mut pts, cubes) = meshmatch_synth::cube_grid([n; 3], 0.5);
    for (q, x) in pts.iter_mut().enumerate() {
        x[1] += 1e-3 * (q % p) as f64;
    }
    let mut m = Mesh::new(pts);
    for (q, c) in cubes.iter().enumerate() {
        m.push_cell_with_material(CellType::Hex8, c, 1 + (q / (n * n) * 2 / n) as i32);
    }
    m.element_sets.insert("bottom".into(), (0..n * n).collect());
    m.node_sets.insert("base".into(), (0..p * p).collect());
    m
}

/// The baseline: points, connectivity and materials as raw little-endian bytes, no format at all.
fn write_raw(mesh: &Mesh, path: &std::path::Path) {
    let mut b = Vec::with_capacity(24 * mesh.n_points() + 8 * mesh.connectivity.len() + 4 * mesh.n_cells());
    for p in &mesh.points {
        p.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
    }
    mesh.connectivity.iter().for_each(|&i| b.extend_from_slice(&(i as u64).to_le_bytes()));
    mesh.materials.iter().for_each(|&m| b.extend_from_slice(&m.to_le_bytes()));
    std::fs::write(path, b).unwrap();
}

/// Reads the baseline file back into vectors (sizes known).
fn read_raw(path: &std::path::Path, n_points: usize, n_conn: usize) -> (Vec<[f64; 3]>, Vec<usize>, Vec<i32>) {
    let b = std::fs::read(path).unwrap();
    let f = |i: usize| f64::from_le_bytes(b[8 * i..8 * i + 8].try_into().unwrap());
    let points = (0..n_points).map(|i| [f(3 * i), f(3 * i + 1), f(3 * i + 2)]).collect();
    let c0 = 24 * n_points;
    let conn = (0..n_conn)
        .map(|i| u64::from_le_bytes(b[c0 + 8 * i..c0 + 8 * i + 8].try_into().unwrap()) as usize)
        .collect();
    let m0 = c0 + 8 * n_conn;
    let mats = b[m0..].chunks_exact(4).map(|c| i32::from_le_bytes(c.try_into().unwrap())).collect();
    (points, conn, mats)
}

fn formats(c: &mut Criterion) {
    let n: usize = std::env::var("MESHMATCH_BENCH_N").ok().and_then(|s| s.parse().ok()).unwrap_or(100);
    let mesh = grid(n);
    let dir = tempfile::tempdir().unwrap();
    let mut g = c.benchmark_group(format!("{}_hex8", mesh.n_cells()));
    g.sample_size(10);
    let raw = dir.path().join("grid.raw");
    g.bench_function("write_raw_baseline", |b| b.iter(|| write_raw(black_box(&mesh), &raw)));
    g.bench_function("read_raw_baseline", |b| {
        b.iter(|| read_raw(black_box(&raw), mesh.n_points(), mesh.connectivity.len()))
    });
    for ext in ["inp", "msh", "vtu", "vtk"] {
        let path = dir.path().join(format!("grid.{ext}"));
        g.bench_function(format!("write_{ext}"), |b| {
            b.iter(|| meshmatch_io::write_mesh(black_box(&mesh), &path).unwrap())
        });
        g.bench_function(format!("read_{ext}"), |b| {
            b.iter(|| meshmatch_io::read_mesh(black_box(&path)).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, formats);
criterion_main!(benches);
