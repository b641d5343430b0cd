//! Where a result came from: commit, machine, device, command line. The keys are those of the
//! Python helper `ravens_sim.provenance.provenance`, so every result file of the project,
//! whichever language wrote it, carries one record, plus the one only a binary has: the
//! commit it was built from (`build_commit`).

use serde::{Deserialize, Serialize};
use std::process::Command;

/// Provenance stored with every result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `git rev-parse HEAD` of the work tree when the result was written, with `-dirty` when
    /// it has uncommitted changes: the commit of the configs and the Python simulator read at
    /// run time.
    pub commit: String,
    /// The commit the `tptf` binary that wrote the result was built from (`build/commit.rs`:
    /// `-dirty` when its Rust sources differed from it, `unknown` outside a checkout). It
    /// differs from `commit` when the work tree moved on during a long run. Absent in files of
    /// older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub build_commit: Option<String>,
    /// The command line that produced the result.
    pub command: String,
    /// Host name.
    pub hostname: String,
    /// CPU model name.
    pub cpu: String,
    /// Every flag of the CPU (`/proc/cpuinfo`), sorted: the instruction sets (AVX-512, AMX,
    /// bf16) libtorch's kernels chose from. Absent in files of older versions.
    #[serde(default)]
    pub cpu_flags: Vec<String>,
    /// Logical cores.
    pub cores: usize,
    /// libtorch intra-op threads.
    pub torch_threads: i32,
    /// `cpu` or `cuda:N (name)`.
    pub device: String,
    /// UTC time, RFC 3339.
    pub utc: String,
}

fn output(cmd: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(cmd).args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The CPU's model name and its flags, sorted (`/proc/cpuinfo`'s first processor; `"unknown"`
/// and none where it cannot be read).
pub fn cpu() -> (String, Vec<String>) {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |key: &str| {
        cpuinfo
            .lines()
            .find(|l| l.split(':').next().is_some_and(|k| k.trim() == key))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
    };
    let model = field("model name").unwrap_or_else(|| "unknown".into());
    let mut flags: Vec<String> = field("flags")
        .map(|f| f.split_whitespace().map(str::to_string).collect())
        .unwrap_or_default();
    flags.sort();
    flags.dedup();
    (model, flags)
}

/// Whether the CPU has bfloat16 arithmetic units (AVX512-BF16 or AMX-BF16 among its flags),
/// which make [`tptf_core::precision::Precision::Bf16`] faster than fp32 there.
pub fn cpu_has_bf16() -> bool {
    flags_have_bf16(&cpu().1)
}

/// Whether CPU `flags` (as [`cpu`] lists them) include bfloat16 units: AVX512-BF16 or
/// AMX-BF16.
pub fn flags_have_bf16(flags: &[String]) -> bool {
    flags.iter().any(|f| f == "avx512_bf16" || f == "amx_bf16")
}

/// This machine's CPU time so far, summed over its cores (`/proc/stat`'s `cpu` line, in clock
/// ticks): every state, and the part the hypervisor gave to other guests while this one
/// wanted to run ("steal"). On a shared VM, steal slows every wall-time measurement without
/// showing in the process's own counters; [`CpuTimes::steal_fraction_since`] says how much.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CpuTimes {
    /// All ticks (user, nice, system, idle, iowait, irq, softirq, steal).
    pub total: u64,
    /// Stolen ticks.
    pub steal: u64,
}

impl CpuTimes {
    /// The counters now; `None` where `/proc/stat` cannot be read (not Linux).
    pub fn now() -> Option<Self> {
        Self::parse(&std::fs::read_to_string("/proc/stat").ok()?)
    }

    /// The `cpu` line of a `/proc/stat` text.
    pub fn parse(stat: &str) -> Option<Self> {
        let line = stat.lines().find(|l| l.split_whitespace().next() == Some("cpu"))?;
        let ticks: Vec<u64> = line
            .split_whitespace()
            .skip(1)
            .take(8)
            .map(|t| t.parse().ok())
            .collect::<Option<_>>()?;
        // user nice system idle iowait irq softirq steal (guest time is inside user).
        (ticks.len() == 8).then(|| Self { total: ticks.iter().sum(), steal: ticks[7] })
    }

