//! Experiment configs (`configs/{smoke,cpu,paper}/*.yaml`): one task (or, for a multi-task
//! run, a list of tasks and κ), one model, how many demonstrations to generate and train on, the
//! training schedule and the evaluation.
//!
//! The protocol follows docs/benchmark.md §10–§11 (thesis §4.1): train seeds even and test
//! seeds odd, only successful demonstrations kept, one sample per iteration drawn from
//! `n_demos` episodes chosen with the run's seed, a checkpoint every `interval` iterations,
//! each checkpoint scored by the mean total reward over held-out test episodes.
//!
//! # The model, by name
//!
//! An experiment file names its model instead of repeating it, and may override fields:
//!
//! ```yaml
//! model:
//!   name: transporter   # configs/models/transporter.yaml
//!   base_width: 32      # overrides, merged into that file (mappings field by field)
//! ```
//!
//! `models/<name>.yaml` is looked up in the experiment file's directory and then in each parent
//! directory (so `configs/cpu/x.yaml` finds `configs/models/`). The resolved config, with the
//! whole model inline under `kind`, is what a run directory keeps as `config.yaml`; a file whose
//! `model` has `kind` instead of `name` is read as such a resolved config.
//!
//! # Multi-task runs
//!
//! Instead of `task`, a multi-task experiment (thesis §3.5) has
//!
//! ```yaml
//! multi_task:
//!   tasks: [block-insertion, towers-of-hanoi]   # default: all ten
//!   kappa: 1                                    # demonstrations per block of Algorithm 1
//! ```
//!
//! and every `data` and `train.n_demos` count is per task: each task has its own datasets,
//! demonstration subset and test seeds ([`tptf_core::sampler`] for how the iterations are
//! spread over the tasks).

use crate::config::ModelConfig;
use crate::error::{bail, Context, Result, RunError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tptf_core::model::PickPlaceModel;
use tptf_core::precision::Precision;
use tptf_episode::tasks::{is_task, TASKS};
use tptf_episode::Split;

/// Where a run's tensors live (`device:` in a config, `--device` on the command line).
///
/// A checkpoint written on one device loads on any other, and CPU and CUDA runs write the same
/// files. On the CPU a seeded run is bit-reproducible (for a given torch thread count); on CUDA
/// it is not (cuDNN picks algorithms, and some backward kernels accumulate with atomics in a
/// varying order), so two CUDA runs of one config agree only to rounding.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum DeviceChoice {
    /// The CPU.
    #[default]
    Cpu,
    /// The first CUDA GPU; an error when there is none.
    Cuda,
    /// The first CUDA GPU when there is one, else the CPU.
    Auto,
}

impl DeviceChoice {
    /// The name of the choice in configs and on the command line (`cpu`, `cuda`, `auto`).
    pub fn name(self) -> &'static str {
        match self {
            DeviceChoice::Cpu => "cpu",
            DeviceChoice::Cuda => "cuda",
            DeviceChoice::Auto => "auto",
        }
    }

    /// The device this choice means on this machine.
    pub fn resolve(self) -> Result<tch::Device> {
        Ok(match self {
            DeviceChoice::Cpu => tch::Device::Cpu,
            DeviceChoice::Cuda if !tch::Cuda::is_available() => {
                bail!("device cuda: CUDA is not available on this machine (use cpu or auto)")
            }
            DeviceChoice::Cuda => tch::Device::Cuda(0),
            DeviceChoice::Auto => tch::Device::cuda_if_available(),
        })
    }

    fn is_cpu(&self) -> bool {
        *self == DeviceChoice::Cpu
    }
}

/// What a run's numbers may be compared with: a label stored with every result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scale {
    /// A few iterations and episodes: checks that the pipeline runs (CI).
    Smoke,
    /// Reduced model and schedule that finish on a 2-core CPU.
    Cpu,
    /// The thesis's protocol (40k iterations, paper-size models; GPU).
    Paper,
}

impl Scale {
    /// The label in files and names (`smoke`, `cpu`, `paper`), as serde writes it.
    pub fn label(self) -> &'static str {
        match self {
            Scale::Smoke => "smoke",
            Scale::Cpu => "cpu",
            Scale::Paper => "paper",
        }
    }
}

