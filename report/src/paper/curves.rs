//! The learning-curve figures: the test score of every checkpoint of every exported run.

use super::results::task_evals;
use super::Ours;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tptf_runner::error::Result;
use tptf_runner::experiment::ExperimentConfig;
use tptf_runner::scores::{Aggregate, CheckpointEval};

/// The learning-curve figures of every exported run group of the grids `grids`
/// (`results_root/<grid>/`): per grid, task and demo count, the test score of each checkpoint
/// of every model's single-task run; per grid, κ and demo count, the mean over tasks of each
/// model's multi-task run, and each task of those runs in a figure of its own
/// (`curves-<grid>-multi-task-k<κ>-<task>-<demos>`); a second training seed's run is a series
/// of its own. Points carry
/// the 95% interval of [`Ours::task`] (per task) and [`Ours::across`] (across tasks). Returns
/// the files written.
pub fn learning_curves(results_root: &Path, grids: &[&str], out: &Path) -> Result<Vec<PathBuf>> {
    type Group = BTreeMap<String, Vec<(u64, f64, f64, f64)>>;
    let mut groups: BTreeMap<(String, String, usize), Group> = BTreeMap::new();
    for grid in grids {
        let dir = results_root.join(grid);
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
            // Per checkpoint, each task's score at it; the iteration is the first task's.
            let aggs: Vec<(u64, Vec<Aggregate>)> = (0..n)
                .map(|i| {
                    (
                        per_task[0][i].iteration,
                        per_task.iter().map(|e| Aggregate::of(&e[i..=i])).collect(),
                    )
                })
                .collect();
            let point = |it: u64, o: Ours| (it, o.mean, o.interval.0, o.interval.1);
            let points: Vec<(u64, f64, f64, f64)> = aggs
                .iter()
                .map(|(it, a)| match a.as_slice() {
                    [one] => point(*it, Ours::task(one, cfg.scale)),
                    _ => point(*it, Ours::across(a, cfg.scale)),
                })
                .collect();
            let what = match &cfg.multi_task {
                Some(m) => format!("multi-task-k{}", m.kappa),
                None => tasks[0].clone(),
            };
            let series = match cfg.train.seed {
                0 => cfg.model.name().to_string(),
                seed => format!("{} (seed {seed})", cfg.model.name()),
            };
            if cfg.multi_task.is_some() {
                // Each task of a multi-task run on its own, so that one sees whether every
                // task had stopped rising by the run's last checkpoint.
                for (k, task) in tasks.iter().enumerate() {
                    let task_points = aggs
                        .iter()
                        .map(|(it, a)| point(*it, Ours::task(&a[k], cfg.scale)))
                        .collect();
                    groups
                        .entry((grid.to_string(), format!("{what}-{task}"), cfg.train.n_demos))
                        .or_default()
                        .insert(series.clone(), task_points);
                }
            }
            groups
                .entry((grid.to_string(), what, cfg.train.n_demos))
                .or_default()
                .insert(series, points);
        }
    }
    let mut written = Vec::new();
    for ((grid, what, demos), models) in groups {
        let series: Vec<crate::plot::ScoreSeries> = models.into_iter().collect();
        let path = out.join("figures").join(format!("curves-{grid}-{what}-{demos}.svg"));
        let title = format!("{what}, {demos} demos ({grid} scale): test score per checkpoint");
        crate::plot::score_curves(&path, &title, &series)?;
        written.push(path);
    }
    Ok(written)
}

/// Checkpoints in each window of the plateau rule ([`plateau`]).
pub const PLATEAU_WINDOW: usize = 4;
/// The rise, in points, below which the later window counts as no rise ([`plateau`]).
pub const PLATEAU_RISE: f64 = 5.0;

/// Where a learning curve stopped rising, by [`plateau`]'s rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Plateau {
    /// The mean of the window ending at `decided_at` rose less than [`PLATEAU_RISE`] over the
    /// window before it, which ends at `iteration`: training past `iteration` bought no
    /// measurable rise.
    At {
        /// The last checkpoint of the earlier window.
        iteration: u64,
        /// The last checkpoint of the later window.
        decided_at: u64,
        /// The later window's mean minus the earlier's, points.
        rise: f64,
    },
    /// Still rising: every pair of windows so far rose by [`PLATEAU_RISE`] or more; `rise` is
    /// the last pair's.
    Rising {
        /// The last checkpoint.
        last: u64,
        /// The last window's mean minus the one before it, points.
        rise: f64,
    },
    /// Fewer than two windows of checkpoints: nothing to decide yet.
    TooShort {
        /// The last checkpoint (0: none).
        last: u64,
    },
}

