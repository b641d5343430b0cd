//! Thesis tables as grids of runs (`configs/tables/`, `configs/grid/`; thesis §4, appendix A).
//!
//! A **table** file names the cells of one thesis table: models × (single-task and/or each κ of
//! multi-task training) × tasks × demonstration counts × aggregates (L4 or all checkpoints),
//! per task or averaged across tasks, and the CSV of the thesis's own numbers. A **scale** file
//! says how a cell is run at that scale: which tasks, demo counts and κ of the tables it keeps,
//! the model sizes, the schedule and the evaluation, and where its cost estimate comes from.
//!
//! [`plan()`] turns tables × a scale into the runs they need. Tables that share runs share them:
//! a run is one model trained once (single-task: one task and demo count; multi-task: the
//! scale's tasks at one demo count and κ), whatever tables read it (4.1 and A.2 read the same
//! runs with another aggregate; 4.4 reads the 1 000-demo runs of both families). Each run is an
//! ordinary experiment config, so `tptf run` trains, evaluates and resumes it.

pub mod local;
pub mod plan;
pub mod runs;

use crate::error::{bail, Context, Result};
use crate::experiment::{ExperimentConfig, Scale};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tptf_episode::tasks::{is_task, TASKS};

/// Which checkpoints a number pools.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Over {
    /// The last `eval.last` checkpoints ("-L4": the final 10% of the thesis's training).
    L4,
    /// Every checkpoint.
    All,
}

impl Over {
    /// The label used in files (`l4`, `all`).
    pub fn label(self) -> &'static str {
        match self {
            Over::L4 => "l4",
            Over::All => "all",
        }
    }
}

/// One thesis table (`configs/tables/<id>.yaml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// The thesis's number: "4.1", "A.5".
    pub table: String,
    /// What the table shows, in a few words.
    pub title: String,
    /// Table 4.3: the complexity report (`results/complexity/`), no training runs.
    #[serde(default)]
    pub complexity: bool,
    /// Cells of single-task runs.
    #[serde(default)]
    pub single_task: bool,
    /// Cells of multi-task runs, one per κ.
    #[serde(default)]
    pub kappa: Vec<u64>,
    /// Models (configs/models/ names).
    #[serde(default)]
    pub models: Vec<String>,
    /// Tasks (default: all ten).
    #[serde(default = "all_tasks")]
    pub tasks: Vec<String>,
    /// Demonstration counts.
    #[serde(default)]
    pub demos: Vec<usize>,
    /// Aggregates over checkpoints.
    #[serde(default)]
    pub aggregates: Vec<Over>,
    /// One number per task (true) or the mean over the tasks (false).
    #[serde(default)]
    pub per_task: bool,
    /// The thesis's numbers: a CSV beside this file.
    #[serde(default)]
    pub thesis: Option<PathBuf>,
}

fn all_tasks() -> Vec<String> {
    TASKS.iter().map(|t| t.to_string()).collect()
}

impl TableSpec {
    /// Reads and checks a table file; errors name the file and field.
    pub fn from_yaml_file(path: &Path) -> Result<Self> {
        crate::config::read_yaml(path, Self::validate)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if self.complexity {
            return Ok(());
        }
        if !self.single_task && self.kappa.is_empty() {
            bail!("invalid field `single_task`/`kappa`: a table needs single-task or multi-task cells");
        }
        if self.kappa.contains(&0) {
            bail!("invalid field `kappa`: every κ must be >= 1");
        }
        for (i, m) in self.models.iter().enumerate() {
            if !crate::config::MODEL_NAMES.contains(&m.as_str()) {
                bail!("invalid field `models[{i}]`: unknown model {m:?}");
            }
        }
        if self.models.is_empty() {
            bail!("invalid field `models`: name at least one model");
        }
        for (i, t) in self.tasks.iter().enumerate() {
            if !is_task(t) {
                bail!("invalid field `tasks[{i}]`: unknown task {t:?}");
            }
        }
        if self.demos.is_empty() || self.demos.contains(&0) {
            bail!("invalid field `demos`: give demonstration counts >= 1");
        }
        if self.aggregates.is_empty() {
            bail!("invalid field `aggregates`: give l4 and/or all");
        }
        Ok(())
    }
}

