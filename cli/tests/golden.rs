//! Golden numbers that pin behaviour across refactors: two tiny seeded training runs (their
//! per-iteration losses and every checkpoint file) and the action each model kind chooses on a
//! recorded observation (block-insertion test seed 1, fused by the simulator).
//!
//! The golden file `cli/tests/fixtures/golden.json` records the CPU it was made on (model name
//! and a digest of its flags). On that CPU every loss, checkpoint byte and chosen action must
//! match exactly. On another CPU libtorch picks other kernels (AVX2 against AVX-512), whose
//! roundings training amplifies: Adam's first steps move a weight by about the learning rate
//! whatever its gradient's size, so noise-level gradients of opposite sign diverge at once,
//! and by iteration 5 the checkpoints differ by up to a percent (seen between the blessing
//! Xeon and an AMD EPYC). There the logit sums of the recorded actions and the losses of the
//! first [`CROSS_CPU_ITERATIONS`] iterations are compared to a relative 1e-3; checkpoints,
//! later losses and argmaxes (a near-tie could flip them) are left out. Regenerate with `TPTF_BLESS=1 cargo test -p tptf-cli --test golden`
//! only for a deliberate change of behaviour, and say so in the commit.

mod common;

use common::{
    run_ok, scratch, synthetic_dataset, tiny_train_config, tptf, TINY_TPTF, TINY_TRANSPORTER,
};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use tch::Tensor;
use tptf_core::checkpoint::CheckpointState;
use tptf_core::testing::seeded;
use tptf_core::Agent;
use tptf_episode::{Episode, AGENT};
use tptf_runner::config::ModelConfig;

const REL_TOL: f64 = 1e-3;

/// Iterations whose losses are compared on a CPU other than the blessing one.
const CROSS_CPU_ITERATIONS: usize = 3;

fn fixtures() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures"))
}

/// The CPU's model name and a digest of its flags: libtorch picks its kernels by instruction set,
/// and virtual machines of different generations can report the same model name.
fn cpu_model() -> String {
    let (model, flags) = tptf_runner::provenance::cpu();
    let digest: String = Sha256::digest(flags.join(" ").as_bytes())
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect();
    format!("{model} (flags {digest})")
}

