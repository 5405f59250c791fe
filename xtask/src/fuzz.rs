//! `cargo xtask fuzz`: drives meshmatch-io's parsers with mutated bytes, on stable Rust.
//!
//! Each target runs in a child process (this binary, `fuzz --worker`) for the given time.
//! The child mutates seeds (the committed `fuzz/corpus/<target>/`, the files of
//! `fuzz/regressions/<target>/`, and files our own writers make), keeps inputs that reach a
//! new outcome (the signature `meshmatch_io::fuzz::run` returns), catches panics and saves
//! each input that panicked to `fuzz/artifacts/<target>/`. Before each run it writes the input
//! to `fuzz/artifacts/<target>/.current`, so when the child dies (abort, stack overflow, out
//! of memory, or its watchdog after 10 s on one input) the parent saves that input as the
//! crash and starts a new child for the time left. `--libfuzzer` runs the cargo-fuzz targets
//! of `fuzz/` instead (nightly only).

use std::collections::{BTreeMap, HashSet};
use std::io::{BufRead, BufReader};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use meshmatch_io::fuzz::TARGETS;
use meshmatch_mesh::{CellType, DataArray, Mesh, Surface};

/// Arguments of `cargo xtask fuzz`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Run only this target (default: all, one after the other).
    #[arg(long)]
    pub target: Option<String>,
    /// Seconds per target.
    #[arg(long, default_value_t = 60)]
    pub seconds: u64,
    /// Seed of the mutation generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run the cargo-fuzz (libFuzzer) targets instead; needs cargo-fuzz and a nightly toolchain.
    #[arg(long)]
    pub libfuzzer: bool,
    /// With --libfuzzer: only build the targets.
    #[arg(long)]
    pub build_only: bool,
    /// Internal: run one target in this process.
    #[arg(long, hide = true)]
    pub worker: bool,
}

/// Largest input the mutator makes (bytes).
const MAX_LEN: usize = 1 << 16;
/// Most inputs kept in the in-memory corpus.
const MAX_CORPUS: usize = 4096;
/// Seconds one input may run before the watchdog calls it a hang.
const HANG_SECONDS: u64 = 10;

/// Run the fuzz targets.
pub fn run(args: Args) -> anyhow::Result<()> {
    let targets: Vec<&str> = match &args.target {
        Some(t) if TARGETS.contains(&t.as_str()) => vec![t.as_str()],
        Some(t) => bail!("unknown fuzz target '{t}' (one of {})", TARGETS.join(", ")),
        None => TARGETS.to_vec(),
    };
    if args.libfuzzer {
        return libfuzzer(&args, &targets);
    }
    if args.worker {
        return worker(targets[0], args.seconds, args.seed);
    }
    let exe = std::env::current_exe().context("finding the xtask binary")?;
    let mut total_crashes = 0;
    for t in targets {
        let (mut execs, mut crashes, mut restarts) = (0u64, 0u64, 0u64);
        let start = Instant::now();
        let mut seed = args.seed;
        loop {
            let left = args.seconds.saturating_sub(start.elapsed().as_secs());
            if left == 0 {
                break;
            }
            let mut child = Command::new(&exe)
                .args(["fuzz", "--worker", "--target", t, "--seconds", &left.to_string()])
                .args(["--seed", &seed.to_string()])
                .stdout(Stdio::piped())
                .spawn()
                .with_context(|| format!("starting the fuzz worker for {t}"))?;
            let out = child.stdout.take().expect("piped stdout");
            for line in BufReader::new(out).lines() {
                let line = line?;
                if let Some(r) = line.strip_prefix("fuzz-result ") {
                    let v: Vec<u64> = r.split_whitespace().filter_map(|x| x.parse().ok()).collect();
                    execs += v.first().copied().unwrap_or(0);
                    crashes += v.get(1).copied().unwrap_or(0);
                } else {
                    println!("{line}");
                }
            }
            let status = child.wait()?;
            if status.success() {
                break;
            }
            // The child died on one input: keep it as the crash.
            let dir = artifacts(t);
            let current = std::fs::read(dir.join(".current")).unwrap_or_default();
            let file = dir.join(format!("abort-{:016x}", fnv(&current)));
            std::fs::write(&file, &current)?;
            eprintln!(
                "xtask fuzz: {t}: the worker died ({status}) on {} ({} bytes)",
                file.display(),
                current.len()
            );
            crashes += 1;
            restarts += 1;
            seed = seed.wrapping_add(0x9e37_79b9);
        }
        let secs = start.elapsed().as_secs_f64();
        println!(
            "xtask fuzz: {t}: {execs} inputs in {secs:.0} s ({:.0}/s), {crashes} crashes, {restarts} restarts",
            execs as f64 / secs.max(1e-9)
        );
        total_crashes += crashes;
    }
    if total_crashes > 0 {
        bail!("{total_crashes} crashing inputs; they are in fuzz/artifacts/<target>/");
    }
    Ok(())
}

