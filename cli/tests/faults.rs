//! Faults injected into real runs of the `tptf` binary:
//! - simulator workers SIGKILLed at random (seeded) times, at least ten times during one
//!   evaluation and during one demonstration collection, change no episode: the results equal a
//!   fault-free run's, episode by episode and byte for byte;
//! - a full disk (simulated with a file-size limit, `ulimit -f`, under which a write fails with
//!   `EFBIG` as it would with `ENOSPC`) while a checkpoint, a dataset episode or an evaluation
//!   result is written gives an error naming the file, leaves the previous complete state
//!   intact, and a rerun without the limit finishes to the fault-free result.
//!
//! The simulator tests are slow (about a minute each on 2 cores) and run by `make test-slow`.

mod common;

use common::{
    attempts, dataset_files, json, loss_rows_without_times, run_ok, scratch, smoke_config,
    snapshot, synthetic_dataset, tiny_train_config, tptf, TINY_TRANSPORTER,
};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use tptf_core::rng::Rng;

/// Kills this many workers per faulted run (the issue asks for at least ten).
const KILLS: usize = 12;

/// The PIDs of the simulator workers (`python -m ravens_sim worker`) whose parent is `parent`.
fn workers_of(parent: u32) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else { return Vec::new() };
    let mut pids = Vec::new();
    for entry in entries.flatten() {
        let Some(pid) = entry.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else { continue };
        // `pid (comm) state ppid ...`: the command name may hold spaces, so split after ')'.
        let ppid = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1))
            .and_then(|p| p.parse::<u32>().ok());
        let cmdline = std::fs::read(entry.path().join("cmdline")).unwrap_or_default();
        let is_worker = String::from_utf8_lossy(&cmdline).contains("ravens_sim");
        if ppid == Some(parent) && is_worker && !stat.contains(") Z ") {
            pids.push(pid);
        }
    }
    pids.sort_unstable();
    pids
}

/// Waits for `child` while SIGKILLing one of its simulator workers, chosen by a seeded RNG,
/// after each of `KILLS` seeded random pauses of 0.3 to 1.5 s; returns its output and the
/// number of workers killed.
fn run_with_worker_kills(mut child: Child, seed: u64) -> (Output, usize) {
    let mut rng = Rng::seed_from_u64(seed);
    let deadline = Instant::now() + Duration::from_secs(900);
    let mut kills = 0;
    while kills < KILLS && child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the faulted run did not finish");
        std::thread::sleep(Duration::from_secs_f64(0.3 + 1.2 * rng.uniform()));
        let workers = workers_of(child.id());
        if workers.is_empty() {
            continue;
        }
        let victim = workers[rng.below(workers.len() as u64) as usize];
        let killed = Command::new("kill").args(["-9", &victim.to_string()]).status().unwrap();
        kills += usize::from(killed.success());
    }
    (child.wait_with_output().unwrap(), kills)
}

/// `tptf` with the restart budget raised above the number of kills, so that no episode can
/// exhaust it even if every kill hits the same one.
fn tptf_under_faults() -> Command {
    let mut c = tptf();
    c.env("TPTF_WORKER_ATTEMPTS", (KILLS + 1).to_string());
    c.stdout(Stdio::piped()).stderr(Stdio::piped());
    c
}

fn assert_success(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
#[ignore = "slow (simulator, about a minute): make test-slow"]
fn twelve_worker_kills_during_a_demo_collection_change_no_episode_byte() {
    let dir = scratch("faults-demos");
    let demos = |root: &Path| {
        let mut c = tptf_under_faults();
        c.args(["demos", "--quiet", "--task", "block-insertion", "--split", "test", "--n", "8"])
            .args(["--workers", "2", "--root"])
            .arg(root);
        c
    };
    let started = Instant::now();
    let reference = demos(&dir.join("reference")).output().unwrap();
    assert_success(&reference, "the fault-free collection");
    let fault_free = started.elapsed();
    let started = Instant::now();
    let (out, kills) = run_with_worker_kills(demos(&dir.join("faulted")).spawn().unwrap(), 7);
    assert_success(&out, "the faulted collection");
    eprintln!(
        "demos: {kills} worker kills; fault-free {:.1} s, faulted {:.1} s",
        fault_free.as_secs_f64(),
        started.elapsed().as_secs_f64()
    );
    assert!(kills >= 10, "only {kills} workers were killed before the collection ended");
    let (a, b) =
        (dir.join("reference/block-insertion-test"), dir.join("faulted/block-insertion-test"));
    let (want, got) = (dataset_files(&a), dataset_files(&b));
    assert_eq!(want.len(), 8);
    let names = |f: &[(String, Vec<u8>)]| f.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&got), names(&want), "other seeds kept");
    for ((name, x), (_, y)) in got.iter().zip(&want) {
        assert!(x == y, "{name} differs from the fault-free collection's");
    }
    assert_eq!(attempts(&b), attempts(&a), "the attempt records differ");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The per-episode results and score of every `eval/iter-*.json` of a run, by file name.
