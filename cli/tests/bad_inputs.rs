//! A corpus of bad inputs through the `tptf` binary: configs, datasets, checkpoints and result
//! files. Each must fail with an exit status other than 0, an error naming the file and the
//! field (or array) at fault, and leave every file as it was (the worker protocol's bad frames
//! are tested in `ravens_bridge/src/protocol.rs`).

mod common;

use common::{run_ok, scratch, snapshot, synthetic_dataset, tiny_train_config, tptf, TINY_TPTF};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `cmd` and checks that it fails, that its error names every one of `names`, and that
/// nothing under `dir` changed.
fn refused(case: &str, dir: &Path, cmd: &mut Command, names: &[&str]) {
    let before = snapshot(dir);
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{case}: accepted\n{err}");
    for name in names {
        assert!(err.contains(name), "{case}: the error does not name {name:?}:\n{err}");
    }
    let after = snapshot(dir);
    let changed: Vec<&String> = after
        .iter()
        .filter(|(p, b)| before.get(*p) != Some(*b))
        .map(|(p, _)| p)
        .chain(before.keys().filter(|p| !after.contains_key(*p)))
        .collect();
    assert!(changed.is_empty(), "{case}: changed {changed:?}");
}

fn python() -> PathBuf {
    std::env::var_os("TPTF_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| common::repo().join(".venv/bin/python"))
}

#[test]
fn bad_configs_are_refused_naming_the_file_and_field_and_write_nothing() {
    let dir = scratch("bad-configs");
    synthetic_dataset(&dir.join("data"), 3);
    let good = std::fs::read_to_string(tiny_train_config(&dir, "good", TINY_TPTF, 10, 5)).unwrap();
    let cases: &[(&str, &str, &str, &str)] = &[
        ("unknown field", "workers: 1", "workers: 1\nworkres: 2", "workres"),
        ("unknown device", "workers: 1", "workers: 1\ndevice: gpu", "device"),
        ("wrong type", "iterations: 10", "iterations: ten", "iterations"),
        ("zero iterations", "iterations: 10", "iterations: 0", "train.iterations"),
        ("negative iterations", "iterations: 10", "iterations: -10", "iterations"),
        ("interval not dividing", "interval: 5", "interval: 3", "train.interval"),
        ("unknown task", "task: block-insertion", "task: block-stacking", "task"),
        ("unknown model", "kind: tptf", "kind: tptf-xxl", "kind"),
        ("n_demos above the episodes", "n_demos: 2", "n_demos: 4", "train.n_demos"),
        (
            "kappa below 1",
            "task: block-insertion",
            "multi_task: {tasks: [block-insertion], kappa: 0}",
            "multi_task.kappa",
        ),
        ("negative learning rate", "learning_rate: 1.0e-3", "learning_rate: -1.0", "learning_rate"),
        (
            "more eval episodes than test",
            "eval: {episodes: 1}",
            "eval: {episodes: 2}",
            "eval.episodes",
        ),
        ("odd crop", "crop_size: 8", "crop_size: 7", "crop_size"),
    ];
    for (case, from, to, field) in cases {
        assert!(good.contains(from), "{case}: the base config has no {from:?}");
        let path = dir.join(format!("{}.yaml", case.replace(' ', "-")));
        std::fs::write(&path, good.replace(from, to)).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        refused(
            case,
            &dir,
            tptf().args(["train", "--quiet", "--config"]).arg(&path),
            &[&name, field],
        );
    }
    // Both at zero: the field at fault is the dataset's, not the evaluation's `1..=0`.
    let path = dir.join("zero-episodes.yaml");
    let zero = good.replace("test_episodes: 1", "test_episodes: 0");
    std::fs::write(&path, zero.replace("eval: {episodes: 1}", "eval: {episodes: 0}")).unwrap();
    refused(
        "zero test and evaluation episodes",
        &dir,
        tptf().args(["train", "--quiet", "--config"]).arg(&path),
        &["zero-episodes.yaml", "data.test_episodes", "must be >= 1"],
    );
    let missing = dir.join("no-such-config.yaml");
    refused(
        "config that does not exist",
        &dir,
        tptf().args(["train", "--quiet", "--config"]).arg(&missing),
        &["no-such-config.yaml"],
    );
    let path = dir.join("no-data.yaml");
    std::fs::write(
        &path,
        good.replace(&dir.join("data").display().to_string(), "/nonexistent/data"),
    )
    .unwrap();
    refused(
        "data root that does not exist",
        &dir,
        tptf().args(["train", "--quiet", "--config"]).arg(&path),
        &["/nonexistent/data/block-insertion-train"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_dataset_files_fail_a_run_before_it_writes_anything() {
    let dir = scratch("bad-datasets");
    let data = dir.join("data");
    synthetic_dataset(&data, 3);
    let episode = data.join("block-insertion-train/000002.npz");
    let script = r#"
import sys, numpy as np
src, out = sys.argv[1], sys.argv[2]
d = dict(np.load(src, allow_pickle=False))
def save(name, **over):
    e = dict(d); e.update(over)
    for k in [k for k, v in over.items() if v is None]:
        del e[k]
    np.savez_compressed(f"{out}/{name}.npz", **e)
save("missing-reward", reward=None)
save("f64-height", height=d["height"].astype(np.float64))
save("bad-color-shape", color=d["color"][:, :, :, :2])
a = d["action"].copy(); a[0, 3] = np.nan
save("nan-action", action=a)
h = d["height"].copy(); h[1, 3, 2] = np.nan
save("nan-height", height=h)
a = d["action"].copy(); a[0, 0] = 5.0
save("far-pick", action=a)
"#;
    let status =
        Command::new(python()).arg("-c").arg(script).arg(&episode).arg(&dir).status().unwrap();
    assert!(status.success(), "crafting the bad episodes");
    let bytes = std::fs::read(&episode).unwrap();
    std::fs::write(dir.join("truncated.npz"), &bytes[..bytes.len() / 2]).unwrap();
    // An episode of another task under this task's directory.
    let other = dir.join("other");
    common::synthetic_task_dataset(&other, "place-red-in-green", 3);
    std::fs::copy(other.join("place-red-in-green-train/000002.npz"), dir.join("wrong-task.npz"))
        .unwrap();
    std::fs::remove_dir_all(&other).unwrap();
    let cases = [
        ("truncated", vec!["000002.npz"]),
        ("missing-reward", vec!["000002.npz", "reward"]),
        ("f64-height", vec!["000002.npz", "height"]),
        ("bad-color-shape", vec!["000002.npz", "color"]),
        ("nan-action", vec!["000002.npz", "action"]),
        ("nan-height", vec!["000002.npz", "steps[1].map.height: NaN at pixel (row 3, col 2)"]),
        (
            "far-pick",
            vec!["000002.npz", "steps[0].action.pose0.position: x = 5 m is outside the workspace"],
        ),
        ("wrong-task", vec!["000002.npz", "place-red-in-green"]),
    ];
    // Every demonstration is used (3 of 3), so the bad one is read before the run starts.
    let config = tiny_train_config(&dir, "run", TINY_TPTF, 10, 5);
    let text = std::fs::read_to_string(&config).unwrap().replace("n_demos: 2", "n_demos: 3");
    std::fs::write(&config, text).unwrap();
    for (case, names) in cases {
        std::fs::copy(dir.join(format!("{case}.npz")), &episode).unwrap();
        refused(case, &dir, tptf().args(["train", "--quiet", "--config"]).arg(&config), &names);
        assert!(!dir.join("runs/run").exists(), "{case}: a run directory was created");
    }
    std::fs::write(&episode, &bytes).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_checkpoints_and_result_files_are_refused_naming_the_file() {
    let dir = scratch("bad-checkpoints");
    synthetic_dataset(&dir.join("data"), 3);
    let config = tiny_train_config(&dir, "run", TINY_TPTF, 10, 5);
    run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&config));
    // Another model's weights: a Transporter run on the same data.
    let other = tiny_train_config(&dir, "other", common::TINY_TRANSPORTER, 10, 5);
    run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&other));
    // A wider TpTf: same layer names, other shapes.
    let wide = tiny_train_config(&dir, "wide", &TINY_TPTF.replace("dim: 16", "dim: 32"), 10, 5);
    run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&wide));
    let ckpt = |run: &str, ext: &str| dir.join(format!("runs/{run}/checkpoints/iter-000010.{ext}"));
    let weights = std::fs::read(ckpt("run", "safetensors")).unwrap();
    let restore = |bytes: &[u8]| std::fs::write(ckpt("run", "safetensors"), bytes).unwrap();
    let resume = || {
        let mut c = tptf();
        c.args(["train", "--quiet", "--config"]).arg(&config);
        c
    };
    let state = std::fs::read_to_string(ckpt("run", "json")).unwrap();
    let eval = || {
        let mut c = tptf();
        c.args(["eval", "--quiet", "--run"]).arg(dir.join("runs/run"));
        c
    };
    // Evaluation lists the test split's seeds; the weights are refused before any episode.
    let test_split = dir.join("data/block-insertion-test");
    std::fs::create_dir_all(&test_split).unwrap();
    std::fs::copy(dir.join("data/block-insertion-train/000000.npz"), test_split.join("000001.npz"))
        .unwrap();
    let verify = || {
        let mut c = tptf();
        c.args(["checkpoints", "verify", "--run"]).arg(dir.join("runs/run"));
        c
    };
    let verified = run_ok(&mut verify());
    assert_eq!(
        verified.matches("verified ").count(),
        4,
        "two checkpoints, two files each:\n{verified}"
    );
    let mut flipped = weights.clone();
    flipped[weights.len() / 2] ^= 0x10;
    restore(&flipped);
    let digest = ["iter-000010.safetensors", "SHA-256", "iter-000010.json records"];
    refused("one flipped bit in the weights, on resume", &dir, &mut resume(), &digest);
    restore(&weights);
    for it in [5, 10] {
        let path = dir.join(format!("runs/run/checkpoints/iter-{it:06}.safetensors"));
        let mut bytes = std::fs::read(&path).unwrap();
        let middle = bytes.len() / 2;
        bytes[middle] ^= 0x10;
        std::fs::write(&path, bytes).unwrap();
    }
    refused("one flipped bit in the weights, on evaluation", &dir, &mut eval(), &["SHA-256"]);
    refused(
        "one flipped bit in the weights of each checkpoint, verified",
        &dir,
        &mut verify(),
        &["2 of 4", "iter-000005.safetensors", "iter-000010.safetensors"],
    );
    restore(&weights[..weights.len() / 2]);
    refused("truncated safetensors", &dir, &mut resume(), &["iter-000010.safetensors", "bytes"]);
    // A marker written before digests: the weights are not checked against it, but what
    // loading them finds wrong is still refused, naming the file.
    let mut old: serde_json::Value = serde_json::from_str(&state).unwrap();
    assert!(old.as_object_mut().unwrap().remove("files").is_some(), "the marker has digests");
    std::fs::write(ckpt("run", "json"), serde_json::to_string_pretty(&old).unwrap()).unwrap();
    restore(&weights[..weights.len() / 2]);
    refused("truncated safetensors, old marker", &dir, &mut resume(), &["iter-000010.safetensors"]);
    restore(&std::fs::read(ckpt("wide", "safetensors")).unwrap());
    refused("weights of other shapes", &dir, &mut resume(), &["iter-000010.safetensors"]);
    restore(&std::fs::read(ckpt("other", "safetensors")).unwrap());
    refused("another model's weights", &dir, &mut resume(), &["iter-000010.safetensors"]);
    std::fs::remove_file(ckpt("run", "safetensors")).unwrap();
    refused("a JSON marker without weights", &dir, &mut resume(), &["iter-000010.safetensors"]);
    restore(&weights);
    // ... and the intact checkpoint loads, with a warning that it was not checked.
    let out = resume().output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "an old marker's checkpoint was refused: {err}");
    assert!(err.contains("iter-000010.json records no file digests"), "no warning: {err}");
    std::fs::write(ckpt("run", "json"), &state).unwrap();
    std::fs::write(ckpt("run", "json"), state.replace("\"iteration\"", "\"iterations\"")).unwrap();
    refused(
        "a checkpoint state with a wrong field",
        &dir,
        &mut resume(),
        &["iter-000010.json", "iterations"],
    );
    std::fs::write(ckpt("run", "json"), &state).unwrap();

    // Result files: a grid whose executor state is corrupt, and an exported evaluation that is
    // not what `tptf paper` reads.
    let runs = dir.join("grid-runs");
    let results = dir.join("results");
    let grid = |sub: &str| {
        let mut c = tptf();
        c.args(["grid", sub, "--scale", "smoke", "--tables", "4.1", "--runs"])
            .arg(&runs)
            .arg("--results")
            .arg(results.join("grid/smoke"));
        c
    };
    let state = runs.join("state/smoke-tptf-block-insertion-1.json");
    std::fs::create_dir_all(state.parent().unwrap()).unwrap();
    std::fs::write(&state, "{\"state\": \"runnning\"}").unwrap();
    refused(
        "corrupt executor state",
        &dir,
        &mut grid("status"),
        &["smoke-tptf-block-insertion-1.json", "runnning"],
    );
    std::fs::remove_file(&state).unwrap();
    let exported = results.join("grid/smoke/smoke-tptf-block-insertion-1");
    std::fs::create_dir_all(exported.join("eval")).unwrap();
    std::fs::copy(dir.join("runs/run/config.yaml"), exported.join("config.yaml")).unwrap();
    std::fs::write(exported.join("eval/iter-000002.json"), "{\"iteration\": 2, \"score\": {}}")
        .unwrap();
    let paper = dir.join("paper");
    refused(
        "an evaluation file without its fields",
        &dir,
        tptf().args(["paper", "--results"]).arg(&results).arg("--out").arg(&paper),
        &["iter-000002.json", "missing field"],
    );
    assert!(!paper.exists(), "paper/ was written from bad results");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_config_finds_its_model_from_its_own_folder_and_names_the_folders_searched() {
    let dir = scratch("config-folder");
    synthetic_dataset(&dir.join("data"), 3);
    let models = dir.join("configs/models");
    std::fs::create_dir_all(&models).unwrap();
    let body: String = TINY_TPTF.lines().map(|l| format!("{}\n", &l[2..])).collect();
    std::fs::write(models.join("tiny.yaml"), body).unwrap();
    let cpu = dir.join("configs/cpu");
    std::fs::create_dir_all(&cpu).unwrap();
    let config = tiny_train_config(&dir, "by-name", "  name: tiny\n", 2, 1);
    std::fs::rename(&config, cpu.join("by-name.yaml")).unwrap();
    for arg in ["by-name.yaml", "./by-name.yaml"] {
        run_ok(tptf().current_dir(&cpu).args(["train", "--quiet", "--config", arg]));
    }
    assert!(dir.join("runs/by-name/checkpoints/iter-000002.json").exists());
    let text = std::fs::read_to_string(cpu.join("by-name.yaml")).unwrap();
    std::fs::write(cpu.join("no-model.yaml"), text.replace("name: tiny", "name: tinier")).unwrap();
    let searched = [
        cpu.join("models/tinier.yaml").display().to_string(),
        models.join("tinier.yaml").display().to_string(),
    ];
    refused(
        "a model config that is nowhere",
        &dir,
        tptf().current_dir(&cpu).args(["train", "--quiet", "--config", "no-model.yaml"]),
        &["no-model.yaml", "model.name", &searched[0], &searched[1]],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_diverging_run_names_the_sample_of_its_non_finite_loss_and_keeps_its_checkpoint() {
    let dir = scratch("non-finite-loss");
    synthetic_dataset(&dir.join("data"), 3);
    let config = tiny_train_config(&dir, "diverge", TINY_TPTF, 10, 1);
    let text = std::fs::read_to_string(&config).unwrap();
    std::fs::write(&config, text.replace("learning_rate: 1.0e-3", "learning_rate: 1.0e30"))
        .unwrap();
    let out = tptf().args(["train", "--quiet", "--config"]).arg(&config).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a learning rate of 1e30 trained 10 iterations: {err}");
    for name in [
        "iteration 2, task block-insertion, episode",
        "block-insertion-train/0000",
        ".npz, step",
        "loss is not finite",
        "logits are not",
    ] {
        assert!(err.contains(name), "the error does not say {name:?}: {err}");
    }
    let run = dir.join("runs/diverge");
    assert_eq!(tptf_core::checkpoint::complete(&run).unwrap(), vec![1], "the last good checkpoint");
    std::fs::remove_dir_all(&dir).unwrap();
}
