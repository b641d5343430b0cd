//! The grid's SLURM executor on a real single-node SLURM cluster (`scripts/slurm-cluster.sh`):
//! the smoke grid of Tables 4.1 and 4.2 submitted as one array job gives, episode by episode,
//! the results of the local executor, and a second submission has nothing left to do.

mod common;

use common::{json, run_ok, scratch, tptf};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The test cluster: started in `dir`, stopped (only its own daemons, by their recorded PIDs)
/// when dropped.
struct Cluster {
    dir: PathBuf,
}

impl Cluster {
    fn start(dir: &Path) -> Self {
        let script = common::repo().join("scripts/slurm-cluster.sh");
        let out = Command::new(&script).arg("start").arg(dir).arg("4").output().unwrap();
        assert!(
            out.status.success(),
            "could not start the test cluster:\n{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        Self { dir: dir.to_path_buf() }
    }

    fn conf(&self) -> PathBuf {
        self.dir.join("slurm.conf")
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let script = common::repo().join("scripts/slurm-cluster.sh");
        let _ = Command::new(script).arg("stop").arg(&self.dir).status();
    }
}

/// `tptf grid <sub>` on the smoke grid of Tables 4.1 and 4.2 with its runs under `dir`.
fn grid(sub: &str, dir: &Path, data: &Path) -> Command {
    let mut c = tptf();
    c.args(["grid", sub, "--scale", "smoke", "--tables", "4.1,4.2", "--runs"])
        .arg(dir.join("runs"))
        .arg("--results")
        .arg(dir.join("results"))
        .arg("--data")
        .arg(data);
    c
}

/// Every episode of every exported run under `results`: (run/file, seed, total reward, steps).
fn episodes(results: &Path) -> Vec<(String, u64, f64, u64)> {
    let mut out = Vec::new();
    let mut stack = vec![results.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if path.is_dir() {
                stack.push(path);
            } else if name.starts_with("iter-") && name.ends_with(".json") {
                let v = json(&path);
                let rel = path.strip_prefix(results).unwrap().display().to_string();
                for e in v["episodes"].as_array().unwrap() {
                    out.push((
                        rel.clone(),
                        e["seed"].as_u64().unwrap(),
                        e["total_reward"].as_f64().unwrap(),
                        e["steps"].as_u64().unwrap(),
                    ));
                }
            }
        }
    }
    out.sort_by(|a, b| a.partial_cmp(b).unwrap());
    out
}

#[test]
fn the_smoke_grid_through_slurm_matches_the_local_executor_episode_by_episode() {
    let dir = scratch("slurm-grid");
    let data = dir.join("data");
    let (local, slurm) = (dir.join("local"), dir.join("slurm"));
    run_ok(grid("run", &local, &data).args(["--executor", "local"]));
    let cluster = Cluster::start(&dir.join("cluster"));
    let profile = common::repo().join("configs/slurm/local.yaml");
    let out = run_ok(
        grid("run", &slurm, &data)
            .args(["--executor", "slurm", "--wait", "--profile"])
            .arg(&profile)
            .env("SLURM_CONF", cluster.conf()),
    );
    assert!(out.contains("submitted 9 runs as SLURM array job"), "{out}");
    let script = std::fs::read_to_string(slurm.join("runs/slurm/array.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-8") && script.contains("#SBATCH --requeue"));
    // Per-run logs, written by the array tasks.
    assert!(std::fs::read_to_string(slurm.join("runs/logs/smoke-tptf-multi-k1-1.log"))
        .unwrap()
        .contains("== SLURM job"));
    let (a, b) = (episodes(&local.join("results")), episodes(&slurm.join("results")));
    assert_eq!(a.len(), 6 * 2 + 3 * 2 * 2, "episodes of the local grid");
    assert_eq!(a, b, "the SLURM executor's episodes differ from the local executor's");
    // Everything is done: status says so and a second submission sends nothing.
    let status = run_ok(grid("status", &slurm, &data).env("SLURM_CONF", cluster.conf()));
    assert!(status.contains("9 runs: 9 done"), "{status}");
    let again = run_ok(
        grid("run", &slurm, &data)
            .args(["--executor", "slurm", "--profile"])
            .arg(&profile)
            .env("SLURM_CONF", cluster.conf()),
    );
    assert!(again.contains("nothing to submit"), "{again}");
    drop(cluster);
    std::fs::remove_dir_all(&dir).unwrap();
}