/// Per-run settings of a grid at one scale (`configs/grid/<grid>.yaml`).
///
/// A scale may have several grids (the cpu scale's 2 000-iteration protocol and a longer
/// one): the file's stem names the grid, its runs (`<grid>-<model>-...`) and its results
/// directory (`results/grid/<grid>/`), so the results of one protocol never overwrite
/// another's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScaleSpec {
    /// The grid's name: the stem of its file (set when read; the scale label otherwise).
    #[serde(skip)]
    pub grid: String,
    /// The scale label every run and result carries.
    pub scale: Scale,
    /// What this scale is for and where it leaves the thesis's protocol.
    pub description: String,
    /// Another grid of the same scale whose cells this one's replace in the tables
    /// (`paper/table-*`): its results stay, and its claims keep their own document.
    #[serde(default)]
    pub supersedes: Option<String>,
    /// Another grid of the same scale that this one is a paired run against: it changes one
    /// thing (a smaller width) to show that the change leaves the order of the models on
    /// `tasks` as it is, so `tptf paper` renders its pairing (`paper/<grid>-pairing.md`), and
    /// a claims document only if the grid also supersedes one (it is then a protocol too).
    #[serde(default)]
    pub pairs_with: Option<Pairing>,
    /// Tasks kept from the tables (default: the tables' own).
    #[serde(default)]
    pub tasks: Option<Vec<String>>,
    /// Demonstration counts kept from the tables (default: the tables' own).
    #[serde(default)]
    pub demos: Option<Vec<usize>>,
    /// κ kept from the tables (default: the tables' own).
    #[serde(default)]
    pub kappa: Option<Vec<u64>>,
    /// Models trained at this scale beside each success table's own (the thesis has TpTf-xs
    /// only in Table 4.4; a reproduction may ask about it everywhere).
    #[serde(default)]
    pub extra_models: Vec<String>,
    /// Overrides merged into each model's `configs/models/<name>.yaml` at this scale.
    #[serde(default)]
    pub models: BTreeMap<String, serde_yaml::Value>,
    /// Training iterations per run (where `schedules` names no other).
    pub iterations: u64,
    /// A checkpoint every `interval` iterations (where `schedules` names no other).
    pub interval: u64,
    /// Schedules that differ from `iterations` and `interval`, by the task of a single-task
    /// run or `multi-task` for the multi-task runs: a task that learns late gets a longer
    /// schedule without lengthening every other task's.
    #[serde(default)]
    pub schedules: BTreeMap<String, Schedule>,
    /// Test episodes per checkpoint and task.
    pub eval_episodes: usize,
    /// Checkpoints in the L4 aggregate.
    pub last: usize,
    /// Train-split episodes generated per task (at least the largest demo count).
    pub train_episodes: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Run seed (the same for every run: same demo subsets and augmentation draws).
    pub seed: u64,
    /// Training seeds, by task or `multi-task`, of the cells that train more than one run
    /// (one run per seed; the first is usually `seed`); a cell not named trains `seed` alone.
    #[serde(default)]
    pub seeds: BTreeMap<String, Vec<u64>>,
    /// Simulator workers per run.
    pub workers: usize,
    /// Where the plan's cost estimate comes from.
    #[serde(default)]
    pub cost: Option<CostSource>,
}

/// A training schedule: its length and checkpoint interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    /// Training iterations.
    pub iterations: u64,
    /// A checkpoint every `interval` iterations.
    pub interval: u64,
}

/// The other side of a paired run ([`ScaleSpec::pairs_with`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pairing {
    /// The grid paired against (`configs/grid/<grid>.yaml`, the same scale).
    pub grid: String,
    /// The tasks whose single-task cells are compared; both grids must have them.
    pub tasks: Vec<String>,
}

