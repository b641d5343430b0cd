//! The complexity table (`tptf complexity`): the columns of thesis Table 4.3 for every model, under the thesis's
//! counting convention and as the true cost of one training step, beside the thesis's row.
//!
//! Peak memory runs real training steps at the requested input: on CPU the process's peak
//! resident set (VmHWM, reset through `/proc/self/clear_refs` before the step); on CUDA the
//! process's peak GPU memory as reported by `nvidia-smi` (CUDA context and allocator cache
//! included, which is what a GPU monitor shows during training).

use crate::config::{ModelConfig, MODEL_NAMES};
use crate::error::{bail, Context, Result, RunError};
use crate::experiment::DeviceChoice;
use crate::provenance::Provenance;
use serde::Serialize;
use std::path::PathBuf;
use tch::{Device, Kind, Tensor};
use tptf_core::complexity::{fp32_mib, parameter_count, ComplexityRow, Convention};
use tptf_core::decode::Labels;
use tptf_core::thesis::{table_4_3, Table43Row};
use tptf_core::train;
use tptf_episode::Pixel;

/// What `tptf complexity` accounts.
#[derive(Debug, Clone)]
pub struct Request {
    /// Models to account; every model when empty.
    pub models: Vec<String>,
    /// Directory holding `models/<model>.yaml`.
    pub configs: PathBuf,
    /// Observation height (rows).
    pub height: i64,
    /// Observation width (columns).
    pub width: i64,
    /// Skip the peak-memory measurement (it runs real training steps).
    pub no_memory: bool,
    /// Device for the memory measurement.
    pub device: DeviceChoice,
}

/// Peak memory of training steps.
#[derive(Debug, Clone, Serialize)]
pub struct Memory {
    /// Peak in MiB.
    pub mib: f64,
    /// What was measured.
    pub method: &'static str,
}

/// One model's report.
#[derive(Debug, Clone, Serialize)]
pub struct ModelReport {
    /// Model name.
    pub model: String,
    /// The resolved config the model was built from.
    pub config: ModelConfig,
    /// Trainable parameters.
    pub params: i64,
    /// Parameters in millions.
    pub params_m: f64,
    /// fp32 size in MiB.
    pub size_mib: f64,
    /// Measured peak memory of a training step, if requested.
    pub memory: Option<Memory>,
    /// Counts under the thesis convention (reproduces Table 4.3).
    pub thesis_convention: ComplexityRow,
    /// Counts of what one training step executes.
    pub true_step: ComplexityRow,
    /// The thesis's published row, if any.
    pub thesis_table_4_3: Option<Table43Row>,
    /// Ours (thesis convention) divided by the thesis's row.
    pub ratio_to_thesis: Option<Ratios>,
}

/// Ratios of our thesis-convention numbers to the thesis's row.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Ratios {
    /// Forward FLOPs.
    pub forward_gflops: f64,
    /// Total FLOPs.
    pub total_gflops: f64,
    /// Forward MACs.
    pub forward_gmacs: f64,
    /// Total MACs.
    pub total_gmacs: f64,
    /// Parameters.
    pub params_m: f64,
    /// Size.
    pub size_mb: f64,
    /// Memory (ours is measured on this machine's device, the thesis's on its GPU).
    pub memory_mb: Option<f64>,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Where it came from.
    pub provenance: Provenance,
    /// Observation `[height, width]`.
    pub input: [i64; 2],
    /// Scale label.
    pub scale: &'static str,
    /// One entry per model.
    pub models: Vec<ModelReport>,
}

/// Builds the report. With several models, each one's memory is measured in a child process
/// that `tptf` starts (the `tptf` binary; its `complexity` subcommand is called).
pub fn report(
    args: &Request,
    tptf: &dyn Fn() -> std::io::Result<std::process::Command>,
) -> Result<Report> {
    let names: Vec<String> = if args.models.is_empty() {
        MODEL_NAMES.iter().map(|s| s.to_string()).collect()
    } else {
        args.models.clone()
    };
    let dev = args.device.resolve()?;
    let mut models = Vec::new();
    for name in &names {
        if !MODEL_NAMES.contains(&name.as_str()) {
            bail!("--model: unknown model `{name}` (known: {})", MODEL_NAMES.join(", "));
        }
        let path = ModelConfig::path_for(&args.configs, name);
        let cfg = ModelConfig::from_yaml_file(&path)?;
        // A process's peak RSS also holds what earlier models left in the allocator: with more
        // than one model, each one's memory is measured in a child process of its own.
        let isolate = names.len() > 1;
        models.push(
            model_report(&cfg, args, dev, isolate.then_some(tptf))
                .with_context(|| format!("model {name}"))?,
        );
    }
    Ok(Report {
        provenance: Provenance::collect(dev),
        input: [args.height, args.width],
        scale: if (args.height, args.width) == (320, 160) { "paper input" } else { "custom input" },
        models,
    })
}

