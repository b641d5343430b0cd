//! The thesis's tables rendered from `results/` (`tptf paper`, `make paper`): nothing is run.
//!
//! Each table of `configs/tables/` becomes `paper/table-<id>.{md,csv,tex}`, one row per cell
//! of the thesis's table (model × training × task × demos [× κ] × aggregate), with our number
//! beside the thesis's. Our number comes from the grid's exported runs
//! (`results/grid/<scale>/<run>/`), at the largest scale that has the run (paper, then cpu,
//! then smoke), and carries that scale; a cell no run covers is shown as missing.
//!
//! Our numbers are recomputed from the per-checkpoint episode files of each run, so every
//! export renders the same way:
//!
//! * per task: mean total reward over the pooled episodes of the aggregate's checkpoints (L4:
//!   the last `eval.last`; all: every one), as SD the thesis's convention (the mean of the
//!   per-checkpoint SDs), and a 95% interval for the mean from the pooled episodes (normal
//!   approximation, `± 1.96 · SD_pooled / √n`; the episodes of one seed at several checkpoints
//!   are not independent, so it is optimistic when checkpoints agree);
//! * across tasks: the mean over tasks of the task means, the mean over tasks of the task SDs
//!   (the thesis's convention; it reproduces Table A.5's "50.9 (20.3)" from Table 4.1's cells),
//!   and the interval `± 1.96 · √(Σ SD_i² / n_i) / m` over the `m` tasks the scale has (fewer
//!   than ten below the paper scale: the row says how many).
//!
//! Table 4.3 comes from `results/complexity/*.json` (`tptf complexity --out`), with the thesis's
//! row that each report carries.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tptf_runner::error::{Context, Result, RunError};
use tptf_runner::experiment::{ExperimentConfig, Scale};
use tptf_runner::grid::{Family, Over, RunKey, TableSpec};
use tptf_runner::scores::{Aggregate, CheckpointEval, CrossTask};

/// Scales in the order a cell prefers them.
pub const SCALES: [Scale; 3] = [Scale::Paper, Scale::Cpu, Scale::Smoke];

/// One of the thesis's numbers (`configs/tables/thesis/*.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThesisValue {
    /// Mean, percent.
    pub mean: f64,
    /// SD, percent (None: the thesis prints only a mean).
    pub sd: Option<f64>,
}

/// Key of a cell: model, task (`all` across tasks), demos, κ (None: single-task), aggregate.
pub type CellKey = (String, String, usize, Option<u64>, Over);

/// Reads a thesis CSV (`model,task,demos,kappa,aggregate,mean,sd`, `#` comments); errors name
/// the file and line.
pub fn read_thesis_csv(path: &Path) -> Result<BTreeMap<CellKey, ThesisValue>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = BTreeMap::new();
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.starts_with('#') && !l.is_empty());
    let header = lines.next().map(|(_, h)| h);
    if header != Some("model,task,demos,kappa,aggregate,mean,sd") {
        tptf_runner::bail!(
            "{}: expected the header model,task,demos,kappa,aggregate,mean,sd",
            path.display()
        );
    }
    for (i, line) in lines {
        let bad = |what: &str| {
            RunError::invalid(format!("{} line {}: {what}: {line:?}", path.display(), i + 1))
        };
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 7 {
            return Err(bad("expected 7 fields"));
        }
        let over = match f[4] {
            "l4" => Over::L4,
            "all" => Over::All,
            _ => return Err(bad("field `aggregate` must be l4 or all")),
        };
        let kappa = if f[3].is_empty() {
            None
        } else {
            Some(f[3].parse().map_err(|_| bad("field `kappa`"))?)
        };
        let sd =
            if f[6].is_empty() { None } else { Some(f[6].parse().map_err(|_| bad("field `sd`"))?) };
        let value = ThesisValue { mean: f[5].parse().map_err(|_| bad("field `mean`"))?, sd };
        let key = (
            f[0].to_string(),
            f[1].to_string(),
            f[2].parse().map_err(|_| bad("field `demos`"))?,
            kappa,
            over,
        );
        out.insert(key, value);
    }
    Ok(out)
}

