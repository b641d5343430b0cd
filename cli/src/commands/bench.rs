//! `tptf bench`: the wall time of one training iteration of every model, for each precision
//! and batch size, on synthetic observations at the input size, as the grid trains them at a
//! scale (`configs/grid/<scale>.yaml`; paper: the thesis's sizes). One warm-up iteration, then
//! the median of the timed ones. On a CPU without bf16 units, bf16 is timed at batch 1 only
//! (emulated, and a batch runs its samples in turn; the report says so). The report (with the CPU's flags, the device and the torch
//! threads in its provenance) is rewritten after every row, so an interrupted bench keeps what
//! it measured; `tptf grid plan` reads a GPU report as the paper scale's step time. The
//! report's format is [`crate::bench`].

use crate::bench::{median, Report, Row, STEAL_WARNING};
use crate::experiment::{DeviceChoice, PrecisionArg};
use crate::grid::{self, ScaleSpec};
use crate::provenance::{Provenance, StealMeter};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tptf_core::decode::Labels;
use tptf_core::precision::{autocast, Precision};
use tptf_core::testing::observation;
use tptf_core::train;
use tptf_episode::{write_atomic, Pixel};

/// Arguments of `tptf bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The scale whose model sizes are timed (`configs/grid/<scale>.yaml`).
    #[arg(long, default_value = "paper")]
    pub scale: String,
    /// Models (comma-separated; default all).
    #[arg(long, value_delimiter = ',')]
    pub models: Vec<String>,
    /// Precisions (comma-separated).
    #[arg(long, value_delimiter = ',', value_enum, default_values = ["fp32", "bf16"])]
    pub precision: Vec<PrecisionArg>,
    /// Batch sizes (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = [1usize, 4, 8])]
    pub batch: Vec<usize>,
    /// Timed iterations per row, after one warm-up iteration.
    #[arg(long, default_value_t = 3)]
    pub iterations: usize,
    /// Observation height (rows).
    #[arg(long, default_value_t = 320)]
    pub height: i64,
    /// Observation width (columns).
    #[arg(long, default_value_t = 160)]
    pub width: i64,
    /// Device.
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceChoice,
    /// Directory holding `grid/` and `models/`.
    #[arg(long, default_value = "configs")]
    pub configs: PathBuf,
    /// The report (JSON), rewritten atomically after every row.
    #[arg(long)]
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
pub fn run(args: &Args) -> Result<Report> {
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
                    // The samples of a batch run one after another: B times batch 1's time.
                    report.skipped.push(format!(
                        "{} bf16 batch {b}: bf16 is emulated on this CPU (no AVX512-BF16 or \
                         AMX) and a batch runs its samples in turn, so it costs {b} times \
                         bf16 batch 1",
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