/// The plateau rule of the learning curves of `results/curves/` (the issue "every scored task
/// learned", written down before any checkpoint past 4 000 iterations on towers-of-hanoi or
/// past 8 000 on align-box-corner had been scored): over checkpoints `(iteration, score %)` in order, a window is
/// [`PLATEAU_WINDOW`] consecutive checkpoints and its mean their scores' mean (with 20 test
/// episodes per checkpoint, 80 episodes). The curve has plateaued at the first checkpoint `c`,
/// from the second full window on, where the window ending at `c` is less than
/// [`PLATEAU_RISE`] points above the window just before it (non-overlapping, so every episode
/// counts once). The plateau iteration is the end of that earlier window. Five points is
/// below the standard error of the difference of two 80-episode windows at the per-episode
/// SDs these tasks show (30–45 points: 5–7 points), so a smaller rise is not one that these
/// episodes can tell from none.
pub fn plateau(points: &[(u64, f64)]) -> Plateau {
    let w = PLATEAU_WINDOW;
    let last = points.last().map_or(0, |p| p.0);
    if points.len() < 2 * w {
        return Plateau::TooShort { last };
    }
    let mean = |end: usize| points[end + 1 - w..=end].iter().map(|p| p.1).sum::<f64>() / w as f64;
    let mut rise = 0.0;
    for end in 2 * w - 1..points.len() {
        rise = mean(end) - mean(end - w);
        if rise < PLATEAU_RISE {
            return Plateau::At { iteration: points[end - w].0, decided_at: points[end].0, rise };
        }
    }
    Plateau::Rising { last, rise }
}

/// One learning curve of `results/curves/`: its run, where it ran, and its points.
struct StudyCurve {
    run: String,
    model: String,
    task: String,
    machine: String,
    demos: usize,
    episodes: usize,
    /// (iteration, mean %, interval low, interval high).
    points: Vec<(u64, f64, f64, f64)>,
}

/// The runs of `dir` (directories holding a `config.yaml`), and those one level down in
/// folders that hold none (a machine's curves kept apart, such as `amd-epyc-2c/`), by path.
fn study_runs(dir: &Path) -> Vec<PathBuf> {
    let subdirs = |dir: &Path| -> Vec<PathBuf> {
        let Ok(listing) = std::fs::read_dir(dir) else { return Vec::new() };
        let mut dirs: Vec<PathBuf> =
            listing.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_dir()).collect();
        dirs.sort();
        dirs
    };
    let mut runs = Vec::new();
    for entry in subdirs(dir) {
        if entry.join("config.yaml").exists() {
            runs.push(entry);
        } else {
            runs.extend(subdirs(&entry).into_iter().filter(|d| d.join("config.yaml").exists()));
        }
    }
    runs
}

