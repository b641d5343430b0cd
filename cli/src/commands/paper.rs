//! `tptf paper`: every thesis table of `configs/tables/` rendered from `results/` into
//! `paper/` as Markdown, CSV and LaTeX, with an index (`paper/README.md`); nothing is run
//! ([`tptf_report::site`]).

use anyhow::Result;
use std::path::PathBuf;

/// Arguments of `tptf paper`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The configs directory (holding `tables/`).
    #[arg(long, default_value = "configs")]
    pub configs: PathBuf,
    /// The results directory (holding `grid/<scale>/`, `complexity/` and `bench/`).
    #[arg(long, default_value = "results")]
    pub results: PathBuf,
    /// Where the tables go.
    #[arg(long, default_value = "paper")]
    pub out: PathBuf,
}

/// Renders every table.
pub fn run(args: &Args) -> Result<()> {
    let tables = tptf_report::site::render(&args.configs, &args.results, &args.out)?;
    println!("{tables} tables rendered into {}", args.out.display());
    Ok(())
}