/// The key of [`ScaleSpec::schedules`] and [`ScaleSpec::seeds`] for the multi-task runs.
pub const MULTI_TASK: &str = "multi-task";

/// Measured times the plan's cost estimate is built from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostSource {
    /// Seconds per training iteration: a `tptf bench` report (its fp32, batch-1 row of each
    /// model), used where the file exists; the sources below otherwise. The paper scale names
    /// the GPU report `make gpu-check` writes.
    #[serde(default)]
    pub step_iterations: Option<PathBuf>,
    /// Seconds per training iteration: an exported run per model (`{model}` is replaced), whose
    /// `loss.csv` median iteration time is used.
    #[serde(default)]
    pub step_runs: Option<String>,
    /// Seconds per training iteration: a `results/bench/*/summary.json`, with the
    /// `group/bench` of each model.
    #[serde(default)]
    pub step_bench: Option<PathBuf>,
    /// The `group/bench` name of each model in `step_bench`.
    #[serde(default)]
    pub bench_names: BTreeMap<String, String>,
    /// Seconds per evaluation episode: an exported run per model and task (`{model}` and
    /// `{task}` replaced; a template without `{task}` serves every task), from its
    /// `eval/iter-*.json` wall times. A task the model has no run of takes the mean over the
    /// other models' runs of it: the simulator, not the policy, takes most of an episode.
    pub episode_runs: String,
    /// Seconds per evaluation episode of a task no model has a run of yet: the oracle's
    /// report of it (`{task}` replaced; `python -m ravens_sim oracle --json`), its mean wall
    /// time per episode. A lower bound: a policy that fails takes more steps than the oracle.
    #[serde(default)]
    pub episode_oracle: Option<String>,
}

impl ScaleSpec {
    /// Reads and checks a grid file; errors name the file and field. The grid is named by
    /// the file's stem, which is its scale's label or begins with it (`cpu`, `cpu-quarter`).
    pub fn from_yaml_file(path: &Path) -> Result<Self> {
        let mut spec: Self = crate::config::read_yaml(path, Self::validate)?;
        spec.grid = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let label = spec.scale.label();
        if spec.grid != label && !spec.grid.starts_with(&format!("{label}-")) {
            bail!(
                "{}: invalid field `scale`: a grid of scale {label} is named `{label}` or \
                 `{label}-<what>`, not {:?}",
                path.display(),
                spec.grid
            );
        }
        Ok(spec)
    }

    /// The grid's name: [`ScaleSpec::grid`], or the scale label for a spec not read from a file.
    pub fn grid_name(&self) -> &str {
        if self.grid.is_empty() {
            self.scale.label()
        } else {
            &self.grid
        }
    }

    /// The key of `family` in [`ScaleSpec::schedules`] and [`ScaleSpec::seeds`].
    fn family_key(family: &Family) -> &str {
        match family {
            Family::SingleTask { task } => task,
            Family::MultiTask { .. } => MULTI_TASK,
        }
    }

    /// The schedule of a run of `family`: its entry of `schedules`, else the default.
    pub fn schedule_of(&self, family: &Family) -> Schedule {
        self.schedules
            .get(Self::family_key(family))
            .copied()
            .unwrap_or(Schedule { iterations: self.iterations, interval: self.interval })
    }

