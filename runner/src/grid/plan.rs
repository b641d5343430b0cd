//! What a grid costs before it runs (`tptf grid plan`): per run, its iterations and
//! evaluation episodes priced with measured step and episode times (the scale's
//! `cost` sources: exported runs, bench reports, the oracle's episode times).

use super::runs::Grid;
use super::CostSource;
use serde::Serialize;
use std::path::{Path, PathBuf};
use tptf_core::checkpoint;

/// One run of the plan with its estimated cost.
#[derive(Debug, Clone, Serialize)]
pub struct PlannedRun {
    /// Run name.
    pub name: String,
    /// Model.
    pub model: String,
    /// Task, or `multi-task (κ = K)`.
    pub trains_on: String,
    /// Demonstrations per task.
    pub demos: usize,
    /// Training iterations.
    pub iterations: u64,
    /// Checkpoints evaluated.
    pub checkpoints: usize,
    /// Evaluation episodes over all checkpoints and tasks.
    pub eval_episodes: usize,
    /// Estimated training seconds (None: no measured step time).
    pub train_seconds: Option<f64>,
    /// Estimated evaluation seconds (None: no measured episode time).
    pub eval_seconds: Option<f64>,
}

/// The whole plan.
#[derive(Debug, Clone, Serialize)]
pub struct Plan {
    /// Scale.
    pub scale: crate::experiment::Scale,
    /// The tables planned.
    pub tables: Vec<String>,
    /// Every run.
    pub runs: Vec<PlannedRun>,
    /// Training iterations in all.
    pub iterations: u64,
    /// Evaluation episodes in all.
    pub eval_episodes: usize,
    /// Estimated hours (training + evaluation) on the machine the times were measured on.
    pub hours: Option<f64>,
    /// Where the estimate's times come from.
    pub cost_basis: Vec<String>,
}

/// Seconds per training iteration of an exported run: the wall time of its training stage
/// (`run.json`) over its iterations (checkpoint writes included), and where it came from.
fn measured_step(template: &str, model: &str) -> Option<(f64, String)> {
    let dir = PathBuf::from(template.replace("{model}", model));
    let text = std::fs::read_to_string(dir.join("run.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let train = &v["stages"]["train"];
    let iterations = train["iterations"].as_f64().filter(|n| *n > 0.0)?;
    let s = train["seconds"].as_f64()? / iterations;
    let cpu = provenance_cpu(&dir.join("run.json"));
    Some((
        s,
        format!(
            "{model}: {s:.2} s/iteration, training wall time in {}/run.json ({cpu})",
            dir.display()
        ),
    ))
}

/// Seconds per training iteration from a criterion summary (`results/bench/*/summary.json`).
fn bench_step(path: &Path, name: &str, model: &str) -> Option<(f64, String)> {
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let (group, bench) = name.split_once('/')?;
    let row =
        v["benches"].as_array()?.iter().find(|b| b["group"] == group && b["bench"] == bench)?;
    let s = row["median_s"].as_f64()?;
    let cpu = v["provenance"]["cpu"].as_str().unwrap_or("unknown CPU");
    Some((
        s,
        format!("{model}: {s:.2} s/iteration, criterion {name} in {} ({cpu})", path.display()),
    ))
}

/// Seconds per training iteration from a `tptf bench` report: the model's fp32 row at batch 1.
fn bench_report_step(path: &Path, model: &str) -> Option<(f64, String)> {
    let report = crate::bench::Report::read(path).ok()?;
    let s = report.row(model, "fp32", 1)?.median_s;
    let p = &report.provenance;
    let on = format!("device {}, {}", p.device, p.cpu);
    Some((s, format!("{model}: {s:.3} s/iteration, tptf bench in {} ({on})", path.display())))
}

/// Seconds per evaluation episode of an exported run (its `eval/iter-*.json` wall times):
/// the run of `model` on `task` that `template` names, with its seconds and episodes.
fn measured_episode(template: &str, model: &str, task: &str) -> Option<(f64, usize, PathBuf)> {
    let dir =
        PathBuf::from(template.replace("{model}", model).replace("{task}", task)).join("eval");
    let (mut seconds, mut episodes) = (0.0, 0usize);
    for entry in std::fs::read_dir(&dir).ok()? {
        let path = entry.ok()?.path();
        let name = path.file_name()?.to_string_lossy().into_owned();
        if !(name.starts_with("iter-") && name.ends_with(".json")) {
            continue;
        }
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).ok()?).ok()?;
        seconds += v["seconds"].as_f64()?;
        episodes += v["episodes"].as_array()?.len();
    }
    (episodes > 0).then(|| (seconds / episodes as f64, episodes, dir))
}

