//! The GPU bundle (`make gpu-bundle`, `bundle/gpu-check.sh`) run as on a bare machine: copied
//! into an empty directory and run there with nothing but a Python venv holding a plain
//! `pip install torch==2.11.0` (no cargo on PATH, no pybullet, no repository), at smoke sizes
//! on the CPU; what comes back evaluates here (train elsewhere, evaluate on this machine).
//!
//! Slow (`make test-slow`): the venv is made once under `target/bundle-torch-venv` (a torch
//! download of a few GB), or named by `TPTF_TORCH_VENV`.

mod common;

use common::{repo, run_ok, scratch, tptf, walk};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A venv with torch 2.11.0 and nothing else of this project: `TPTF_TORCH_VENV`, else made
/// under `target/` with the interpreter `.venv` was made from.
fn torch_venv() -> PathBuf {
    if let Some(dir) = std::env::var_os("TPTF_TORCH_VENV") {
        return PathBuf::from(dir);
    }
    let dir = repo().join("target/bundle-torch-venv");
    let python = dir.join("bin/python");
    let has_torch =
        |p: &Path| Command::new(p).args(["-c", "import torch"]).status().is_ok_and(|s| s.success());
    if !has_torch(&python) {
        let base = run_ok(
            Command::new(repo().join(".venv/bin/python"))
                .args(["-c", "import sys; print(sys.base_prefix)"]),
        );
        let base = PathBuf::from(base.trim()).join("bin/python3");
        run_ok(Command::new(base).arg("-m").arg("venv").arg(&dir));
        run_ok(Command::new(dir.join("bin/pip")).args(["install", "-q", "torch==2.11.0"]));
    }
    let other = Command::new(&python)
        .args(["-c", "import pybullet"])
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(!other.success(), "{}: the bare venv must not hold pybullet", dir.display());
    dir
}

/// Runs the bundle's entry point in `cwd` the way a bare machine would: a PATH of the system's
/// directories only (no cargo, no project venv) and the venv's Python named.
fn gpu_check(bundle: &Path, cwd: &Path, venv: &Path, out: &Path) -> std::process::Output {
    Command::new(bundle.join("gpu-check.sh"))
        .args(["--device", "cpu", "--size", "smoke", "--out"])
        .arg(out)
        .current_dir(cwd)
        .env_clear()
        .env("PATH", "/usr/local/bin:/usr/bin:/bin")
        .env("HOME", cwd)
        .env("OMP_NUM_THREADS", "1")
        .env("TPTF_PYTHON", venv.join("bin/python"))
        .output()
        .unwrap()
}

#[test]
#[ignore = "slow (a torch venv, the simulator, a bundle run): make test-slow"]
fn the_bundle_trains_from_an_empty_directory_with_only_torch_and_its_checkpoints_score_here() {
    let venv = torch_venv();
    let root = scratch("gpu-bundle");
    let data = root.join("data");
    for (split, n) in [("train", "1"), ("test", "1")] {
        run_ok(
            tptf().args(["demos", "--task", "block-insertion", "--split", split, "--n", n]).args([
                "--workers",
                "1",
                "--quiet",
                "--root",
                data.to_str().unwrap(),
            ]),
        );
    }
    let bundle = root.join("made/bundle");
    run_ok(
        Command::new(repo().join("scripts/gpu_bundle.sh"))
            .arg(&bundle)
            .arg(&data)
            .current_dir(repo())
            .env("TPTF_BIN", env!("CARGO_BIN_EXE_tptf")),
    );
    let size: u64 = walk(&bundle).iter().map(|f| f.metadata().unwrap().len()).sum();
    assert!(size < 60 << 20, "the bundle is {size} bytes");

    // Moved to a machine that has nothing else: an empty directory, the bundle copied in.
    let bare = root.join("bare");
    std::fs::create_dir_all(&bare).unwrap();
    run_ok(Command::new("cp").arg("-r").arg(&bundle).arg(bare.join("bundle")));
    let out = bare.join("out");
    let run = gpu_check(&bare.join("bundle"), &bare, &venv, &out);
    let log = format!(
        "{}\n{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(run.status.success(), "gpu-check.sh failed:\n{log}");
    let files = walk(&out);
    assert!(files.len() <= 8, "{} files come back: {files:?}", files.len());
    for f in &files {
        assert!(f.metadata().unwrap().len() < 16 << 20, "{} is 16 MiB or more", f.display());
    }

    // Unpacked here, the runs trained there score here.
    let back = root.join("back");
    std::fs::create_dir_all(&back).unwrap();
    run_ok(Command::new("tar").arg("-xJf").arg(out.join("results.tar.xz")).current_dir(&back));
    let bench = common::json(&back.join("reports/bench.json"));
    assert_eq!(bench["provenance"]["device"], "cpu", "{bench}");
    for model in ["sptptf", "transporter"] {
        let name = format!("gpu-check-{model}-block-insertion-1");
        let parts: Vec<PathBuf> = files
            .iter()
            .filter(|f| f.file_name().unwrap().to_string_lossy().starts_with(&name))
            .cloned()
            .collect();
        assert!(!parts.is_empty(), "{name}: no weights came back: {files:?}");
        let joined = root.join(format!("{name}.tar.xz"));
        let mut bytes = Vec::new();
        for p in &parts {
            bytes.extend(std::fs::read(p).unwrap());
        }
        std::fs::write(&joined, bytes).unwrap();
        run_ok(Command::new("tar").arg("-xJf").arg(&joined).current_dir(&back));
        let run_dir = back.join("runs").join(&name);
        assert!(run_dir.join("loss.csv").is_file(), "{name}: no loss log");
        run_ok(
            tptf()
                .arg("eval")
                .arg("--run")
                .arg(&run_dir)
                .arg("--data")
                .arg(&data)
                .args(["--workers", "1"]),
        );
        let eval = common::json(&run_dir.join("eval/iter-000004.json"));
        assert_eq!(eval["episodes"].as_array().map(Vec::len), Some(1), "{name}: {eval}");
    }

    // Another torch than the bundle's is refused, naming both.
    let stale = bare.join("bundle/TORCH_VERSION");
    std::fs::write(&stale, "2.10.0\n").unwrap();
    let run = gpu_check(&bare.join("bundle"), &bare, &venv, &bare.join("out-refused"));
    let err =
        format!("{}{}", String::from_utf8_lossy(&run.stdout), String::from_utf8_lossy(&run.stderr));
    assert!(!run.status.success());
    assert!(err.contains("2.11.0") && err.contains("2.10.0"), "{err}");
    std::fs::remove_dir_all(&root).unwrap();
}
