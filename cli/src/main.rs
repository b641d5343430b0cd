//! The `tptf` command line.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// tptf: Transporter-style pick-and-place policies (Transporter, TpTf, SpTpTf) on Ravens-10.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Thesis Table 4.3: FLOPs, MACs, params, peak memory and size of every model.
    Complexity(tptf_cli::commands::complexity::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Complexity(args) => tptf_cli::commands::complexity::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