fn artifacts(target: &str) -> PathBuf {
    crate::workspace_root().join("fuzz/artifacts").join(target)
}

/// One target in this process until `seconds` have passed; prints `fuzz-result EXECS CRASHES`.
fn worker(target: &str, seconds: u64, seed: u64) -> anyhow::Result<()> {
    let dir = artifacts(target);
    std::fs::create_dir_all(&dir)?;
    let current = std::fs::File::create(dir.join(".current"))?;
    let mut corpus = seeds(target)?;
    if corpus.is_empty() {
        bail!("no seeds for {target}");
    }
    // Panics are caught and reported here, not printed by the default hook.
    let last_panic: Arc<std::sync::Mutex<String>> = Arc::default();
    let lp = last_panic.clone();
    std::panic::set_hook(Box::new(move |info| {
        let loc = info.location().map(|l| format!("{}:{}", l.file(), l.line())).unwrap_or_default();
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        *lp.lock().unwrap_or_else(|e| e.into_inner()) = format!("{loc}: {msg}");
    }));
    let progress = Arc::new(AtomicU64::new(0));
    let p = progress.clone();
    std::thread::spawn(move || {
        let mut seen = (0, Instant::now());
        loop {
            std::thread::sleep(Duration::from_millis(500));
            let now = p.load(Ordering::Relaxed);
            if now != seen.0 {
                seen = (now, Instant::now());
            } else if seen.1.elapsed() > Duration::from_secs(HANG_SECONDS) {
                eprintln!("xtask fuzz: one input ran for more than {HANG_SECONDS} s");
                std::process::abort();
            }
        }
    });
    let mut rng = Rng(seed.wrapping_mul(0x2545_f491_4f6c_dd1d) | 1);
    let mut outcomes = HashSet::new();
    for s in &corpus {
        if let Some(sig) = meshmatch_io::fuzz::run(target, s) {
            outcomes.insert(sig);
        }
    }
    let mut crash_sites: BTreeMap<String, usize> = BTreeMap::new();
    let (mut execs, mut crashes) = (0u64, 0u64);
    let deadline = Instant::now() + Duration::from_secs(seconds);
    while Instant::now() < deadline {
        for _ in 0..64 {
            let input = mutate(&corpus, &mut rng);
            current.set_len(0)?;
            current.write_all_at(&input, 0)?;
            match std::panic::catch_unwind(|| meshmatch_io::fuzz::run(target, &input)) {
                Ok(sig) => {
                    if let Some(sig) = sig
                        && outcomes.insert(sig)
                        && corpus.len() < MAX_CORPUS
                    {
                        corpus.push(input);
                    }
                }
                Err(_) => {
                    crashes += 1;
                    let site = last_panic.lock().unwrap_or_else(|e| e.into_inner()).clone();
                    // One report per panic location (the message varies with the input).
                    let at = site.split(": ").next().unwrap_or("").to_string();
                    let n = crash_sites.entry(at).or_default();
                    *n += 1;
                    if *n == 1 {
                        let file = dir.join(format!("crash-{:016x}", fnv(&input)));
                        std::fs::write(&file, &input)?;
                        println!("xtask fuzz: {target}: panic at {site}; input in {}", file.display());
                    }
                }
            }
            execs += 1;
            progress.store(execs, Ordering::Relaxed);
        }
    }
    println!(
        "xtask fuzz: {target}: corpus {} inputs, {} outcomes, {} panic sites",
        corpus.len(),
        outcomes.len(),
        crash_sites.len()
    );
    println!("fuzz-result {execs} {crashes}");
    Ok(())
}

