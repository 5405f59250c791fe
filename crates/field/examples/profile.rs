//! Quick CPU-time figures for profiling (`perf record`, callgrind) on a loaded machine; the
//! benchmarks with baselines are in `benches/field.rs`.
//!
//! `cargo run --release -p meshmatch-field --example profile -- [exact|batch|octree|all] [n_theta]`
//! (`batch`: only the exact field's batches on a 1-thread pool, `REPS` times, for callgrind).
#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use meshmatch_field::{DistanceField, Hit, OctreeMap, OctreeParams, SurfaceField};

/// CPU time of this thread in seconds (Linux schedstat).
fn thread_cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    s.split_whitespace().next().and_then(|t| t.parse::<f64>().ok()).unwrap_or(0.0) * 1e-9
}

/// CPU time of the whole process in seconds (utime + stime, 10 ms ticks).
fn process_cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let Some(close) = s.rfind(')') else { return 0.0 };
    let f: Vec<f64> = s[close + 2..].split_whitespace().map(|t| t.parse().unwrap_or(0.0)).collect();
    (f[11] + f[12]) / 100.0
}

/// Batch throughput at 1 and 2 threads: wall clock and per CPU second.
fn batch(field: &dyn DistanceField, queries: &[[f64; 3]], name: &str) {
    let mut out = vec![Hit::default(); queries.len()];
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| field.query_batch(queries, &mut out));
        let reps = 5;
        let (t0, c0) = (Instant::now(), process_cpu());
        for _ in 0..reps {
            pool.install(|| field.query_batch(queries, &mut out));
        }
        let n = (reps * queries.len()) as f64;
        eprintln!(
            "{name} batch, {threads} threads: {:.0} q/s wall, {:.0} q/s per CPU second",
            n / t0.elapsed().as_secs_f64(),
            n / (process_cpu() - c0)
        );
    }
}

fn main() {
    let what = std::env::args().nth(1).unwrap_or_else(|| "all".into());
    let nt: usize = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(159);
    let s = common::blob([0.0; 3], 50.0, 0.1, nt, 2 * nt - 2);
    let t0 = Instant::now();
    let exact = SurfaceField::new(&s).unwrap();
    eprintln!(
        "{} triangles, signed {}, BVH {:.3} s, {:.1} MB",
        exact.n_triangles(),
        exact.is_signed(),
        t0.elapsed().as_secs_f64(),
        exact.memory_bytes() as f64 / 1e6
    );
    let n_queries = std::env::var("QUERIES").ok().and_then(|q| q.parse().ok()).unwrap_or(100_000);
    let queries = common::shell(n_queries, 50.0, 5.0, 3);
    if what == "batch" {
        let reps = std::env::var("REPS").ok().and_then(|r| r.parse().ok()).unwrap_or(1);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let mut out = vec![Hit::default(); queries.len()];
        let c0 = process_cpu();
        for _ in 0..reps {
            pool.install(|| exact.query_batch(&queries, &mut out));
        }
        let sum: f64 = out.iter().map(|h| h.distance).sum();
        let n = (reps * queries.len()) as f64;
        eprintln!(
            "exact batch, 1 thread: {:.0} q/s per CPU second (checksum {sum})",
            n / (process_cpu() - c0)
        );
        return;
    }
    if what != "octree" {
        let c0 = thread_cpu();
        let sum: f64 = queries.iter().map(|q| exact.query(*q).distance).sum();
        let dc = thread_cpu() - c0;
        eprintln!(
            "exact single queries: {:.2} us CPU each (checksum {sum})",
            dc / queries.len() as f64 * 1e6
        );
        if std::env::var_os("NO_BATCH").is_none() {
            batch(&exact, &queries, "exact");
        }
    }
    if what != "exact" {
        let params = OctreeParams { eps: 0.05, padding: 10.0, ..OctreeParams::default() };
        let (t0, c0) = (Instant::now(), process_cpu());
        let map = OctreeMap::build(&exact, &params).unwrap();
        eprintln!(
            "octree build: {:.3} s wall, {:.2} s CPU, {:?}",
            t0.elapsed().as_secs_f64(),
            process_cpu() - c0,
            map.stats()
        );
        for _ in 0..3 {
            let c0 = thread_cpu();
            let sum: f64 = queries.iter().map(|q| map.query(*q).distance).sum();
            let dc = thread_cpu() - c0;
            eprintln!(
                "octree single queries: {:.1} ns CPU each (checksum {sum})",
                dc / queries.len() as f64 * 1e9
            );
        }
        batch(&map, &queries, "octree");
    }
}