    /// The share of the machine's time stolen between `earlier` and these counters (0 to 1;
    /// `None` when no tick passed).
    pub fn steal_fraction_since(&self, earlier: &Self) -> Option<f64> {
        let total = self.total.checked_sub(earlier.total)?;
        let steal = self.steal.checked_sub(earlier.steal)?;
        (total > 0).then(|| steal as f64 / total as f64)
    }
}

/// The stolen share of the machine's time over successive intervals (a bench row, a
/// checkpoint evaluation, a checkpoint interval of training): [`StealMeter::lap`] ends one
/// and starts the next from the same reading.
#[derive(Debug, Clone, Copy)]
pub struct StealMeter {
    last: Option<CpuTimes>,
}

impl StealMeter {
    /// A meter whose first interval starts now.
    pub fn start() -> Self {
        Self { last: CpuTimes::now() }
    }

    /// The share (0 to 1) stolen since the start or the previous lap; 0 when no tick passed
    /// (nothing could be stolen); `None` where `/proc/stat` cannot be read.
    pub fn lap(&mut self) -> Option<f64> {
        let now = CpuTimes::now();
        let share = self.last.zip(now).map(|(a, b)| b.steal_fraction_since(&a).unwrap_or(0.0));
        self.last = now;
        share
    }
}

/// The name of a machine's result files (`results/bench/<machine>/`,
/// `results/bridge/throughput-<machine>.json`): the CPU model, lower-case, without trademark
/// signs and the words "processor" and "cpu" or the clock, its bfloat16 units (`-amx` for
/// AMX-BF16, else `-bf16` for AVX512-BF16, nothing without either) and the logical cores:
/// `"AMD EPYC"`, no bf16, 2 → `amd-epyc-2c`; with `avx512_bf16` → `amd-epyc-bf16-2c`;
/// `"Intel(R) Xeon(R) Processor"` with `amx_bf16`, 2 → `intel-xeon-amx-2c`. Host names do
/// not tell machines apart (every VM of this project is `vm`), CPUs do; and virtual CPUs of
/// one model name differ in exactly the units that decide bf16's speed.
pub fn machine_key(cpu: &str, flags: &[String], cores: usize) -> String {
    let cpu = cpu.to_lowercase().replace("(r)", " ").replace("(tm)", " ");
    let cpu = cpu.split('@').next().unwrap_or_default();
    let words: Vec<String> = cpu
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty() && *w != "processor" && *w != "cpu")
        .map(str::to_string)
        .collect();
    let model = if words.is_empty() { "unknown-cpu".to_string() } else { words.join("-") };
    let has = |flag: &str| flags.iter().any(|f| f == flag);
    let units = if has("amx_bf16") {
        "-amx"
    } else if has("avx512_bf16") {
        "-bf16"
    } else {
        ""
    };
    format!("{model}{units}-{cores}c")
}

impl Provenance {
    /// This machine's [`machine_key`].
    pub fn machine(&self) -> String {
        machine_key(&self.cpu, &self.cpu_flags, self.cores)
    }