/// One experiment: demonstrations, training and evaluation of one model on one task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Run name: the run directory is `<runs_dir>/<name>`.
    pub name: String,
    /// Ravens task of a single-task run (exactly one of `task` and `multi_task`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<String>,
    /// A multi-task run: its tasks and κ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multi_task: Option<MultiTaskConfig>,
    /// What the results may be compared with.
    pub scale: Scale,
    /// Directory holding the runs.
    #[serde(default = "default_runs_dir")]
    pub runs_dir: PathBuf,
    /// Simulator worker processes for demonstrations and evaluation.
    pub workers: usize,
    /// Demonstrations.
    pub data: DataConfig,
    /// The model (any kind the shared crate supports).
    pub model: ModelConfig,
    /// Training schedule.
    pub train: TrainConfig,
    /// Evaluation.
    pub eval: EvalConfig,
    /// Where training and evaluation run (default cpu; `--device` overrides it).
    #[serde(default, skip_serializing_if = "DeviceChoice::is_cpu")]
    pub device: DeviceChoice,
    /// The dtype of the convolutions and linear layers in training and evaluation: `fp32`
    /// (default, the thesis's) or `bf16` over fp32 master weights ([`tptf_core::precision`];
    /// `--precision` overrides it). Fast where the processor has bf16 units (AVX512-BF16, AMX,
    /// CUDA); elsewhere it runs, slower, and says so.
    #[serde(default, skip_serializing_if = "is_fp32")]
    pub precision: Precision,
}

/// A precision choice of the command line (`--precision fp32|bf16`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum PrecisionArg {
    /// Everything in fp32.
    Fp32,
    /// Convolutions and linear layers in bfloat16 over fp32 master weights.
    Bf16,
}

impl From<PrecisionArg> for Precision {
    fn from(p: PrecisionArg) -> Self {
        match p {
            PrecisionArg::Fp32 => Precision::Fp32,
            PrecisionArg::Bf16 => Precision::Bf16,
        }
    }
}

fn is_fp32(p: &Precision) -> bool {
    *p == Precision::Fp32
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

fn one() -> usize {
    1
}

/// The tasks of a multi-task run and the sampler's block size (thesis §3.5, Algorithm 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MultiTaskConfig {
    /// The tasks, in the order their demonstration subsets are drawn (default: all ten).
    #[serde(default = "all_tasks")]
    pub tasks: Vec<String>,
    /// κ: demonstrations of one task trained on before switching (1, 10, 100 in the thesis).
    pub kappa: u64,
}

fn all_tasks() -> Vec<String> {
    TASKS.iter().map(|t| t.to_string()).collect()
}

/// Where the demonstrations live and how many to generate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    /// Dataset root: episodes go to `<root>/<task>-<split>/`.
    pub root: PathBuf,
    /// Successful train-split episodes to generate (even seeds), per task.
    pub train_episodes: usize,
    /// Successful test-split episodes to generate (odd seeds), per task; their seeds are the
    /// evaluation scenes (docs/benchmark.md §11).
    pub test_episodes: usize,
    /// Also store the three raw camera images per step (about 6 MB per step before compression).
    #[serde(default)]
    pub raw_images: bool,
}

/// The training schedule (docs/benchmark.md §10.3, §12.7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Episodes the run samples from (per task), drawn without replacement with `seed` (1, 10,
    /// 100, 1000 in the thesis).
    pub n_demos: usize,
    /// Training iterations (one sample each; 40 000 in the thesis).
    pub iterations: u64,
    /// A checkpoint every `interval` iterations (1 000 in the thesis), and at the end.
    pub interval: u64,
    /// Adam learning rate (1e-4 in the original).
    pub learning_rate: f64,
    /// Run seed: the demo subset, the samples, the augmentation and the initial weights.
    pub seed: u64,
    /// SE(2) augmentation of every sample (docs/benchmark.md §12.2).
    pub augment: bool,
    /// Samples per iteration (default 1, the original's); the step follows their mean loss,
    /// computed in one batched forward and backward pass.
    /// `iterations` and `interval` count steps, so a run of batch B sees B times the samples.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub batch_size: usize,
}

