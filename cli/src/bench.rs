//! The report of `tptf bench` (`results/bench/<machine>/iterations-<scale>.json`, and
//! `results/bench/gpu/iterations.json` from `make gpu-check`): the wall time of one training
//! iteration per model, precision and batch size. [`crate::commands::bench`] writes it,
//! `tptf grid plan` reads a scale's step cost from it, and `tptf paper` renders every report
//! into `paper/speed.md` ([`render_speed`]), bf16 against fp32 side by side.

use crate::provenance::{flags_have_bf16, Provenance};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One model, precision and batch size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Row {
    /// Model name.
    pub model: String,
    /// `fp32` or `bf16`.
    pub precision: String,
    /// Samples per iteration.
    pub batch: usize,
    /// Wall time of each timed iteration, seconds.
    pub seconds: Vec<f64>,
    /// Their median.
    pub median_s: f64,
    /// `batch / median_s`.
    pub samples_per_s: f64,
    /// The share of the machine's CPU time stolen by the hypervisor while the row was timed
    /// ([`crate::provenance::CpuTimes`]); above [`STEAL_WARNING`] the row measured the host's
    /// other guests as much as the model. Absent in reports of older versions.
    #[serde(default)]
    pub steal_fraction: Option<f64>,
}

/// The steal share above which a timing is flagged: `tptf bench` warns, `paper/speed.md`
/// marks the row.
pub const STEAL_WARNING: f64 = 0.05;

/// The report of `tptf bench`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Report {
    /// What was timed.
    pub what: String,
    /// The scale whose model sizes were timed.
    pub scale: String,
    /// Observation rows.
    pub height: i64,
    /// Observation columns.
    pub width: i64,
    /// Whether the CPU has bf16 units (AVX512-BF16 or AMX); bf16 is emulated without them.
    pub cpu_bf16: bool,
    /// Every row measured so far.
    pub rows: Vec<Row>,
    /// Rows not measured, and why.
    pub skipped: Vec<String>,
    /// Where and how.
    pub provenance: Provenance,
}

/// The median of `values` (the mean of the two middle ones for an even count; NaN for none).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

impl Report {
    /// Reads a report, naming the file and the field that does not parse.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read bench report {}", path.display()))?;
        let de = &mut serde_json::Deserializer::from_str(&text);
        serde_path_to_error::deserialize(de)
            .with_context(|| format!("{}: not a `tptf bench` report", path.display()))
    }

    /// The row of `model` in `precision` at `batch`, if measured.
    pub fn row(&self, model: &str, precision: &str, batch: usize) -> Option<&Row> {
        self.rows.iter().find(|r| r.model == model && r.precision == precision && r.batch == batch)
    }

    /// Prints the rows as a table.
    pub fn print(&self) {
        println!(
            "{:<12} {:>5} {:>6} {:>12} {:>10} {:>7}",
            "model", "prec", "batch", "s/iteration", "samples/s", "stolen"
        );
        for r in &self.rows {
            let stolen =
                r.steal_fraction.map(|f| format!("{:.0}%", 100.0 * f)).unwrap_or("-".into());
            println!(
                "{:<12} {:>5} {:>6} {:>12.3} {:>10.2} {:>7}",
                r.model, r.precision, r.batch, r.median_s, r.samples_per_s, stolen
            );
        }
    }
}

/// Every report of `make bench` and `make gpu-check` under `bench_dir` (`results/bench/`):
/// the files `<dir>/iterations*.json`, sorted by path. Nothing when `bench_dir` is absent.
pub fn find_reports(bench_dir: &Path) -> Result<Vec<(PathBuf, Report)>> {
    let mut paths = Vec::new();
    let Ok(dirs) = std::fs::read_dir(bench_dir) else { return Ok(Vec::new()) };
    for dir in dirs {
        let dir = dir.with_context(|| format!("cannot list {}", bench_dir.display()))?.path();
        let Ok(files) = std::fs::read_dir(&dir) else { continue };
        for file in files {
            let path = file.with_context(|| format!("cannot list {}", dir.display()))?.path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            if name.starts_with("iterations") && name.ends_with(".json") {
                paths.push(path);
            }
        }
    }
    paths.sort();
    paths.into_iter().map(|p| Report::read(&p).map(|r| (p, r))).collect()
}

fn seconds_cell(row: Option<&Row>) -> (String, String) {
    match row {
        Some(r) => (format!("{:.3}", r.median_s), format!("{:.3}", r.samples_per_s)),
        None => ("-".into(), "-".into()),
    }
}