/// Seconds per oracle episode of `task` from its report (`template`, `{task}` replaced).
fn oracle_episode(template: &str, task: &str) -> Option<(f64, PathBuf)> {
    let path = PathBuf::from(template.replace("{task}", task));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).ok()?).ok()?;
    Some((v["summary"]["mean_time_per_episode"]["total"].as_f64()?, path))
}

/// Seconds per evaluation episode of `model` on `task`, and where it comes from (see
/// [`CostSource::episode_runs`]): the model's own run of the task, else the mean of the
/// other models' runs of it, else the oracle's episodes.
fn episode_cost(c: &CostSource, model: &str, task: &str) -> Option<(f64, String)> {
    if let Some((s, n, dir)) = measured_episode(&c.episode_runs, model, task) {
        return Some((
            s,
            format!(
                "{model} on {task}: {s:.2} s/evaluation episode, {} ({n} episodes)",
                dir.display()
            ),
        ));
    }
    // The other models' runs of the task: only a template naming the task has them.
    let others: Vec<(f64, &str)> = if c.episode_runs.contains("{task}") {
        crate::config::MODEL_NAMES
            .iter()
            .filter(|m| **m != model)
            .filter_map(|m| measured_episode(&c.episode_runs, m, task).map(|(s, _, _)| (s, *m)))
            .collect()
    } else {
        Vec::new()
    };
    if !others.is_empty() {
        let s = others.iter().map(|(s, _)| s).sum::<f64>() / others.len() as f64;
        let names: Vec<&str> = others.iter().map(|(_, m)| *m).collect();
        return Some((
            s,
            format!(
                "{model} on {task}: {s:.2} s/evaluation episode, the mean of the runs of {} on it \
                 (none of its own yet)",
                names.join(", ")
            ),
        ));
    }
    let (s, path) = oracle_episode(c.episode_oracle.as_deref()?, task)?;
    Some((
        s,
        format!(
            "{model} on {task}: {s:.2} s/evaluation episode, the oracle's in {} (no run of the \
             task yet; a lower bound: a failing policy takes more steps)",
            path.display()
        ),
    ))
}

fn provenance_cpu(run_json: &Path) -> String {
    std::fs::read_to_string(run_json)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| {
            let p = &v["provenance"];
            Some(format!("{}, {} torch threads", p["cpu"].as_str()?, p["torch_threads"]))
        })
        .unwrap_or_else(|| "machine not recorded".into())
}

