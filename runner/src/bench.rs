//! The report of `tptf bench` (`results/bench/<machine>/iterations-<scale>.json`, and
//! `results/bench/gpu/iterations.json` from `make gpu-check`): the wall time of one training
//! iteration per model, precision and batch size (one batched forward and backward pass per
//! iteration), measured by [`measure`] (`tptf bench`), and the samples per second of each
//! batch size against batch 1 ([`Report::samples_per_s_vs_batch_1`]);
//! `tptf grid plan` reads a scale's step cost from it, and `tptf paper` renders every report
//! into `paper/speed.md` (`tptf_report::speed`), bf16 against fp32 side by side.

use crate::error::{bail, Context, Result};
use crate::experiment::{DeviceChoice, PrecisionArg};
use crate::grid::{self, ScaleSpec};
use crate::provenance::Provenance;
use crate::provenance::StealMeter;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tptf_core::decode::Labels;
use tptf_core::precision::{autocast, Precision};
use tptf_core::testing::observation;
use tptf_core::train;
use tptf_episode::{write_atomic, Pixel};

/// One model, precision and batch size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Row {
    /// Model name.
    pub model: String,
    /// `fp32` or `bf16`.
    pub precision: String,
    /// Samples per iteration.
    pub batch: usize,
    /// Wall time of each timed iteration, seconds.
    pub seconds: Vec<f64>,
    /// Their median.
    pub median_s: f64,
    /// `batch / median_s`.
    pub samples_per_s: f64,
    /// The share of the machine's CPU time stolen by the hypervisor while the row was timed
    /// ([`crate::provenance::CpuTimes`]); above [`STEAL_WARNING`] the row measured the host's
    /// other guests as much as the model. Absent in reports of older versions.
    #[serde(default)]
    pub steal_fraction: Option<f64>,
}

/// The steal share above which a timing is flagged: `tptf bench` warns, `paper/speed.md`
/// marks the row.
pub const STEAL_WARNING: f64 = 0.05;

/// The report of `tptf bench`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Report {
    /// What was timed.
    pub what: String,
    /// The scale whose model sizes were timed.
    pub scale: String,
    /// Observation rows.
    pub height: i64,
    /// Observation columns.
    pub width: i64,
    /// Whether the CPU has bf16 units (AVX512-BF16 or AMX); bf16 is emulated without them.
    pub cpu_bf16: bool,
    /// Every row measured so far.
    pub rows: Vec<Row>,
    /// Rows not measured, and why.
    pub skipped: Vec<String>,
    /// Where and how.
    pub provenance: Provenance,
}

/// The median of `values` (the mean of the two middle ones for an even count; NaN for none).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

impl Report {
    /// Reads a report, naming the file and the field that does not parse.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read bench report {}", path.display()))?;
        let de = &mut serde_json::Deserializer::from_str(&text);
        serde_path_to_error::deserialize(de)
            .with_context(|| format!("{}: not a `tptf bench` report", path.display()))
    }

    /// The row of `model` in `precision` at `batch`, if measured.
    pub fn row(&self, model: &str, precision: &str, batch: usize) -> Option<&Row> {
        self.rows.iter().find(|r| r.model == model && r.precision == precision && r.batch == batch)
    }

    /// The training samples per second of `row` against its model's in the same precision at
    /// batch 1 (what the batched forward pass buys), if batch 1 was measured.
    pub fn samples_per_s_vs_batch_1(&self, row: &Row) -> Option<f64> {
        let one = self.row(&row.model, &row.precision, 1)?;
        Some(row.samples_per_s / one.samples_per_s)
    }

    /// Prints the rows as a table, with each row's samples per second against batch 1's.
    pub fn print(&self) {
        println!(
            "{:<12} {:>5} {:>6} {:>12} {:>10} {:>8} {:>7}",
            "model", "prec", "batch", "s/iteration", "samples/s", "vs B=1", "stolen"
        );
        for r in &self.rows {
            let stolen =
                r.steal_fraction.map(|f| format!("{:.0}%", 100.0 * f)).unwrap_or("-".into());
            let ratio =
                self.samples_per_s_vs_batch_1(r).map(|x| format!("{x:.2}x")).unwrap_or("-".into());
            println!(
                "{:<12} {:>5} {:>6} {:>12.3} {:>10.2} {:>8} {:>7}",
                r.model, r.precision, r.batch, r.median_s, r.samples_per_s, ratio, stolen
            );
        }
    }
}

