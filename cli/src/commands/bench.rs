//! `tptf bench`: the wall time of one training iteration of every model, for each precision
//! and batch size, on synthetic observations at the input size, as the grid trains them at a
//! scale (`configs/grid/<scale>.yaml`; paper: the thesis's sizes). One warm-up iteration, then
//! the median of the timed ones. A batch is one batched forward and backward pass; the table
//! prints each batch's samples per second against batch 1's (`--batch 1,8`: what B = 8 buys).
//! On a CPU without bf16 units, bf16 is timed at batch 1 only (emulated, and a batch costs
//! about B times batch 1; the report says so). The report (with the CPU's flags, the device and the torch
//! threads in its provenance) is rewritten after every row, so an interrupted bench keeps what
//! it measured; `tptf grid plan` reads a GPU report as the paper scale's step time. The
//! report's format is [`tptf_runner::bench`].

use anyhow::Result;
use std::path::PathBuf;
use tptf_runner::bench::{measure, Report, Request};
use tptf_runner::experiment::{DeviceChoice, PrecisionArg};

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

/// Times every row and writes the report.
pub fn run(args: &Args) -> Result<Report> {
    Ok(measure(&Request {
        scale: args.scale.clone(),
        models: args.models.clone(),
        precision: args.precision.clone(),
        batch: args.batch.clone(),
        iterations: args.iterations,
        height: args.height,
        width: args.width,
        device: args.device,
        configs: args.configs.clone(),
        out: args.out.clone(),
    })?)
}
