//! The simulator worker and pool against real `python -m ravens_sim worker` processes: typed
//! steps and oracle actions, Python errors with task and seed, restart of a killed or hung
//! worker with its episode rerun, and the dataset layout of a recorded oracle episode.

use ravens_bridge::heightmap::Fusion;
use ravens_bridge::rollout::{record_oracle_episode, run_policy_episode, EpisodeJob};
use ravens_bridge::{BridgeError, Flow, Observe, Pool, Worker, WorkerConfig};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use tptf_episode::Split;

fn config() -> WorkerConfig {
    let python = std::env::var_os("TPTF_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"));
    assert!(python.exists(), "{} missing: run `make setup` or set TPTF_PYTHON", python.display());
    WorkerConfig { python, ..WorkerConfig::from_env() }
}

/// An executable `dir/python` that runs the shell line `prelude`, then the project's Python
/// with its arguments.
fn python_wrapper(dir: &std::path::Path, prelude: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let wrapper = dir.join("python");
    let python = config().python;
    let script = format!("#!/bin/sh\n{prelude}\nexec '{}' \"$@\"\n", python.display());
    std::fs::write(&wrapper, script).unwrap();
    std::fs::set_permissions(&wrapper, std::fs::Permissions::from_mode(0o755)).unwrap();
    wrapper
}

fn job(task: &str, seed: u64) -> EpisodeJob {
    EpisodeJob { task: task.into(), seed }
}

#[test]
fn worker_returns_typed_steps_and_the_oracle_solves_block_insertion() {
    let mut w = Worker::spawn(&config()).unwrap();
    let first = w.reset("block-insertion", 1).unwrap();
    assert_eq!((first.reward, first.done, first.max_steps), (0.0, false, 3));
    let obs = first.obs.as_ref().expect("a reset observes");
    assert_eq!(obs.color.len(), 3 * 480 * 640 * 3);
    assert_eq!(obs.depth.len(), 3 * 480 * 640);
    assert_eq!(first.info.len(), 2, "fixture and block");
    let action = w.oracle().unwrap().expect("the oracle acts");
    let step = w.step(Some(&action)).unwrap();
    assert!((step.reward - 1.0).abs() < 1e-9 && step.done, "reward {}", step.reward);
    assert!(step.obs.is_some(), "a plain step observes the state it ends in");
    // The same seed gives the same scene, bit for bit.
    let again = w.reset("block-insertion", 1).unwrap();
    assert_eq!(again.obs, first.obs);
    w.close().unwrap();
}

#[test]
fn a_step_carries_images_only_as_asked_and_the_outcome_does_not_depend_on_it() {
    let mut w = Worker::spawn(&config()).unwrap();
    let first = w.reset("block-insertion", 1).unwrap();
    let going = w.step_observing(None, Observe::UnlessDone).unwrap();
    assert!(!going.done && going.obs == first.obs, "a no-op step sees the same scene");
    let blind = w.step_observing(None, Observe::Never).unwrap();
    assert!(!blind.done && blind.obs.is_none());
    let action = w.oracle().unwrap().expect("the oracle acts");
    let last = w.step_observing(Some(&action), Observe::UnlessDone).unwrap();
    assert!(last.done && last.obs.is_none(), "no images once the episode has ended");
    w.reset("block-insertion", 1).unwrap();
    let observed = w.step(Some(&action)).unwrap();
    assert_eq!((observed.reward, observed.done, &observed.info), (last.reward, true, &last.info));
    w.close().unwrap();
}

#[test]
fn python_errors_name_the_task_and_seed_and_leave_the_worker_usable() {
    let mut w = Worker::spawn(&config()).unwrap();
    let err = w.reset("no-such-task", 7).unwrap_err();
    match &err {
        BridgeError::Python { episode, kind, message, .. } => {
            assert_eq!(kind, "KeyError");
            assert!(message.contains("no-such-task"), "{message}");
            assert_eq!((episode.task.as_deref(), episode.seed), (Some("no-such-task"), Some(7)));
        }
        other => panic!("expected a Python error, got {other:?}"),
    }
    assert!(err.to_string().contains("no-such-task seed 7"), "{err}");
    assert!(w.reset("block-insertion", 3).is_ok());
}

