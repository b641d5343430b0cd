//! Every YAML file under `configs/` parses into its schema and validates; the model configs
//! equal the presets the crates document.

use sptptf::SptptfConfig;
use std::path::{Path, PathBuf};
use tptf::TptfConfig;
use tptf_baselines::TransporterConfig;
use tptf_cli::config::{ModelConfig, MODEL_NAMES};
use tptf_cli::experiment::ExperimentConfig;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn yaml_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            yaml_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "yaml" || e == "yml") {
            out.push(path);
        }
    }
}

#[test]
fn every_yaml_in_configs_parses_and_validates() {
    let root = repo().join("configs");
    let mut files = Vec::new();
    yaml_files(&root, &mut files);
    assert!(!files.is_empty());
    for f in files {
        let rel = f.strip_prefix(&root).unwrap();
        match rel.components().next().and_then(|c| c.as_os_str().to_str()) {
            Some("models") => {
                ModelConfig::from_yaml_file(&f).unwrap_or_else(|e| panic!("{e:#}"));
            }
            Some("experiments") => {
                ExperimentConfig::from_yaml_file(&f).unwrap_or_else(|e| panic!("{e:#}"));
            }
            other => panic!("{}: no schema known for configs/{other:?}", f.display()),
        }
    }
}

#[test]
fn every_known_model_has_a_config_named_after_it() {
    for name in MODEL_NAMES {
        let cfg =
            ModelConfig::from_yaml_file(&ModelConfig::path_for(&repo().join("configs"), name))
                .unwrap();
        assert_eq!(cfg.name(), *name);
    }
}

#[test]
fn transporter_yaml_is_the_paper_preset() {
    let path = repo().join("configs/models/transporter.yaml");
    assert_eq!(
        ModelConfig::from_yaml_file(&path).unwrap(),
        ModelConfig::Transporter(TransporterConfig::paper())
    );
}

#[test]
fn transformer_yamls_are_the_paper_presets() {
    let load = |name: &str| {
        ModelConfig::from_yaml_file(&repo().join(format!("configs/models/{name}.yaml"))).unwrap()
    };
    assert_eq!(load("tptf"), ModelConfig::Tptf(TptfConfig::paper()));
    assert_eq!(load("tptf-xs"), ModelConfig::TptfXs(TptfConfig::paper_xs()));
    assert_eq!(load("sptptf"), ModelConfig::Sptptf(SptptfConfig::paper()));
}

#[test]
fn unknown_fields_are_rejected_with_the_field_name() {
    let text = "kind: transporter\nbase_width: 64\nfeature_channels: 3\nbase_widht: 2\n\
                transport: {crop_size: 64, n_rotations: 36, interp: nearest}\n";
    let err = serde_yaml::from_str::<ModelConfig>(text).unwrap_err().to_string();
    assert!(err.contains("base_widht"), "{err}");
}

#[test]
fn invalid_values_name_the_field() {
    let dir = std::env::temp_dir().join(format!("tptf-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.yaml");
    std::fs::write(
        &path,
        "kind: transporter\nbase_width: 64\nfeature_channels: 3\n\
         transport: {crop_size: 63, n_rotations: 36, interp: nearest}\n",
    )
    .unwrap();
    let err = format!("{:#}", ModelConfig::from_yaml_file(&path).unwrap_err());
    assert!(err.contains("transport.crop_size") && err.contains("bad.yaml"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn experiment_configs_reject_inconsistent_counts_naming_the_field() {
    let path = repo().join("configs/experiments/smoke.yaml");
    let mut cfg = ExperimentConfig::from_yaml_file(&path).unwrap();
    cfg.train.n_demos = cfg.data.train_episodes + 1;
    let err = format!("{:#}", cfg.validate().unwrap_err());
    assert!(err.contains("train.n_demos"), "{err}");
    let mut cfg = ExperimentConfig::from_yaml_file(&path).unwrap();
    cfg.task = "stack-blocks".into();
    let err = format!("{:#}", cfg.validate().unwrap_err());
    assert!(err.contains("`task`") && err.contains("block-insertion"), "{err}");
    let text =
        std::fs::read_to_string(&path).unwrap().replace("workers: 1", "workers: 1\nworkres: 2");
    let err = serde_yaml::from_str::<ExperimentConfig>(&text).unwrap_err().to_string();
    assert!(err.contains("workres"), "{err}");
}

#[test]
fn checkpoint_schedule_ends_at_the_last_iteration() {
    let mut cfg =
        ExperimentConfig::from_yaml_file(&repo().join("configs/experiments/quickstart.yaml"))
            .unwrap();
    cfg.train.iterations = 1000;
    cfg.train.interval = 300;
    assert_eq!(cfg.checkpoint_iterations(), vec![300, 600, 900, 1000]);
}
