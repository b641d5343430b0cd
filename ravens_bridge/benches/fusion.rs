//! Heightmap fusion (docs/benchmark.md §4.2) on a real recorded observation: `fusion/rust_fuse`
//! (the binning built for this CPU's features where it has them, as the pipeline runs it) and
//! `fusion/rust_fuse_portable` (the portable build).
//!
//! The observation (block-insertion, seed 1) is written once by `tests/fixture.py` into
//! `target/fusion-fixture/` (Python: `TPTF_PYTHON`, else `<workspace>/.venv/bin/python`); the
//! same run records numpy's `fuse` median time there, which this bench prints for comparison.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Command;

use criterion::{criterion_group, criterion_main, Criterion};
use ravens_bridge::heightmap::Fusion;

const TASK: &str = "block-insertion";
const SEED: &str = "1";

/// Directory holding the fixture, produced on first use.
fn fixture_dir() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest.join("../target"));
    let dir = target.join("fusion-fixture").join(format!("{TASK}-{SEED}"));
    if !dir.join("numpy_fuse_seconds.txt").exists() {
        let python = std::env::var_os("TPTF_PYTHON")
            .map(PathBuf::from)
            .unwrap_or_else(|| manifest.join("../.venv/bin/python"));
        assert!(python.exists(), "Python {} not found: set TPTF_PYTHON", python.display());
        let status = Command::new(&python)
            .arg(manifest.join("tests/fixture.py"))
            .args([dir.as_os_str(), TASK.as_ref(), SEED.as_ref()])
            .status()
            .expect("cannot run fixture.py");
        assert!(status.success(), "fixture.py failed: {status}");
    }
    dir
}

fn bench(c: &mut Criterion) {
    let dir = fixture_dir();
    let colors = std::fs::read(dir.join("color.u8")).unwrap();
    let depths: Vec<f32> = std::fs::read(dir.join("depth.f32"))
        .unwrap()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let numpy = std::fs::read_to_string(dir.join("numpy_fuse_seconds.txt")).unwrap();
    eprintln!("numpy fuse on the same observation: median {} s", numpy.trim());
    let fusion = Fusion::agent();
    c.bench_function("fusion/rust_fuse", |b| {
        b.iter(|| fusion.fuse(black_box(&colors), black_box(&depths)).unwrap())
    });
    let portable = Fusion::agent().portable();
    c.bench_function("fusion/rust_fuse_portable", |b| {
        b.iter(|| portable.fuse(black_box(&colors), black_box(&depths)).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