    /// The training seeds of a cell of `family`: its entry of `seeds`, else `[seed]`.
    pub fn seeds_of(&self, family: &Family) -> Vec<u64> {
        self.seeds.get(Self::family_key(family)).cloned().unwrap_or_else(|| vec![self.seed])
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let check_schedule = |field: &str, s: Schedule| -> Result<()> {
            if s.iterations == 0 || s.interval == 0 || !s.iterations.is_multiple_of(s.interval) {
                bail!("invalid field `{field}interval`: must divide iterations ({})", s.iterations);
            }
            if ((s.iterations / s.interval) as usize) < self.last {
                bail!(
                    "invalid field `{field}iterations`: {} iterations at interval {} make fewer \
                     checkpoints than `last` = {}",
                    s.iterations,
                    s.interval,
                    self.last
                );
            }
            Ok(())
        };
        check_schedule("", Schedule { iterations: self.iterations, interval: self.interval })?;
        let known_key = |k: &str| k == MULTI_TASK || is_task(k);
        for (key, s) in &self.schedules {
            if !known_key(key) {
                bail!("invalid field `schedules.{key}`: neither a task nor `{MULTI_TASK}`");
            }
            check_schedule(&format!("schedules.{key}."), *s)?;
        }
        for (key, seeds) in &self.seeds {
            if !known_key(key) {
                bail!("invalid field `seeds.{key}`: neither a task nor `{MULTI_TASK}`");
            }
            let mut distinct = seeds.clone();
            distinct.sort_unstable();
            distinct.dedup();
            if seeds.is_empty() || distinct.len() != seeds.len() {
                bail!(
                    "invalid field `seeds.{key}`: give one or more distinct seeds, got {seeds:?}"
                );
            }
        }
        if self.eval_episodes == 0 || self.last == 0 || self.workers == 0 {
            bail!("invalid field `eval_episodes`/`last`/`workers`: must be >= 1");
        }
        if let Some(tasks) = &self.tasks {
            for (i, t) in tasks.iter().enumerate() {
                if !is_task(t) {
                    bail!("invalid field `tasks[{i}]`: unknown task {t:?}");
                }
            }
        }
        if let Some(d) = &self.demos {
            if let Some(&max) = d.iter().max() {
                if max > self.train_episodes {
                    bail!(
                        "invalid field `train_episodes`: {} is below the largest demo count {max}",
                        self.train_episodes
                    );
                }
            }
        }
        for m in self.models.keys() {
            if !crate::config::MODEL_NAMES.contains(&m.as_str()) {
                bail!("invalid field `models`: unknown model {m:?}");
            }
        }
        for (i, m) in self.extra_models.iter().enumerate() {
            if !crate::config::MODEL_NAMES.contains(&m.as_str()) {
                bail!("invalid field `extra_models[{i}]`: unknown model {m:?}");
            }
        }
        if let Some(p) = &self.pairs_with {
            if p.tasks.is_empty() {
                bail!("invalid field `pairs_with.tasks`: name the tasks the pairing compares");
            }
            for (i, t) in p.tasks.iter().enumerate() {
                if !is_task(t) {
                    bail!("invalid field `pairs_with.tasks[{i}]`: unknown task {t:?}");
                }
                if !self.tasks.as_ref().is_none_or(|own| own.contains(t)) {
                    bail!("invalid field `pairs_with.tasks[{i}]`: {t:?} is not a task of `tasks`");
                }
            }
        }
        Ok(())
    }
}

/// What one run trains on.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    /// One task.
    SingleTask {
        /// The task.
        task: String,
    },
    /// The scale's tasks with S(Φ, κ).
    MultiTask {
        /// κ.
        kappa: u64,
    },
}

/// One run of a grid.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct RunKey {
    /// Model name.
    pub model: String,
    /// Single-task (which task) or multi-task (which κ).
    pub family: Family,
    /// Demonstrations per task.
    pub demos: usize,
    /// Training seed.
    pub seed: u64,
}

impl RunKey {
    /// The run's name (its run and results directory) in grid `grid`:
    /// `<grid>-<model>-<task>-<demos>` or `<grid>-<model>-multi-k<κ>-<demos>`, with `-seed<n>`
    /// after it for a training seed other than 0 (so a grid's seed-0 runs keep the names they
    /// had before it trained other seeds).
    pub fn name(&self, grid: &str) -> String {
        let mut name = match &self.family {
            Family::SingleTask { task } => format!("{grid}-{}-{task}-{}", self.model, self.demos),
            Family::MultiTask { kappa } => {
                format!("{grid}-{}-multi-k{kappa}-{}", self.model, self.demos)
            }
        };
        if self.seed != 0 {
            name.push_str(&format!("-seed{}", self.seed));
        }
        name
    }
}