/// The committed corpus and regressions of `target`, and files our writers make.
fn seeds(target: &str) -> anyhow::Result<Vec<Vec<u8>>> {
    let root = crate::workspace_root().join("fuzz");
    let mut out = Vec::new();
    for dir in [root.join("corpus").join(target), root.join("regressions").join(target)] {
        if let Ok(entries) = std::fs::read_dir(&dir) {
            let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
            paths.sort();
            for p in paths {
                out.push(std::fs::read(&p).with_context(|| format!("reading {}", p.display()))?);
            }
        }
    }
    let tmp = tempfile::tempdir()?;
    let d = tmp.path();
    let mixed = sample_mesh(CellType::ALL);
    let write = |mesh: &Mesh, name: &str, format: meshmatch_io::MeshFormat| -> anyhow::Result<()> {
        meshmatch_io::write_mesh_as(mesh, &d.join(name), format).map(|_| ()).map_err(anyhow::Error::from)
    };
    let read = |name: &str| std::fs::read(d.join(name)).unwrap_or_default();
    let pair = |a: &str, b: &str| [read(a), vec![0], read(b)].concat();
    use meshmatch_io::MeshFormat as F;
    match target {
        "vtk_legacy" => {
            write(&mixed, "m.vtk", F::VtkLegacy)?;
            out.push(read("m.vtk"));
            meshmatch_io::write_surface(&sample_surface(), &d.join("s.vtk"))?;
            out.push(read("s.vtk"));
        }
        "vtu" => {
            write(&mixed, "m.vtu", F::Vtu)?;
            out.push(read("m.vtu"));
            meshmatch_io::write_surface(&sample_surface(), &d.join("s.vtp"))?;
            out.push(read("s.vtp"));
        }
        "abaqus" => {
            write(&mixed, "m.inp", F::Abaqus)?;
            out.push(read("m.inp"));
        }
        "gmsh" => {
            for (f, n) in [(F::Gmsh41, "a"), (F::Gmsh41Binary, "b"), (F::Gmsh22, "c"), (F::Gmsh22Binary, "d")]
            {
                write(&mixed, &format!("{n}.msh"), f)?;
                out.push(read(&format!("{n}.msh")));
            }
        }
        "ansys" => {
            write(&sample_mesh(&CellType::ALL[..4]), "m.elem", F::Ansys)?;
            out.push(pair("m.node", "m.elem"));
        }
        "tetgen" => {
            write(&sample_mesh(&[CellType::Tet4, CellType::Tet4]), "m.ele", F::TetGen)?;
            out.push(pair("m.node", "m.ele"));
        }
        _ => {
            let s = sample_surface();
            for name in ["s.stl", "s.ply", "s.obj"] {
                meshmatch_io::write_surface(&s, &d.join(name))?;
                out.push(read(name));
            }
            out.push(b"x,y,z\n0,0,0\n1,0,0\n0,1,0.5\n".to_vec());
            out.push(b"0 0 0 0 0 1\n1 0 0 0 0 1\n".to_vec());
        }
    }
    out.retain(|s| !s.is_empty());
    Ok(out)
}

/// One element of each kind (consecutive nodes), with sets, labels and data arrays.
fn sample_mesh(kinds: &[CellType]) -> Mesh {
    let n: usize = kinds.iter().map(|k| k.node_count()).sum();
    let mut m =
        Mesh::new((0..n).map(|i| [i as f64 * 0.5, (i % 3) as f64 - 1.25, (i % 5) as f64 * 1e-3]).collect());
    let mut base = 0;
    for (i, &k) in kinds.iter().enumerate() {
        let nodes: Vec<usize> = (base..base + k.node_count()).collect();
        m.push_cell_with_material(k, &nodes, i as i32 + 1);
        base += k.node_count();
    }
    m.node_sets.insert("tips".into(), vec![0, n - 1]);
    m.element_sets.insert("first".into(), vec![0]);
    m.node_ids = Some((0..n as u64).map(|i| 10 + 3 * i).collect());
    m.point_data.push(DataArray::f64("u", 3, (0..3 * n).map(|i| i as f64 * 0.25).collect()));
    m
}

fn sample_surface() -> Surface {
    Surface {
        vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        triangles: vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
        normals: None,
    }
}

/// xorshift64* (no dependency; the sequence only has to be reproducible per seed).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in 0..n (n > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Numbers that break parsers: signs, zero, overflow, huge counts, non-finite values.
const NUMBERS: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "-0",
    "255",
    "256",
    "65535",
    "2147483647",
    "2147483648",
    "-2147483649",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "18446744073709551615",
    "99999999999999999999",
    "1e308",
    "1e309",
    "-1e309",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1.5",
    ".",
    "-",
    "e",
    "0x10",
    "",
];
/// Bytes with a meaning in some format.
const BYTES: &[u8] = b"\n\r\t ,;*$\"'<>/=_-+.0123456789eE\0\xff\x80";