fn evaluations(run: &Path) -> Vec<(String, serde_json::Value)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(run.join("eval"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("iter-"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| {
            let v = json(p);
            let kept = serde_json::json!({"episodes": v["episodes"], "score": v["score"]});
            (p.file_name().unwrap().to_string_lossy().into_owned(), kept)
        })
        .collect()
}

/// The smoke pipeline with `episodes` test episodes per checkpoint, run fault-free; returns
/// its run directory.
fn smoke_run(dir: &Path, episodes: usize) -> PathBuf {
    let config = smoke_config(dir, "block-insertion.yaml");
    let text = std::fs::read_to_string(&config)
        .unwrap()
        .replace("test_episodes: 1", &format!("test_episodes: {episodes}"))
        .replace("  episodes: 1", &format!("  episodes: {episodes}"));
    std::fs::write(&config, text).unwrap();
    run_ok(tptf().args(["run", "--quiet", "--config"]).arg(&config));
    dir.join("runs/smoke-block-insertion")
}

#[test]
#[ignore = "slow (simulator, about a minute): make test-slow"]
fn twelve_worker_kills_during_an_evaluation_change_no_episode_result() {
    let dir = scratch("faults-eval");
    let run = smoke_run(&dir, 8);
    let reference = evaluations(&run);
    assert_eq!(reference.len(), 2, "two checkpoints evaluated");
    assert_eq!(reference[0].1["episodes"].as_array().unwrap().len(), 8);
    std::fs::remove_dir_all(run.join("eval")).unwrap();

    let started = Instant::now();
    let mut eval = tptf_under_faults();
    eval.args(["eval", "--quiet", "--workers", "2", "--run"]).arg(&run);
    let (out, kills) = run_with_worker_kills(eval.spawn().unwrap(), 11);
    assert_success(&out, "the faulted evaluation");
    eprintln!("eval: {kills} worker kills; faulted {:.1} s", started.elapsed().as_secs_f64());
    assert!(kills >= 10, "only {kills} workers were killed before the evaluation ended");
    assert_eq!(evaluations(&run), reference, "the faulted evaluation scored other episodes");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `tptf args...` run with a file-size limit of `blocks` KiB (`ulimit -f`) and SIGXFSZ ignored,
/// so that a write past the limit fails with `EFBIG`, as a write to a full disk fails.
fn tptf_with_size_limit(blocks: u64, args: &[&str], paths: &[&Path]) -> Output {
    let mut c = Command::new("bash");
    c.args(["-c", "trap '' XFSZ; ulimit -f \"$0\"; exec \"$@\"", &blocks.to_string()])
        .arg(env!("CARGO_BIN_EXE_tptf"))
        .args(args)
        .args(paths)
        .current_dir(common::repo());
    c.output().unwrap()
}

#[test]
fn a_checkpoint_that_does_not_fit_on_disk_fails_naming_it_and_leaves_the_last_one_loadable() {
    let dir = scratch("full-disk-checkpoint");
    synthetic_dataset(&dir.join("data"), 3);
    let config = tiny_train_config(&dir, "run", TINY_TRANSPORTER, 10, 5);
    run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&config));
    let run = dir.join("runs/run");
    let ckpt = run.join("checkpoints");
    let finished = snapshot(&ckpt);
    let reference_rows = loss_rows_without_times(&run);
    assert_eq!(reference_rows.len(), 10);
    // Back to the state after the first checkpoint: iteration 10's files removed.
    for name in finished.keys() {
        if name.starts_with("iter-000010") {
            std::fs::remove_file(ckpt.join(name)).unwrap();
        }
    }
    let before = snapshot(&ckpt);
    assert_eq!(before.len(), 3, "{:?}", before.keys());
    let smallest = before.iter().filter(|(n, _)| n.ends_with(".safetensors")).map(|(_, b)| b.len());
    let blocks = smallest.min().unwrap() as u64 / 1024 - 1;
    let loss_size = std::fs::metadata(run.join("loss.csv")).unwrap().len();
    assert!(loss_size * 2 < blocks * 1024, "the limit would stop loss.csv first");

    let out = tptf_with_size_limit(blocks, &["train", "--quiet", "--config"], &[&config]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "training past the size limit succeeded");
    assert!(stderr.contains("iter-000010"), "the error does not name the checkpoint: {stderr}");
    assert!(stderr.contains("too large"), "the error does not say why: {stderr}");
    assert_eq!(
        snapshot(&ckpt),
        before,
        "the previous checkpoint changed or parts of the new remain"
    );

    // A loss row cut short by the full disk, of an iteration before the checkpoint: dropped.
    let mut log = std::fs::OpenOptions::new().append(true).open(run.join("loss.csv")).unwrap();
    std::io::Write::write_all(&mut log, b"3,5.1").unwrap();
    drop(log);
    // Without the limit it resumes from iteration 5 to the same checkpoint as the first run.
    run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&config));
    assert!(
        snapshot(&ckpt) == finished,
        "the resumed run's checkpoints differ from the fault-free run's"
    );
    assert_eq!(
        loss_rows_without_times(&run),
        reference_rows,
        "the loss log differs from the fault-free run's"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_demonstration_that_does_not_fit_on_disk_fails_naming_it_and_leaves_the_dataset_intact() {
    let dir = scratch("full-disk-demos");
    let root = dir.join("data");
    let demos = ["demos", "--quiet", "--task", "block-insertion", "--split", "train", "--root"];
    let args = |n: &'static str| {
        let mut a = demos.to_vec();
        a.splice(a.len() - 1..a.len() - 1, ["--n", n]);
        a
    };
    run_ok(tptf().args(args("1")).arg(&root));
    let data = root.join("block-insertion-train");
    let before = snapshot(&data);
    let npz = before.iter().find(|(n, _)| n.ends_with(".npz")).unwrap().1.len() as u64;
    let out = tptf_with_size_limit(npz / 2 / 1024, &args("2"), &[&root]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "demos past the size limit succeeded");
    assert!(stderr.contains("000002.npz"), "the error does not name the episode: {stderr}");
    assert!(stderr.contains("too large"), "the error does not say why: {stderr}");
    assert_eq!(snapshot(&data), before, "the dataset changed");
    run_ok(tptf().args(args("2")).arg(&root));
    assert_eq!(dataset_files(&data).len(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
#[ignore = "slow (simulator): make test-slow"]
fn an_evaluation_result_that_does_not_fit_on_disk_fails_naming_it_and_changes_nothing() {
    let dir = scratch("full-disk-eval");
    let run = smoke_run(&dir, 2);
    let finished = snapshot(&run.join("eval"));
    std::fs::remove_file(run.join("eval/iter-000004.json")).unwrap();
    std::fs::remove_file(run.join("eval/summary.json")).unwrap();
    let before = snapshot(&run);
    let out = tptf_with_size_limit(1, &["eval", "--quiet", "--run"], &[&run]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "evaluation past the size limit succeeded");
    assert!(stderr.contains("iter-000004.json"), "the error does not name the result: {stderr}");
    assert!(stderr.contains("too large"), "the error does not say why: {stderr}");
    assert_eq!(snapshot(&run), before, "the run directory changed");
    run_ok(tptf().args(["eval", "--quiet", "--run"]).arg(&run));
    let again = snapshot(&run.join("eval"));
    assert!(again.keys().eq(finished.keys()));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
#[ignore = "slow (simulator): make test-slow"]
fn a_nan_in_a_workers_observation_is_an_error_naming_task_and_seed_and_scores_nothing() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("faults-nan-observation");
    let run = smoke_run(&dir, 2);
    std::fs::remove_dir_all(run.join("eval")).unwrap();
    // A `python` that serves the real worker with one NaN depth pixel in seed 3's reset.
    let python = std::env::var_os("TPTF_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| common::repo().join(".venv/bin/python"));
    let inject = "import runpy, sys\n\
        import ravens_sim.env as env\n\
        reset = env.Environment.reset\n\
        def poisoned(self, task, seed):\n    \
            result = reset(self, task, seed)\n    \
            if seed == 3:\n        \
                result['obs']['depth'][2, 100, 200] = float('nan')\n    \
            return result\n\
        env.Environment.reset = poisoned\n\
        sys.argv = ['ravens_sim'] + sys.argv[3:]\n\
        runpy.run_module('ravens_sim', run_name='__main__')\n";
    std::fs::write(dir.join("inject.py"), inject).unwrap();
    let wrapper = dir.join("python");
    let script = format!(
        "#!/bin/sh\nexec '{}' -c \"$(cat '{}')\" \"$@\"\n",
        python.display(),
        dir.join("inject.py").display()
    );
    std::fs::write(&wrapper, script).unwrap();
    std::fs::set_permissions(&wrapper, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = tptf()
        .env("TPTF_PYTHON", &wrapper)
        .args(["eval", "--quiet", "--workers", "1", "--run"])
        .arg(&run)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "an evaluation on a NaN observation succeeded");
    assert!(
        stderr.contains("block-insertion seed 3"),
        "the error does not name task and seed: {stderr}"
    );
    assert!(stderr.contains("depth holds 1 non-finite"), "the error does not say what: {stderr}");
    let scored: Vec<_> = std::fs::read_dir(run.join("eval"))
        .map(|d| d.map(|e| e.unwrap().file_name()).collect())
        .unwrap_or_default();
    assert!(scored.is_empty(), "the failed evaluation recorded {scored:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