/// Every thesis CSV of `dir` (`configs/tables/thesis/`) in one map; a cell printed in several
/// tables keeps the first file's number (file names in order).
pub fn read_all_thesis_csvs(dir: &Path) -> Result<BTreeMap<CellKey, ThesisValue>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect();
    files.sort();
    let mut all = BTreeMap::new();
    for f in files {
        for (k, v) in read_thesis_csv(&f)? {
            all.entry(k).or_insert(v);
        }
    }
    Ok(all)
}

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
        }
    }
}

/// The per-checkpoint evaluations of one task of an exported run, by iteration.
fn task_evals(results: &Path, cfg: &ExperimentConfig, task: &str) -> Result<Vec<CheckpointEval>> {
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

/// The exported runs found under `results/grid/<scale>/`, read once.
pub struct Results {
    root: PathBuf,
    cache: BTreeMap<(Scale, String), Option<(ExperimentConfig, PathBuf)>>,
}

impl Results {
    /// Runs under `root` (`results/grid`).
    pub fn new(root: &Path) -> Self {
        Self { root: root.to_path_buf(), cache: BTreeMap::new() }
    }

    fn run(&mut self, scale: Scale, name: &str) -> Result<Option<(ExperimentConfig, PathBuf)>> {
        let key = (scale, name.to_string());
        if let Some(hit) = self.cache.get(&key) {
            return Ok(hit.clone());
        }
        let dir = self.root.join(scale.label()).join(name);
        let found = if dir.join("config.yaml").exists() {
            Some((ExperimentConfig::from_yaml_file(&dir.join("config.yaml"))?, dir))
        } else {
            None
        };
        self.cache.insert(key, found.clone());
        Ok(found)
    }

    /// The resolved config of `run` at `scale`, if that run is exported.
    pub fn config_at(&mut self, scale: Scale, run: &RunKey) -> Result<Option<ExperimentConfig>> {
        Ok(self.run(scale, &run.name(scale))?.map(|(cfg, _)| cfg))
    }

    /// Whether any exported run at any scale trained `model`.
    pub fn has_model(&mut self, model: &str) -> Result<bool> {
        for scale in SCALES {
            let Ok(listing) = std::fs::read_dir(self.root.join(scale.label())) else {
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

    /// The checkpoint evaluations of `task` in `run` at `scale` that `over` pools (the last
    /// `eval.last` of them, or all), oldest first; None if that run exported no scores.
    pub fn evals_at(
        &mut self,
        scale: Scale,
        run: &RunKey,
        task: &str,
        over: Over,
    ) -> Result<Option<Vec<CheckpointEval>>> {
        let Some((cfg, dir)) = self.run(scale, &run.name(scale))? else { return Ok(None) };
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

    /// The aggregate of `task` in `run` at `scale`, if that run exported its scores.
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
        let Some((cfg, dir)) = self.run(scale, &run.name(scale))? else { return Ok(None) };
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
            match task {
                Some(t) => {
                    if let Some(a) = self.aggregate_at(scale, run, t, over)? {
                        return Ok(Some(Ours::task(&a, scale)));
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
                        if let Some(a) = self.aggregate_at(scale, &key, t, over)? {
                            per_task.push(a);
                        }
                    }
                    if !per_task.is_empty() {
                        return Ok(Some(Ours::across(&per_task, scale)));
                    }
                }
            }
        }
        Ok(None)
    }
}

/// One rendered row.
#[derive(Debug, Clone)]
pub struct Row {
    /// Model.
    pub model: String,
    /// `single-task` or `multi-task`.
    pub training: String,
    /// Task, or `all` across tasks.
    pub task: String,
    /// Demos per task.
    pub demos: usize,
    /// κ of a multi-task cell.
    pub kappa: Option<u64>,
    /// Aggregate.
    pub over: Over,
    /// Ours.
    pub ours: Option<Ours>,
    /// The thesis's.
    pub thesis: Option<ThesisValue>,
}

/// The rows of a success-rate table: every cell of the thesis's table.
pub fn table_rows(spec: &TableSpec, tables_dir: &Path, results: &mut Results) -> Result<Vec<Row>> {
    let thesis = match &spec.thesis {
        Some(f) => read_thesis_csv(&tables_dir.join(f))?,
        None => BTreeMap::new(),
    };
    let mut families: Vec<(Option<u64>, Family)> = Vec::new();
    if spec.single_task {
        families.push((None, Family::SingleTask { task: String::new() }));
    }
    families.extend(spec.kappa.iter().map(|&k| (Some(k), Family::MultiTask { kappa: k })));
    let tasks: Vec<Option<&str>> = if spec.per_task {
        spec.tasks.iter().map(|t| Some(t.as_str())).collect()
    } else {
        vec![None]
    };
    // Models a scale trained beside the table's own (`extra_models`) get rows too.
    let mut models = spec.models.clone();
    for m in tptf_runner::config::MODEL_NAMES {
        if !models.iter().any(|x| x == m) && results.has_model(m)? {
            models.push(m.to_string());
        }
    }
    let mut rows = Vec::new();
    for model in &models {
        for (kappa, family) in &families {
            for task in &tasks {
                for &demos in &spec.demos {
                    for &over in &spec.aggregates {
                        let family = match (family, task) {
                            (Family::SingleTask { .. }, Some(t)) => {
                                Family::SingleTask { task: t.to_string() }
                            }
                            (f, _) => f.clone(),
                        };
                        let key = RunKey { model: model.clone(), family, demos };
                        let ours = results.cell(&key, *task, over)?;
                        let task_name = task.unwrap_or("all").to_string();
                        let thesis = thesis
                            .get(&(model.clone(), task_name.clone(), demos, *kappa, over))
                            .copied();
                        rows.push(Row {
                            model: model.clone(),
                            training: if kappa.is_some() { "multi-task" } else { "single-task" }
                                .into(),
                            task: task_name,
                            demos,
                            kappa: *kappa,
                            over,
                            ours,
                            thesis,
                        });
                    }
                }
            }
        }
    }
    Ok(rows)
}

fn ours_text(o: &Option<Ours>) -> (String, String, String, String) {
    match o {
        Some(o) => (
            format!("{:.1} ({:.1})", o.mean, o.sd_thesis),
            format!("[{:.1}, {:.1}]", o.interval.0, o.interval.1),
            if o.tasks > 1 {
                format!("{} ({} tasks)", o.episodes, o.tasks)
            } else {
                o.episodes.to_string()
            },
            o.scale.label().to_string(),
        ),
        None => ("missing".into(), "-".into(), "-".into(), "-".into()),
    }
}

fn thesis_text(t: &Option<ThesisValue>) -> String {
    match t {
        Some(ThesisValue { mean, sd: Some(sd) }) => format!("{mean:.1} ({sd:.1})"),
        Some(ThesisValue { mean, sd: None }) => format!("{mean:.1}"),
        None => "-".into(),
    }
}

/// The three renderings (Markdown, CSV, LaTeX) of a success-rate table.
pub fn render(spec: &TableSpec, rows: &[Row]) -> (String, String, String) {
    let head = [
        "model",
        "training",
        "task",
        "demos",
        "κ",
        "over",
        "ours: mean (SD)",
        "95% CI",
        "episodes",
        "scale",
        "thesis: mean (SD)",
    ];
    let have = rows.iter().filter(|r| r.ours.is_some()).count();
    let mut md = format!(
        "# Table {}: {}\n\nOurs: mean (SD, the thesis's convention: the mean of the per-checkpoint SDs) \
         of the total reward in percent, its 95% interval and episode count, and the scale of \
         the run; \"thesis\" is the thesis's own number. {have} of {} cells have a run. \
         Generated by `tptf paper` from `results/grid/`.\n\n| {} |\n|{}|\n",
        spec.table,
        spec.title,
        rows.len(),
        head.join(" | "),
        head.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    let mut csv = String::from(
        "model,training,task,demos,kappa,aggregate,ours_mean,ours_sd_thesis,ours_ci_low,ours_ci_high,episodes,tasks,scale,thesis_mean,thesis_sd\n",
    );
    let mut tex = format!(
        "% Table {} ({}): generated by `tptf paper`; ours beside the thesis's numbers.\n\
         \\begin{{tabular}}{{lllrrlllrll}}\n\\hline\nmodel & training & task & demos & $\\kappa$ & over & ours & 95\\% CI & episodes & scale & thesis \\\\\n\\hline\n",
        spec.table, spec.title
    );
    for r in rows {
        let (o, ci, n, scale) = ours_text(&r.ours);
        let kappa = r.kappa.map_or("-".to_string(), |k| k.to_string());
        let th = thesis_text(&r.thesis);
        md.push_str(&format!(
            "| {} | {} | {} | {} | {kappa} | {} | {o} | {ci} | {n} | {scale} | {th} |\n",
            r.model,
            r.training,
            r.task,
            r.demos,
            r.over.label()
        ));
        let num = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.4}"));
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.model,
            r.training,
            r.task,
            r.demos,
            r.kappa.map_or(String::new(), |k| k.to_string()),
            r.over.label(),
            num(r.ours.as_ref().map(|o| o.mean)),
            num(r.ours.as_ref().map(|o| o.sd_thesis)),
            num(r.ours.as_ref().map(|o| o.interval.0)),
            num(r.ours.as_ref().map(|o| o.interval.1)),
            r.ours.as_ref().map_or(String::new(), |o| o.episodes.to_string()),
            r.ours.as_ref().map_or(String::new(), |o| o.tasks.to_string()),
            r.ours.as_ref().map_or(String::new(), |o| o.scale.label().to_string()),
            num(r.thesis.map(|t| t.mean)),
            num(r.thesis.and_then(|t| t.sd)),
        ));
        tex.push_str(&format!(
            "{} & {} & {} & {} & {kappa} & {} & {o} & {} & {n} & {scale} & {th} \\\\\n",
            r.model,
            r.training,
            r.task,
            r.demos,
            r.over.label(),
            ci.replace('[', "$[").replace(']', "]$")
        ));
    }
    tex.push_str("\\hline\n\\end{tabular}\n");
    (md, csv, tex)
}

/// The newest complexity report (`tptf complexity --out`) in `dir` with its path.
fn complexity_report(dir: &Path) -> Result<Option<(PathBuf, serde_json::Value)>> {
    let Ok(listing) = std::fs::read_dir(dir) else { return Ok(None) };
    let mut files: Vec<PathBuf> = listing
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    let Some(file) = files.pop() else { return Ok(None) };
    let text =
        std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
    let report: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", file.display()))?;
    Ok(Some((file, report)))
}

/// Table 4.3's columns: name, the path of our number in a report's model entry, the key of the
/// thesis's number in its `thesis_table_4_3`.
const COMPLEXITY_COLUMNS: [(&str, &str, &str); 7] = [
    ("forward GFLOPs", "thesis_convention/forward_gflops", "forward_gflops"),
    ("train GFLOPs", "thesis_convention/total_gflops", "total_gflops"),
    ("forward GMACs", "thesis_convention/forward_gmacs", "forward_gmacs"),
    ("train GMACs", "thesis_convention/total_gmacs", "total_gmacs"),
    ("params (M)", "params_m", "params_m"),
    ("memory (MiB)", "memory/mib", "memory_mb"),
    ("size (MiB)", "size_mib", "size_mb"),
];

/// The number at `path` (`a/b`) of a JSON value.
fn json_number(v: &serde_json::Value, path: &str) -> Option<f64> {
    path.split('/').fold(v.clone(), |v, k| v[k].clone()).as_f64()
}

/// A model's size and cost for the model-size figure (Table 4.4): ours as counted in the newest
/// complexity report (paper-size models) and the thesis's Table 4.3 row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelSize {
    /// Parameters, millions (ours).
    pub params_m: f64,
    /// Forward GFLOPs under the thesis's convention (ours).
    pub forward_gflops: f64,
    /// The thesis's parameters, millions.
    pub thesis_params_m: f64,
    /// The thesis's forward GFLOPs.
    pub thesis_forward_gflops: f64,
}