/// Every report of `make bench` and `make gpu-check` under `bench_dir` (`results/bench/`):
/// the files `<dir>/iterations*.json`, sorted by path. Nothing when `bench_dir` is absent.
pub fn find_reports(bench_dir: &Path) -> Result<Vec<(PathBuf, Report)>> {
    let mut paths = Vec::new();
    let Ok(dirs) = std::fs::read_dir(bench_dir) else { return Ok(Vec::new()) };
    for dir in dirs {
        let dir = dir.with_context(|| format!("cannot list {}", bench_dir.display()))?.path();
        let Ok(files) = std::fs::read_dir(&dir) else { continue };
        for file in files {
            let path = file.with_context(|| format!("cannot list {}", dir.display()))?.path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            if name.starts_with("iterations") && name.ends_with(".json") {
                paths.push(path);
            }
        }
    }
    paths.sort();
    paths.into_iter().map(|p| Report::read(&p).map(|r| (p, r))).collect()
}

/// What `tptf bench` times (see the module doc).
#[derive(Debug, Clone)]
pub struct Request {
    /// The scale whose model sizes are timed (`configs/grid/<scale>.yaml`).
    pub scale: String,
    /// Models (comma-separated; default all).
    pub models: Vec<String>,
    /// Precisions (comma-separated).
    pub precision: Vec<PrecisionArg>,
    /// Batch sizes (comma-separated).
    pub batch: Vec<usize>,
    /// Timed iterations per row, after one warm-up iteration.
    pub iterations: usize,
    /// Observation height (rows).
    pub height: i64,
    /// Observation width (columns).
    pub width: i64,
    /// Device.
    pub device: DeviceChoice,
    /// Directory holding `grid/` and `models/`.
    pub configs: PathBuf,
    /// The report (JSON), rewritten atomically after every row.
    pub out: PathBuf,
}

/// The model configs the grid trains at `scale`.
fn scale_models(
    configs: &Path,
    scale: &str,
    only: &[String],
) -> Result<Vec<crate::config::ModelConfig>> {
    let path = configs.join("grid").join(format!("{scale}.yaml"));
    let spec = ScaleSpec::from_yaml_file(&path)?;
    let all: Vec<String> = crate::config::MODEL_NAMES.iter().map(|m| m.to_string()).collect();
    let names = if only.is_empty() { &all } else { only };
    names
        .iter()
        .map(|m| {
            grid::model_at_scale(&spec, m, configs)
                .with_context(|| format!("--models: {m} at {}", path.display()))
        })
        .collect()
}