/// A table restricted to what a scale keeps.
#[derive(Debug, Clone)]
pub struct ScaledTable {
    /// The table file's contents.
    pub spec: TableSpec,
    /// Its tasks at this scale.
    pub tasks: Vec<String>,
    /// Its demo counts at this scale.
    pub demos: Vec<usize>,
    /// Its κ at this scale.
    pub kappa: Vec<u64>,
}

impl ScaledTable {
    /// `spec` restricted to `scale`'s tasks, demo counts and κ, with its extra models.
    pub fn new(mut spec: TableSpec, scale: &ScaleSpec) -> Self {
        if !spec.complexity {
            for m in &scale.extra_models {
                if !spec.models.contains(m) {
                    spec.models.push(m.clone());
                }
            }
        }
        let keep = |all: &[String], only: &Option<Vec<String>>| -> Vec<String> {
            all.iter().filter(|x| only.as_ref().is_none_or(|o| o.contains(x))).cloned().collect()
        };
        let tasks = keep(&spec.tasks, &scale.tasks);
        let demos = spec
            .demos
            .iter()
            .copied()
            .filter(|d| scale.demos.as_ref().is_none_or(|o| o.contains(d)))
            .collect();
        let kappa = spec
            .kappa
            .iter()
            .copied()
            .filter(|k| scale.kappa.as_ref().is_none_or(|o| o.contains(k)))
            .collect();
        Self { spec, tasks, demos, kappa }
    }

    /// The runs this table reads at `scale`: one per cell and training seed.
    pub fn runs(&self, scale: &ScaleSpec) -> Vec<RunKey> {
        let mut runs = Vec::new();
        if self.spec.complexity {
            return runs;
        }
        let mut push = |model: &String, family: Family, demos: usize| {
            for seed in scale.seeds_of(&family) {
                runs.push(RunKey { model: model.clone(), family: family.clone(), demos, seed });
            }
        };
        for model in &self.spec.models {
            for &demos in &self.demos {
                if self.spec.single_task {
                    for task in &self.tasks {
                        push(model, Family::SingleTask { task: task.clone() }, demos);
                    }
                }
                for &kappa in &self.kappa {
                    push(model, Family::MultiTask { kappa }, demos);
                }
            }
        }
        runs
    }
}

/// The `*.yaml` files directly in `dir`, by name.
fn yaml_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let listing = std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))?;
    let mut files: Vec<PathBuf> = listing
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    files.sort();
    Ok(files)
}

/// The tables of `configs/tables/` named by `which` ("all" or a comma-separated list of ids
/// such as `4.1,A.5`), in the order given (all: file order).
pub fn load_tables(dir: &Path, which: &str) -> Result<Vec<TableSpec>> {
    let mut all = Vec::new();
    for f in yaml_files(dir)? {
        all.push(TableSpec::from_yaml_file(&f)?);
    }
    if which == "all" {
        return Ok(all);
    }
    which
        .split(',')
        .map(|id| {
            let id = id.trim();
            all.iter().find(|t| t.table.eq_ignore_ascii_case(id)).cloned().with_context(|| {
                let known: Vec<&str> = all.iter().map(|t| t.table.as_str()).collect();
                format!("no table {id:?} in {}; known: {}", dir.display(), known.join(", "))
            })
        })
        .collect()
}

