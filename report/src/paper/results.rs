//! Loading the grid's exported runs (`results/grid/<scale>/<run>/`): their configs, checkpoint
//! evaluations and aggregates ([`Results`]), our number for a cell ([`Ours`]) and what a run
//! cost ([`RunCost`]).

use super::SCALES;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tptf_runner::error::{Context, Result};
use tptf_runner::experiment::{ExperimentConfig, Scale};
use tptf_runner::grid::{Family, Over, RunKey, ScaleSpec};
use tptf_runner::scores::{Aggregate, CheckpointEval, CrossTask};

/// One training seed's run of a cell: the seed and its checkpoint evaluations.
pub type SeedEvals = (u64, Vec<CheckpointEval>);

/// Our number for a cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Ours {
    /// Mean, percent.
    pub mean: f64,
    /// SD in the thesis's convention, percent.
    pub sd_thesis: f64,
    /// 95% interval for the mean.
    pub interval: (f64, f64),
    /// Episodes behind the number.
    pub episodes: usize,
    /// Tasks averaged (1 for a per-task cell).
    pub tasks: usize,
    /// The scale of the run.
    pub scale: Scale,
    /// The grid of the run (`results/grid/<grid>/`; the scale's label for the scale's own).
    pub grid: String,
    /// The mean of each training seed's run alone, where the cell pools more than one seed
    /// (empty otherwise): the between-seed spread beside the interval, which counts only the
    /// test episodes' noise.
    pub seed_means: Vec<(u64, f64)>,
}

impl Ours {
    /// A per-task cell from its aggregate.
    pub fn task(a: &Aggregate, scale: Scale) -> Self {
        let half = crate::stats::half_width(a.sd_percent, a.episodes);
        Self {
            mean: a.mean_percent,
            sd_thesis: a.sd_thesis_percent,
            interval: ((a.mean_percent - half).max(0.0), (a.mean_percent + half).min(100.0)),
            episodes: a.episodes,
            tasks: 1,
            scale,
            grid: scale.label().to_string(),
            seed_means: Vec::new(),
        }
    }

    /// A cross-task cell from one aggregate per task.
    pub fn across(per_task: &[Aggregate], scale: Scale) -> Self {
        let x = CrossTask::of(per_task);
        let half = crate::stats::half_width_of_mean(
            per_task.iter().map(|a| a.sd_percent.powi(2) / a.episodes.max(1) as f64),
        );
        Self {
            mean: x.mean_percent,
            sd_thesis: x.sd_thesis_percent,
            interval: ((x.mean_percent - half).max(0.0), (x.mean_percent + half).min(100.0)),
            episodes: per_task.iter().map(|a| a.episodes).sum(),
            tasks: per_task.len(),
            scale,
            grid: scale.label().to_string(),
            seed_means: Vec::new(),
        }
    }
}

/// The per-checkpoint evaluations of one task of an exported run, by iteration.
pub(super) fn task_evals(
    results: &Path,
    cfg: &ExperimentConfig,
    task: &str,
) -> Result<Vec<CheckpointEval>> {
    let dir = if cfg.multi_task.is_some() {
        results.join("eval").join(task)
    } else {
        results.join("eval")
    };
    let mut evals = Vec::new();
    let Ok(listing) = std::fs::read_dir(&dir) else { return Ok(evals) };
    for entry in listing {
        let path = entry.with_context(|| format!("listing {}", dir.display()))?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if name.starts_with("iter-") && name.ends_with(".json") {
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            let e: CheckpointEval = serde_json::from_str(&text)
                .with_context(|| format!("parsing {}", path.display()))?;
            evals.push(e);
        }
    }
    evals.sort_by_key(|e| e.iteration);
    Ok(evals)
}

/// What one exported run cost, from its own logs: the training's seconds (the loss log's
/// per-iteration times of the iterations it kept, over every call that trained it; work lost
/// to an interruption after the last checkpoint is not counted), the evaluation's (every
/// checkpoint file's), and the CPUs named in its loss log and evaluation files. A run uses
/// the whole machine it runs on, so these are hours of that machine.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunCost {
    /// Training seconds.
    pub train_seconds: f64,
    /// Evaluation seconds.
    pub eval_seconds: f64,
    /// The CPUs that ran it.
    pub cpus: std::collections::BTreeSet<String>,
    /// Training and evaluation seconds that a steal record covers: the loss log's
    /// ([`tptf_runner::loss_log::steal_comment`]) and the evaluation files'
    /// (`steal_fraction`); none in files written before them.
    pub steal_recorded_seconds: f64,
    /// The part of those seconds the hypervisor stole: each checkpoint interval's (and each
    /// evaluation's) seconds times its recorded share. Wall time on a busy host overstates the
    /// machine's work by this.
    pub stolen_seconds: f64,
    /// The training calls that wrote its loss log, in order (each one's commit, binary and CPU).
    pub calls: Vec<tptf_runner::loss_log::TrainingCall>,
    /// The last iteration in its loss log.
    pub last_iteration: u64,
    /// The builds that evaluated its checkpoints: the binary's commit where the evaluation file
    /// records it, and the work tree's.
    pub eval_builds: std::collections::BTreeSet<(Option<String>, String)>,
}

