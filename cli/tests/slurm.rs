//! The grid's SLURM executor on a real single-node SLURM cluster (`scripts/slurm-cluster.sh`):
//! the smoke grid of Tables 4.1 and 4.2 submitted as one array job gives, episode by episode,
//! the results of the local executor, and a second submission has nothing left to do.

mod common;

use common::{json, loss_rows_without_times, run_ok, scratch, snapshot, tptf};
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

/// The poll of `squeue` for `job` until it has left the queue (or `limit` passes).
fn wait_for_queue_to_empty(job: &str, conf: &Path, limit: std::time::Duration) {
    let start = std::time::Instant::now();
    loop {
        let out = Command::new("squeue")
            .args(["-h", "-j", job])
            .env("SLURM_CONF", conf)
            .output()
            .unwrap();
        if out.status.success() && String::from_utf8_lossy(&out.stdout).trim().is_empty() {
            return;
        }
        assert!(start.elapsed() < limit, "job {job} still queued after {limit:?}");
        std::thread::sleep(std::time::Duration::from_millis(500));
    }
}

#[test]
#[ignore = "slow (a SLURM array task requeued in the middle of training): make test-slow"]
fn a_requeued_array_task_resumes_from_its_checkpoint_to_the_uninterrupted_result() {
    let dir = scratch("slurm-requeue");
    // The smoke grid's Table 4.1, cut to one run long enough to be requeued mid-training: the
    // Transporter on block-insertion, 100 iterations with a checkpoint every 20. Both executors
    // give it one torch thread (the thread count changes the rounding).
    let configs = dir.join("configs");
    let copied =
        Command::new("cp").arg("-r").arg(common::repo().join("configs")).arg(&configs).status();
    assert!(copied.unwrap().success());
    let scale = configs.join("grid/smoke.yaml");
    let text = std::fs::read_to_string(&scale).unwrap();
    let text = text
        .replace("tasks: [block-insertion, place-red-in-green]", "tasks: [block-insertion]")
        .replace("iterations: 4\ninterval: 2", "iterations: 100\ninterval: 20");
    assert!(text.contains("iterations: 100"), "the smoke scale's schedule moved: {text}");
    std::fs::write(&scale, text).unwrap();
    let table = configs.join("tables/4.1.yaml");
    let text = std::fs::read_to_string(&table).unwrap();
    std::fs::write(
        &table,
        text.replace("models: [tptf, sptptf, transporter]", "models: [transporter]"),
    )
    .unwrap();
    let data = dir.join("data");
    let grid = |sub: &str, root: &Path| {
        let mut c = tptf();
        c.args(["grid", sub, "--scale", "smoke", "--tables", "4.1", "--configs"])
            .arg(&configs)
            .arg("--runs")
            .arg(root.join("runs"))
            .arg("--results")
            .arg(root.join("results"))
            .arg("--data")
            .arg(&data);
        c
    };
    let (local, slurm) = (dir.join("local"), dir.join("slurm"));
    run_ok(grid("run", &local).args(["--executor", "local", "--jobs", "2"]));
    let name = "smoke-transporter-block-insertion-1";
    let reference = local.join("runs").join(name);
    assert_eq!(snapshot(&reference.join("checkpoints")).len(), 5 * 3, "five complete checkpoints");

    let cluster = Cluster::start(&dir.join("cluster"));
    let profile = common::repo().join("configs/slurm/local.yaml");
    let out = run_ok(
        grid("run", &slurm)
            .args(["--executor", "slurm", "--profile"])
            .arg(&profile)
            .env("SLURM_CONF", cluster.conf()),
    );
    assert!(out.contains("submitted 1 runs as SLURM array job"), "{out}");
    let submissions = std::fs::read_to_string(slurm.join("runs/slurm/submissions.jsonl")).unwrap();
    let job = serde_json::from_str::<serde_json::Value>(submissions.lines().last().unwrap())
        .unwrap()["job"]
        .as_str()
        .unwrap()
        .to_string();
    // Requeue the task once its first checkpoint is complete and training goes on.
    let run = slurm.join("runs").join(name);
    let start = std::time::Instant::now();
    while !run.join("checkpoints/iter-000020.json").exists() {
        assert!(
            start.elapsed().as_secs() < 600,
            "the array task never reached its first checkpoint"
        );
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let requeue = Command::new("scontrol")
        .args(["requeue", &format!("{job}_0")])
        .env("SLURM_CONF", cluster.conf())
        .output()
        .unwrap();
    assert!(requeue.status.success(), "scontrol requeue: {requeue:?}");
    let at_requeue = loss_rows_without_times(&run).len();
    // SLURM holds a requeued job for about two minutes (`Reason=BeginTime`) before it reruns.
    wait_for_queue_to_empty(&job, &cluster.conf(), std::time::Duration::from_secs(900));
    let log = std::fs::read_to_string(slurm.join("runs/logs").join(format!("{name}.log"))).unwrap();
    assert!(log.contains("(restart 1)"), "the task did not run again:\n{log}");
    assert!(at_requeue < 100, "requeued after training had finished ({at_requeue} rows)");
    let mut resumed = log
        .lines()
        .filter_map(|l| l.split("resumed from ").nth(1)?.trim_end_matches(')').parse::<u64>().ok());
    assert!(resumed.any(|it| it > 0), "the rerun did not resume from a checkpoint:\n{log}");
    let status = run_ok(grid("status", &slurm).env("SLURM_CONF", cluster.conf()));
    assert!(status.contains("1 runs: 1 done"), "{status}");
    let (got, want) =
        (snapshot(&run.join("checkpoints")), snapshot(&reference.join("checkpoints")));
    assert_eq!(got.keys().collect::<Vec<_>>(), want.keys().collect::<Vec<_>>());
    for ((name, a), (_, b)) in got.iter().zip(&want) {
        assert!(a == b, "{name} differs from the uninterrupted run's");
    }
    assert_eq!(
        loss_rows_without_times(&run),
        loss_rows_without_times(&reference),
        "the loss log differs from the uninterrupted run's"
    );
    drop(cluster);
    std::fs::remove_dir_all(&dir).unwrap();
}
