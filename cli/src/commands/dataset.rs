//! `tptf dataset inspect DIR`: statistics of a demonstration dataset and PNGs of sampled steps
//! ([`tptf_report::dataset`]).

use anyhow::Result;
use std::path::PathBuf;
use tptf_report::dataset::{inspect, Range, Stats};

/// `tptf dataset` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum Command {
    /// Print statistics of a dataset and write PNGs of sampled steps.
    Inspect(InspectArgs),
}

/// Arguments of `tptf dataset inspect`.
#[derive(Debug, Clone, clap::Args)]
pub struct InspectArgs {
    /// Dataset directory (`<root>/<task>-<split>`).
    pub dir: PathBuf,
    /// Steps to draw as PNGs.
    #[arg(long, default_value_t = 4)]
    pub samples: usize,
    /// Where to write the PNGs (default: `<dir>/inspect`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed of the step sample.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print the statistics as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs a `dataset` subcommand.
pub fn run(cmd: &Command) -> Result<()> {
    match cmd {
        Command::Inspect(args) => {
            let stats = inspect(&args.dir, args.samples, args.out.as_deref(), args.seed)?;
            if args.json {
                println!("{}", serde_json::to_string_pretty(&stats)?);
            } else {
                print_stats(&stats);
            }
            Ok(())
        }
    }
}

fn print_stats(s: &Stats) {
    let fmt = |r: &Option<Range>, scale: f64, unit: &str| {
        r.map(|r| {
            format!("{:.3} / {:.3} / {:.3}{unit}", r.min * scale, r.mean * scale, r.max * scale)
        })
        .unwrap_or_else(|| "-".into())
    };
    println!("dataset {}: {} episodes", s.name, s.episodes);
    println!("  actions per episode (min/mean/max): {}", fmt(&s.actions, 1.0, ""));
    println!("  total reward:                       {}", fmt(&s.total_reward, 1.0, ""));
    println!("  highest point:                      {}", fmt(&s.max_height, 100.0, " cm"));
    println!("  heightmap coverage:                 {}", fmt(&s.coverage, 100.0, " %"));
    println!("  raw camera images stored in {} episodes", s.with_raw_images);
    let bins: Vec<String> = s
        .rotation_bins
        .iter()
        .enumerate()
        .filter(|(_, &c)| c > 0)
        .map(|(i, c)| format!("{}°:{c}", i * 10))
        .collect();
    println!("  place rotation bins: {}", bins.join(" "));
    for p in &s.images {
        println!("  wrote {}", p.display());
    }
}