/// One to four stacked mutations of a corpus entry (with crossover from another entry).
fn mutate(corpus: &[Vec<u8>], rng: &mut Rng) -> Vec<u8> {
    let mut b = corpus[rng.below(corpus.len())].clone();
    for _ in 0..1 + rng.below(4) {
        let len = b.len();
        match rng.below(12) {
            // Flip a bit.
            0 if len > 0 => {
                let i = rng.below(len);
                b[i] ^= 1 << rng.below(8);
            }
            // Set a byte to a meaningful or random value.
            1 if len > 0 => {
                let i = rng.below(len);
                b[i] = if rng.below(2) == 0 { BYTES[rng.below(BYTES.len())] } else { rng.next() as u8 };
            }
            // Insert bytes.
            2 => {
                let i = rng.below(len + 1);
                let n = 1 + rng.below(8);
                let ins: Vec<u8> = (0..n).map(|_| BYTES[rng.below(BYTES.len())]).collect();
                b.splice(i..i, ins);
            }
            // Delete a range.
            3 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(64));
                b.drain(i..i + n);
            }
            // Truncate.
            4 if len > 0 => b.truncate(rng.below(len)),
            // Duplicate a range in place.
            5 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(256));
                let r = b[i..i + n].to_vec();
                b.splice(i..i, r);
            }
            // Replace a number (a run of digits, sign, dot) by an interesting one.
            6 | 7 => {
                let starts: Vec<usize> = (0..len)
                    .filter(|&i| b[i].is_ascii_digit() && (i == 0 || !b[i - 1].is_ascii_alphanumeric()))
                    .collect();
                if !starts.is_empty() {
                    let s = starts[rng.below(starts.len())];
                    let mut e = s;
                    while e < len && (b[e].is_ascii_digit() || b[e] == b'.' || b[e] == b'e' || b[e] == b'-') {
                        e += 1;
                    }
                    let s = if s > 0 && b[s - 1] == b'-' { s - 1 } else { s };
                    b.splice(s..e, NUMBERS[rng.below(NUMBERS.len())].bytes());
                }
            }
            // Duplicate, delete or swap whole lines.
            8 | 9 => {
                let mut lines: Vec<Vec<u8>> =
                    b.split_inclusive(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
                if !lines.is_empty() {
                    let i = rng.below(lines.len());
                    match rng.below(3) {
                        0 => {
                            let l = lines[i].clone();
                            lines.insert(rng.below(lines.len() + 1), l);
                        }
                        1 => {
                            lines.remove(i);
                        }
                        _ => {
                            let j = rng.below(lines.len());
                            lines.swap(i, j);
                        }
                    }
                    b = lines.concat();
                }
            }
            // Splice in a piece of another entry.
            10 => {
                let o = &corpus[rng.below(corpus.len())];
                if !o.is_empty() {
                    let i = rng.below(o.len());
                    let n = 1 + rng.below((o.len() - i).min(512));
                    let at = rng.below(len + 1);
                    b.splice(at..at, o[i..i + n].iter().copied());
                }
            }
            // Overwrite 1, 2, 4 or 8 bytes with a little-endian boundary value (binary formats).
            _ => {
                let w = 1 << rng.below(4);
                if len >= w {
                    let i = rng.below(len - w + 1);
                    let v: u64 = [0, 1, u64::MAX, 1 << 31, 1 << 32, 0x7fff_ffff, rng.next()][rng.below(7)];
                    b[i..i + w].copy_from_slice(&v.to_le_bytes()[..w]);
                }
            }
        }
    }
    b.truncate(MAX_LEN);
    b
}

/// FNV-1a of the bytes (artifact names).
fn fnv(b: &[u8]) -> u64 {
    b.iter().fold(0xcbf2_9ce4_8422_2325, |h, &c| (h ^ c as u64).wrapping_mul(0x100_0000_01b3))
}

/// The cargo-fuzz targets of `fuzz/` (nightly).
fn libfuzzer(args: &Args, targets: &[&str]) -> anyhow::Result<()> {
    let root = crate::workspace_root();
    let ok = Command::new("cargo").args(["fuzz", "--version"]).output().is_ok_and(|o| o.status.success());
    if !ok {
        bail!("cargo-fuzz is not installed: run `cargo install cargo-fuzz` (it needs a nightly toolchain)");
    }
    for t in targets {
        let mut cmd = Command::new("cargo");
        cmd.current_dir(&root).arg("+nightly").arg("fuzz");
        if args.build_only {
            cmd.args(["build", t]);
        } else {
            let corpus: &Path = &root.join("fuzz/corpus").join(t);
            cmd.args(["run", t]).arg(corpus).arg("--").arg(format!("-max_total_time={}", args.seconds));
        }
        eprintln!("xtask fuzz: {t} (libFuzzer)");
        let status = cmd.status().with_context(|| format!("running cargo fuzz for {t}"))?;
        if !status.success() {
            bail!("fuzz target {t} failed ({status}); crashes are in fuzz/artifacts/{t}/");
        }
    }
    Ok(())
}