/// Every grid file of `dir` (`configs/grid/`), by name.
pub fn load_grids(dir: &Path) -> Result<Vec<ScaleSpec>> {
    let grids: Vec<ScaleSpec> =
        yaml_files(dir)?.iter().map(|f| ScaleSpec::from_yaml_file(f)).collect::<Result<_>>()?;
    for g in &grids {
        if let Some(old) = &g.supersedes {
            let Some(o) = grids.iter().find(|o| o.grid == *old) else {
                bail!(
                    "{}: invalid field `supersedes`: no grid {old:?} in {}",
                    dir.join(format!("{}.yaml", g.grid)).display(),
                    dir.display()
                );
            };
            if o.scale != g.scale || o.grid == g.grid {
                bail!(
                    "{}: invalid field `supersedes`: {old:?} is not another grid of scale {}",
                    dir.join(format!("{}.yaml", g.grid)).display(),
                    g.scale.label()
                );
            }
        }
        // Following `supersedes` from any grid must end: a cycle has no grid to read first.
        let mut chain = vec![g.grid.as_str()];
        let mut at = g;
        while let Some(old) = &at.supersedes {
            if chain.contains(&old.as_str()) {
                bail!(
                    "{}: invalid field `supersedes`: grids supersede each other in a cycle ({} → \
                     {old})",
                    dir.join(format!("{}.yaml", g.grid)).display(),
                    chain.join(" → ")
                );
            }
            chain.push(old);
            // A grid named but missing is reported when that grid's own field is checked.
            let Some(next) = grids.iter().find(|o| o.grid == *old) else { break };
            at = next;
        }
        if let Some(p) = &g.pairs_with {
            let file = dir.join(format!("{}.yaml", g.grid));
            let Some(o) = grids.iter().find(|o| o.grid == p.grid && o.grid != g.grid) else {
                bail!(
                    "{}: invalid field `pairs_with.grid`: no other grid {:?} in {}",
                    file.display(),
                    p.grid,
                    dir.display()
                );
            };
            if o.scale != g.scale {
                bail!(
                    "{}: invalid field `pairs_with.grid`: {:?} is of scale {}, not {}",
                    file.display(),
                    p.grid,
                    o.scale.label(),
                    g.scale.label()
                );
            }
            for (i, t) in p.tasks.iter().enumerate() {
                if !o.tasks.as_ref().is_none_or(|own| own.contains(t)) {
                    bail!(
                        "{}: invalid field `pairs_with.tasks[{i}]`: grid {:?} has no task {t:?}",
                        file.display(),
                        p.grid
                    );
                }
            }
        }
    }
    Ok(grids)
}

/// The grids of `grids` the tables read, in the order they read a scale's cells: per scale,
/// the grids superseding the scale's own grid (the one named as the scale), newest first,
/// then the scale's own. A grid outside such a chain (an ablation at another width) has its
/// claims document but no cells in the tables.
pub fn table_order(grids: &[ScaleSpec]) -> Vec<&ScaleSpec> {
    let mut out = Vec::new();
    for root in grids.iter().filter(|g| g.grid_name() == g.scale.label()) {
        let mut chain = vec![root];
        while let Some(newer) = grids.iter().find(|g| {
            g.supersedes.as_deref() == Some(chain[chain.len() - 1].grid_name())
                && !chain.iter().any(|c| c.grid_name() == g.grid_name())
        }) {
            chain.push(newer);
        }
        out.extend(chain.into_iter().rev());
    }
    out
}

/// The distinct runs of `tables` at `scale`, in the order the executors start them: by
/// training seed, then demo count, then single-task runs task by task and multi-task runs κ by
/// κ, then model, so that every model of one setting finishes before the next setting starts,
/// a grid stopped half-way holds whole comparisons, and second seeds come after every first.
pub fn plan(tables: &[ScaledTable], scale: &ScaleSpec) -> Vec<RunKey> {
    let mut runs: Vec<RunKey> = tables.iter().flat_map(|t| t.runs(scale)).collect();
    runs.sort_by(|a, b| {
        (a.seed, a.demos, &a.family, &a.model).cmp(&(b.seed, b.demos, &b.family, &b.model))
    });
    runs.dedup();
    runs
}

