//! The demonstration → training → evaluation pipeline through the `tptf` binary: the smoke
//! config end to end on the simulator, and bit-identical checkpoints after SIGKILL and resume.

mod common;

use common::{
    attempts, dataset_files, json, run_ok, scratch, smoke_config, snapshot, synthetic_dataset,
    synthetic_task_dataset, tiny_multi_task_config, tiny_train_config, tptf, TINY_TRANSPORTER,
};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};
use tptf_episode::lock::{Contention, DirLock};
use tptf_episode::Episode;

#[test]
fn smoke_config_runs_demos_train_and_eval_end_to_end() {
    let dir = scratch("smoke");
    let config = smoke_config(&dir, "block-insertion.yaml");
    let results = dir.join("results");
    // The run directory and the demonstrations where the command line puts them, not where
    // the config does (`dir/runs`, `dir/data`).
    let elsewhere = dir.join("elsewhere");
    let run_it = || {
        run_ok(
            tptf()
                .args(["run", "--quiet", "--config"])
                .arg(&config)
                .arg("--results")
                .arg(&results)
                .arg("--runs")
                .arg(elsewhere.join("runs"))
                .arg("--data")
                .arg(elsewhere.join("data")),
        )
    };
    let stdout = run_it();
    assert!(stdout.contains("last 2 checkpoints"), "{stdout}");
    assert!(!dir.join("runs").exists() && !dir.join("data").exists());

    // Demonstrations: one successful episode per split, readable, with its attempt recorded.
    for (split, seed) in [("train", 0), ("test", 1)] {
        let data = elsewhere.join(format!("data/block-insertion-{split}"));
        let ep = Episode::read_npz(&data.join(format!("{seed:06}.npz"))).unwrap();
        assert_eq!((ep.seed, ep.rows, ep.cols), (seed, 320, 160));
        assert!(ep.total_reward() > 0.99);
        let attempts = json(&data.join("attempts.json"));
        assert_eq!(attempts["attempts"][seed.to_string()]["success"], true);
    }
    // Training: resolved config (naming where the run and its data went), a loss row per
    // iteration, two complete checkpoints.
    let run = elsewhere.join("runs/smoke-block-insertion");
    let resolved = std::fs::read_to_string(run.join("config.yaml")).unwrap();
    assert!(resolved.contains("kind: transporter"));
    assert!(resolved.contains(&elsewhere.join("data").display().to_string()), "{resolved}");
    let losses = std::fs::read_to_string(run.join("loss.csv")).unwrap();
    assert!(losses.starts_with("# tptf train from iteration 0: commit "), "{losses}");
    // The call names the binary's build commit beside the work tree's.
    assert!(losses.lines().next().unwrap().contains(", binary "), "{losses}");
    assert_eq!(losses.lines().filter(|l| !l.starts_with('#')).count(), 5, "{losses}");
    // Each checkpoint records the CPU time the hypervisor stole over its iterations.
    let steal: Vec<_> =
        losses.lines().filter_map(tptf_runner::loss_log::parse_steal_comment).collect();
    assert_eq!(steal.iter().map(|&(a, b, _)| (a, b)).collect::<Vec<_>>(), [(1, 2), (3, 4)]);
    assert!(steal.iter().all(|&(_, _, f)| (0.0..=1.0).contains(&f)), "{losses}");
    for it in [2, 4] {
        for ext in ["safetensors", "adam.safetensors", "json"] {
            assert!(run.join(format!("checkpoints/iter-{it:06}.{ext}")).exists(), "{it} {ext}");
        }
        // Evaluation: one episode per checkpoint with its rewards.
        let eval = json(&run.join(format!("eval/iter-{it:06}.json")));
        assert!(eval["provenance"]["commit"].is_string(), "evaluation without provenance");
        // With the share of the machine's time the hypervisor stole while it ran.
        let stolen = eval["steal_fraction"].as_f64().expect("evaluation without steal");
        assert!((0.0..=1.0).contains(&stolen), "{stolen}");
        assert_eq!(eval["episodes"][0]["seed"], 1);
        // And each episode's own wall seconds, within the checkpoint's.
        let each: Vec<f64> = eval["episode_seconds"]
            .as_array()
            .expect("evaluation without per-episode seconds")
            .iter()
            .map(|s| s.as_f64().unwrap())
            .collect();
        let total = eval["seconds"].as_f64().unwrap();
        assert_eq!(each.len(), eval["episodes"].as_array().unwrap().len());
        assert!(each.iter().all(|&s| s > 0.0 && s <= total), "{each:?} of {total}");
        let score = eval["score"]["mean_percent"].as_f64().unwrap();
        assert!((0.0..=100.0).contains(&score), "{score}");
    }
    let summary = json(&run.join("eval/summary.json"));
    assert_eq!(summary["last_iterations"], serde_json::json!([2, 4]));
    assert_eq!(summary["all"]["episodes"], 2);
    assert_eq!(summary["scale"], "smoke");
    assert!(summary["provenance"]["commit"].is_string());
    // Results export.
    let report = json(&results.join("run.json"));
    assert_eq!(report["summary"]["task"], "block-insertion");
    assert!(report["stages"]["train"]["seconds"].as_f64().unwrap() > 0.0);
    assert!(results.join("loss.csv").exists() && results.join("eval/iter-000004.json").exists());
    let svg = std::fs::read_to_string(results.join("curves.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("iteration"), "curves.svg is not a plot");
    // The finished run run again: nothing it recorded changes (no loss-log line, and run.json,
    // the summary and the export keep the stage times and provenance of the calls that
    // trained and evaluated).
    let before = (snapshot(&run), snapshot(&results));
    let again = run_it();
    assert!(again.contains("last 2 checkpoints"), "{again}");
    assert!(before == (snapshot(&run), snapshot(&results)), "a finished run's files changed");

    // Demos resume: asking for two train episodes with two workers adds exactly seed 2.
    let out = run_ok(
        tptf()
            .args(["demos", "--quiet", "--task", "block-insertion", "--split", "train"])
            .args(["--n", "2", "--workers", "2", "--root"])
            .arg(elsewhere.join("data")),
    );
    assert!(out.contains("2 episodes kept"), "{out}");
    let mut seeds: Vec<_> = std::fs::read_dir(elsewhere.join("data/block-insertion-train"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".npz"))
        .collect();
    seeds.sort();
    assert_eq!(seeds, ["000000.npz", "000002.npz"]);
    // Evaluating again skips the checkpoints already scored on the same seeds.
    let out = run_ok(tptf().args(["eval", "--quiet", "--run"]).arg(&run));
    assert!(out.contains("iteration      4"), "{out}");

    // Heatmaps of the last checkpoint on the first test scene: three map-sized panels (6 px
    // apart) and a record of the action the evaluation would take there.
    let png = PathBuf::from(run_ok(tptf().args(["viz", "--run"]).arg(&run)).trim());
    assert_eq!(png, run.join("viz/block-insertion-1-iter-000004.png"));
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let info = decoder.read_info().unwrap().info().clone();
    assert_eq!((info.width, info.height), (3 * 160 + 2 * 6, 320));
    let record = json(&png.with_extension("json"));
    assert_eq!((record["iteration"].as_u64(), record["seed"].as_u64()), (Some(4), Some(1)));
    assert!(
        record["action"]["pose1"]["position"].is_array()
            && record["provenance"]["commit"].is_string()
    );
    let wrong =
        tptf().args(["viz", "--task", "towers-of-hanoi", "--run"]).arg(&run).output().unwrap();
    assert!(!wrong.status.success());
    assert!(String::from_utf8_lossy(&wrong.stderr).contains("not trained on towers-of-hanoi"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_multi_task_smoke_config_runs_end_to_end_with_per_task_scores() {
    let dir = scratch("smoke-multi");
    let config = smoke_config(&dir, "multi-task.yaml");
    let tasks = ["block-insertion", "place-red-in-green"];
    // `tptf demos --config` fills both splits of every task of the config.
    let out = run_ok(tptf().args(["demos", "--quiet", "--config"]).arg(&config));
    assert_eq!(out.matches("1 episodes kept").count(), 4, "{out}");
    let results = dir.join("results");
    let stdout = run_ok(
        tptf().args(["run", "--quiet", "--config"]).arg(&config).arg("--results").arg(&results),
    );
    assert!(stdout.contains("on 2 tasks (κ = 2)"), "{stdout}");
    let run = dir.join("runs/smoke-multi-task");
    let log = std::fs::read_to_string(run.join("loss.csv")).unwrap();
    let rows: Vec<&str> = log.lines().filter(|l| !l.starts_with('#')).skip(1).collect();
    assert_eq!(rows.len(), 4, "{log}");
    // κ = 2: iterations 1-2 are one task, 3-4 the other.
    let task_of = |row: &str| row.split(',').nth(1).unwrap().to_string();
    assert_eq!(task_of(rows[0]), task_of(rows[1]));
    assert_eq!(task_of(rows[2]), task_of(rows[3]));
    assert_ne!(task_of(rows[0]), task_of(rows[2]));
    let summary = json(&run.join("eval/summary.json"));
    assert_eq!(summary["kappa"], 2);
    assert_eq!(summary["tasks"].as_array().unwrap().len(), 2);
    assert_eq!(summary["last"]["tasks"], 2);
    let mut mean = 0.0;
    for (k, task) in tasks.iter().enumerate() {
        let per_task = json(&run.join(format!("eval/{task}/summary.json")));
        assert_eq!(per_task["task"], *task);
        assert_eq!(summary["tasks"][k]["task"], *task);
        assert_eq!(per_task["last_iterations"], serde_json::json!([2, 4]));
        let eval = json(&run.join(format!("eval/{task}/iter-000004.json")));
        assert_eq!(eval["episodes"][0]["seed"], 1);
        assert!(results.join(format!("eval/{task}/iter-000002.json")).exists());
        assert!(results.join(format!("eval/{task}/curves.svg")).exists());
        mean += per_task["last"]["mean_percent"].as_f64().unwrap() / 2.0;
    }
    let got = summary["last"]["mean_percent"].as_f64().unwrap();
    assert!((got - mean).abs() < 1e-9, "cross-task mean {got}, task means give {mean}");
    assert!(results.join("curves.svg").exists() && results.join("eval/summary.json").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

fn loss_rows(run: &Path) -> usize {
    std::fs::read_to_string(run.join("loss.csv"))
        .map(|t| t.lines().filter(|l| !l.starts_with('#')).count().saturating_sub(1))
        .unwrap_or(0)
}

/// Starts `tptf train --config config`, SIGKILLs it once the loss log of `run` has
/// `kill_after` rows, and returns the rows it had.
fn train_and_kill(config: &Path, run: &Path, kill_after: usize, total: usize) -> usize {
    let mut child = tptf()
        .args(["train", "--quiet", "--config"])
        .arg(config)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Generous: on a machine shared with other work the first iterations can take minutes.
    let deadline = Instant::now() + Duration::from_secs(600);
    while loss_rows(run) < kill_after {
        assert!(Instant::now() < deadline, "training never reached iteration {kill_after}");
        assert!(child.try_wait().unwrap().is_none(), "finished before the kill");
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let at_kill = loss_rows(run);
    assert!(at_kill < total, "killed at {at_kill} rows, after the run had finished");
    at_kill
}

/// The sorted file names of a checkpoint directory.
fn checkpoint_files(dir: &Path) -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    files
}

#[test]
fn sigkill_at_three_points_and_resume_gives_identical_checkpoints() {
    let dir = scratch("resume");
    synthetic_dataset(&dir.join("data"), 3);
    let reference = tiny_train_config(&dir, "reference", TINY_TRANSPORTER, 60, 5);
    run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&reference));
    let ref_ckpt = dir.join("runs/reference/checkpoints");
    let files = checkpoint_files(&ref_ckpt);
    assert_eq!(files.len(), 12 * 3, "{files:?}");

    for (k, kill_after) in [4usize, 23, 41].into_iter().enumerate() {
        let name = format!("killed-{k}");
        let config = tiny_train_config(&dir, &name, TINY_TRANSPORTER, 60, 5);
        let run = dir.join("runs").join(&name);
        let at_kill = train_and_kill(&config, &run, kill_after, 60);
        let out = run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&config));
        assert!(!out.contains("resumed from 0") || at_kill < 5, "{name}: {out}");
        for f in &files {
            let a = std::fs::read(ref_ckpt.join(f)).unwrap();
            let b = std::fs::read(run.join("checkpoints").join(f))
                .unwrap_or_else(|e| panic!("{name}: {f}: {e}"));
            assert!(a == b, "{name} (killed after {at_kill} iterations): {f} differs");
        }
        assert_eq!(loss_rows(&run), 60, "{name}: the loss log has one row per iteration");
    }

    // A run directory belongs to one config.
    let other = std::fs::read_to_string(&reference).unwrap().replace("seed: 3", "seed: 4");
    std::fs::write(&reference, other).unwrap();
    let out = tptf().args(["train", "--quiet", "--config"]).arg(&reference).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("different config") && err.contains("train.seed: 3 -> 4"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_second_writer_of_a_run_directory_is_refused_naming_the_holder_until_it_is_killed() {
    let dir = scratch("lock");
    synthetic_dataset(&dir.join("data"), 3);
    // Long enough never to finish during the test: it is killed.
    let config = tiny_train_config(&dir, "locked", TINY_TRANSPORTER, 1_000_000, 1000);
    let run = dir.join("runs/locked");
    let mut first = tptf()
        .args(["train", "--quiet", "--config"])
        .arg(&config)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while loss_rows(&run) < 2 {
        assert!(Instant::now() < deadline, "the first training never started");
        std::thread::sleep(Duration::from_millis(5));
    }
    let holder = format!("pid {}", first.id());
    for args in [vec!["train", "--quiet", "--config"], vec!["eval", "--quiet", "--run"]] {
        let target = if args[0] == "train" { config.clone() } else { run.clone() };
        let out = tptf().args(&args).arg(&target).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "a second `tptf {}` ran beside the first", args[0]);
        assert!(err.contains("is locked by process") && err.contains(&holder), "{err}");
    }
    assert!(first.try_wait().unwrap().is_none(), "the refused writers disturbed the first");
    first.kill().unwrap(); // SIGKILL: the kernel drops its lock, the file stays
    first.wait().unwrap();
    assert!(run.join(".lock").exists());
    // The lock file outlives its holder but not its lock: a restart may take it at once.
    let lock = DirLock::acquire(&run, "test", Contention::Fail).expect("a stale lock blocks");
    assert!(std::fs::read_to_string(lock.path()).unwrap().contains("test"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_multi_task_run_killed_twice_resumes_to_identical_checkpoints_and_sampler_state() {
    let dir = scratch("multi-resume");
    let tasks = ["block-insertion", "place-red-in-green", "towers-of-hanoi"];
    for task in tasks {
        synthetic_task_dataset(&dir.join("data"), task, 3);
    }
    // κ = 4 with 2 demos per task: blocks cycle through the demos and cross checkpoints.
    let reference = tiny_multi_task_config(&dir, "reference", &tasks, 4, 45, 5);
    run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&reference));
    let ref_ckpt = dir.join("runs/reference/checkpoints");
    let files = checkpoint_files(&ref_ckpt);
    assert_eq!(files.len(), 9 * 3, "{files:?}");
    let state = json(&ref_ckpt.join("iter-000045.json"));
    assert_eq!(state["multi_task"]["kappa"], 4);
    assert_eq!(state["multi_task"]["demos"].as_array().unwrap().len(), 3);
    // 45 = 11 blocks of 4 and one draw: the 12th block (round 4, position 2) has begun.
    assert_eq!(state["multi_task"]["position"], 2);
    assert_eq!(state["multi_task"]["block"].as_array().unwrap().len(), 1);
    let log = std::fs::read_to_string(dir.join("runs/reference/loss.csv")).unwrap();
    assert!(log.contains("\niteration,task,pick_loss,place_loss,seconds\n"), "{log}");
    for task in tasks {
        let rows = log.lines().filter(|l| l.split(',').nth(1) == Some(task)).count();
        assert!((12..=20).contains(&rows), "{task}: {rows} of 45 iterations");
    }

    for (k, kill_after) in [7usize, 33].into_iter().enumerate() {
        let name = format!("killed-{k}");
        let config = tiny_multi_task_config(&dir, &name, &tasks, 4, 45, 5);
        let run = dir.join("runs").join(&name);
        let at_kill = train_and_kill(&config, &run, kill_after, 45);
        run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&config));
        for f in &files {
            let a = std::fs::read(ref_ckpt.join(f)).unwrap();
            let b = std::fs::read(run.join("checkpoints").join(f))
                .unwrap_or_else(|e| panic!("{name}: {f}: {e}"));
            assert!(a == b, "{name} (killed after {at_kill} iterations): {f} differs");
        }
        let cut = |t: String| {
            t.lines()
                .filter(|l| !l.starts_with('#'))
                .map(|l| {
                    l.rsplit_once(',').map_or(l.to_string(), |(head, _seconds)| head.to_string())
                })
                .collect::<Vec<_>>()
        };
        let (a, b) =
            (cut(log.clone()), cut(std::fs::read_to_string(run.join("loss.csv")).unwrap()));
        assert_eq!(a, b, "{name}: the loss log (but its timings) differs");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn probe_scores_every_checkpoint_on_train_episodes_outside_the_demo_pool() {
    let dir = scratch("probe");
    synthetic_dataset(&dir.join("data"), 5); // seeds 0..=8; the pool is the first 3
    let config = tiny_train_config(&dir, "probed", TINY_TRANSPORTER, 10, 5);
    run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&config));
    let run = dir.join("runs/probed");
    let out = run_ok(tptf().args(["probe", "--quiet", "--validation", "2", "--run"]).arg(&run));
    assert!(out.contains("iteration     10: pick"), "{out}");
    let summary = json(&run.join("eval/probe.json"));
    assert_eq!(summary["seeds"], serde_json::json!([6, 8]));
    let checkpoints = summary["checkpoints"].as_array().unwrap();
    assert_eq!(checkpoints.len(), 2);
    for c in checkpoints {
        assert_eq!(c[1]["steps"], 4, "two actions in each of two episodes");
        let place = c[1]["place_error_px"].as_f64().unwrap();
        assert!(place >= 0.0 && c[1]["pick_hit"].as_f64().unwrap() <= 1.0, "{c}");
    }
    let record = json(&run.join("eval/probe-iter-000005.json"));
    assert!(record["provenance"]["commit"].is_string());
    assert_eq!(record["steps"][0]["seed"], 6);
    assert!(record["means"].get("grad_norms").is_none(), "gradient norms only when asked");
    // With --grad-norms the checkpoints are probed again, with a norm per block and loss: the
    // pick loss reaches the attention network only, the place loss the transport only.
    run_ok(
        tptf().args(["probe", "--quiet", "--grad-norms", "--validation", "2", "--run"]).arg(&run),
    );
    let record = json(&run.join("eval/probe-iter-000005.json"));
    let norms = record["means"]["grad_norms"].as_object().expect("gradient norms");
    let (mut attention, mut transport) = (0, 0);
    for (block, g) in norms {
        let (pick, place) = (g["pick"].as_f64().unwrap(), g["place"].as_f64().unwrap());
        if block.starts_with("attention") {
            attention += 1;
            assert!(pick > 0.0 && place == 0.0, "{block}: {g}");
        } else {
            transport += 1;
            assert!(block.starts_with("transport") && pick == 0.0 && place > 0.0, "{block}: {g}");
        }
    }
    assert!(attention > 0 && transport > 0, "{norms:?}");
    // Asking for more validation episodes than exist names the command that makes them.
    let fail = tptf().args(["probe", "--quiet", "--validation", "3", "--run"]).arg(&run).output();
    let fail = fail.unwrap();
    assert!(!fail.status.success());
    assert!(String::from_utf8_lossy(&fail.stderr).contains("tptf demos"), "{fail:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn demos_killed_at_several_points_resume_to_the_same_dataset_byte_for_byte() {
    let dir = scratch("demos-kill");
    let demos = |root: &Path| {
        let mut c = tptf();
        c.args(["demos", "--quiet", "--task", "block-insertion", "--split", "train", "--n", "3"])
            .arg("--root")
            .arg(root);
        c
    };
    run_ok(&mut demos(&dir.join("reference")));
    let reference = dir.join("reference/block-insertion-train");
    let files = dataset_files(&reference);
    assert_eq!(files.len(), 3);
    for kill_after in [0usize, 1, 2] {
        let root = dir.join(format!("killed-{kill_after}"));
        let data = root.join("block-insertion-train");
        let mut child = demos(&root).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        let deadline = Instant::now() + Duration::from_secs(300);
        // Kill once `kill_after` episodes are on disk (0: while the first is being recorded).
        loop {
            assert!(Instant::now() < deadline, "demos never reached {kill_after} episodes");
            assert!(child.try_wait().unwrap().is_none(), "finished before the kill");
            let on_disk = if data.exists() { dataset_files(&data).len() } else { 0 };
            if on_disk >= kill_after && (kill_after > 0 || data.exists()) {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        child.kill().unwrap(); // SIGKILL, its worker with it
        child.wait().unwrap();
        run_ok(&mut demos(&root));
        let got = dataset_files(&data);
        let left: Vec<String> = std::fs::read_dir(&data)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-"))
            .collect();
        assert!(left.is_empty(), "killed after {kill_after}: temporary files left: {left:?}");
        let names = |f: &[(String, Vec<u8>)]| f.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
        assert_eq!(names(&got), names(&files), "killed after {kill_after}: other seeds kept");
        for ((name, a), (_, b)) in got.iter().zip(&files) {
            if a != b {
                let keep = std::env::temp_dir().join(format!("demos-kill-{kill_after}-{name}"));
                std::fs::write(&keep, a).unwrap();
                std::fs::write(keep.with_extension("ref.npz"), b).unwrap();
            }
            assert!(a == b, "killed after {kill_after}: {name} differs");
        }
        assert_eq!(attempts(&data), attempts(&reference), "killed after {kill_after}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
#[ignore = "slow (ten simulator resets): make test-slow"]
fn scenes_draws_the_first_observation_of_every_task_beside_its_name() {
    let dir = scratch("scenes");
    let out = dir.join("scenes.svg");
    run_ok(tptf().args(["scenes", "--seed", "3", "--out"]).arg(&out));
    let svg = std::fs::read_to_string(&out).unwrap();
    assert_eq!(svg.matches("<image ").count(), 10, "one scene per task");
    for task in tptf_episode::tasks::TASKS {
        assert!(svg.contains(&format!(">{task}</text>")), "{task} is not labelled");
    }
    assert!(svg.contains("href=\"data:image/png;base64,iVBORw0KGgo"), "scenes are not PNGs");
    let record = json(&out.with_extension("json"));
    assert_eq!(record["seed"], 3);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_device_comes_from_the_config_or_the_flag_and_a_run_resumes_on_another_device() {
    let dir = scratch("device");
    synthetic_dataset(&dir.join("data"), 3);
    let config = tiny_train_config(&dir, "run", TINY_TRANSPORTER, 10, 5);
    let train = |extra: &[&str]| {
        let mut c = tptf();
        c.args(["train", "--quiet", "--config"]).arg(&config).args(extra);
        c
    };
    // CUDA asked for where there is none: refused before anything is written.
    if !tch::Cuda::is_available() {
        let out = train(&["--device", "cuda"]).output().unwrap();
        assert!(!out.status.success());
        assert!(String::from_utf8_lossy(&out.stderr).contains("CUDA is not available"), "{out:?}");
        assert!(!dir.join("runs/run/checkpoints").exists(), "a refused run wrote checkpoints");
    }
    // `auto` trains on whatever there is; the loss log names the device.
    let run = dir.join("runs/run");
    let killed = train_and_kill(&config, &run, 7, 10);
    assert!(killed >= 5, "killed before the first checkpoint");
    run_ok(&mut train(&["--device", "auto"]));
    let log = std::fs::read_to_string(run.join("loss.csv")).unwrap();
    let expected = if tch::Cuda::is_available() { "device cuda" } else { "device cpu" };
    let last_call = log.lines().rfind(|l| l.starts_with("# tptf train from")).unwrap();
    assert!(last_call.contains(expected), "the resumed call's device: {log}");
    // A config's `device:` field is read, and a run directory does not belong to one device.
    let text = std::fs::read_to_string(&config)
        .unwrap()
        .replace("workers: 1\n", "workers: 1\ndevice: auto\n");
    std::fs::write(&config, text.replace("iterations: 10", "iterations: 15")).unwrap();
    run_ok(&mut train(&[]));
    let resolved = std::fs::read_to_string(run.join("config.yaml")).unwrap();
    assert!(resolved.contains("device: auto"), "{resolved}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn dataset_inspect_counts_the_episodes_and_draws_the_sampled_steps() {
    let dir = scratch("inspect");
    synthetic_dataset(&dir, 3);
    let data = dir.join("block-insertion-train");
    let out = run_ok(
        tptf()
            .args(["dataset", "inspect"])
            .arg(&data)
            .args(["--samples", "2", "--json", "--out"])
            .arg(dir.join("png")),
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["episodes"], 3);
    assert_eq!(v["seeds"], serde_json::json!([0, 2, 4]));
    // Two actions per synthetic episode, rewards 0 + 0.5 + 1.0.
    assert_eq!(
        (v["actions"]["min"].as_f64(), v["actions"]["max"].as_f64()),
        (Some(2.0), Some(2.0))
    );
    assert_eq!(v["total_reward"]["mean"].as_f64(), Some(1.5));
    let bins: u64 = v["rotation_bins"].as_array().unwrap().iter().filter_map(|c| c.as_u64()).sum();
    assert_eq!(bins, 6, "every action's place rotation is binned once");
    let images = v["images"].as_array().unwrap();
    assert_eq!(images.len(), 2);
    for p in images {
        let bytes = std::fs::read(p.as_str().unwrap()).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{p}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_trained_on_another_machine_evaluates_here_from_its_copied_directory() {
    // "There": a run trained beside its demonstrations, then copied here and gone there.
    let dir = scratch("remote-run");
    let there = dir.join("there");
    synthetic_dataset(&there.join("data"), 3);
    let config = tiny_train_config(&there, "run", TINY_TRANSPORTER, 4, 2);
    run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&config));
    let run = dir.join("here/runs/run");
    common::copy_tree(&there.join("runs/run"), &run);
    std::fs::remove_dir_all(&there).unwrap();
    let trained_log = std::fs::read_to_string(run.join("loss.csv")).unwrap();
    // "Here": the test episodes live under another root than the resolved config names.
    let data = dir.join("here/data");
    let test_split = data.join("block-insertion-test");
    std::fs::create_dir_all(&test_split).unwrap();
    let seed_file = test_split.join("000001.npz");
    synthetic_dataset(&dir.join("synthetic"), 1);
    std::fs::copy(dir.join("synthetic/block-insertion-train/000000.npz"), &seed_file).unwrap();
    let eval = || {
        let mut c = tptf();
        c.args(["eval", "--quiet", "--run"]).arg(&run);
        c
    };
    let out = eval().output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "evaluated without its test episodes");
    let gone = there.join("data/block-insertion-test");
    assert!(stderr.contains(&gone.display().to_string()), "names the missing dataset: {stderr}");
    assert!(!run.join("eval").exists(), "a refused evaluation wrote results");
    run_ok(eval().arg("--data").arg(&data));
    // Both checkpoints scored on this machine, each with its weights' digest and the
    // evaluation's own provenance; the training's provenance (the loss log) is kept as it was.
    for it in [2, 4] {
        let scored = json(&run.join(format!("eval/iter-{it:06}.json")));
        assert_eq!(scored["episodes"][0]["seed"], 1);
        assert_eq!(scored["provenance"]["device"], "cpu", "{scored}");
        let state = json(&run.join(format!("checkpoints/iter-{it:06}.json")));
        let recorded = &state["files"][format!("iter-{it:06}.safetensors")]["sha256"];
        assert!(recorded.is_string(), "{state}");
        assert_eq!(&scored["weights"]["sha256"], recorded, "{scored}");
    }
    assert_eq!(std::fs::read_to_string(run.join("loss.csv")).unwrap(), trained_log);
    std::fs::remove_dir_all(&dir).unwrap();
}
