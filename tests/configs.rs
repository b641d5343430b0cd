//! Every YAML file under `configs/` parses into its schema and validates; experiments refer to
//! their model by name; the model configs equal the presets the crates document; the grids the
//! tables and scales plan.

use sptptf::SptptfConfig;
use std::path::{Path, PathBuf};
use tptf::{TptfConfig, TptfXsConfig};
use tptf_baselines::TransporterConfig;
use tptf_runner::config::{ModelConfig, MODEL_NAMES};
use tptf_runner::experiment::ExperimentConfig;
use tptf_runner::grid::{self, Family, RunKey, ScaleSpec, ScaledTable, TableSpec};

pub(crate) fn repo() -> PathBuf {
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
            Some(tier @ ("smoke" | "cpu" | "paper")) => {
                let cfg = ExperimentConfig::from_yaml_file(&f).unwrap_or_else(|e| panic!("{e:#}"));
                assert_eq!(serde_yaml::to_value(cfg.scale).unwrap(), tier, "{}", f.display());
                assert_eq!(
                    cfg.scale.label(),
                    tier,
                    "{}: Scale::label and serde disagree",
                    f.display()
                );
                let raw: serde_yaml::Value =
                    serde_yaml::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
                assert!(
                    raw["model"]["name"].is_string() && raw["model"].get("kind").is_none(),
                    "{}: experiments name their model (`model: {{name: ...}}`), not inline it",
                    f.display()
                );
            }
            Some("tables") => {
                TableSpec::from_yaml_file(&f).unwrap_or_else(|e| panic!("{e:#}"));
            }
            Some("slurm") => {
                tptf_runner::slurm::Profile::from_yaml_file(&f).unwrap_or_else(|e| panic!("{e:#}"));
            }
            Some("grid") => {
                let s = ScaleSpec::from_yaml_file(&f).unwrap_or_else(|e| panic!("{e:#}"));
                let stem = f.file_stem().and_then(|s| s.to_str()).unwrap();
                assert_eq!(s.grid_name(), stem, "{}", f.display());
                let label = s.scale.label();
                assert_eq!(serde_yaml::to_value(s.scale).unwrap(), label, "the label is serde's");
                assert!(stem == label || stem.starts_with(&format!("{label}-")), "{}", f.display());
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
    assert_eq!(load("tptf-xs"), ModelConfig::TptfXs(TptfXsConfig::paper()));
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
    let path = repo().join("configs/smoke/block-insertion.yaml");
    let mut cfg = ExperimentConfig::from_yaml_file(&path).unwrap();
    cfg.train.n_demos = cfg.data.train_episodes + 1;
    let err = format!("{:#}", cfg.validate().unwrap_err());
    assert!(err.contains("train.n_demos"), "{err}");
    let mut cfg = ExperimentConfig::from_yaml_file(&path).unwrap();
    cfg.task = Some("stack-blocks".into());
    let err = format!("{:#}", cfg.validate().unwrap_err());
    assert!(err.contains("`task`") && err.contains("block-insertion"), "{err}");
    let text =
        std::fs::read_to_string(&path).unwrap().replace("workers: 1", "workers: 1\nworkres: 2");
    let err = serde_yaml::from_str::<ExperimentConfig>(&text).unwrap_err().to_string();
    assert!(err.contains("workres"), "{err}");
}

/// An experiment file in a scratch `configs/` tree with a `models/` directory beside it.
fn scratch_experiment(name: &str, model: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tptf-cfg-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("models")).unwrap();
    std::fs::create_dir_all(dir.join("smoke")).unwrap();
    std::fs::copy(
        repo().join("configs/models/transporter.yaml"),
        dir.join("models/transporter.yaml"),
    )
    .unwrap();
    let text = std::fs::read_to_string(repo().join("configs/smoke/block-insertion.yaml")).unwrap();
    let start = text.find("model:").unwrap();
    let end = text.find("train:").unwrap();
    let path = dir.join("smoke/experiment.yaml");
    std::fs::write(&path, format!("{}{model}{}", &text[..start], &text[end..])).unwrap();
    path
}