/// Evaluation of the checkpoints (docs/benchmark.md §11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalConfig {
    /// Test episodes per checkpoint: the first seeds of the test dataset.
    pub episodes: usize,
    /// Checkpoints aggregated as "L4" (the last four in the thesis).
    #[serde(default = "default_last")]
    pub last: usize,
}

fn default_runs_dir() -> PathBuf {
    PathBuf::from("runs")
}

fn default_last() -> usize {
    4
}

impl ExperimentConfig {
    /// Checks every field; errors name it.
    pub fn validate(&self) -> Result<()> {
        let field = |name: &str, reason: String| -> Result<()> {
            bail!("invalid config field `{name}`: {reason}")
        };
        if self.name.is_empty() || self.name.contains('/') || self.name.starts_with('.') {
            field("name", format!("must be a plain directory name, got {:?}", self.name))?;
        }
        let unknown = |task: &str| format!("unknown task {task:?}; valid: {}", TASKS.join(", "));
        match (&self.task, &self.multi_task) {
            (Some(task), None) if !is_task(task) => field("task", unknown(task))?,
            (Some(_), None) => {}
            (None, Some(m)) => {
                if m.tasks.is_empty() {
                    field("multi_task.tasks", "must name at least one task".into())?;
                }
                for (i, task) in m.tasks.iter().enumerate() {
                    if !is_task(task) {
                        field(&format!("multi_task.tasks[{i}]"), unknown(task))?;
                    }
                    if m.tasks[..i].contains(task) {
                        field(
                            &format!("multi_task.tasks[{i}]"),
                            format!("{task:?} is listed twice"),
                        )?;
                    }
                }
                if m.kappa == 0 {
                    field("multi_task.kappa", "must be >= 1".into())?;
                }
            }
            (Some(_), Some(_)) => field(
                "task",
                "a config has either `task` (single-task) or `multi_task`, not both".into(),
            )?,
            (None, None) => {
                field("task", "missing: name a task, or give `multi_task: {tasks, kappa}`".into())?
            }
        }
        if self.workers == 0 {
            field("workers", "must be >= 1".into())?;
        }
        self.model.validate().context("invalid config field `model`")?;
        let (d, t, e) = (&self.data, &self.train, &self.eval);
        if d.train_episodes == 0 {
            field("data.train_episodes", "must be >= 1".into())?;
        }
        if d.test_episodes == 0 {
            field("data.test_episodes", "must be >= 1 (the evaluation's episodes)".into())?;
        }
        if t.n_demos == 0 || t.n_demos > d.train_episodes {
            field(
                "train.n_demos",
                format!(
                    "must be in 1..={} (data.train_episodes), got {}",
                    d.train_episodes, t.n_demos
                ),
            )?;
        }
        if t.iterations == 0 {
            field("train.iterations", "must be >= 1".into())?;
        }
        if t.batch_size == 0 {
            field("train.batch_size", "must be >= 1".into())?;
        }
        if t.interval == 0 || t.interval > t.iterations || !t.iterations.is_multiple_of(t.interval)
        {
            field(
                "train.interval",
                format!(
                    "must divide train.iterations ({}) into whole checkpoints, got {}",
                    t.iterations, t.interval
                ),
            )?;
        }
        if !(t.learning_rate.is_finite() && t.learning_rate > 0.0) {
            field("train.learning_rate", format!("must be > 0, got {}", t.learning_rate))?;
        }
        if e.episodes == 0 || e.episodes > d.test_episodes {
            field(
                "eval.episodes",
                format!(
                    "must be in 1..={} (data.test_episodes), got {}",
                    d.test_episodes, e.episodes
                ),
            )?;
        }
        if e.last == 0 {
            field("eval.last", "must be >= 1".into())?;
        }
        Ok(())
    }