/// `paper/curves.md` and its figures (`figures/curves-study-<task>.svg`): every single-task
/// learning curve of `curves_dir` (`results/curves/`), one figure per task with a series per
/// model and machine, and a table of where each curve plateaus by [`plateau`]'s rule. None
/// when there are no curves. Returns the document and the figures written.
pub fn curve_study(curves_dir: &Path, out: &Path) -> Result<Option<(String, Vec<PathBuf>)>> {
    let mut curves = Vec::new();
    for run in study_runs(curves_dir) {
        let cfg = ExperimentConfig::from_yaml_file(&run.join("config.yaml"))?;
        let Some(task) = cfg.task.clone() else { continue };
        let evals = task_evals(&run, &cfg, &task)?;
        if evals.is_empty() {
            continue;
        }
        let machine = evals
            .iter()
            .find_map(|e| e.provenance.as_ref())
            .map_or("unknown machine".to_string(), |p| {
                tptf_runner::provenance::machine_key(&p.cpu, &p.cpu_flags, p.cores)
            });
        let points = evals
            .iter()
            .map(|e| {
                let o = Ours::task(&Aggregate::of(std::slice::from_ref(e)), cfg.scale);
                (e.iteration, o.mean, o.interval.0, o.interval.1)
            })
            .collect();
        curves.push(StudyCurve {
            run: run.strip_prefix(curves_dir).unwrap_or(&run).display().to_string(),
            model: cfg.model.name().to_string(),
            task,
            machine,
            demos: cfg.train.n_demos,
            episodes: cfg.eval.episodes,
            points,
        });
    }
    if curves.is_empty() {
        return Ok(None);
    }
    let mut md = format!(
        "# Learning curves to a plateau\n\nGenerated by `tptf paper` from `results/curves/` \
         (nothing typed by hand): each run's test score at every checkpoint (mean total \
         reward over its test episodes, 95% interval). A curve has **plateaued** at the \
         first checkpoint, from its second full window on, where the mean of the last \
         {PLATEAU_WINDOW} checkpoints is less than {PLATEAU_RISE} points above the mean of the \
         {PLATEAU_WINDOW} before them; the plateau iteration is the end of that earlier \
         window. The rule was written down before any checkpoint past 4 000 iterations on \
         towers-of-hanoi or past 8 000 on align-box-corner had been scored; five points is below the standard \
         error of the difference of two such windows of 20-episode checkpoints. Runs on \
         different machine kinds are different runs (libtorch picks other kernels), shown \
         apart.\n\n| task | model | machine | run | demos | checkpoints (episodes each) | \
         last | last {PLATEAU_WINDOW} | plateau |\n|---|---|---|---|---|---|---|---|---|\n"
    );
    let mut tasks: Vec<&str> = curves.iter().map(|c| c.task.as_str()).collect();
    tasks.sort();
    tasks.dedup();
    let mut written = Vec::new();
    for task in tasks {
        let mut series = Vec::new();
        for c in curves.iter().filter(|c| c.task == task) {
            let scores: Vec<(u64, f64)> = c.points.iter().map(|p| (p.0, p.1)).collect();
            let tail = &scores[scores.len().saturating_sub(PLATEAU_WINDOW)..];
            let last_mean = tail.iter().map(|p| p.1).sum::<f64>() / tail.len() as f64;
            let verdict = match plateau(&scores) {
                Plateau::At { iteration, decided_at, rise } => format!(
                    "**at {iteration}** (the window to {decided_at} is {rise:+.1} points over it)"
                ),
                Plateau::Rising { last, rise } => {
                    format!("still rising at {last} ({rise:+.1} points over the window before)")
                }
                Plateau::TooShort { .. } => {
                    format!("not decided: fewer than {} checkpoints", 2 * PLATEAU_WINDOW)
                }
            };
            let (first, last) = (scores[0].0, scores[scores.len() - 1].0);
            md.push_str(&format!(
                "| {task} | {} | {} | `{}` | {} | {} from {first} ({}) | {last}: {:.1} | {last_mean:.1} \
                 | {verdict} |\n",
                c.model,
                c.machine,
                c.run,
                c.demos,
                scores.len(),
                c.episodes,
                scores[scores.len() - 1].1,
            ));
            series.push((format!("{} ({})", c.model, c.machine), c.points.clone()));
        }
        let name = format!("curves-study-{task}.svg");
        let path = out.join("figures").join(&name);
        let title = format!("{task}: test score per checkpoint, every curve of results/curves/");
        crate::plot::score_curves(&path, &title, &series)?;
        written.push(path);
    }
    md.push_str("\nFigures, one per task:\n\n");
    for path in &written {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        md.push_str(&format!("![{name}](figures/{name})\n\n"));
    }
    Ok(Some((md, written)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(scores: &[f64]) -> Vec<(u64, f64)> {
        scores.iter().enumerate().map(|(i, &s)| ((i as u64 + 1) * 1000, s)).collect()
    }

    #[test]
    fn a_curve_plateaus_where_a_window_stops_rising_five_points_over_the_one_before() {
        // The first pair of windows: 1-4k (20) against 5-8k (50).
        let rising = curve(&[10.0, 20.0, 20.0, 30.0, 40.0, 50.0, 50.0, 60.0]);
        assert_eq!(plateau(&rising), Plateau::Rising { last: 8000, rise: 30.0 });
        // Levelling off, but each window still 5 points or more above the one before it:
        // 7-10k (54.25) against 3-6k (42.5) is the last pair.
        let levelling = curve(&[10.0, 20.0, 20.0, 30.0, 40.0, 50.0, 50.0, 60.0, 52.0, 55.0, 50.0]);
        match plateau(&levelling) {
            Plateau::Rising { last: 11_000, rise } => assert!((rise - 11.75).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
        let flat = curve(&[50.0, 55.0, 60.0, 55.0, 57.0, 58.0, 52.0, 60.0]);
        assert_eq!(
            plateau(&flat),
            Plateau::At { iteration: 4000, decided_at: 8000, rise: 1.75 },
            "a window 1.75 points over the one before is no rise"
        );
        assert_eq!(plateau(&curve(&[50.0; 7])), Plateau::TooShort { last: 7000 });
        assert_eq!(plateau(&[]), Plateau::TooShort { last: 0 });
    }
}