/// Times every row and writes the report.
pub fn measure(args: &Request) -> Result<Report> {
    if args.iterations == 0 || args.batch.contains(&0) {
        bail!("--iterations and every --batch must be >= 1");
    }
    let device = args.device.resolve()?;
    let models = scale_models(&args.configs, &args.scale, &args.models)?;
    let (h, w) = (args.height, args.width);
    let largest = args.batch.iter().copied().max().unwrap_or(1);
    let observations: Vec<tch::Tensor> =
        (0..largest as i64).map(|k| observation(h, w, k).to_device(device)).collect();
    let mut report = Report {
        what: format!(
            "one training iteration (forward, backward, Adam) on synthetic {h}x{w} observations, \
             {} timed after one warm-up; models as the {} grid trains them",
            args.iterations, args.scale
        ),
        scale: args.scale.clone(),
        height: h,
        width: w,
        cpu_bf16: crate::provenance::cpu_has_bf16(),
        rows: Vec::new(),
        skipped: Vec::new(),
        provenance: Provenance::collect(device),
    };
    let emulated_bf16 = device == tch::Device::Cpu && !report.cpu_bf16;
    let total = models.len() * args.precision.len() * args.batch.len();
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "bench [{elapsed_precise}] {bar:30} {pos}/{len} rows (ETA {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    for cfg in &models {
        for &p in &args.precision {
            let precision = Precision::from(p);
            for &b in &args.batch {
                if emulated_bf16 && precision == Precision::Bf16 && b > 1 {
                    // Emulated bf16 is compute-bound: a batch costs about B times batch 1.
                    report.skipped.push(format!(
                        "{} bf16 batch {b}: bf16 is emulated on this CPU (no AVX512-BF16 or \
                         AMX), where a batch's one pass costs about {b} times bf16 batch 1",
                        cfg.name()
                    ));
                    bar.inc(1);
                    continue;
                }
                bar.set_message(format!("{} {} B={b}", cfg.name(), precision.name()));
                tch::manual_seed(0);
                let model = cfg.build(device)?;
                let mut opt = train::adam(model.var_store(), 1e-4)?;
                let labels: Vec<Labels> = (0..b as i64)
                    .map(|k| Labels {
                        pick: Pixel::new(h / 2 - k, w / 2 + k),
                        place: Pixel::new(h / 3 + k, w / 3),
                        rotation: k % model.n_rotations(),
                    })
                    .collect();
                let batch: Vec<(tch::Tensor, &Labels)> =
                    observations.iter().zip(&labels).map(|(o, l)| (o.shallow_clone(), l)).collect();
                let _precision = autocast(precision);
                let mut seconds = Vec::with_capacity(args.iterations);
                // Started after the warm-up iteration, with the timed ones.
                let mut steal = None;
                for i in 0..=args.iterations {
                    if i == 1 {
                        steal = Some(StealMeter::start());
                    }
                    let t = Instant::now();
                    train::train_batch_step(model.as_ref(), &mut opt, &batch)?;
                    if i > 0 {
                        seconds.push(t.elapsed().as_secs_f64());
                    }
                }
                let median_s = median(&seconds);
                let steal_fraction = steal.as_mut().and_then(StealMeter::lap);
                if let Some(f) = steal_fraction.filter(|&f| f > STEAL_WARNING) {
                    bar.suspend(|| {
                        eprintln!(
                            "warning: {} {} batch {b}: {:.0}% of the CPU time was stolen by the \
                             hypervisor while timing; rerun on a quiet host",
                            cfg.name(),
                            precision.name(),
                            100.0 * f
                        )
                    });
                }
                report.rows.push(Row {
                    model: cfg.name().to_string(),
                    precision: precision.name().to_string(),
                    batch: b,
                    seconds,
                    median_s,
                    samples_per_s: b as f64 / median_s,
                    steal_fraction,
                });
                write_atomic(&args.out, serde_json::to_string_pretty(&report)?.as_bytes())?;
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    // Rows skipped after the last measured one are recorded too.
    write_atomic(&args.out, serde_json::to_string_pretty(&report)?.as_bytes())?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bench_report_that_does_not_parse_is_refused_naming_file_and_field() {
        let dir = std::env::temp_dir().join(format!("tptf-bench-report-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("m")).unwrap();
        let path = dir.join("m/iterations-cpu.json");
        std::fs::write(&path, r#"{"what": "x", "scale": 3}"#).unwrap();
        let err = format!("{:#}", find_reports(&dir).unwrap_err());
        assert!(err.contains("iterations-cpu.json") && err.contains("scale"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn samples_per_second_are_compared_with_batch_1_of_the_same_model_and_precision() {
        let row = |model: &str, precision: &str, batch: usize, median_s: f64| Row {
            model: model.into(),
            precision: precision.into(),
            batch,
            seconds: vec![median_s],
            median_s,
            samples_per_s: batch as f64 / median_s,
            steal_fraction: None,
        };
        let report = Report {
            what: String::new(),
            scale: "smoke".into(),
            height: 64,
            width: 32,
            cpu_bf16: false,
            rows: vec![
                row("tptf", "fp32", 1, 0.5),
                row("tptf", "fp32", 8, 1.0),
                row("tptf", "bf16", 8, 1.0),
                row("transporter", "fp32", 1, 0.25),
            ],
            skipped: Vec::new(),
            provenance: Provenance::collect(tch::Device::Cpu),
        };
        // 8 samples in 1 s against 1 in 0.5 s: four times the samples per second
        assert_eq!(report.samples_per_s_vs_batch_1(&report.rows[1]), Some(4.0));
        assert_eq!(report.samples_per_s_vs_batch_1(&report.rows[0]), Some(1.0));
        // bf16 has no batch-1 row of its own; fp32's is not its baseline
        assert_eq!(report.samples_per_s_vs_batch_1(&report.rows[2]), None);
    }

    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }
}