fn sha256(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Per-tensor sum and sum of absolute values of a safetensors file, by name.
fn tensor_sums(path: &Path) -> Value {
    let tensors = Tensor::read_safetensors(path).unwrap();
    let mut sums = serde_json::Map::new();
    for (name, t) in tensors {
        let t = t.to_kind(tch::Kind::Double);
        sums.insert(
            name,
            json!([t.sum(None).double_value(&[]), t.abs().sum(None).double_value(&[])]),
        );
    }
    Value::Object(sums)
}

/// Trains `model` for 10 iterations (checkpoints at 5 and 10) on the synthetic dataset.
fn training_run(name: &str, model: &str) -> Value {
    let dir = scratch(&format!("golden-{name}"));
    synthetic_dataset(&dir.join("data"), 3);
    let config = tiny_train_config(&dir, name, model, 10, 5);
    run_ok(tptf().args(["train", "--quiet", "--config"]).arg(&config));
    let run = dir.join("runs").join(name);
    let log = std::fs::read_to_string(run.join("loss.csv")).unwrap();
    let losses: Vec<Value> = log
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            json!([f[1].parse::<f64>().unwrap(), f[2].parse::<f64>().unwrap()])
        })
        .collect();
    let mut files = serde_json::Map::new();
    for it in [5, 10] {
        for ext in ["safetensors", "adam.safetensors", "json"] {
            let file = format!("iter-{it:06}.{ext}");
            let path = run.join("checkpoints").join(&file);
            let mut entry = json!({"sha256": sha256(&path)});
            if ext == "json" {
                // The marker's digests are those of its two files; without them it is the
                // marker of the blessed format, byte for byte.
                let text = std::fs::read_to_string(&path).unwrap();
                let mut marker: CheckpointState = serde_json::from_str(&text).unwrap();
                let names: Vec<&String> = marker.files.keys().collect();
                let expected =
                    [format!("iter-{it:06}.adam.safetensors"), format!("iter-{it:06}.safetensors")];
                assert_eq!(names, expected.iter().collect::<Vec<_>>(), "{file}: digested files");
                for (name, digest) in &marker.files {
                    let digested = run.join("checkpoints").join(name);
                    assert_eq!(digest.sha256, sha256(&digested), "{file}: digest of {name}");
                    assert_eq!(digest.bytes, std::fs::metadata(&digested).unwrap().len());
                }
                marker.files.clear();
                let unmarked = serde_json::to_string_pretty(&marker).unwrap() + "\n";
                let digest: String = Sha256::digest(unmarked.as_bytes())
                    .iter()
                    .map(|b| format!("{b:02x}"))
                    .collect();
                entry = json!({"sha256": digest});
                let mut state = serde_json::to_value(&marker).unwrap();
                let obj = state.as_object_mut().unwrap();
                entry["mean_losses"] =
                    json!([obj.remove("mean_pick_loss"), obj.remove("mean_place_loss")]);
                entry["exact"] = state;
            } else {
                entry["sums"] = tensor_sums(&path);
            }
            files.insert(file, entry);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    json!({"losses": losses, "checkpoints": files})
}

/// The tiny models of every kind at the 320×160 input.
fn tiny_models() -> Vec<(&'static str, &'static str)> {
    let backbone = |dim: u32| {
        format!(
            "backbone: {{height: 320, width: 160, patch_size: 8, dim: {dim}, depth: 1, \
             mlp_ratio: 2, head_stages: 1, head_blocks: 1, head_mlp_ratio: 2, \
             feature_channels: 3}}\n"
        )
    };
    let transport = "transport: {crop_size: 16, n_rotations: 4, interp: nearest, \
                     crop_strategy: window, correlation: fft}\n";
    let leak = |s: String| -> &'static str { Box::leak(s.into_boxed_str()) };
    vec![
        (
            "transporter",
            leak(format!("kind: transporter\nbase_width: 8\nfeature_channels: 3\n{transport}")),
        ),
        (
            "tptf",
            leak(format!("kind: tptf\n{}attention: {{head_dim: 8}}\n{transport}", backbone(16))),
        ),
        (
            "tptf-xs",
            leak(format!("kind: tptf-xs\n{}attention: {{head_dim: 8}}\n{transport}", backbone(32))),
        ),
        (
            "sptptf",
            leak(format!(
                "kind: sptptf\n{}spectral: {{init_std: 0.02}}\n{transport}",
                backbone(16)
            )),
        ),
    ]
}

/// The action each tiny model (weights seeded with 0) chooses on the recorded observation,
/// with the sums of its pick logits and of the place logits for that pick.
fn recorded_actions() -> Value {
    let episode = Episode::read_npz(&fixtures().join("block-insertion-test-000001.npz")).unwrap();
    let map = &episode.steps[0].map;
    let mut out = serde_json::Map::new();
    for (name, yaml) in tiny_models() {
        let cfg: ModelConfig = serde_yaml::from_str(yaml).unwrap();
        let agent = Agent::new(seeded(0, || cfg.build(tch::Device::Cpu)).unwrap(), AGENT);
        let action = agent.act(map).unwrap();
        let obs = agent.get_input(map);
        let logits = tch::no_grad(|| agent.model().forward_t(&obs, None, false)).unwrap();
        out.insert(
            name.to_string(),
            json!({
                "action": action,
                "pick_pixel": [logits.pick_pixel.row, logits.pick_pixel.col],
                "pick_sum": logits.pick.to_kind(tch::Kind::Double).sum(None).double_value(&[]),
                "place_sum": logits.place.to_kind(tch::Kind::Double).sum(None).double_value(&[]),
            }),
        );
    }
    Value::Object(out)
}

fn golden_now() -> Value {
    json!({
        "cpu": cpu_model(),
        "training": {
            "transporter": training_run("transporter", TINY_TRANSPORTER),
            "tptf": training_run("tptf", TINY_TPTF),
        },
        "act": recorded_actions(),
    })
}

/// Compares `got` with `want`: numbers to [`REL_TOL`] (exactly when `exact`), strings named
/// `sha256` only when `exact`, everything else exactly. Returns the paths that differ.
fn diff(want: &Value, got: &Value, path: &str, exact: bool, out: &mut Vec<String>) {
    match (want, got) {
        (Value::Object(a), Value::Object(b)) => {
            let keys: std::collections::BTreeSet<_> = a.keys().chain(b.keys()).collect();
            for k in keys {
                let (x, y) = (a.get(k).unwrap_or(&Value::Null), b.get(k).unwrap_or(&Value::Null));
                // Bytes, argmaxes that a near-tie could flip, and training past its first
                // iterations, only on the blessing CPU.
                if !exact
                    && matches!(k.as_str(), "sha256" | "action" | "pick_pixel" | "checkpoints")
                {
                    continue;
                }
                if let (false, "losses", Value::Array(a), Value::Array(b)) =
                    (exact, k.as_str(), x, y)
                {
                    let n = CROSS_CPU_ITERATIONS;
                    let (a, b) = (&a[..n.min(a.len())], &b[..n.min(b.len())]);
                    diff(&json!(a), &json!(b), &format!("{path}.{k}"), exact, out);
                    continue;
                }
                diff(x, y, &format!("{path}.{k}"), exact, out);
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                diff(x, y, &format!("{path}[{i}]"), exact, out);
            }
        }
        (Value::Number(a), Value::Number(b)) if a.is_f64() || b.is_f64() => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            let close = if exact {
                a == b
            } else {
                (a - b).abs() <= REL_TOL * a.abs().max(b.abs()).max(1e-6)
            };
            if !close {
                out.push(format!("{path}: golden {a}, now {b}"));
            }
        }
        _ if want == got => {}
        _ => out.push(format!("{path}: golden {want}, now {got}")),
    }
}

#[test]
fn tiny_training_runs_and_recorded_actions_match_the_golden_file() {
    let path = fixtures().join("golden.json");
    let now = golden_now();
    if std::env::var_os("TPTF_BLESS").is_some() {
        std::fs::write(&path, serde_json::to_string_pretty(&now).unwrap() + "\n").unwrap();
        return;
    }
    let want = common::json(&path);
    let exact = want["cpu"] == now["cpu"];
    let mut diffs = Vec::new();
    let mut want_body = want.clone();
    want_body.as_object_mut().unwrap().remove("cpu");
    let mut now_body = now.clone();
    now_body.as_object_mut().unwrap().remove("cpu");
    diff(&want_body, &now_body, "golden", exact, &mut diffs);
    assert!(
        diffs.is_empty(),
        "behaviour changed ({} comparison; golden CPU {}, this CPU {}):\n{}",
        if exact { "exact" } else { "tolerance" },
        want["cpu"],
        now["cpu"],
        diffs.join("\n")
    );
}