#[test]
fn a_killed_worker_is_restarted_and_its_episode_rerun() {
    let pool = Pool::new(config(), 2);
    let attempts = AtomicUsize::new(0);
    let mut results = Vec::new();
    pool.run(
        [1u64, 3, 5].into_iter().map(|s| job("block-insertion", s)),
        |worker, job| {
            // The first attempt at seed 3 kills its own worker mid-episode (as a crash would).
            if job.seed == 3 && attempts.fetch_add(1, Ordering::SeqCst) == 0 {
                worker.reset(&job.task, job.seed)?;
                std::process::Command::new("kill")
                    .args(["-9", &worker.pid().to_string()])
                    .status()
                    .unwrap();
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
            let step = worker.reset(&job.task, job.seed)?;
            Ok((worker.pid(), step.info.len()))
        },
        |job, result| {
            results.push((job.seed, result));
            Flow::Continue
        },
    );
    results.sort_by_key(|r| r.0);
    assert_eq!(results.iter().map(|r| r.0).collect::<Vec<_>>(), vec![1, 3, 5]);
    for (seed, r) in &results {
        assert!(r.is_ok(), "seed {seed}: {r:?}");
    }
    assert_eq!(attempts.load(Ordering::SeqCst), 2, "seed 3 ran twice");
}

#[test]
fn a_pool_keeps_its_workers_for_the_next_run_and_their_episodes_do_not_change() {
    let episodes = |pool: &Pool| {
        let mut seen = Vec::new();
        pool.run(
            [1u64, 3].into_iter().map(|s| job("block-insertion", s)),
            |worker, job| Ok((worker.pid(), worker.reset(&job.task, job.seed)?.obs)),
            |job, r| {
                seen.push((job.seed, r.unwrap()));
                Flow::Continue
            },
        );
        seen
    };
    let pool = Pool::new(config(), 1);
    assert_eq!(pool.idle_workers(), 0, "no worker before the first job");
    let first = episodes(&pool);
    assert_eq!(pool.idle_workers(), 1, "the worker waits for the next run");
    let second = episodes(&pool);
    assert_eq!(first.len(), 2);
    let pids = |e: &[(u64, (u32, _))]| e.iter().map(|(_, (pid, _))| *pid).collect::<Vec<_>>();
    assert_eq!(pids(&second), pids(&first), "the second run reused the first one's worker");
    let scenes = |e: &[(u64, (u32, Option<_>))]| {
        e.iter().map(|(s, (_, o))| (*s, o.clone())).collect::<Vec<_>>()
    };
    assert_eq!(scenes(&second), scenes(&first), "a kept worker's scenes are a fresh one's");
    let fresh = Pool::new(config(), 1);
    assert_eq!(scenes(&episodes(&fresh)), scenes(&first));
    assert!(pool.clone().idle_workers() == 0, "a clone starts its own workers");
}

#[test]
fn a_worker_that_stops_answering_is_killed_at_the_timeout_and_its_episode_rerun() {
    // Several times a quiet reset (about 0.5 s): at 1.5 s a loaded machine (a training run
    // beside the tests) timed out a healthy worker's reset too.
    let timeout = std::time::Duration::from_millis(4000);
    let pool = Pool::new(WorkerConfig { timeout, ..config() }, 1);
    let attempts = AtomicUsize::new(0);
    let mut results = Vec::new();
    let started = std::time::Instant::now();
    pool.run(
        [1u64, 3].into_iter().map(|s| job("block-insertion", s)),
        |worker, job| {
            // The first attempt at seed 3 freezes its worker (SIGSTOP): alive, never answering.
            if job.seed == 3 && attempts.fetch_add(1, Ordering::SeqCst) == 0 {
                std::process::Command::new("kill")
                    .args(["-STOP", &worker.pid().to_string()])
                    .status()
                    .unwrap();
                let err = worker.reset(&job.task, job.seed).unwrap_err();
                assert!(err.is_worker_death(), "{err:?}");
                assert!(err.to_string().contains("killed as hung"), "{err}");
                return Err(err);
            }
            let step = worker.reset(&job.task, job.seed)?;
            Ok((worker.pid(), step.info.len()))
        },
        |job, result| {
            results.push((job.seed, result));
            Flow::Continue
        },
    );
    assert!(started.elapsed() >= timeout, "the hung request returned before its deadline");
    results.sort_by_key(|r| r.0);
    for (seed, r) in &results {
        assert!(r.is_ok(), "seed {seed}: {r:?}");
    }
    assert_eq!(attempts.load(Ordering::SeqCst), 2, "seed 3 ran twice");
    let pids: Vec<u32> = results.iter().map(|r| r.1.as_ref().unwrap().0).collect();
    assert_ne!(pids[0], pids[1], "the hung worker was replaced");
}

#[test]
fn a_worker_that_dies_while_it_starts_costs_its_job_one_attempt_not_the_run() {
    // The first start of the interpreter dies before its `hello` (as a worker killed while it
    // imports would); later starts are the real worker.
    let dir = std::env::temp_dir().join(format!("tptf-pool-start-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mark = dir.join("started-once");
    let once = format!("if [ ! -e '{0}' ]; then touch '{0}'; kill -9 $$; fi", mark.display());
    let wrapper = python_wrapper(&dir, &once);
    let pool = Pool::new(WorkerConfig { python: wrapper, ..config() }, 1);
    let mut results = Vec::new();
    pool.run(
        std::iter::once(job("block-insertion", 1)),
        |worker, job| worker.reset(&job.task, job.seed).map(|s| s.info.len()),
        |_, r| {
            results.push(r);
            Flow::Continue
        },
    );
    assert!(mark.exists(), "the first start did not run");
    assert!(matches!(results.as_slice(), [Ok(2)]), "{results:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_job_that_always_kills_its_worker_reports_exhausted_restarts() {
    let mut pool = Pool::new(config(), 1);
    pool.max_attempts = 2;
    let result = Mutex::new(None);
    pool.run(
        std::iter::once(job("block-insertion", 9)),
        |worker, job| -> Result<(), BridgeError> {
            std::process::Command::new("kill")
                .args(["-9", &worker.pid().to_string()])
                .status()
                .unwrap();
            std::thread::sleep(std::time::Duration::from_millis(100));
            worker.reset(&job.task, job.seed).map(drop)
        },
        |_, r| {
            *result.lock().unwrap() = Some(r);
            Flow::Continue
        },
    );
    let err = result.into_inner().unwrap().unwrap().unwrap_err();
    assert!(matches!(err, BridgeError::RestartsExhausted { attempts: 2, .. }), "{err:?}");
    assert!(err.to_string().contains("block-insertion seed 9"), "{err}");
}

#[test]
fn oracle_episodes_are_recorded_in_the_dataset_layout() {
    let mut w = Worker::spawn(&config()).unwrap();
    let fusion = Fusion::agent();
    let ep =
        record_oracle_episode(&mut w, &fusion, &job("block-insertion", 0), Split::Train, false)
            .unwrap();
    assert_eq!((ep.rows, ep.cols, ep.seed), (320, 160, 0));
    assert_eq!(ep.steps.len(), ep.n_actions() + 1);
    assert!(ep.total_reward() > 0.99);
    let (first, last) = (&ep.steps[0], ep.steps.last().unwrap());
    assert!(first.action.is_some() && first.info.is_none() && first.reward == 0.0);
    assert!(last.action.is_none() && last.info.is_some() && last.reward > 0.99);
    assert_eq!(first.map.color.len(), 320 * 160 * 3);
    // A policy that repeats the oracle's first action scores the same on that scene.
    let action = first.action.unwrap();
    let r =
        run_policy_episode(&mut w, &fusion, &job("block-insertion", 0), |_| Ok(action)).unwrap();
    assert!(r.done && (r.total_reward - ep.total_reward()).abs() < 1e-9, "{r:?}");
}

#[path = "../../build/sim_source.rs"]
mod sim_source;

/// The tree's simulator package.
fn from_tree() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(sim_source::PACKAGE)
}

/// A copy of the simulator's source (the files its digest covers) in a fresh temporary
/// directory named after `name`, and a worker config whose Python finds that copy first:
/// (directory, its `ravens_sim` package, config).
fn source_copy(name: &str) -> (PathBuf, PathBuf, WorkerConfig) {
    let dir = std::env::temp_dir().join(format!("tptf-pool-{name}-{}", std::process::id()));
    let package = dir.join("ravens_sim");
    let from = from_tree();
    for file in sim_source::files(&from) {
        let dest = package.join(&file);
        std::fs::create_dir_all(dest.parent().unwrap()).unwrap();
        std::fs::copy(from.join(&file), dest).unwrap();
    }
    let wrapper = python_wrapper(&dir, &format!("export PYTHONPATH='{}'", dir.display()));
    (dir, package, WorkerConfig { python: wrapper, ..config() })
}

#[test]
fn a_worker_writes_no_bytecode_into_the_simulator_package_the_build_watches() {
    let (dir, package, copy) = source_copy("bytecode");
    let mut worker = Worker::spawn(&copy).unwrap();
    worker.reset("block-insertion", 1).unwrap();
    worker.close().unwrap();
    // Everything below the package now, against the source that was copied.
    let mut found = Vec::new();
    let mut pending = vec![package.clone()];
    while let Some(at) = pending.pop() {
        for entry in std::fs::read_dir(&at).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                pending.push(path);
            } else {
                let relative = path.strip_prefix(&package).unwrap();
                found.push(relative.to_string_lossy().into_owned());
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    found.sort();
    assert_eq!(found, sim_source::files(&from_tree()), "the worker wrote into the package");
}

#[test]
fn a_worker_running_other_simulator_source_than_the_binary_was_built_with_is_refused() {
    // An edited copy of ravens_sim, put first on the worker's path, as a binary built
    // before an edit of the tree would meet it.
    let (dir, package, copy) = source_copy("source");

    // The unedited copy is the same source: accepted.
    Worker::spawn(&copy).expect("an identical copy is the same source").close().unwrap();

    let base = package.join("tasks/base.py");
    let text = std::fs::read_to_string(&base).unwrap();
    std::fs::write(&base, format!("{text}# an edit after the build\n")).unwrap();
    let err = Worker::spawn(&copy).expect_err("an edited copy is other source");
    std::fs::remove_dir_all(&dir).unwrap();
    match &err {
        BridgeError::SourceMismatch { package: at, theirs, ours } => {
            assert_eq!(std::path::Path::new(at), package.as_path());
            assert_eq!(ours, ravens_bridge::SIM_SOURCE_DIGEST);
            assert_ne!(theirs, ours);
        }
        other => panic!("expected SourceMismatch, got {other}"),
    }
    assert!(err.to_string().contains("rebuild the binary"), "{err}");
}