fn model_report(
    cfg: &ModelConfig,
    args: &Request,
    dev: Device,
    isolate: Option<&dyn Fn() -> std::io::Result<std::process::Command>>,
) -> Result<ModelReport> {
    tch::manual_seed(0);
    let model = cfg.build(Device::Cpu)?;
    let params = parameter_count(model.var_store());
    let (h, w) = (args.height, args.width);
    let thesis = ComplexityRow::from_forward(
        Convention::Thesis,
        model.forward_counts(Convention::Thesis, h, w),
    );
    let true_step = ComplexityRow::from_forward(
        Convention::TrueStep,
        model.forward_counts(Convention::TrueStep, h, w),
    );
    drop(model);
    let memory = match (args.no_memory, isolate) {
        (true, _) => None,
        (false, Some(tptf)) => Some(peak_memory_in_child(cfg.name(), args, tptf)?),
        (false, None) => Some(peak_memory(cfg, h, w, dev)?),
    };
    let params_m = params as f64 / 1e6;
    let size_mib = fp32_mib(params);
    let row = table_4_3(cfg.name()).copied();
    let ratio_to_thesis = row.map(|r| Ratios {
        forward_gflops: thesis.forward_gflops / r.forward_gflops,
        total_gflops: thesis.total_gflops / r.total_gflops,
        forward_gmacs: thesis.forward_gmacs / r.forward_gmacs,
        total_gmacs: thesis.total_gmacs / r.total_gmacs,
        params_m: params_m / r.params_m,
        size_mb: size_mib / r.size_mb,
        memory_mb: memory.as_ref().map(|m| m.mib / r.memory_mb),
    });
    Ok(ModelReport {
        model: cfg.name().to_string(),
        config: cfg.clone(),
        params,
        params_m,
        size_mib,
        memory,
        thesis_convention: thesis,
        true_step,
        thesis_table_4_3: row,
        ratio_to_thesis,
    })
}

/// A deterministic observation and a label at the image centre.
fn step_input(h: i64, w: i64, dev: Device) -> (Tensor, Labels) {
    let opts = (Kind::Float, dev);
    let color = Tensor::rand([3, h, w], opts) * 255.0;
    let height = Tensor::rand([1, h, w], opts) * 0.05;
    let obs = Tensor::cat(&[color, height.repeat([3, 1, 1])], 0);
    let labels =
        Labels { pick: Pixel::new(h / 2, w / 2), place: Pixel::new(h / 3, w / 3), rotation: 1 };
    (obs, labels)
}

fn peak_memory(cfg: &ModelConfig, h: i64, w: i64, dev: Device) -> Result<Memory> {
    tch::manual_seed(0);
    let model = cfg.build(dev)?;
    let mut opt = train::adam(model.var_store(), 1e-4)?;
    let (obs, labels) = step_input(h, w, dev);
    // The first step allocates Adam's moments; measure the steady state after it.
    train::train_step(model.as_ref(), &mut opt, &obs, &labels)?;
    match dev {
        Device::Cuda(_) => cuda_peak(|| {
            for _ in 0..3 {
                train::train_step(model.as_ref(), &mut opt, &obs, &labels)?;
            }
            tch::Cuda::synchronize(0);
            Ok(())
        }),
        _ => {
            std::fs::write("/proc/self/clear_refs", "5")
                .context("resetting the peak RSS through /proc/self/clear_refs")?;
            train::train_step(model.as_ref(), &mut opt, &obs, &labels)?;
            Ok(Memory { mib: vm_hwm_kib()? as f64 / 1024.0, method: CPU_METHOD })
        }
    }
}

/// Runs `tptf complexity --model NAME --json` in a fresh process and returns its memory.
fn peak_memory_in_child(
    name: &str,
    args: &Request,
    tptf: &dyn Fn() -> std::io::Result<std::process::Command>,
) -> Result<Memory> {
    let out = tptf()
        .context("locating the tptf executable")?
        .args(["complexity", "--json", "--model", name, "--device"])
        .arg(args.device.name())
        .arg("--configs")
        .arg(&args.configs)
        .args(["--height", &args.height.to_string(), "--width", &args.width.to_string()])
        .output()
        .with_context(|| format!("running `tptf complexity --model {name}` in a child process"))?;
    if !out.status.success() {
        bail!("memory measurement of {name} failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    let report: serde_json::Value =
        serde_json::from_slice(&out.stdout).context("parsing the child's JSON report")?;
    let m = &report["models"][0]["memory"];
    let mib = m["mib"].as_f64().context("child report has no memory.mib")?;
    let method = match m["method"].as_str() {
        Some(s) if s.starts_with("cuda") => CUDA_METHOD,
        _ => CPU_METHOD,
    };
    Ok(Memory { mib, method })
}

const CPU_METHOD: &str = "cpu: peak RSS (VmHWM) during one training step, one process per model";
const CUDA_METHOD: &str = "cuda: peak process GPU memory (nvidia-smi), one process per model";

fn vm_hwm_kib() -> Result<u64> {
    let status =
        std::fs::read_to_string("/proc/self/status").context("reading /proc/self/status")?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .context("no VmHWM line in /proc/self/status")
}

/// Runs `work` while polling `nvidia-smi` for this process's GPU memory; returns the peak.
fn cuda_peak(work: impl FnOnce() -> Result<()>) -> Result<Memory> {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let pid = std::process::id().to_string();
    let done = Arc::new(AtomicBool::new(false));
    let poller = {
        let done = done.clone();
        std::thread::spawn(move || {
            let mut peak = 0u64;
            loop {
                let finished = done.load(Ordering::SeqCst);
                let out = std::process::Command::new("nvidia-smi")
                    .args(["--query-compute-apps=pid,used_memory", "--format=csv,noheader,nounits"])
                    .output();
                if let Ok(out) = out {
                    for line in String::from_utf8_lossy(&out.stdout).lines() {
                        let mut parts = line.split(',').map(str::trim);
                        if parts.next() == Some(pid.as_str()) {
                            if let Some(Ok(mib)) = parts.next().map(str::parse::<u64>) {
                                peak = peak.max(mib);
                            }
                        }
                    }
                }
                if finished {
                    return peak;
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
        })
    };
    let result = work();
    done.store(true, Ordering::SeqCst);
    let peak = poller.join().map_err(|_| RunError::invalid("nvidia-smi poller panicked"))?;
    result?;
    if peak == 0 {
        bail!("nvidia-smi reported no GPU memory for process {}", std::process::id());
    }
    Ok(Memory { mib: peak as f64, method: CUDA_METHOD })
}