#[test]
fn model_overrides_merge_field_by_field_into_the_named_model() {
    let path = scratch_experiment(
        "merge",
        "model:\n  name: transporter\n  base_width: 16\n  transport: {n_rotations: 8}\n",
    );
    let cfg = ExperimentConfig::from_yaml_file(&path).unwrap();
    let mut want = TransporterConfig::paper();
    want.base_width = 16;
    want.transport.n_rotations = 8; // the other transport fields stay the named model's
    assert_eq!(cfg.model, ModelConfig::Transporter(want));
    std::fs::remove_dir_all(path.parent().unwrap().parent().unwrap()).unwrap();
}

#[test]
fn bad_model_references_name_the_file_and_the_field() {
    for (case, model, needle) in [
        ("unknown", "model: {name: resnet}\n", "models/resnet.yaml"),
        ("typo", "model: {name: transporter, base_widht: 8}\n", "base_widht"),
        ("both", "model: {name: transporter, kind: tptf}\n", "both `name` and `kind`"),
        ("missing", "model: {base_width: 8}\n", "model.name"),
    ] {
        let path = scratch_experiment(case, model);
        let err = format!("{:#}", ExperimentConfig::from_yaml_file(&path).unwrap_err());
        assert!(err.contains(needle) && err.contains("experiment.yaml"), "{case}: {err}");
        std::fs::remove_dir_all(path.parent().unwrap().parent().unwrap()).unwrap();
    }
}

#[test]
fn each_quickstart_resolves_to_the_config_of_its_committed_run() {
    for (config, run) in [
        ("configs/cpu/quickstart.yaml", "results/quickstart"),
        ("configs/cpu/quickstart-transporter.yaml", "results/quickstart-transporter"),
    ] {
        let cfg = ExperimentConfig::from_yaml_file(&repo().join(config)).unwrap();
        let committed: ExperimentConfig = serde_yaml::from_str(
            &std::fs::read_to_string(repo().join(run).join("config.yaml")).unwrap(),
        )
        .unwrap();
        assert_eq!(cfg, committed, "{config} against {run}/config.yaml");
    }
}

#[test]
fn a_multi_task_config_defaults_to_all_ten_tasks_and_names_bad_task_lists() {
    let path = repo().join("configs/paper/multi-task-tptf.yaml");
    let cfg = ExperimentConfig::from_yaml_file(&path).unwrap();
    assert_eq!(cfg.tasks().len(), 10);
    assert!(cfg.task.is_none());
    assert_eq!(cfg.task_label(), "10 tasks, κ = 1");
    let check = |edit: &dyn Fn(&mut ExperimentConfig), field: &str| {
        let mut cfg = ExperimentConfig::from_yaml_file(&path).unwrap();
        edit(&mut cfg);
        let err = format!("{:#}", cfg.validate().unwrap_err());
        assert!(err.contains(field), "expected `{field}` in: {err}");
    };
    check(&|c| c.multi_task.as_mut().unwrap().kappa = 0, "multi_task.kappa");
    check(
        &|c| c.multi_task.as_mut().unwrap().tasks[3] = "stack-cups".into(),
        "multi_task.tasks[3]",
    );
    check(
        &|c| {
            c.multi_task.as_mut().unwrap().tasks[4] =
                c.multi_task.as_ref().unwrap().tasks[0].clone()
        },
        "listed twice",
    );
    check(&|c| c.multi_task.as_mut().unwrap().tasks.clear(), "multi_task.tasks");
    check(&|c| c.task = Some("block-insertion".into()), "not both");
    check(&|c| c.multi_task = None, "`task`");
}

