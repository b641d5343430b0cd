//! The learning-curve figures: the test score of every checkpoint of every exported run.

use super::results::task_evals;
use super::{Ours, SCALES};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tptf_runner::error::Result;
use tptf_runner::experiment::ExperimentConfig;
use tptf_runner::scores::{Aggregate, CheckpointEval};

/// The learning-curve figures of every exported run group: per scale, task and demo count, the
/// test score of each checkpoint of every model's single-task run; per scale, κ and demo count,
/// the mean over tasks of each model's multi-task run. Points carry the 95% interval of
/// [`Ours::task`] (per task) and [`Ours::across`] (across tasks). Returns the files written.
pub fn learning_curves(results_root: &Path, out: &Path) -> Result<Vec<PathBuf>> {
    type Group = BTreeMap<String, Vec<(u64, f64, f64, f64)>>;
    let mut groups: BTreeMap<(String, String, usize), Group> = BTreeMap::new();
    for scale in SCALES {
        let dir = results_root.join(scale.label());
        let Ok(listing) = std::fs::read_dir(&dir) else { continue };
        let mut names: Vec<PathBuf> = listing.filter_map(|e| e.ok().map(|e| e.path())).collect();
        names.sort();
        for run in names {
            if !run.join("config.yaml").exists() {
                continue;
            }
            let cfg = ExperimentConfig::from_yaml_file(&run.join("config.yaml"))?;
            let tasks = cfg.tasks();
            let per_task: Vec<Vec<CheckpointEval>> =
                tasks.iter().map(|t| task_evals(&run, &cfg, t)).collect::<Result<_>>()?;
            let n = per_task.iter().map(Vec::len).min().unwrap_or(0);
            if n == 0 {
                continue;
            }
            let points: Vec<(u64, f64, f64, f64)> = (0..n)
                .map(|i| {
                    let aggs: Vec<Aggregate> =
                        per_task.iter().map(|e| Aggregate::of(&e[i..=i])).collect();
                    let o = if aggs.len() == 1 {
                        Ours::task(&aggs[0], scale)
                    } else {
                        Ours::across(&aggs, scale)
                    };
                    (per_task[0][i].iteration, o.mean, o.interval.0, o.interval.1)
                })
                .collect();
            let what = match &cfg.multi_task {
                Some(m) => format!("multi-task-k{}", m.kappa),
                None => tasks[0].clone(),
            };
            groups
                .entry((scale.label().to_string(), what, cfg.train.n_demos))
                .or_default()
                .insert(cfg.model.name().to_string(), points);
        }
    }
    let mut written = Vec::new();
    for ((scale, what, demos), models) in groups {
        let series: Vec<crate::plot::ScoreSeries> = models.into_iter().collect();
        let path = out.join("figures").join(format!("curves-{scale}-{what}-{demos}.svg"));
        let title = format!("{what}, {demos} demos ({scale} scale): test score per checkpoint");
        crate::plot::score_curves(&path, &title, &series)?;
        written.push(path);
    }
    Ok(written)
}
