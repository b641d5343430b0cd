//! The thesis's own numbers: its CSVs of `configs/tables/thesis/`, one value per cell.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tptf_runner::error::{Context, Result, RunError};
use tptf_runner::grid::Over;

/// One of the thesis's numbers (`configs/tables/thesis/*.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThesisValue {
    /// Mean, percent.
    pub mean: f64,
    /// SD, percent (None: the thesis prints only a mean).
    pub sd: Option<f64>,
}

/// Key of a cell: model, task (`all` across tasks), demos, κ (None: single-task), aggregate.
pub type CellKey = (String, String, usize, Option<u64>, Over);

/// Reads a thesis CSV (`model,task,demos,kappa,aggregate,mean,sd`, `#` comments); errors name
/// the file and line.
pub fn read_thesis_csv(path: &Path) -> Result<BTreeMap<CellKey, ThesisValue>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = BTreeMap::new();
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.starts_with('#') && !l.is_empty());
    let header = lines.next().map(|(_, h)| h);
    if header != Some("model,task,demos,kappa,aggregate,mean,sd") {
        tptf_runner::bail!(
            "{}: expected the header model,task,demos,kappa,aggregate,mean,sd",
            path.display()
        );
    }
    for (i, line) in lines {
        let bad = |what: &str| {
            RunError::invalid(format!("{} line {}: {what}: {line:?}", path.display(), i + 1))
        };
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 7 {
            return Err(bad("expected 7 fields"));
        }
        let over = match f[4] {
            "l4" => Over::L4,
            "all" => Over::All,
            _ => return Err(bad("field `aggregate` must be l4 or all")),
        };
        let kappa = if f[3].is_empty() {
            None
        } else {
            Some(f[3].parse().map_err(|_| bad("field `kappa`"))?)
        };
        let sd =
            if f[6].is_empty() { None } else { Some(f[6].parse().map_err(|_| bad("field `sd`"))?) };
        let value = ThesisValue { mean: f[5].parse().map_err(|_| bad("field `mean`"))?, sd };
        let key = (
            f[0].to_string(),
            f[1].to_string(),
            f[2].parse().map_err(|_| bad("field `demos`"))?,
            kappa,
            over,
        );
        out.insert(key, value);
    }
    Ok(out)
}

/// Every thesis CSV of `dir` (`configs/tables/thesis/`) in one map; a cell printed in several
/// tables keeps the first file's number (file names in order).
pub fn read_all_thesis_csvs(dir: &Path) -> Result<BTreeMap<CellKey, ThesisValue>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect();
    files.sort();
    let mut all = BTreeMap::new();
    for f in files {
        for (k, v) in read_thesis_csv(&f)? {
            all.entry(k).or_insert(v);
        }
    }
    Ok(all)
}
