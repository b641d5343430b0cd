//! The loss log `loss.csv` of a run: its format, written by [`crate::train`] and read by the
//! reports, in one place.
//!
//! The file starts with one `#` comment line per training call that wrote it
//! ([`call_comment`]: commit, binary, machine, first iteration), then the CSV header
//! ([`LOSS_HEADER`], or [`MULTI_TASK_LOSS_HEADER`] with a `task` column) and one row per
//! iteration. At every checkpoint a comment ([`steal_comment`]) records the share of the
//! machine's CPU time the hypervisor stole since the previous one: on a shared VM the `seconds`
//! are wall time, not the machine's work. `numpy.loadtxt` and `pandas.read_csv(comment="#")`
//! skip the comments.

use crate::error::{Context, Result};
use crate::provenance::Provenance;
use std::path::Path;
use tptf_episode::write_atomic;

/// The loss log's header of a single-task run.
pub const LOSS_HEADER: &str = "iteration,pick_loss,place_loss,seconds";
/// The loss log's header of a multi-task run.
pub const MULTI_TASK_LOSS_HEADER: &str = "iteration,task,pick_loss,place_loss,seconds";

/// The loss log's comment at a checkpoint: the share of the machine's CPU time stolen by the
/// hypervisor ([`crate::provenance::StealMeter`]) while iterations `first..=last` trained, e.g.
/// `# cpu steal over iterations 1-250: 12.5% of the machine's time`.
pub fn steal_comment(first: u64, last: u64, fraction: f64) -> String {
    format!(
        "# cpu steal over iterations {first}-{last}: {:.1}% of the machine's time",
        100.0 * fraction
    )
}

/// The iterations and stolen share (0 to 1) of a [`steal_comment`] line; `None` for any other
/// line.
pub fn parse_steal_comment(line: &str) -> Option<(u64, u64, f64)> {
    let rest = line.strip_prefix("# cpu steal over iterations ")?;
    let (range, rest) = rest.split_once(": ")?;
    let (first, last) = range.split_once('-')?;
    let percent = rest.strip_suffix("% of the machine's time")?;
    Some((first.parse().ok()?, last.parse().ok()?, percent.parse::<f64>().ok()? / 100.0))
}

/// One training call of a run, as its loss log's first lines record it ([`call_comment`]): a
/// run trained, resumed or restarted by several calls has one line per call.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TrainingCall {
    /// The iteration the call started from: 0, or the checkpoint it resumed.
    pub from: u64,
    /// The work tree's commit when the call ran (`-dirty` with uncommitted edits).
    pub commit: String,
    /// The commit the binary was built from; `None` where the line predates that record or the
    /// binary did not know it.
    pub binary: Option<String>,
    /// The CPU's model name.
    pub cpu: String,
    /// Torch's intra-op threads.
    pub torch_threads: u64,
}

/// The loss log's line of a training call starting at iteration `keep`: the commit, binary,
/// machine, device and precision it trained with, e.g. `# tptf train from iteration 250:
/// commit C, binary B, host H, cpu CPU (2 cores, 2 torch threads), device cpu, precision fp32,
/// UTC; config: config.yaml`.
pub fn call_comment(
    keep: u64,
    p: &Provenance,
    precision: tptf_core::precision::Precision,
) -> String {
    format!(
        "# tptf train from iteration {keep}: commit {}, binary {}, host {}, cpu {} ({} cores, {} \
         torch threads), device {}, precision {}, {}; config: config.yaml",
        p.commit,
        p.build_commit.as_deref().unwrap_or("unknown"),
        p.hostname,
        p.cpu,
        p.cores,
        p.torch_threads,
        p.device,
        precision.name(),
        p.utc
    )
}

/// The [`TrainingCall`] of a [`call_comment`] line, also of the older lines without the binary
/// (or the precision); `None` for any other line.
pub fn parse_call_comment(line: &str) -> Option<TrainingCall> {
    let rest = line.strip_prefix("# tptf train from iteration ")?;
    let (from, rest) = rest.split_once(": commit ")?;
    let (commit, rest) = rest.split_once(", ")?;
    let (binary, rest) = match rest.strip_prefix("binary ") {
        Some(rest) => {
            let (binary, rest) = rest.split_once(", ")?;
            ((binary != "unknown").then(|| binary.to_string()), rest)
        }
        None => (None, rest),
    };
    // A host name holds no ", cpu "; a CPU's name may hold parentheses ("Intel(R)"), never " (".
    let (_host, rest) = rest.strip_prefix("host ")?.split_once(", cpu ")?;
    let (cpu, rest) = rest.split_once(" (")?;
    let (counts, _) = rest.split_once(" torch threads)")?;
    let (_cores, threads) = counts.split_once(" cores, ")?;
    Some(TrainingCall {
        from: from.parse().ok()?,
        commit: commit.to_string(),
        binary,
        cpu: cpu.to_string(),
        torch_threads: threads.parse().ok()?,
    })
}

