//! A run's small outputs copied into a results directory (`tptf export`, `tptf run --results`,
//! the grid's collect): what is committed under `results/`.

use crate::error::{Context, Result};
use std::collections::BTreeMap;
use std::path::Path;
use tptf_core::checkpoint::{self, CheckpointPaths};
use tptf_episode::write_atomic;

/// Copies the small outputs of a run directory into `dir`: `run.json` (stages, summary and
/// provenance of the `tptf run` call), `config.yaml`, `loss.csv`, `checkpoints.json` (the
/// checkpoint files' sizes and SHA-256 digests, from their completion markers),
/// `eval/*.json` (and a multi-task run's `eval/<task>/*.json` and curves) and the curves
/// (`curves.svg`, and
/// `curves.png` where the run has one). A loss log without provenance comments (written before
/// training recorded them) gets one naming `run.json` and its commit. `dir` is replaced as a
/// whole ([`tptf_episode::replace_dir_with`]): files of an earlier export are not kept.
pub fn export(run_dir: &Path, dir: &Path) -> Result<()> {
    // The directory changes as a whole: no reader sees a new run.json beside old scores.
    tptf_episode::replace_dir_with(dir, |dir: &Path| export_into(run_dir, dir))
}

fn export_into(run_dir: &Path, dir: &Path) -> Result<()> {
    let read =
        |from: &Path| std::fs::read(from).with_context(|| format!("reading {}", from.display()));
    let run_json = read(&run_dir.join("run.json"))?;
    let report: serde_json::Value = serde_json::from_slice(&run_json)
        .with_context(|| format!("parsing {}", run_dir.join("run.json").display()))?;
    write_atomic(&dir.join("run.json"), &run_json)?;
    write_atomic(&dir.join("config.yaml"), &read(&run_dir.join("config.yaml"))?)?;
    let mut losses = read(&run_dir.join("loss.csv"))?;
    if !losses.starts_with(b"#") {
        let p = &report["provenance"];
        let line = format!(
            "# loss log of the run in run.json: commit {}, host {}, cpu {}; config: config.yaml\n",
            p["commit"].as_str().unwrap_or("unknown"),
            p["hostname"].as_str().unwrap_or("unknown"),
            p["cpu"].as_str().unwrap_or("unknown"),
        );
        losses.splice(0..0, line.into_bytes());
    }
    write_atomic(&dir.join("loss.csv"), &losses)?;
    write_checkpoint_digests(run_dir, dir, &report["provenance"])?;
    let eval_dir = run_dir.join("eval");
    copy_eval_files(&eval_dir, &dir.join("eval"))?;
    write_atomic(&dir.join("curves.svg"), &read(&eval_dir.join("curves.svg"))?)?;
    // Runs evaluated before figures had a PNG have only the SVG.
    copy_if_present(&eval_dir, dir, "curves.png")
}

/// Writes `dir/checkpoints.json`: the run's provenance and, per complete checkpoint of the run
/// (by iteration), the
/// size and SHA-256 of each file as its marker records them, so that the exported scores
/// (whose evaluation files name the weights they scored) can be traced to, and checked
/// against, the exact checkpoint files. Markers without digests give empty entries.
fn write_checkpoint_digests(
    run_dir: &Path,
    dir: &Path,
    provenance: &serde_json::Value,
) -> Result<()> {
    let mut digests = BTreeMap::new();
    for it in checkpoint::complete(run_dir)? {
        let state = checkpoint::read_state(&CheckpointPaths::new(run_dir, it).state)?;
        digests.insert(format!("{it}"), state.files);
    }
    // With the run's provenance (commit, machine), as every result file carries it.
    let record = serde_json::json!({"provenance": provenance, "checkpoints": digests});
    let json = serde_json::to_string_pretty(&record)? + "\n";
    Ok(write_atomic(&dir.join("checkpoints.json"), json.as_bytes())?)
}

/// Copies `from/file` into `to/file`, where it exists.
fn copy_if_present(from: &Path, to: &Path, file: &str) -> Result<()> {
    let source = from.join(file);
    if source.exists() {
        let bytes =
            std::fs::read(&source).with_context(|| format!("reading {}", source.display()))?;
        write_atomic(&to.join(file), &bytes)?;
    }
    Ok(())
}

/// Copies the JSON files of `from` into `to`, and those of each subdirectory (a multi-task
/// run's tasks) with its curves.
fn copy_eval_files(from: &Path, to: &Path) -> Result<()> {
    let listing = std::fs::read_dir(from).with_context(|| format!("listing {}", from.display()))?;
    for entry in listing {
        let path = entry.with_context(|| format!("listing {}", from.display()))?.path();
        let Some(name) = path.file_name() else { continue };
        if path.is_dir() {
            copy_eval_files(&path, &to.join(name))?;
            for curves in ["curves.svg", "curves.png"] {
                copy_if_present(&path, &to.join(name), curves)?;
            }
        } else if path.extension().is_some_and(|e| e == "json") {
            let bytes =
                std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
            write_atomic(&to.join(name), &bytes)?;
        }
    }
    Ok(())
}