/// The tasks a grid's multi-task runs train on: the scale's task list, else the union of the
/// tables' tasks in benchmark order.
pub fn multi_task_tasks(tables: &[ScaledTable], scale: &ScaleSpec) -> Vec<String> {
    if let Some(t) = &scale.tasks {
        return t.clone();
    }
    all_tasks().into_iter().filter(|t| tables.iter().any(|x| x.tasks.contains(t))).collect()
}

/// The model `model` as the grid trains it at `scale`: the paper preset of
/// `configs/models/<model>.yaml` with the scale's overrides (any run's; they share it).
pub fn model_at_scale(
    scale: &ScaleSpec,
    model: &str,
    configs: &Path,
) -> Result<crate::config::ModelConfig> {
    if !crate::config::MODEL_NAMES.contains(&model) {
        bail!("unknown model {model:?}; valid: {}", crate::config::MODEL_NAMES.join(", "));
    }
    let demos = scale.demos.as_ref().and_then(|d| d.first().copied()).unwrap_or(1);
    let key = RunKey {
        model: model.to_string(),
        family: Family::SingleTask { task: "block-insertion".into() },
        demos,
        seed: scale.seed,
    };
    let runs = (Path::new("runs"), Path::new("data"));
    Ok(experiment(&key, scale, &[], configs, runs.0, runs.1)?.model)
}

/// The experiment config of one run of the grid: runs under `runs_dir`, data under
/// `data_root`, models resolved from `configs/models/` (with the scale's overrides), the
/// schedule of the run's family and the run's seed.
pub fn experiment(
    run: &RunKey,
    scale: &ScaleSpec,
    multi_tasks: &[String],
    configs: &Path,
    runs_dir: &Path,
    data_root: &Path,
) -> Result<ExperimentConfig> {
    let mut model = serde_yaml::Mapping::new();
    model.insert("name".into(), run.model.clone().into());
    if let Some(serde_yaml::Value::Mapping(over)) = scale.models.get(&run.model) {
        for (k, v) in over {
            model.insert(k.clone(), v.clone());
        }
    }
    let mut cfg = serde_yaml::Mapping::new();
    cfg.insert("name".into(), run.name(scale.grid_name()).into());
    match &run.family {
        Family::SingleTask { task } => {
            cfg.insert("task".into(), task.clone().into());
        }
        Family::MultiTask { kappa } => {
            let tasks: Vec<serde_yaml::Value> =
                multi_tasks.iter().map(|t| t.clone().into()).collect();
            let mut m = serde_yaml::Mapping::new();
            m.insert("tasks".into(), tasks.into());
            m.insert("kappa".into(), (*kappa).into());
            cfg.insert("multi_task".into(), m.into());
        }
    }
    let schedule = scale.schedule_of(&run.family);
    let text = format!(
        "scale: {scale}\nruns_dir: {runs}\nworkers: {workers}\n\
         data: {{root: {data}, train_episodes: {train}, test_episodes: {test}}}\n\
         train: {{n_demos: {demos}, iterations: {its}, interval: {interval}, \
         learning_rate: {lr:e}, seed: {seed}, augment: true}}\n\
         eval: {{episodes: {test}, last: {last}}}\n",
        scale = scale.scale.label(),
        runs = runs_dir.display(),
        workers = scale.workers,
        data = data_root.display(),
        train = scale.train_episodes.max(run.demos),
        test = scale.eval_episodes,
        demos = run.demos,
        its = schedule.iterations,
        interval = schedule.interval,
        lr = scale.learning_rate,
        seed = run.seed,
        last = scale.last,
    );
    let serde_yaml::Value::Mapping(rest) = serde_yaml::from_str(&text)? else {
        bail!("internal: the generated config is not a mapping");
    };
    cfg.extend(rest);
    cfg.insert("model".into(), model.into());
    let origin = format!("grid run {}", run.name(scale.grid_name()));
    ExperimentConfig::from_value(cfg.into(), configs, &origin)
}