/// The plan of `g` with its cost estimate.
pub fn make_plan(g: &Grid) -> Plan {
    let mut basis = Vec::new();
    let mut runs = Vec::new();
    let cost = g.scale.cost.as_ref();
    let mut step_of = std::collections::BTreeMap::new();
    let mut episode_of = std::collections::BTreeMap::new();
    for (key, cfg) in &g.runs {
        let step = step_of
            .entry(key.model.clone())
            .or_insert_with(|| {
                let c = cost?;
                let from_report =
                    c.step_iterations.as_ref().and_then(|p| bench_report_step(p, &key.model));
                let found = from_report.or_else(|| match (&c.step_bench, &c.step_runs) {
                    (Some(path), _) => bench_step(path, c.bench_names.get(&key.model)?, &key.model),
                    (None, Some(t)) => measured_step(t, &key.model),
                    (None, None) => None,
                });
                found.map(|(s, why)| {
                    basis.push(why);
                    s
                })
            })
            .to_owned();
        let checkpoints = checkpoint::schedule(cfg.train.iterations, cfg.train.interval).len();
        let per_task = checkpoints * cfg.eval.episodes;
        let eval_episodes = per_task * cfg.tasks().len();
        // Every task's episodes at that task's cost: a multi-step task's take several times a
        // one-step task's.
        let eval_seconds = cfg
            .tasks()
            .iter()
            .map(|task| {
                let s = episode_of
                    .entry((key.model.clone(), task.clone()))
                    .or_insert_with(|| {
                        episode_cost(cost?, &key.model, task).map(|(s, why)| {
                            basis.push(why);
                            s
                        })
                    })
                    .to_owned();
                s.map(|s| s * per_task as f64)
            })
            .sum::<Option<f64>>();
        runs.push(PlannedRun {
            name: cfg.name.clone(),
            model: key.model.clone(),
            trains_on: match &key.family {
                crate::grid::Family::SingleTask { task } => task.clone(),
                crate::grid::Family::MultiTask { kappa } => {
                    format!("multi-task ({} tasks, κ = {kappa})", cfg.tasks().len())
                }
            },
            demos: key.demos,
            iterations: cfg.train.iterations,
            checkpoints,
            eval_episodes,
            train_seconds: step.map(|s| s * cfg.train.iterations as f64),
            eval_seconds,
        });
    }
    let hours = runs
        .iter()
        .map(|r| Some(r.train_seconds? + r.eval_seconds?))
        .sum::<Option<f64>>()
        .map(|s| s / 3600.0);
    Plan {
        scale: g.scale.scale,
        tables: g.tables.iter().map(|t| t.spec.table.clone()).collect(),
        iterations: runs.iter().map(|r| r.iterations).sum(),
        eval_episodes: runs.iter().map(|r| r.eval_episodes).sum(),
        runs,
        hours,
        cost_basis: basis,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An exported run's evaluation: `checkpoints` files of `episodes` episodes taking `seconds`.
    fn fake_eval(dir: &Path, checkpoints: usize, episodes: usize, seconds: f64) {
        std::fs::create_dir_all(dir.join("eval")).unwrap();
        for k in 0..checkpoints {
            let v = serde_json::json!({
                "iteration": k,
                "seconds": seconds,
                "episodes": vec![serde_json::json!({}); episodes],
            });
            std::fs::write(dir.join(format!("eval/iter-{k:06}.json")), v.to_string()).unwrap();
        }
    }

    #[test]
    fn an_episode_costs_its_own_run_else_the_other_models_mean_else_the_oracles() {
        let dir = std::env::temp_dir().join(format!("tptf-episode-cost-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        // tptf's and sptptf's block-insertion runs: 2 s and 4 s per episode.
        fake_eval(&dir.join("tptf-block-insertion"), 2, 10, 20.0);
        fake_eval(&dir.join("sptptf-block-insertion"), 1, 5, 20.0);
        std::fs::write(
            dir.join("oracle-towers-of-hanoi.json"),
            r#"{"summary": {"mean_time_per_episode": {"total": 11.5}}}"#,
        )
        .unwrap();
        let c = CostSource {
            step_iterations: None,
            step_runs: None,
            step_bench: None,
            bench_names: Default::default(),
            episode_runs: format!("{}/{{model}}-{{task}}", dir.display()),
            episode_oracle: Some(format!("{}/oracle-{{task}}.json", dir.display())),
        };
        let cost = |model, task| episode_cost(&c, model, task).map(|(s, _)| s);
        assert_eq!(cost("tptf", "block-insertion"), Some(2.0));
        assert_eq!(cost("sptptf", "block-insertion"), Some(4.0));
        // No run of its own: the mean of the models that ran the task.
        let (s, why) = episode_cost(&c, "transporter", "block-insertion").unwrap();
        assert_eq!(s, 3.0);
        assert!(why.contains("mean of the runs of tptf, sptptf"), "{why}");
        // No model ran the task: the oracle's episodes, flagged as a lower bound.
        let (s, why) = episode_cost(&c, "tptf", "towers-of-hanoi").unwrap();
        assert_eq!(s, 11.5);
        assert!(why.contains("lower bound"), "{why}");
        // Neither a run nor an oracle report: unknown.
        assert_eq!(cost("tptf", "align-box-corner"), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