fn grid_of(scale: &str, tables: &str) -> Vec<(RunKey, ExperimentConfig)> {
    let configs = repo().join("configs");
    let scale = ScaleSpec::from_yaml_file(&configs.join(format!("grid/{scale}.yaml"))).unwrap();
    let tables: Vec<ScaledTable> = grid::load_tables(&configs.join("tables"), tables)
        .unwrap()
        .into_iter()
        .map(|t| ScaledTable::new(t, &scale))
        .collect();
    let multi = grid::multi_task_tasks(&tables, &scale);
    grid::plan(&tables, &scale)
        .into_iter()
        .map(|k| {
            let cfg = grid::experiment(
                &k,
                &scale,
                &multi,
                &configs,
                Path::new("runs"),
                Path::new("data"),
            )
            .unwrap();
            (k, cfg)
        })
        .collect()
}

#[test]
fn the_paper_grid_is_the_thesis_protocol_with_shared_runs_counted_once() {
    let all = grid_of("paper", "all");
    // Single-task: 3 models x 10 tasks x 4 demo counts, plus TpTf-xs's 10 tasks at 1 000
    // demos (Table 4.4); multi-task: 3 models x 3 kappa x 4 demo counts, plus TpTf-xs's 3.
    assert_eq!(all.len(), 120 + 10 + 36 + 3);
    assert!(all.iter().all(|(_, c)| c.train.iterations == 40_000 && c.train.interval == 1000));
    assert!(all.iter().all(|(_, c)| c.eval.episodes == 100 && c.eval.last == 4));
    let multi = all.iter().filter(|(_, c)| c.multi_task.is_some()).count();
    assert_eq!(multi, 39);
    assert!(all.iter().filter(|(_, c)| c.multi_task.is_some()).all(|(_, c)| c.tasks().len() == 10));
    // Tables 4.1 and A.2 read the same runs; 4.4 adds only TpTf-xs's.
    let a = grid_of("paper", "4.1");
    let b = grid_of("paper", "A.2");
    assert_eq!(
        a.iter().map(|r| &r.0).collect::<Vec<_>>(),
        b.iter().map(|r| &r.0).collect::<Vec<_>>()
    );
    assert_eq!(grid_of("paper", "4.1,A.2,4.2,A.3").len(), 156);
    let names: std::collections::BTreeSet<&str> =
        all.iter().map(|(_, c)| c.name.as_str()).collect();
    assert_eq!(names.len(), all.len(), "run names collide");
}

#[test]
fn the_cpu_grid_trains_block_insertion_exactly_as_the_committed_cpu_protocol() {
    for model in ["transporter", "tptf", "sptptf"] {
        let (_, grid_cfg) = grid_of("cpu", "4.1")
            .into_iter()
            .find(|(k, _)| {
                k.model == model
                    && k.family == Family::SingleTask { task: "block-insertion".into() }
                    && k.demos == 10
            })
            .unwrap();
        let path = repo().join(format!("configs/cpu/protocol/block-insertion-{model}.yaml"));
        let protocol = ExperimentConfig::from_yaml_file(&path).unwrap();
        assert_eq!(protocol, grid_cfg, "{model}");
    }
}