    /// Collects provenance for a result computed on `device`.
    pub fn collect(device: tch::Device) -> Self {
        let commit = output("git", &["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
        let dirty = output("git", &["status", "--porcelain", "--untracked-files=no"])
            .is_some_and(|s| !s.is_empty());
        let (cpu, cpu_flags) = cpu();
        let device = match device {
            tch::Device::Cuda(i) => {
                let name = output("nvidia-smi", &["--query-gpu=name", "--format=csv,noheader"])
                    .and_then(|s| s.lines().nth(i).map(str::to_string))
                    .unwrap_or_default();
                format!("cuda:{i} ({name})")
            }
            _ => "cpu".into(),
        };
        let known = commit != "unknown";
        Self {
            commit: if dirty && known { format!("{commit}-dirty") } else { commit },
            build_commit: Some(env!("TPTF_BUILD_COMMIT").to_string()),
            command: command_line(),
            hostname: output("hostname", &[]).unwrap_or_else(|| "unknown".into()),
            cpu,
            cpu_flags,
            cores: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
            torch_threads: tch::get_num_threads(),
            device,
            utc: output("date", &["-u", "+%Y-%m-%dT%H:%M:%SZ"]).unwrap_or_default(),
        }
    }
}

/// This process's command line, space-separated.
pub fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_machine_is_named_by_its_cpu_model_bf16_units_and_cores_not_its_host() {
        let none: [String; 0] = [];
        assert_eq!(machine_key("AMD EPYC", &none, 2), "amd-epyc-2c");
        assert_eq!(machine_key("Intel(R) Xeon(R) Processor", &none, 2), "intel-xeon-2c");
        assert_eq!(
            machine_key("Intel(R) Xeon(R) Platinum 8480+ CPU @ 2.00GHz", &none, 16),
            "intel-xeon-platinum-8480-16c"
        );
        assert_eq!(
            machine_key("AMD EPYC 7B13 64-Core Processor", &none, 4),
            "amd-epyc-7b13-64-core-4c"
        );
        assert_eq!(machine_key("", &none, 1), "unknown-cpu-1c");
        let flags = |f: &[&str]| f.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        // Two VMs that report the same model name, one with AVX512-BF16: two keys.
        assert_eq!(
            machine_key("AMD EPYC", &flags(&["avx2", "avx512_bf16"]), 2),
            "amd-epyc-bf16-2c"
        );
        // AMX names the machine whether or not AVX512-BF16 is listed beside it.
        assert_eq!(
            machine_key("Intel(R) Xeon(R) Processor", &flags(&["amx_bf16", "avx512_bf16"]), 2),
            "intel-xeon-amx-2c"
        );
    }

    #[test]
    fn steal_is_read_from_the_cpu_line_of_proc_stat() {
        let before = "cpu  100 0 50 800 10 0 5 35 0 0\ncpu0 50 0 25 400 5 0 2 18 0 0\n";
        let after = "cpu  160 0 60 830 10 0 5 135 0 0\ncpu0 80 0 30 415 5 0 2 68 0 0\n";
        let (a, b) = (CpuTimes::parse(before).unwrap(), CpuTimes::parse(after).unwrap());
        assert_eq!(a, CpuTimes { total: 1000, steal: 35 });
        // 200 ticks passed, 100 of them stolen.
        assert_eq!(b.steal_fraction_since(&a), Some(0.5));
        assert_eq!(a.steal_fraction_since(&a), None);
        assert_eq!(CpuTimes::parse("cpu0 1 2 3\n"), None);
        assert!(CpuTimes::now().is_some(), "this project runs on Linux");
        // A meter's laps are shares of the machine's time, even where no tick passed.
        let mut meter = StealMeter::start();
        for _ in 0..2 {
            assert!(meter.lap().is_some_and(|f| (0.0..=1.0).contains(&f)));
        }
    }

    #[test]
    fn the_binary_records_the_commit_it_was_built_from() {
        let p = Provenance::collect(tch::Device::Cpu);
        let build = p.build_commit.clone().expect("a binary always knows its build");
        let head = build.trim_end_matches("-dirty");
        assert!(
            head == "unknown" || (head.len() == 40 && head.chars().all(|c| c.is_ascii_hexdigit())),
            "{build}"
        );
        // Records of older versions, and the Python helper's, have no build commit and still parse.
        let mut v = serde_json::to_value(&p).unwrap();
        v.as_object_mut().unwrap().remove("build_commit");
        let old: Provenance = serde_json::from_value(v).unwrap();
        assert_eq!(old.build_commit, None);
    }
}