/// Opens `loss.csv` for appending after cutting it back to the rows of iterations `<= keep`
/// (rows written after the checkpoint a resumed run starts from). The file starts with one
/// `#` comment line per training call that wrote it (commit, machine, first iteration), then
/// the CSV header and rows (`numpy.loadtxt` and `pandas.read_csv(comment="#")` skip them).
pub fn open_loss_log(
    path: &Path,
    header: &str,
    keep: u64,
    device: tch::Device,
    precision: tptf_core::precision::Precision,
) -> Result<std::fs::File> {
    let p = Provenance::collect(device);
    let mut comments = Vec::new();
    let mut rows = vec![header.to_string()];
    let columns = header.split(',').count();
    if path.exists() {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        // A steal record of iterations past `keep` (a newer checkpoint that did not survive)
        // goes with their rows.
        comments.extend(
            text.lines()
                .filter(|l| l.starts_with('#'))
                .filter(|l| parse_steal_comment(l).is_none_or(|(_, last, _)| last <= keep))
                .map(str::to_string),
        );
        rows.extend(
            text.lines()
                .skip(1)
                .filter(|l| {
                    // A row cut short (a full disk, a kill mid-write) is never kept.
                    let fields: Vec<&str> = l.split(',').collect();
                    fields.len() == columns
                        && fields.last().is_some_and(|s| s.parse::<f64>().is_ok())
                        && fields[0].parse::<u64>().is_ok_and(|i| i <= keep)
                })
                .map(str::to_string),
        );
    }
    comments.push(call_comment(keep, &p, precision));
    comments.extend(rows);
    write_atomic(path, (comments.join("\n") + "\n").as_bytes())?;
    std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_loss_log_drops_the_rows_and_steal_records_past_its_checkpoint() {
        let dir = std::env::temp_dir().join(format!("tptf-loss-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("loss.csv");
        // Checkpoints at 2 and 4 were written, but the run resumes from 2 (4 was damaged).
        let log = format!(
            "# tptf train from iteration 0: commit c\n{LOSS_HEADER}\n1,1,1,0.5\n2,1,1,0.5\n{}\n\
             3,1,1,0.5\n4,1,1,0.5\n{}\n",
            steal_comment(1, 2, 0.25),
            steal_comment(3, 4, 0.5),
        );
        std::fs::write(&path, log).unwrap();
        drop(open_loss_log(&path, LOSS_HEADER, 2, tch::Device::Cpu, Default::default()).unwrap());
        let text = std::fs::read_to_string(&path).unwrap();
        let steal: Vec<_> = text.lines().filter_map(parse_steal_comment).collect();
        assert_eq!(steal, [(1, 2, 0.25)], "{text}");
        let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).skip(1).collect();
        assert_eq!(rows, ["1,1,1,0.5", "2,1,1,0.5"]);
        assert_eq!(text.lines().filter(|l| l.starts_with("# tptf train from")).count(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_training_calls_line_reads_back_and_so_do_the_older_lines_without_its_binary() {
        let mut p = Provenance::collect(tch::Device::Cpu);
        p.cpu = "Intel(R) Xeon(R) Processor".into();
        p.build_commit = Some("b".repeat(40));
        let line = call_comment(250, &p, tptf_core::precision::Precision::Fp32);
        let call = parse_call_comment(&line).unwrap();
        assert_eq!(call.from, 250);
        assert_eq!(
            (call.commit, call.binary.as_deref()),
            (p.commit.clone(), p.build_commit.as_deref())
        );
        assert_eq!(
            (call.cpu.as_str(), call.torch_threads),
            (p.cpu.as_str(), p.torch_threads as u64)
        );
        p.build_commit = None;
        let line = call_comment(0, &p, tptf_core::precision::Precision::Fp32);
        assert_eq!(parse_call_comment(&line).unwrap().binary, None, "{line}");
        // Written before the binary and the precision were recorded.
        let old = "# tptf train from iteration 0: commit c-dirty, host vm, cpu AMD EPYC (2 cores, \
                   1 torch threads), device cpu, 2026-12-15T12:54:58Z; config: config.yaml";
        let call = parse_call_comment(old).unwrap();
        assert_eq!(
            call,
            TrainingCall {
                from: 0,
                commit: "c-dirty".into(),
                binary: None,
                cpu: "AMD EPYC".into(),
                torch_threads: 1
            }
        );
        assert_eq!(parse_call_comment("# tptf train from iteration 0: commit c"), None);
        assert_eq!(parse_call_comment(&steal_comment(1, 2, 0.5)), None);
    }

    #[test]
    fn a_steal_comment_reads_back_and_nothing_else_does() {
        assert_eq!(parse_steal_comment(&steal_comment(251, 500, 0.125)), Some((251, 500, 0.125)));
        assert_eq!(parse_steal_comment("# tptf train from iteration 0: commit c"), None);
        assert_eq!(parse_steal_comment("1,1,1,0.5"), None);
    }
}
