//! `tptf machine`: what this machine is, as the results record it. The machine key names its
//! result files (`results/bench/<machine>/`, `results/bridge/throughput-<machine>.json`,
//! `results/complexity/table-4-3-<machine>.json`); the CPU's features decide whether bf16 is
//! fast here ([`tptf_runner::provenance::flags_have_bf16`]).

use anyhow::Result;
use tptf_runner::provenance::{flags_have_bf16, Provenance};

/// Arguments of `tptf machine`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Print only the machine key (for scripts and the Makefile).
    #[arg(long, conflicts_with = "json")]
    pub key: bool,
    /// Print the provenance record every result carries, with the key, as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The instruction sets libtorch's CPU kernels choose from, in the order they matter here.
const FEATURES: [&str; 6] = ["avx2", "fma", "avx512f", "avx512_bf16", "amx_bf16", "amx_tile"];

/// Prints the machine's key, or its description.
pub fn run(args: &Args) -> Result<()> {
    let p = Provenance::collect(tch::Device::Cpu);
    if args.key {
        println!("{}", p.machine());
        return Ok(());
    }
    if args.json {
        let mut v = serde_json::to_value(&p)?;
        v["machine"] = p.machine().into();
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let present: Vec<&str> =
        FEATURES.iter().copied().filter(|f| p.cpu_flags.iter().any(|x| x == f)).collect();
    let cuda = tch::Cuda::device_count();
    println!("machine   {}", p.machine());
    println!("cpu       {} ({} logical cores)", p.cpu, p.cores);
    println!(
        "features  {}",
        if present.is_empty() { "none of them".into() } else { present.join(" ") }
    );
    println!(
        "bf16      {}",
        if flags_have_bf16(&p.cpu_flags) {
            "bf16 units (AVX512-BF16 or AMX): --precision bf16 runs fast here"
        } else {
            "no bf16 units: --precision bf16 runs emulated, slower than fp32"
        }
    );
    println!("cuda      {cuda} device(s)");
    Ok(())
}
