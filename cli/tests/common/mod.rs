//! Helpers shared by the integration tests of the `tptf` binary: running it, scratch
//! directories, and the tiny synthetic dataset and training config of the resume and golden
//! tests.
#![allow(dead_code)] // each test binary uses its own subset

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use tptf_core::rng::Rng;
use tptf_episode::pose::yaw_quaternion;
use tptf_episode::{Episode, Heightmap, PickPlace, Pose, Split, Step};

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The `tptf` binary, run from the repository root.
pub fn tptf() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tptf"));
    c.current_dir(repo());
    c
}

/// A fresh, empty scratch directory named for the test and this process.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tptf-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Every file under `dir`, recursively, sorted.
pub fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files.extend(walk(&path));
        } else {
            files.push(path);
        }
    }
    files.sort();
    files
}

/// Copies the files of `from` into `to`, recursively.
pub fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// A JSON file's value; panics naming the file.
pub fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs `cmd`, asserts success and returns its standard output.
pub fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Writes `n` synthetic 32×16 episodes (two actions each) under `<root>/block-insertion-train`.
pub fn synthetic_dataset(root: &Path, n: u64) {
    synthetic_task_dataset(root, "block-insertion", n);
}

/// Writes `n` synthetic 32×16 episodes (two actions each) of `task` under `<root>/<task>-train`.
pub fn synthetic_task_dataset(root: &Path, task: &str, n: u64) {
    let dir = root.join(format!("{task}-train"));
    std::fs::create_dir_all(&dir).unwrap();
    let (rows, cols) = (32, 16);
    let mut rng = Rng::seed_from_u64(42);
    let pose = |row: f64, col: f64, yaw: f64| Pose {
        position: [0.25 + col * 0.003125, -0.5 + row * 0.003125, 0.02],
        orientation: yaw_quaternion(yaw),
    };
    for k in 0..n {
        let mut steps = Vec::new();
        for t in 0..3 {
            let color = (0..rows * cols * 3).map(|_| rng.below(256) as u8).collect();
            let height = (0..rows * cols).map(|_| rng.uniform() as f32 * 0.05).collect();
            let action = (t < 2).then(|| PickPlace {
                pose0: pose(8.0 + t as f64, 4.0 + k as f64, 0.0),
                pose1: pose(24.0, 10.0 - t as f64, 1.5),
            });
            steps.push(Step {
                map: Heightmap { rows, cols, color, height },
                action,
                reward: 0.5 * f64::from(t.min(2)) / 1.0,
                info: None,
                raw: None,
            });
        }
        let ep = Episode { task: task.into(), split: Split::Train, seed: 2 * k, rows, cols, steps };
        ep.write_npz(&dir.join(format!("{:06}.npz", 2 * k))).unwrap();
    }
}

/// A tiny training config over [`synthetic_dataset`] under `dir`: `model` is the YAML body of
/// the model (indented by two spaces), `iterations` and `interval` the schedule.
pub fn tiny_train_config(
    dir: &Path,
    name: &str,
    model: &str,
    iterations: u64,
    interval: u64,
) -> PathBuf {
    let text = format!(
        "name: {name}\ntask: block-insertion\nscale: smoke\nruns_dir: {runs}\nworkers: 1\n\
         data: {{root: {data}, train_episodes: 3, test_episodes: 1}}\n\
         model:\n{model}\
         train: {{n_demos: 2, iterations: {iterations}, interval: {interval}, \
         learning_rate: 1.0e-3, seed: 3, augment: true}}\n\
         eval: {{episodes: 1}}\n",
        runs = dir.join("runs").display(),
        data = dir.join("data").display(),
    );
    let path = dir.join(format!("{name}.yaml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// [`tiny_train_config`] as a multi-task run over `tasks` (each needs a synthetic dataset).
pub fn tiny_multi_task_config(
    dir: &Path,
    name: &str,
    tasks: &[&str],
    kappa: u64,
    iterations: u64,
    interval: u64,
) -> PathBuf {
    let path = tiny_train_config(dir, name, TINY_TRANSPORTER, iterations, interval);
    let text = std::fs::read_to_string(&path).unwrap().replace(
        "task: block-insertion\n",
        &format!("multi_task: {{tasks: [{}], kappa: {kappa}}}\n", tasks.join(", ")),
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// The tiny Transporter of the resume and golden tests (32×16 input, crop 8, 4 rotations).
pub const TINY_TRANSPORTER: &str =
    "  kind: transporter\n  base_width: 8\n  feature_channels: 3\n  \
     transport: {crop_size: 8, n_rotations: 4, interp: nearest, crop_strategy: window, \
     correlation: fft}\n";

/// A tiny TpTf for the 32×16 synthetic episodes.
pub const TINY_TPTF: &str = "  kind: tptf\n  backbone: {height: 32, width: 16, patch_size: 4, \
     dim: 16, depth: 1, mlp_ratio: 2, head_stages: 1, head_blocks: 1, head_mlp_ratio: 2, \
     feature_channels: 3}\n  attention: {head_dim: 8}\n  transport: {crop_size: 8, \
     n_rotations: 4, interp: nearest, crop_strategy: window, correlation: fft}\n";

/// The smoke config with its data and runs moved under `dir`, beside a copy of the model
/// configs so that its `model.name` resolves.
pub fn smoke_config(dir: &Path, file: &str) -> PathBuf {
    let configs = repo().join("configs");
    let text = std::fs::read_to_string(configs.join("smoke").join(file)).unwrap();
    let text = text
        .replace("runs_dir: runs", &format!("runs_dir: {}", dir.join("runs").display()))
        .replace("root: data", &format!("root: {}", dir.join("data").display()));
    let models = dir.join("configs/models");
    std::fs::create_dir_all(&models).unwrap();
    for entry in std::fs::read_dir(configs.join("models")).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), models.join(entry.file_name())).unwrap();
    }
    std::fs::create_dir_all(dir.join("configs/smoke")).unwrap();
    let path = dir.join("configs/smoke").join(file);
    std::fs::write(&path, text).unwrap();
    path
}

/// The `.npz` files of a dataset directory with their bytes.
pub fn dataset_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "npz"))
        .map(|p| {
            (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap())
        })
        .filter(|(name, _)| !name.starts_with('.'))
        .collect();
    files.sort();
    files
}

/// A dataset's attempts without their wall times: (seed, success, total reward, steps).
pub fn attempts(dir: &Path) -> Vec<(String, bool, f64, u64)> {
    let v = json(&dir.join("attempts.json"));
    v["attempts"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(seed, a)| {
            let reward = a["total_reward"].as_f64().unwrap();
            (seed.clone(), a["success"].as_bool().unwrap(), reward, a["steps"].as_u64().unwrap())
        })
        .collect()
}

/// Every file under `dir` by its path relative to `dir`, with its bytes, except lock files
/// (they record their last holder).
pub fn snapshot(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.file_name().is_some_and(|n| n != ".lock") {
                let rel = path.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&path).unwrap());
            }
        }
    }
    out
}

/// A run's loss-log rows without the header and their wall times (iteration, [task,] pick
/// loss, place loss): what a resumed run must reproduce exactly.
pub fn loss_rows_without_times(run: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(run.join("loss.csv")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.rsplit_once(',').map_or(l, |(kept, _)| kept).to_string())
        .collect()
}
