//! Speed of the distance fields, each against a baseline measured in the same run:
//! the point field against raw kiddo, 2 threads against 1, the octree map against the exact field.
//! `cargo bench -p meshmatch-field -- --warm-up-time 1 --measurement-time 3`

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use meshmatch_field::{DistanceField, Hit, OctreeMap, OctreeParams, PointField, SurfaceField};

/// Queries per iteration of the nearest-point group: 1 M as in the issue, or `FIELD_BENCH_QUERIES`
/// (fewer keep a loaded machine's run short).
fn n_queries() -> usize {
    std::env::var("FIELD_BENCH_QUERIES").ok().and_then(|q| q.parse().ok()).unwrap_or(1_000_000)
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

fn nearest_point(c: &mut Criterion) {
    let points = common::shell(100_000, 50.0, 1.0, 1);
    // Registration queries: atlas points within a few mm of the patient surface.
    let queries = common::shell(n_queries(), 50.0, 2.0, 2);
    let tree = ImmutableKdTree::<f64, 3>::new_from_slice(&points).unwrap();
    let field = PointField::new(points.clone()).unwrap();
    let mut out = vec![Hit::default(); queries.len()];
    // Each thread count gets its own explicit pool in the same run, so the 1- and 2-thread rows
    // compare directly (meaningful only on an otherwise idle machine).
    let mut g = c.benchmark_group("nearest_point_100k_points");
    g.sample_size(10).throughput(Throughput::Elements(queries.len() as u64));
    g.bench_function("raw_kiddo_1_thread", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for q in &queries {
                let r = tree.query(q).nearest_one::<SquaredEuclidean<f64>>().execute();
                s += r.distance + r.item as f64;
            }
            black_box(s)
        })
    });
    g.bench_function("point_field_1_thread", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for q in &queries {
                let h = field.query(*q);
                s += h.distance + h.index as f64;
            }
            black_box(s)
        })
    });
    for threads in [1, 2] {
        let p = pool(threads);
        g.bench_function(format!("point_field_batch_{threads}_threads"), |b| {
            b.iter(|| p.install(|| field.query_batch(&queries, &mut out)))
        });
    }
    g.finish();
}

fn surfaces(c: &mut Criterion) {
    // About 100 k triangles on a bumpy 100 mm object.
    let s = common::blob([0.0; 3], 50.0, 0.1, 159, 316);
    let t0 = Instant::now();
    let exact = SurfaceField::new(&s).unwrap();
    eprintln!(
        "surface: {} triangles, signed {}, BVH built in {:.3} s, {:.1} MB",
        exact.n_triangles(),
        exact.is_signed(),
        t0.elapsed().as_secs_f64(),
        exact.memory_bytes() as f64 / 1e6
    );
    let queries = common::shell(100_000, 50.0, 5.0, 3);
    let mut out = vec![Hit::default(); queries.len()];
    let params = OctreeParams { eps: 0.05, padding: 10.0, ..OctreeParams::default() };
    let p2 = pool(2);
    let map = p2.install(|| OctreeMap::build(&exact, &params).unwrap());

    let mut g = c.benchmark_group("surface_100k_triangles_100k_queries");
    g.sample_size(10).throughput(Throughput::Elements(queries.len() as u64));
    // Single queries in random order, one thread: no Morton sort, no warm start.
    let single = |field: &dyn DistanceField| {
        let mut s = 0.0;
        for q in &queries {
            let h = field.query(*q);
            s += h.distance + h.gradient[0];
        }
        s
    };
    g.bench_function("exact_triangle_single_1_thread", |b| b.iter(|| black_box(single(&exact))));
    g.bench_function("octree_map_single_1_thread", |b| b.iter(|| black_box(single(&map))));
    for threads in [1, 2] {
        let p = pool(threads);
        g.bench_function(format!("exact_triangle_batch_{threads}_threads"), |b| {
            b.iter(|| p.install(|| exact.query_batch(&queries, &mut out)))
        });
        g.bench_function(format!("octree_map_batch_{threads}_threads"), |b| {
            b.iter(|| p.install(|| map.query_batch(&queries, &mut out)))
        });
    }
    g.finish();

    // The build takes seconds: timed once per thread count instead of criterion's 10 samples.
    let p1 = pool(1);
    let t0 = Instant::now();
    let map1 = p1.install(|| OctreeMap::build(&exact, &params).unwrap());
    let one = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let map2 = p2.install(|| OctreeMap::build(&exact, &params).unwrap());
    let two = t0.elapsed().as_secs_f64();
    assert_eq!(map1.stats(), map2.stats());
    eprintln!(
        "octree build, eps {}: 1 thread {one:.3} s, 2 threads {two:.3} s, speed-up {:.2}x; {} leaves, {:.1} MB",
        params.eps,
        one / two,
        map2.stats().leaves,
        map2.stats().bytes as f64 / 1e6
    );
}

criterion_group!(benches, nearest_point, surfaces);
criterion_main!(benches);
