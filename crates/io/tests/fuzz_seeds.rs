//! The fuzz seeds and every crash the fuzzer found (`fuzz/corpus/`, `fuzz/regressions/`) run
//! through the parsers without a panic, and so does every truncation of every seed.

use std::path::PathBuf;

fn files(kind: &str, target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz").join(kind).join(target);
    let Ok(entries) = std::fs::read_dir(&dir) else { return Vec::new() };
    let mut out: Vec<(PathBuf, Vec<u8>)> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    out.sort();
    out
}

#[test]
fn regressions_and_truncated_seeds_do_not_panic() {
    let mut runs = 0;
    for &t in meshmatch_io::fuzz::TARGETS {
        let seeds = files("corpus", t);
        assert!(!seeds.is_empty(), "fuzz/corpus/{t} has no seeds");
        for (path, b) in seeds.iter().chain(&files("regressions", t)) {
            let r = std::panic::catch_unwind(|| meshmatch_io::fuzz::run(t, b));
            assert!(r.is_ok(), "{t}: {} panics", path.display());
            runs += 1;
        }
        for (path, b) in &seeds {
            for n in 0..b.len() {
                let r = std::panic::catch_unwind(|| meshmatch_io::fuzz::run(t, &b[..n]));
                assert!(r.is_ok(), "{t}: the first {n} bytes of {} panic", path.display());
                runs += 1;
            }
        }
    }
    assert!(runs > 1000, "{runs}");
}