/// `paper/speed.md`: for every report (`(path, report)` as [`find_reports`] gives them), its
/// machine and provenance, then one line per model and batch with the fp32 and bf16 iteration
/// times, samples per second and bf16's speed-up (fp32 time over bf16 time). `None` when there
/// is no report.
pub fn render_speed(reports: &[(PathBuf, Report)]) -> Option<String> {
    if reports.is_empty() {
        return None;
    }
    let mut md = String::from(
        "# Training speed per machine, model, precision and batch\n\n\
         Generated by `tptf paper` from the reports of `make bench` (`tptf bench`; \
         `make gpu-check` on a GPU) under `results/bench/`. Each row is the median wall time \
         of one training iteration (forward, backward, Adam step) on synthetic observations, \
         after one warm-up. bf16 speed-up = fp32 seconds / bf16 seconds at the same batch; \
         above 1, bf16 is faster. CPU stolen: the larger share of the machine's time that the \
         hypervisor gave to other guests while the row's two precisions were timed (`-` in \
         reports older than the column); in bold above 5%, where the row timed a busy host as \
         much as the model. A CPU without bf16 units (AVX512-BF16 or AMX) emulates \
         bf16, and its bf16 rows beyond batch 1 are not measured.\n",
    );
    for (path, report) in reports {
        let p = &report.provenance;
        let units = if flags_have_bf16(&p.cpu_flags) {
            "bf16 units (AVX512-BF16 or AMX)"
        } else {
            "no bf16 units"
        };
        let build = p.build_commit.as_deref().map(|c| format!(", binary {c}")).unwrap_or_default();
        let _ = write!(
            md,
            "\n## {machine}, {scale} scale\n\n`{file}`: {cpu}, {cores} cores, {units}; device \
             {device}, {threads} torch threads; commit {commit}{build}, {utc}. Timed: {what}.\n\n\
             | model | batch | fp32 s/iteration | fp32 samples/s | bf16 s/iteration | bf16 \
             samples/s | bf16 speed-up | CPU stolen |\n|---|---|---|---|---|---|---|---|\n",
            machine = p.machine(),
            scale = report.scale,
            file = path.display(),
            cpu = p.cpu,
            cores = p.cores,
            device = p.device,
            threads = p.torch_threads,
            commit = p.commit,
            utc = p.utc,
            what = report.what,
        );
        let mut keys: Vec<(&str, usize)> = Vec::new();
        for r in &report.rows {
            if !keys.contains(&(r.model.as_str(), r.batch)) {
                keys.push((r.model.as_str(), r.batch));
            }
        }
        for (model, batch) in keys {
            let fp32 = report.row(model, "fp32", batch);
            let bf16 = report.row(model, "bf16", batch);
            let (f_s, f_rate) = seconds_cell(fp32);
            let (b_s, b_rate) = seconds_cell(bf16);
            let speedup = match (fp32, bf16) {
                (Some(f), Some(b)) => format!("{:.2}", f.median_s / b.median_s),
                _ => "-".into(),
            };
            let stolen =
                [fp32, bf16].iter().flatten().filter_map(|r| r.steal_fraction).reduce(f64::max);
            let stolen = match stolen {
                Some(f) if f > STEAL_WARNING => format!("**{:.0}%**", 100.0 * f),
                Some(f) => format!("{:.0}%", 100.0 * f),
                None => "-".into(),
            };
            let _ = writeln!(
                md,
                "| {model} | {batch} | {f_s} | {f_rate} | {b_s} | {b_rate} | {speedup} | {stolen} |"
            );
        }
        if !report.skipped.is_empty() {
            md.push_str("\nNot measured:\n\n");
            for s in &report.skipped {
                let _ = writeln!(md, "* {s}");
            }
        }
    }
    Some(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(model: &str, precision: &str, batch: usize, s: f64) -> Row {
        Row {
            model: model.into(),
            precision: precision.into(),
            batch,
            seconds: vec![s],
            median_s: s,
            samples_per_s: batch as f64 / s,
            steal_fraction: Some(0.01),
        }
    }

    #[test]
    fn the_speed_table_puts_bf16_beside_fp32_with_its_speed_up() {
        let mut provenance = Provenance::collect(tch::Device::Cpu);
        provenance.cpu_flags = vec!["avx512_bf16".into()];
        let report = Report {
            what: "one iteration".into(),
            scale: "paper".into(),
            height: 320,
            width: 160,
            cpu_bf16: true,
            rows: vec![
                row("sptptf", "fp32", 1, 1.5),
                row("sptptf", "fp32", 4, 4.0),
                Row { steal_fraction: Some(0.25), ..row("sptptf", "bf16", 1, 0.75) },
            ],
            skipped: vec!["sptptf bf16 batch 4: interrupted".into()],
            provenance,
        };
        let md = render_speed(&[(PathBuf::from("results/bench/x/iterations-paper.json"), report)])
            .expect("one report renders");
        // The bf16 row's 25% steal marks the line.
        assert!(
            md.contains("| sptptf | 1 | 1.500 | 0.667 | 0.750 | 1.333 | 2.00 | **25%** |"),
            "{md}"
        );
        // A batch measured in fp32 only has no bf16 cells and no speed-up.
        assert!(md.contains("| sptptf | 4 | 4.000 | 1.000 | - | - | - | 1% |"), "{md}");
        assert!(
            md.contains("`results/bench/x/iterations-paper.json`") && md.contains("bf16 units")
        );
        assert!(md.contains("* sptptf bf16 batch 4: interrupted"), "{md}");
        assert_eq!(render_speed(&[]), None);
    }

    #[test]
    fn a_bench_report_that_does_not_parse_is_refused_naming_file_and_field() {
        let dir = std::env::temp_dir().join(format!("tptf-bench-report-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("m")).unwrap();
        let path = dir.join("m/iterations-cpu.json");
        std::fs::write(&path, r#"{"what": "x", "scale": 3}"#).unwrap();
        let err = format!("{:#}", find_reports(&dir).unwrap_err());
        assert!(err.contains("iterations-cpu.json") && err.contains("scale"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }
}