#[test]
fn a_grid_runs_every_model_of_one_setting_before_the_next_setting() {
    let keys: Vec<RunKey> = grid_of("cpu", "all").into_iter().map(|(k, _)| k).collect();
    let models = ["sptptf", "tptf", "tptf-xs", "transporter"];
    assert_eq!(keys.len() % models.len(), 0);
    for setting in keys.chunks(models.len()) {
        let names: Vec<&str> = setting.iter().map(|k| k.model.as_str()).collect();
        assert_eq!(names, models, "one setting, every model in turn");
        assert!(setting
            .iter()
            .all(|k| k.family == setting[0].family && k.demos == setting[0].demos));
    }
    let families: Vec<&Family> = keys.iter().step_by(models.len()).map(|k| &k.family).collect();
    let single = families.iter().take_while(|f| matches!(f, Family::SingleTask { .. })).count();
    assert_eq!(single, 4, "single-task settings come first: {families:?}");
    assert_eq!(
        families[single..],
        [&Family::MultiTask { kappa: 1 }, &Family::MultiTask { kappa: 100 }]
    );
}
/// The cpu grid's file with `extra` YAML appended, parsed and validated as `name.yaml` would be.
fn cpu_grid_with(extra: &str) -> Result<ScaleSpec, String> {
    let dir = std::env::temp_dir().join(format!("tptf-grid-spec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(repo().join("configs/grid/cpu.yaml")).unwrap();
    let path = dir.join("cpu-long.yaml");
    std::fs::write(&path, format!("{text}\n{extra}")).unwrap();
    let spec = ScaleSpec::from_yaml_file(&path).map_err(|e| format!("{e:#}"));
    std::fs::remove_dir_all(&dir).unwrap();
    spec
}

fn planned(scale: &ScaleSpec) -> Vec<(RunKey, ExperimentConfig)> {
    let configs = repo().join("configs");
    let tables: Vec<ScaledTable> = grid::load_tables(&configs.join("tables"), "all")
        .unwrap()
        .into_iter()
        .map(|t| ScaledTable::new(t, scale))
        .collect();
    let multi = grid::multi_task_tasks(&tables, scale);
    grid::plan(&tables, scale)
        .into_iter()
        .map(|k| {
            let runs = (Path::new("runs"), Path::new("data"));
            let cfg = grid::experiment(&k, scale, &multi, &configs, runs.0, runs.1).unwrap();
            (k, cfg)
        })
        .collect()
}

#[test]
fn a_grid_gives_a_task_its_own_schedule_and_a_cell_several_seeds_named_apart() {
    let spec = cpu_grid_with(
        "schedules:\n  towers-of-hanoi: {iterations: 8000, interval: 1000}\n  \
         multi-task: {iterations: 12000, interval: 2000}\nseeds:\n  multi-task: [0, 1]\n",
    )
    .unwrap();
    assert_eq!(spec.grid_name(), "cpu-long", "a grid is named by its file");
    let runs = planned(&spec);
    let base = grid_of("cpu", "all");
    // Every cell of the 2 000-iteration grid, plus a second seed of each multi-task cell.
    let multi_cells = base.iter().filter(|(k, _)| matches!(k.family, Family::MultiTask { .. }));
    assert_eq!(runs.len(), base.len() + multi_cells.count());
    for (key, cfg) in &runs {
        let schedule = match &key.family {
            Family::SingleTask { task } if task == "towers-of-hanoi" => (8000, 1000),
            Family::SingleTask { .. } => (2000, 250),
            Family::MultiTask { .. } => (12000, 2000),
        };
        assert_eq!((cfg.train.iterations, cfg.train.interval), schedule, "{}", cfg.name);
        assert_eq!(cfg.train.seed, key.seed, "{}", cfg.name);
        assert!(cfg.name.starts_with("cpu-long-"), "{}", cfg.name);
        assert_eq!(cfg.name.ends_with("-seed1"), key.seed == 1, "{}", cfg.name);
    }
    // Seed 0 keeps the names the grid's runs had before it had a second seed.
    let names: std::collections::BTreeSet<String> =
        runs.iter().map(|(_, c)| c.name.clone()).collect();
    for (_, cfg) in &base {
        let renamed = cfg.name.replacen("cpu-", "cpu-long-", 1);
        assert!(names.contains(&renamed), "{renamed} is planned");
    }
    assert!(names.contains("cpu-long-tptf-multi-k100-10-seed1"), "{names:?}");
    assert_eq!(names.len(), runs.len(), "run names collide");
    // Every first seed's run starts before any second seed's.
    let first_second = runs.iter().position(|(k, _)| k.seed == 1).unwrap();
    assert!(runs[first_second..].iter().all(|(k, _)| k.seed == 1));
}

#[test]
fn bad_schedules_and_seeds_are_refused_naming_the_field() {
    for (extra, field) in [
        (
            "schedules:\n  towers-of-hano: {iterations: 8000, interval: 1000}\n",
            "schedules.towers-of-hano",
        ),
        (
            "schedules:\n  towers-of-hanoi: {iterations: 8000, interval: 3000}\n",
            "schedules.towers-of-hanoi.interval",
        ),
        (
            "schedules:\n  multi-task: {iterations: 3000, interval: 1000}\n",
            "schedules.multi-task.iterations",
        ),
        ("schedules:\n  multi-task: {iterations: 3000, every: 1000}\n", "every"),
        ("seeds:\n  multi-task: [0, 0]\n", "seeds.multi-task"),
        ("seeds:\n  multi-task: []\n", "seeds.multi-task"),
        ("seeds:\n  multitask: [0, 1]\n", "seeds.multitask"),
    ] {
        let err = cpu_grid_with(extra).expect_err(extra);
        assert!(err.contains(field) && err.contains("cpu-long.yaml"), "{extra}: {err}");
    }
}

#[test]
fn a_superseding_grid_is_read_before_the_one_it_supersedes_and_must_name_one_of_its_scale() {
    let grids = grid::load_grids(&repo().join("configs/grid")).unwrap();
    let order: Vec<&str> = grid::table_order(&grids).iter().map(|g| g.grid_name()).collect();
    for scale in ["smoke", "cpu", "paper"] {
        assert_eq!(order.iter().filter(|n| **n == scale).count(), 1, "{order:?}");
    }
    assert!(!order.contains(&"cpu-quarter"), "a width ablation fills no table cell: {order:?}");
    for g in &grids {
        if let Some(old) = &g.supersedes {
            let (new_at, old_at) = (
                order.iter().position(|n| *n == g.grid).unwrap(),
                order.iter().position(|n| n == old).unwrap(),
            );
            assert!(new_at < old_at, "{order:?}");
        }
    }
    let dir = std::env::temp_dir().join(format!("tptf-grid-supersedes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["cpu", "smoke"] {
        let from = repo().join(format!("configs/grid/{name}.yaml"));
        std::fs::copy(from, dir.join(format!("{name}.yaml"))).unwrap();
    }
    let cpu = std::fs::read_to_string(dir.join("cpu.yaml")).unwrap();
    std::fs::write(dir.join("paper-side.yaml"), &cpu).unwrap();
    let err = format!("{:#}", grid::load_grids(&dir).unwrap_err());
    assert!(err.contains("paper-side.yaml") && err.contains("`scale`"), "{err}");
    std::fs::remove_file(dir.join("paper-side.yaml")).unwrap();
    std::fs::write(dir.join("cpu-side.yaml"), &cpu).unwrap();
    std::fs::write(dir.join("cpu-long.yaml"), format!("{cpu}\nsupersedes: smoke\n")).unwrap();
    let err = format!("{:#}", grid::load_grids(&dir).unwrap_err());
    assert!(err.contains("cpu-long.yaml") && err.contains("supersedes"), "{err}");
    // Two grids superseding each other: neither can be read first.
    std::fs::write(dir.join("cpu-long.yaml"), format!("{cpu}\nsupersedes: cpu-side\n")).unwrap();
    std::fs::write(dir.join("cpu-side.yaml"), format!("{cpu}\nsupersedes: cpu-long\n")).unwrap();
    let err = format!("{:#}", grid::load_grids(&dir).unwrap_err());
    assert!(err.contains("supersedes") && err.contains("cycle"), "{err}");
    std::fs::write(dir.join("cpu-side.yaml"), &cpu).unwrap();
    std::fs::write(dir.join("cpu-long.yaml"), format!("{cpu}\nsupersedes: cpu\n")).unwrap();
    let grids = grid::load_grids(&dir).unwrap();
    let order: Vec<&str> = grid::table_order(&grids).iter().map(|g| g.grid_name()).collect();
    assert_eq!(order, ["cpu-long", "cpu", "smoke"], "cpu-side supersedes nothing: no cells");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_paired_grid_must_name_another_grid_of_its_scale_and_tasks_both_grids_have() {
    let dir = std::env::temp_dir().join(format!("tptf-grid-pairs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["cpu", "smoke"] {
        let from = repo().join(format!("configs/grid/{name}.yaml"));
        std::fs::copy(from, dir.join(format!("{name}.yaml"))).unwrap();
    }
    let cpu = std::fs::read_to_string(dir.join("cpu.yaml")).unwrap();
    let side = dir.join("cpu-side.yaml");
    let with = |pairing: &str| std::fs::write(&side, format!("{cpu}\npairs_with: {pairing}\n"));
    for (pairing, field) in [
        ("{grid: cpu-wide, tasks: [block-insertion]}", "pairs_with.grid"),
        ("{grid: smoke, tasks: [block-insertion]}", "pairs_with.grid"),
        ("{grid: cpu-side, tasks: [block-insertion]}", "pairs_with.grid"),
        ("{grid: cpu, tasks: [stack-block-pyramid]}", "pairs_with.tasks[0]"),
        ("{grid: cpu, tasks: []}", "pairs_with.tasks"),
        ("{grid: cpu, tasks: [block-insertion], tsks: []}", "tsks"),
    ] {
        with(pairing).unwrap();
        let err = format!("{:#}", grid::load_grids(&dir).unwrap_err());
        assert!(err.contains("cpu-side.yaml") && err.contains(field), "{pairing}: {err}");
    }
    with("{grid: cpu, tasks: [block-insertion]}").unwrap();
    let grids = grid::load_grids(&dir).unwrap();
    let side = grids.iter().find(|g| g.grid == "cpu-side").unwrap();
    let p = side.pairs_with.as_ref().unwrap();
    assert_eq!(
        (p.grid.as_str(), p.tasks.as_slice()),
        ("cpu", &["block-insertion".to_string()][..])
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_aggregates_label_is_its_serde_name() {
    for over in [grid::Over::L4, grid::Over::All] {
        assert_eq!(serde_yaml::to_value(over).unwrap(), over.label(), "{over:?}");
    }
}

#[test]
fn each_head_stage_ablation_config_is_its_grid_run_with_the_other_head_variant() {
    let dir = repo().join("configs/cpu/ablation/head-stages");
    let mut seen = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let ablation = ExperimentConfig::from_yaml_file(&path).unwrap();
        let (model, task) = (ablation.model.name(), ablation.task.clone().unwrap());
        let (_, grid_cfg) = grid_of("cpu", "4.1")
            .into_iter()
            .find(|(k, _)| {
                k.model == model && k.family == Family::SingleTask { task: task.clone() }
            })
            .unwrap_or_else(|| panic!("{}: no grid run of {model} on {task}", path.display()));
        // Only the heads differ: one stage against two, the second without a block.
        let stages = |c: &ExperimentConfig| {
            let v = serde_yaml::to_value(&c.model).unwrap();
            let b = &v["backbone"];
            (b["head_stages"].as_i64().unwrap(), b["head_block_stages"].as_i64())
        };
        let mut pair = [stages(&ablation), stages(&grid_cfg)];
        pair.sort();
        assert_eq!(pair, [(1, None), (2, Some(1))], "{}", path.display());
        let differences = ablation.training_differences(&grid_cfg);
        assert!(
            differences.iter().all(|d| d.starts_with("model.backbone.head_")),
            "{}: {differences:?}",
            path.display()
        );
        seen.push((model.to_string(), task));
    }
    seen.sort();
    assert!(
        seen.contains(&("tptf".into(), "block-insertion".into()))
            && seen.contains(&("tptf".into(), "align-box-corner".into())),
        "the ablation trains TpTf on block-insertion and the rotation-precision task: {seen:?}"
    );
}