impl RunCost {
    /// The iterations each call trained that the run kept, `(first, last, call)` in order: a
    /// call's run up to where a later call started again (a resume from a checkpoint, or a
    /// restart from 0 that discarded it). Calls none of whose iterations were kept are left out.
    pub fn kept_calls(&self) -> Vec<(u64, u64, &tptf_runner::loss_log::TrainingCall)> {
        let mut kept = Vec::new();
        for (i, call) in self.calls.iter().enumerate() {
            let end =
                self.calls[i + 1..].iter().map(|c| c.from).fold(self.last_iteration, u64::min);
            if end > call.from {
                kept.push((call.from + 1, end, call));
            }
        }
        kept
    }
}

/// The exported runs found under `results/grid/<grid>/`, read once: at each scale, one grid's
/// (by default the grid named as the scale, one training seed per cell; [`Results::with_grid`]
/// names another, and the training seeds of its cells).
pub struct Results {
    root: PathBuf,
    grids: BTreeMap<Scale, ScaleSpec>,
    fallbacks: BTreeMap<Scale, Vec<ScaleSpec>>,
    /// By grid and run name.
    cache: BTreeMap<(String, String), Option<(ExperimentConfig, PathBuf)>>,
}

impl Results {
    /// Runs under `root` (`results/grid`).
    pub fn new(root: &Path) -> Self {
        Self {
            root: root.to_path_buf(),
            grids: BTreeMap::new(),
            fallbacks: BTreeMap::new(),
            cache: BTreeMap::new(),
        }
    }

    /// Reads the runs of `spec`'s scale from grid `spec` (`results/grid/<its name>/`), pooling
    /// the runs of every training seed [`ScaleSpec::seeds_of`] gives a cell.
    pub fn with_grid(mut self, spec: ScaleSpec) -> Self {
        self.grids.insert(spec.scale, spec);
        self
    }

    /// Where the grid of `spec`'s scale has no run of a table's cell, [`Results::cell`] reads
    /// it from grid `spec` (tried in the order added): a grid superseded by a longer protocol
    /// keeps filling the cells the new one has not run yet, each labelled with its grid.
    pub fn with_fallback(mut self, spec: ScaleSpec) -> Self {
        self.fallbacks.entry(spec.scale).or_default().push(spec);
        self
    }

    /// The name of the grid read at `scale`.
    pub fn grid_name(&self, scale: Scale) -> &str {
        self.grids.get(&scale).map_or(scale.label(), ScaleSpec::grid_name)
    }

    /// The training seeds of a cell of `family` at `scale`: the grid's, or seed 0 alone.
    pub fn seeds(&self, scale: Scale, family: &Family) -> Vec<u64> {
        self.grids.get(&scale).map_or_else(|| vec![0], |g| g.seeds_of(family))
    }

    /// The run name of `run` (with its own seed) at `scale`.
    pub fn run_name(&self, scale: Scale, run: &RunKey) -> String {
        run.name(self.grid_name(scale))
    }

    fn run(&mut self, scale: Scale, name: &str) -> Result<Option<(ExperimentConfig, PathBuf)>> {
        let key = (self.grid_name(scale).to_string(), name.to_string());
        if let Some(hit) = self.cache.get(&key) {
            return Ok(hit.clone());
        }
        let dir = self.root.join(self.grid_name(scale)).join(name);
        let found = if dir.join("config.yaml").exists() {
            Some((ExperimentConfig::from_yaml_file(&dir.join("config.yaml"))?, dir))
        } else {
            None
        };
        self.cache.insert(key, found.clone());
        Ok(found)
    }

    /// The resolved config of `run` (its own seed) at `scale`, if that run is exported.
    pub fn config_at(&mut self, scale: Scale, run: &RunKey) -> Result<Option<ExperimentConfig>> {
        let name = self.run_name(scale, run);
        Ok(self.run(scale, &name)?.map(|(cfg, _)| cfg))
    }

    /// Whether any exported run at any scale trained `model`.
    pub fn has_model(&mut self, model: &str) -> Result<bool> {
        for scale in SCALES {
            let Ok(listing) = std::fs::read_dir(self.root.join(self.grid_name(scale))) else {
                continue;
            };
            for entry in listing {
                let name = entry?.file_name().to_string_lossy().into_owned();
                if let Some((cfg, _)) = self.run(scale, &name)? {
                    if cfg.model.name() == model {
                        return Ok(true);
                    }
                }
            }
        }
        Ok(false)
    }