/// Every model's [`ModelSize`] from the newest complexity report in `dir` (empty without one).
pub fn model_sizes(dir: &Path) -> Result<BTreeMap<String, ModelSize>> {
    let Some((_, report)) = complexity_report(dir)? else { return Ok(BTreeMap::new()) };
    let mut out = BTreeMap::new();
    for m in report["models"].as_array().into_iter().flatten() {
        let th = &m["thesis_table_4_3"];
        let size = (|| {
            Some(ModelSize {
                params_m: json_number(m, "params_m")?,
                forward_gflops: json_number(m, "thesis_convention/forward_gflops")?,
                thesis_params_m: json_number(th, "params_m")?,
                thesis_forward_gflops: json_number(th, "forward_gflops")?,
            })
        })();
        if let (Some(name), Some(size)) = (m["model"].as_str(), size) {
            out.insert(name.to_string(), size);
        }
    }
    Ok(out)
}

/// Table 4.3 as bars (`paper/figures/table-4.3.{svg,png}`): per column, ours beside the
/// thesis's for every model (None when there is no report).
pub fn complexity_figure(dir: &Path) -> Result<Option<crate::plot::Figure>> {
    let Some((file, report)) = complexity_report(dir)? else { return Ok(None) };
    let models: Vec<&serde_json::Value> =
        report["models"].as_array().into_iter().flatten().collect();
    let names: Vec<String> =
        models.iter().map(|m| m["model"].as_str().unwrap_or("?").to_string()).collect();
    let panels = [0usize, 1, 4, 5]
        .iter()
        .map(|&c| {
            let (name, ours, thesis) = COMPLEXITY_COLUMNS[c];
            let bars =
                |label: &str, f: &dyn Fn(&serde_json::Value) -> Option<f64>| crate::plot::Bars {
                    label: label.into(),
                    values: models.iter().map(|m| f(m)).collect(),
                };
            (
                name.to_string(),
                vec![
                    bars("ours", &|m| json_number(m, ours)),
                    bars("thesis", &|m| json_number(&m["thesis_table_4_3"], thesis)),
                ],
            )
        })
        .collect::<Vec<_>>();
    let title = format!(
        "Table 4.3: complexity per model, ours (counted under the thesis's convention; {}) and the thesis's",
        file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
    );
    Ok(Some(crate::plot::bars_figure(&title, &names, &panels, 2)?))
}