    /// Parses, resolves (see the module docs) and validates an experiment file; errors name the
    /// file and the field.
    pub fn from_yaml_file(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let value: serde_yaml::Value =
            serde_yaml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        // Model references resolve from the file's own folder, whatever the working directory
        // (`configs/cpu/quickstart.yaml` finds `configs/models/` from inside `configs/cpu/`).
        let canonical = path
            .canonicalize()
            .with_context(|| format!("resolving the folder of {}", path.display()))?;
        let dir = canonical.parent().unwrap_or(Path::new("/"));
        Self::from_value(value, dir, &path.display().to_string())
    }

    /// [`ExperimentConfig::from_yaml_file`] for a config built in memory: `models/<name>.yaml`
    /// is looked up from `dir` upwards; errors name `origin`.
    pub fn from_value(mut value: serde_yaml::Value, dir: &Path, origin: &str) -> Result<Self> {
        if let Some(model) = value.get_mut("model") {
            resolve_model(dir, model).with_context(|| format!("{origin}: field `model`"))?;
        }
        // Deserialised with its path, so a type error names the field (`train.iterations`).
        let cfg: Self = serde_path_to_error::deserialize(value).map_err(|e| {
            let field = e.path().to_string();
            RunError::invalid(format!("parsing {origin}: field `{field}`: {}", e.into_inner()))
        })?;
        cfg.validate().with_context(|| format!("validating {origin}"))?;
        Ok(cfg)
    }

    /// The resolved config of a run directory (`run/config.yaml`), placed where the directory
    /// is now: `runs_dir` and `name` are taken from `run`'s path, wherever it has moved.
    pub fn from_run_dir(run: &Path) -> Result<Self> {
        let mut cfg = Self::from_yaml_file(&run.join("config.yaml"))?;
        cfg.runs_dir = run.parent().map(Path::to_path_buf).unwrap_or_default();
        if let Some(name) = run.file_name() {
            cfg.name = name.to_string_lossy().into_owned();
        }
        Ok(cfg)
    }

    /// Builds the config's model with fresh weights on its [`DeviceChoice`], libtorch's
    /// generator seeded by the run seed (the only use of that generator in a run).
    pub fn build_model(&self) -> Result<Box<dyn PickPlaceModel>> {
        tch::manual_seed(self.train.seed as i64);
        self.model.build(self.device.resolve()?)
    }

    /// Applies the command line's `--device` and `--precision`, where given.
    pub fn apply_overrides(
        &mut self,
        device: Option<DeviceChoice>,
        precision: Option<PrecisionArg>,
    ) {
        self.device = device.unwrap_or(self.device);
        self.precision = precision.map_or(self.precision, Into::into);
    }

    /// The config's precision, after a warning on stderr where it is bf16 on a CPU without
    /// bf16 units (it runs, emulated and slower than fp32). The warning is printed once per
    /// process: `tptf run` checks for its training and again for its evaluation.
    pub fn check_precision(&self) -> Result<Precision> {
        static WARNED: std::sync::Once = std::sync::Once::new();
        if self.precision == Precision::Bf16
            && self.device.resolve()? == tch::Device::Cpu
            && !crate::provenance::cpu_has_bf16()
        {
            WARNED.call_once(|| {
                eprintln!(
                "warning: precision bf16 on a CPU without AVX512-BF16 or AMX: bf16 products are \
                 emulated here and run slower than fp32"
            )
            });
        }
        Ok(self.precision)
    }

    /// Where `other` trains another model than `self`, as `field: ours -> theirs` lines with
    /// dotted field paths (empty: the same run). What counts is the task or tasks, the data,
    /// the architecture, the schedule, the seed and the precision. Where a run lives is not
    /// what it is (`name`, `runs_dir`, `data.root`: a run directory or the demonstrations may
    /// move), nor where or how long it runs (`device`, `workers`, `train.iterations`, which may
    /// grow), nor how it is evaluated (`eval`).
    pub fn training_differences(&self, other: &Self) -> Vec<String> {
        let identity = |c: &Self| {
            let mut c = c.clone();
            c.name = String::new();
            c.runs_dir = PathBuf::new();
            c.data.root = PathBuf::new();
            c.train.iterations = 0;
            c.eval = EvalConfig { episodes: 0, last: 0 };
            c.workers = 0;
            c.device = DeviceChoice::default();
            serde_yaml::to_value(c).unwrap_or(serde_yaml::Value::Null)
        };
        let mut out = Vec::new();
        yaml_differences("", &identity(self), &identity(other), &mut out);
        out
    }

