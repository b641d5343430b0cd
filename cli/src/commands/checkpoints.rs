//! `tptf checkpoints verify --run DIR`: every checkpoint file of a run checked against the
//! size and SHA-256 its marker records ([`tptf_runner::checkpoints::verify_run`]).

use anyhow::{bail, Result};
use std::path::PathBuf;
use tptf_runner::checkpoints::{verify_run, FileStatus};

/// `tptf checkpoints` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum Command {
    /// Check every checkpoint file of a run against its marker's digests (no tensor is
    /// loaded); fails naming each file that differs.
    Verify(VerifyArgs),
}

/// Arguments of `tptf checkpoints verify`.
#[derive(Debug, Clone, clap::Args)]
pub struct VerifyArgs {
    /// Run directory.
    #[arg(long)]
    pub run: PathBuf,
    /// Only the checkpoint at this iteration (default: every complete one).
    #[arg(long)]
    pub iteration: Option<u64>,
    /// Print the checks as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs a `checkpoints` subcommand.
pub fn run(cmd: &Command) -> Result<()> {
    match cmd {
        Command::Verify(args) => {
            let checks = verify_run(&args.run, args.iteration)?;
            if args.json {
                println!("{}", serde_json::to_string_pretty(&checks)?);
            }
            let mut failed = Vec::new();
            for c in &checks {
                let mib = c.bytes as f64 / (1024.0 * 1024.0);
                let rate = if c.seconds > 0.0 { mib / c.seconds } else { 0.0 };
                let (word, detail) = match &c.status {
                    FileStatus::Verified => ("verified", String::new()),
                    FileStatus::Unrecorded => {
                        ("unchecked", " (its marker records no digests)".into())
                    }
                    FileStatus::Failed(e) => {
                        failed.push(c.file.display().to_string());
                        ("FAILED", format!(": {e}"))
                    }
                };
                let line = format!(
                    "{word} {} ({mib:.1} MiB in {:.3} s, {rate:.0} MiB/s){detail}",
                    c.file.display(),
                    c.seconds
                );
                if args.json {
                    eprintln!("{line}");
                } else {
                    println!("{line}");
                }
            }
            if !failed.is_empty() {
                bail!(
                    "{} of {} checkpoint files of {} failed verification: {}",
                    failed.len(),
                    checks.len(),
                    args.run.display(),
                    failed.join(", ")
                );
            }
            Ok(())
        }
    }
}