/// Table 4.3 from the newest complexity report in `dir`: Markdown, CSV and LaTeX (None when
/// there is no report).
pub fn render_complexity(dir: &Path) -> Result<Option<(String, String, String)>> {
    let Some((file, report)) = complexity_report(dir)? else { return Ok(None) };
    let p = &report["provenance"];
    let mut md = format!(
        "# Table 4.3: complexity of the models\n\nOurs (counted under the thesis's convention; \
         memory: {}) beside the thesis's number, from `{}` (commit {}, {}). The true cost of a \
         training step is in that report's `true_step`.\n\n| model | {} |\n|---|{}|\n",
        report["models"][0]["memory"]["method"].as_str().unwrap_or("see the report"),
        file.display(),
        p["commit"].as_str().unwrap_or("?"),
        p["cpu"].as_str().unwrap_or("?"),
        COMPLEXITY_COLUMNS
            .iter()
            .map(|c| format!("{} ours / thesis", c.0))
            .collect::<Vec<_>>()
            .join(" | "),
        COMPLEXITY_COLUMNS.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    let mut csv = String::from("model");
    for c in &COMPLEXITY_COLUMNS {
        csv.push_str(&format!(",{0} (ours),{0} (thesis)", c.0));
    }
    csv.push('\n');
    let mut tex = String::from("% Table 4.3: generated by `tptf paper`.\n\\begin{tabular}{l");
    tex.push_str(&"r".repeat(COMPLEXITY_COLUMNS.len()));
    tex.push_str("}\n\\hline\nmodel");
    for c in &COMPLEXITY_COLUMNS {
        tex.push_str(&format!(" & {}", c.0));
    }
    tex.push_str(" \\\\\n\\hline\n");
    for m in report["models"].as_array().into_iter().flatten() {
        let name = m["model"].as_str().unwrap_or("?");
        let th = &m["thesis_table_4_3"];
        let fmt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
        let cells: Vec<(String, String)> = COMPLEXITY_COLUMNS
            .iter()
            .map(|c| (fmt(json_number(m, c.1)), fmt(json_number(th, c.2))))
            .collect();
        md.push_str(&format!(
            "| {name} | {} |\n",
            cells.iter().map(|(o, t)| format!("{o} / {t}")).collect::<Vec<_>>().join(" | ")
        ));
        csv.push_str(name);
        tex.push_str(name);
        for (o, t) in &cells {
            csv.push_str(&format!(",{o},{t}"));
            tex.push_str(&format!(" & {o} ({t})"));
        }
        csv.push('\n');
        tex.push_str(" \\\\\n");
    }
    tex.push_str("\\hline\n\\end{tabular}\n");
    Ok(Some((md, csv, tex)))
}

/// The figures of a success-rate table, as `(file stem, figure)` under `paper/figures/`:
/// a single-task table with several demo counts as success against demonstrations (log axis),
/// one panel per task (Table 4.1 as curves); a multi-task table with several κ as success
/// against κ (log axis), one panel per task and one figure per demo count, or, across tasks,
/// one panel per demo count (Table 4.2's ablation). Each model is a solid line of our numbers
/// (95% intervals as error bars; the label names the scales behind them) and a thin line with
/// hollow markers of the thesis's. Other tables get no figure.
pub fn table_figures(
    spec: &TableSpec,
    rows: &[Row],
    sizes: &BTreeMap<String, ModelSize>,
) -> Result<Vec<(String, crate::plot::Figure)>> {
    let mut figures = table_figure_panels(spec, rows);
    figures.extend(size_figure_panels(spec, rows, sizes));
    figures
        .into_iter()
        .map(|(file, title, panels)| {
            let cols = if panels.len() > 4 { 3 } else { panels.len().min(2) };
            Ok((file, crate::plot::panels_figure(&title, &panels, cols)?))
        })
        .collect()
}

/// The model-size figure of a table whose rows compare models at one demo count across
/// trainings (Table 4.4): success against parameters and against forward GFLOPs, one panel
/// per aggregate and axis, one series per training (single-task, each κ), a point per model.
/// The thesis's points sit at the thesis's Table 4.3 sizes; ours only for paper-scale cells,
/// at our counted sizes (a reduced scale trains smaller models than the ones counted).
pub fn size_figure_panels(
    spec: &TableSpec,
    rows: &[Row],
    sizes: &BTreeMap<String, ModelSize>,
) -> Vec<(String, String, Vec<crate::plot::Panel>)> {
    use crate::plot::{Panel, Point, Series};
    if !spec.single_task || spec.kappa.is_empty() || spec.per_task || sizes.is_empty() {
        return Vec::new();
    }
    let trainings: Vec<Option<u64>> =
        std::iter::once(None).chain(spec.kappa.iter().map(|&k| Some(k))).collect();
    let mut panels = Vec::new();
    for &over in &spec.aggregates {
        for (axis, ours_x, thesis_x) in [
            (
                "parameters (M)",
                (|s: &ModelSize| s.params_m) as fn(&ModelSize) -> f64,
                (|s: &ModelSize| s.thesis_params_m) as fn(&ModelSize) -> f64,
            ),
            (
                "forward GFLOPs",
                |s: &ModelSize| s.forward_gflops,
                |s: &ModelSize| s.thesis_forward_gflops,
            ),
        ] {
            let mut series = Vec::new();
            for (k, kappa) in trainings.iter().enumerate() {
                let name = kappa.map_or("single-task".to_string(), |k| format!("multi-task κ={k}"));
                let of =
                    |r: &&Row| r.kappa == *kappa && r.over == over && sizes.contains_key(&r.model);
                let mut ours: Vec<Point> = rows
                    .iter()
                    .filter(of)
                    .filter_map(|r| {
                        let o = r.ours.as_ref().filter(|o| o.scale == Scale::Paper)?;
                        Some(Point {
                            x: ours_x(&sizes[&r.model]),
                            y: o.mean,
                            interval: Some(o.interval),
                        })
                    })
                    .collect();
                let mut thesis: Vec<Point> = rows
                    .iter()
                    .filter(of)
                    .filter_map(|r| {
                        r.thesis.map(|t| Point {
                            x: thesis_x(&sizes[&r.model]),
                            y: t.mean,
                            interval: None,
                        })
                    })
                    .collect();
                for (points, reference, label) in [
                    (&mut ours, false, format!("{name} (paper scale)")),
                    (&mut thesis, true, format!("{name} (thesis)")),
                ] {
                    points.sort_by(|a, b| a.x.total_cmp(&b.x));
                    if !points.is_empty() {
                        series.push(Series { label, colour: k, reference, points: points.clone() });
                    }
                }
            }
            // The model at each of the thesis's sizes, staggered so that close ones stay legible.
            let mut at: Vec<(f64, &String)> = sizes.iter().map(|(m, s)| (thesis_x(s), m)).collect();
            at.sort_by(|a, b| a.0.total_cmp(&b.0));
            let notes = at
                .iter()
                .enumerate()
                .map(|(i, (x, m))| (*x, 34.0 + 5.0 * (i % 2) as f64, m.to_string()))
                .collect();
            panels.push(Panel {
                title: format!("{} ({})", axis, over.label()),
                x_desc: axis.into(),
                y_desc: format!("success across tasks, {} (%)", over.label()),
                log_x: true,
                reference_y: None,
                series,
                notes,
            });
        }
    }
    let title =
        format!("Table {}: success against model size (the thesis's Table 4.3 sizes)", spec.table);
    vec![(format!("table-{}-size.svg", spec.table.to_lowercase()), title, panels)]
}

/// What [`table_figures`] draws: per figure its file name, title and panels.
pub fn table_figure_panels(
    spec: &TableSpec,
    rows: &[Row],
) -> Vec<(String, String, Vec<crate::plot::Panel>)> {
    use crate::plot::{model_colour, Panel, Point, Series};
    let id = spec.table.to_lowercase();
    let by_kappa = !spec.single_task && spec.kappa.len() > 1;
    let by_demos = spec.kappa.is_empty() && spec.demos.len() > 1;
    if !by_kappa && !by_demos {
        return Vec::new();
    }
    let x_of = |r: &Row| if by_kappa { r.kappa.unwrap_or(1) as f64 } else { r.demos as f64 };
    // Figures, then panels, in the order of the rows.
    type Panels<'r> = Vec<(String, Vec<&'r Row>)>;
    let mut figures: Vec<(String, String, Panels)> = Vec::new();
    for r in rows {
        let (file, title, panel) = if by_kappa && spec.per_task {
            (
                format!("table-{id}-kappa-{}demos.svg", r.demos),
                format!("Table {}, {} demos: success against κ", spec.table, r.demos),
                r.task.clone(),
            )
        } else if by_kappa {
            let file = format!("table-{id}-kappa.svg");
            (file, format!("Table {}: success against κ", spec.table), format!("{} demos", r.demos))
        } else {
            let title = format!("Table {}: success against demonstrations", spec.table);
            (format!("table-{id}-demos.svg"), title, r.task.clone())
        };
        let at = match figures.iter().position(|f| f.0 == file) {
            Some(i) => i,
            None => {
                figures.push((file, title, Vec::new()));
                figures.len() - 1
            }
        };
        let panels = &mut figures[at].2;
        match panels.iter_mut().find(|p| p.0 == panel) {
            Some(p) => p.1.push(r),
            None => panels.push((panel, vec![r])),
        }
    }
    let mut out = Vec::new();
    for (file, title, panels) in figures {
        let panels: Vec<Panel> = panels
            .into_iter()
            .map(|(name, rows)| {
                let mut models: Vec<&str> = Vec::new();
                for r in &rows {
                    if !models.contains(&r.model.as_str()) {
                        models.push(&r.model);
                    }
                }
                let mut series = Vec::new();
                for m in models {
                    let of: Vec<&&Row> = rows.iter().filter(|r| r.model == m).collect();
                    let ours: Vec<Point> = of
                        .iter()
                        .filter_map(|r| {
                            r.ours.as_ref().map(|o| Point {
                                x: x_of(r),
                                y: o.mean,
                                interval: Some(o.interval),
                            })
                        })
                        .collect();
                    let mut scales: Vec<&str> = of
                        .iter()
                        .filter_map(|r| r.ours.as_ref().map(|o| o.scale.label()))
                        .collect();
                    scales.sort_unstable();
                    scales.dedup();
                    if !ours.is_empty() {
                        series.push(Series {
                            label: format!("{m} ({} scale)", scales.join("/")),
                            colour: model_colour(m),
                            reference: false,
                            points: ours,
                        });
                    }
                    let thesis: Vec<Point> = of
                        .iter()
                        .filter_map(|r| {
                            r.thesis.map(|t| Point { x: x_of(r), y: t.mean, interval: None })
                        })
                        .collect();
                    if !thesis.is_empty() {
                        series.push(Series {
                            label: format!("{m} (thesis)"),
                            colour: model_colour(m),
                            reference: true,
                            points: thesis,
                        });
                    }
                }
                Panel {
                    title: name,
                    x_desc: if by_kappa { "κ".into() } else { "demonstrations per task".into() },
                    y_desc: format!("success, {} (%)", rows[0].over.label()),
                    log_x: true,
                    reference_y: None,
                    series,
                    notes: Vec::new(),
                }
            })
            .collect();
        out.push((file, title, panels));
    }
    out
}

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