    /// The checkpoint evaluations of `task` that `over` pools (the last `eval.last`, or all),
    /// oldest first, of the one run `run` names (its own seed); None if it exported no scores.
    fn run_evals_at(
        &mut self,
        scale: Scale,
        run: &RunKey,
        task: &str,
        over: Over,
    ) -> Result<Option<Vec<CheckpointEval>>> {
        let name = self.run_name(scale, run);
        let Some((cfg, dir)) = self.run(scale, &name)? else { return Ok(None) };
        if !cfg.tasks().iter().any(|t| t == task) {
            return Ok(None);
        }
        let mut evals = task_evals(&dir, &cfg, task)?;
        if evals.is_empty() {
            return Ok(None);
        }
        if over == Over::L4 {
            evals.drain(..evals.len() - cfg.eval.last.min(evals.len()));
        }
        Ok(Some(evals))
    }

    /// The cell of `run` (whatever its seed): per training seed of the cell, that seed's run's
    /// checkpoint evaluations of `task` that `over` pools; None unless every seed's run
    /// exported scores (a cell is read whole or not at all).
    pub fn seed_evals_at(
        &mut self,
        scale: Scale,
        run: &RunKey,
        task: &str,
        over: Over,
    ) -> Result<Option<Vec<SeedEvals>>> {
        let mut out = Vec::new();
        for seed in self.seeds(scale, &run.family) {
            let key = RunKey { seed, ..run.clone() };
            match self.run_evals_at(scale, &key, task, over)? {
                Some(evals) => out.push((seed, evals)),
                None => return Ok(None),
            }
        }
        Ok(Some(out))
    }

    /// The checkpoint evaluations of `task` in the cell of `run` at `scale` that `over` pools,
    /// every training seed's in turn; None unless every seed's run exported scores.
    pub fn evals_at(
        &mut self,
        scale: Scale,
        run: &RunKey,
        task: &str,
        over: Over,
    ) -> Result<Option<Vec<CheckpointEval>>> {
        Ok(self
            .seed_evals_at(scale, run, task, over)?
            .map(|seeds| seeds.into_iter().flat_map(|(_, e)| e).collect()))
    }

    /// The aggregate of `task` in the cell of `run` at `scale` (every training seed's episodes
    /// pooled), if every seed's run exported its scores.
    pub fn aggregate_at(
        &mut self,
        scale: Scale,
        run: &RunKey,
        task: &str,
        over: Over,
    ) -> Result<Option<Aggregate>> {
        Ok(self.evals_at(scale, run, task, over)?.map(|e| Aggregate::of(&e)))
    }

    /// What `run` at `scale` cost, from its own files (None if it is not exported): see
    /// [`RunCost`].
    pub fn cost_at(&mut self, scale: Scale, run: &RunKey) -> Result<Option<RunCost>> {
        let name = self.run_name(scale, run);
        let Some((cfg, dir)) = self.run(scale, &name)? else { return Ok(None) };
        let mut cost = RunCost::default();
        let path = dir.join("loss.csv");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let mut seconds_column = None;
        let mut steal = Vec::new();
        let mut seconds_of = std::collections::BTreeMap::new();
        for line in text.lines() {
            if let Some(record) = tptf_runner::loss_log::parse_steal_comment(line) {
                steal.push(record);
            } else if let Some(call) = tptf_runner::loss_log::parse_call_comment(line) {
                cost.cpus.insert(call.cpu.clone());
                cost.calls.push(call);
            } else if let Some(comment) = line.strip_prefix('#') {
                // An export's `# loss log of the run in run.json: commit C, host H, cpu CPU; …`.
                if let Some((_, rest)) = comment.split_once(", cpu ") {
                    // The CPU's own name may hold parentheses ("Intel(R) Xeon(R)"), never " (".
                    let rest = rest.split(';').next().unwrap_or(rest);
                    let cpu = rest.split_once(" (").map_or(rest, |(cpu, _)| cpu).trim();
                    cost.cpus.insert(cpu.to_string());
                }
            } else if line.starts_with("iteration") {
                seconds_column = line.split(',').position(|c| c == "seconds");
            } else if let Some(col) = seconds_column {
                let fields: Vec<&str> = line.split(',').collect();
                let field = fields.get(col).copied().unwrap_or_default();
                let seconds = field.parse::<f64>().with_context(|| {
                    format!("{}: seconds {field:?} of row {line:?}", path.display())
                })?;
                cost.train_seconds += seconds;
                if let Ok(it) = fields[0].parse::<u64>() {
                    seconds_of.insert(it, seconds);
                    cost.last_iteration = cost.last_iteration.max(it);
                }
            }
        }
        for (first, last, fraction) in steal {
            let covered: f64 = seconds_of.range(first..=last).map(|(_, s)| s).sum();
            cost.steal_recorded_seconds += covered;
            cost.stolen_seconds += fraction * covered;
        }
        if seconds_column.is_none() {
            tptf_runner::bail!("{}: no header row with a `seconds` column", path.display());
        }
        for task in cfg.tasks() {
            for e in task_evals(&dir, &cfg, &task)? {
                cost.eval_seconds += e.seconds;
                if let Some(f) = e.steal_fraction {
                    cost.steal_recorded_seconds += e.seconds;
                    cost.stolen_seconds += f * e.seconds;
                }
                if let Some(p) = e.provenance {
                    cost.cpus.insert(p.cpu);
                    cost.eval_builds.insert((p.build_commit, p.commit));
                }
            }
        }
        Ok(Some(cost))
    }

