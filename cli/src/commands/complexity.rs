//! `tptf complexity`: the columns of thesis Table 4.3 for every model
//! ([`tptf_runner::complexity`]), printed as a table or JSON.

use anyhow::Result;
use std::path::PathBuf;
use tptf_core::complexity::ComplexityRow;
use tptf_episode::write_atomic;
use tptf_runner::complexity::{report, Memory, Report, Request};
use tptf_runner::experiment::DeviceChoice;

/// Arguments of `tptf complexity`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model to account (repeatable); every model when omitted.
    #[arg(long)]
    pub model: Vec<String>,
    /// Print the report as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON report (with provenance) to this file, atomically.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Directory holding `models/<model>.yaml`.
    #[arg(long, default_value = "configs")]
    pub configs: PathBuf,
    /// Observation height (rows).
    #[arg(long, default_value_t = 320)]
    pub height: i64,
    /// Observation width (columns).
    #[arg(long, default_value_t = 160)]
    pub width: i64,
    /// Skip the peak-memory measurement (it runs real training steps).
    #[arg(long)]
    pub no_memory: bool,
    /// Device for the memory measurement.
    #[arg(long, value_enum, default_value = "auto")]
    pub device: DeviceChoice,
}

/// Runs `tptf complexity`.
pub fn run(args: &Args) -> Result<()> {
    let request = Request {
        models: args.model.clone(),
        configs: args.configs.clone(),
        height: args.height,
        width: args.width,
        no_memory: args.no_memory,
        device: args.device,
    };
    let report = report(&request, &|| crate::this_executable().map_err(std::io::Error::other))?;
    let json = serde_json::to_string_pretty(&report)?;
    if let Some(out) = &args.out {
        write_atomic(out, format!("{json}\n").as_bytes())?;
    }
    if args.json {
        println!("{json}");
    } else {
        print_table(&report);
    }
    Ok(())
}

fn print_table(r: &Report) {
    println!(
        "Table 4.3 columns, input {}x{} (rows x cols), batch 1. `thesis conv.` counts as the \
         thesis did (each network once on the unpadded observation; calflops rules); `true step` \
         counts what one training step executes here. Thesis rows are the thesis's numbers.",
        r.input[0], r.input[1]
    );
    println!(
        "{:<12} {:<14} {:>11} {:>12} {:>10} {:>11} {:>9} {:>11} {:>9}",
        "model",
        "accounting",
        "fwd GFLOPs",
        "total GFLOPs",
        "fwd GMACs",
        "total GMACs",
        "params M",
        "memory MiB",
        "size MiB"
    );
    let mem = |m: &Option<Memory>| m.as_ref().map_or("-".into(), |m| format!("{:.0}", m.mib));
    for m in &r.models {
        let row = |label: &str, c: &ComplexityRow, memory: String| {
            println!(
                "{:<12} {:<14} {:>11.2} {:>12.2} {:>10.2} {:>11.2} {:>9.2} {:>11} {:>9.2}",
                if label == "thesis conv." { m.model.as_str() } else { "" },
                label,
                c.forward_gflops,
                c.total_gflops,
                c.forward_gmacs,
                c.total_gmacs,
                m.params_m,
                memory,
                m.size_mib
            )
        };
        row("thesis conv.", &m.thesis_convention, mem(&m.memory));
        row("true step", &m.true_step, mem(&m.memory));
        if let (Some(t), Some(q)) = (&m.thesis_table_4_3, &m.ratio_to_thesis) {
            println!(
                "{:<12} {:<14} {:>11.2} {:>12.2} {:>10.2} {:>11.2} {:>9.2} {:>11.0} {:>9.2}",
                "",
                "thesis table",
                t.forward_gflops,
                t.total_gflops,
                t.forward_gmacs,
                t.total_gmacs,
                t.params_m,
                t.memory_mb,
                t.size_mb
            );
            println!(
                "{:<12} {:<14} {:>11.3} {:>12.3} {:>10.3} {:>11.3} {:>9.3} {:>11} {:>9.3}",
                "",
                "ratio",
                q.forward_gflops,
                q.total_gflops,
                q.forward_gmacs,
                q.total_gmacs,
                q.params_m,
                q.memory_mb.map_or("-".into(), |x| format!("{x:.3}")),
                q.size_mb
            );
        }
        if let Some(mm) = &m.memory {
            println!("{:<12} memory: {}", "", mm.method);
        }
    }
}