    /// The run directory.
    pub fn run_dir(&self) -> PathBuf {
        self.runs_dir.join(&self.name)
    }

    /// The run's tasks: the one task, or the multi-task list in its order.
    pub fn tasks(&self) -> Vec<String> {
        match (&self.task, &self.multi_task) {
            (_, Some(m)) => m.tasks.clone(),
            (Some(task), None) => vec![task.clone()],
            (None, None) => Vec::new(),
        }
    }

    /// What the run trains on, for titles and messages: the task, or "N tasks, κ = K".
    pub fn task_label(&self) -> String {
        match (&self.task, &self.multi_task) {
            (_, Some(m)) => format!("{} tasks, κ = {}", m.tasks.len(), m.kappa),
            (Some(task), None) => task.clone(),
            (None, None) => String::new(),
        }
    }

    /// The dataset directory of `task`'s `split`.
    pub fn dataset_dir(&self, task: &str, split: Split) -> PathBuf {
        tptf_episode::dataset::dataset_dir(&self.data.root, task, split)
    }
}

/// Replaces a `model: {name: N, ...overrides}` mapping by `models/N.yaml` (found from `dir`
/// upwards) with the overrides merged in; leaves a resolved model (one with `kind`) as it is.
fn resolve_model(dir: &Path, model: &mut serde_yaml::Value) -> Result<()> {
    let serde_yaml::Value::Mapping(fields) = model else {
        bail!("expected a mapping `{{name: <model config>, ...overrides}}`");
    };
    let name_key = serde_yaml::Value::from("name");
    let Some(name) = fields.remove(&name_key) else {
        if fields.contains_key("kind") {
            return Ok(());
        }
        bail!("`model.name` is missing: name a model config of configs/models/");
    };
    let Some(name) = name.as_str() else { bail!("`model.name` must be a string") };
    if fields.contains_key("kind") {
        bail!("`model` has both `name` and `kind`: the kind comes from models/{name}.yaml");
    }
    let candidates: Vec<PathBuf> =
        dir.ancestors().map(|d| d.join("models").join(format!("{name}.yaml"))).collect();
    let file = candidates.iter().find(|f| f.is_file()).with_context(|| {
        let searched: Vec<String> = candidates.iter().map(|f| f.display().to_string()).collect();
        format!("`model.name`: no models/{name}.yaml; searched {}", searched.join(", "))
    })?;
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let mut base: serde_yaml::Value =
        serde_yaml::from_str(&text).with_context(|| format!("parsing {}", file.display()))?;
    merge(&mut base, std::mem::take(model));
    *model = base;
    Ok(())
}

/// Merges `over` into `base`: mappings field by field (recursively), anything else replaced.
pub fn merge(base: &mut serde_yaml::Value, over: serde_yaml::Value) {
    match (base, over) {
        (serde_yaml::Value::Mapping(b), serde_yaml::Value::Mapping(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
}

/// Collects the dotted paths where `a` and `b` differ (a missing field reads `~`).
fn yaml_differences(
    path: &str,
    a: &serde_yaml::Value,
    b: &serde_yaml::Value,
    out: &mut Vec<String>,
) {
    use serde_yaml::Value;
    match (a, b) {
        (Value::Mapping(ma), Value::Mapping(mb)) => {
            let mut keys: Vec<&Value> = ma.keys().collect();
            keys.extend(mb.keys().filter(|k| !ma.contains_key(*k)));
            for k in keys {
                let name = k.as_str().map_or_else(|| format!("{k:?}"), str::to_string);
                let sub = if path.is_empty() { name } else { format!("{path}.{name}") };
                let (x, y) = (ma.get(k).unwrap_or(&Value::Null), mb.get(k).unwrap_or(&Value::Null));
                yaml_differences(&sub, x, y, out);
            }
        }
        _ if a == b => {}
        _ => {
            let show = |v: &Value| serde_yaml::to_string(v).unwrap_or_default().trim().to_string();
            out.push(format!("{path}: {} -> {}", show(a), show(b)));
        }
    }
}