    /// Our number for a cell, at the largest scale that has it.
    pub fn cell(&mut self, run: &RunKey, task: Option<&str>, over: Over) -> Result<Option<Ours>> {
        for scale in SCALES {
            let fallbacks = self.fallbacks.get(&scale).cloned().unwrap_or_default();
            if let Some(ours) = self.cell_at(scale, run, task, over)? {
                return Ok(Some(ours));
            }
            let primary = self.grids.get(&scale).cloned();
            for grid in fallbacks {
                self.grids.insert(scale, grid);
                let found = self.cell_at(scale, run, task, over);
                match &primary {
                    Some(p) => self.grids.insert(scale, p.clone()),
                    None => self.grids.remove(&scale),
                };
                if let Some(ours) = found? {
                    return Ok(Some(ours));
                }
            }
        }
        Ok(None)
    }

    /// [`Results::cell`] in the grid read at `scale` alone (no other scale, no fallback).
    pub fn cell_at(
        &mut self,
        scale: Scale,
        run: &RunKey,
        task: Option<&str>,
        over: Over,
    ) -> Result<Option<Ours>> {
        match task {
            Some(t) => {
                if let Some(seeds) = self.seed_evals_at(scale, run, t, over)? {
                    let pooled: Vec<CheckpointEval> =
                        seeds.iter().flat_map(|(_, e)| e.iter().cloned()).collect();
                    let mut ours = Ours::task(&Aggregate::of(&pooled), scale);
                    ours.grid = self.grid_name(scale).to_string();
                    if seeds.len() > 1 {
                        ours.seed_means = seeds
                            .iter()
                            .map(|(seed, e)| (*seed, Aggregate::of(e).mean_percent))
                            .collect();
                    }
                    return Ok(Some(ours));
                }
            }
            None => {
                // Across tasks: single-task runs of every task the scale ran, or the
                // multi-task run's tasks.
                let mut per_task = Vec::new();
                for t in tptf_episode::tasks::TASKS {
                    let key = match &run.family {
                        Family::SingleTask { .. } => RunKey {
                            family: Family::SingleTask { task: t.to_string() },
                            ..run.clone()
                        },
                        Family::MultiTask { .. } => run.clone(),
                    };
                    if let Some(seeds) = self.seed_evals_at(scale, &key, t, over)? {
                        per_task.push(seeds);
                    }
                }
                if !per_task.is_empty() {
                    let pooled: Vec<Aggregate> = per_task
                        .iter()
                        .map(|seeds| {
                            let all: Vec<CheckpointEval> =
                                seeds.iter().flat_map(|(_, e)| e.iter().cloned()).collect();
                            Aggregate::of(&all)
                        })
                        .collect();
                    let mut ours = Ours::across(&pooled, scale);
                    ours.grid = self.grid_name(scale).to_string();
                    ours.seed_means = across_seed_means(&per_task);
                    return Ok(Some(ours));
                }
            }
        }
        Ok(None)
    }
}

/// Per training seed, the mean over tasks of that seed's task means, where every task has the
/// same seeds and more than one (empty otherwise: a spread over unlike sets means nothing).
fn across_seed_means(per_task: &[Vec<SeedEvals>]) -> Vec<(u64, f64)> {
    let seeds: Vec<u64> = per_task[0].iter().map(|(s, _)| *s).collect();
    let same = per_task.iter().all(|t| t.iter().map(|(s, _)| *s).eq(seeds.iter().copied()));
    if seeds.len() < 2 || !same {
        return Vec::new();
    }
    (0..seeds.len())
        .map(|i| {
            let sum: f64 = per_task.iter().map(|t| Aggregate::of(&t[i].1).mean_percent).sum();
            (seeds[i], sum / per_task.len() as f64)
        })
        .collect()
}
