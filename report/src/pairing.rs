//! A paired run's verdict (`paper/<grid>-pairing.md`, written by `tptf paper`): whether a grid
//! that changes one thing against another ([`ScaleSpec::pairs_with`]: the cpu grid at a
//! quarter of its width) orders the models of the paired tasks as the other grid does.
//!
//! Per task, each model's single-task cell is its L4 mean with the 95% interval of the tables
//! ([`crate::paper::Ours`]). Two models are **tied** in a grid when each one's mean lies inside
//! the other's interval (the difference is inside both runs' intervals); otherwise the one with
//! the higher mean is above. The order **changed** when some pair is above one way in one grid
//! and the other way in the other; a pair tied in either grid is no change of order. The
//! verdict is pending until every model the grid plans for the task has both cells.

use crate::paper::{Ours, Results};
use std::fmt::Write as _;
use tptf_runner::error::Result;
use tptf_runner::grid::{self, Family, Over, RunKey, ScaleSpec, ScaledTable, TableSpec};

/// Where two models stand against each other in one grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// Not a tie, and the first model's mean is the higher.
    Above,
    /// Not a tie, and the first model's mean is the lower.
    Below,
    /// Each mean inside the other's interval.
    Tie,
}

impl Order {
    /// The order of cell `a` against cell `b`.
    pub fn of(a: &Ours, b: &Ours) -> Self {
        let inside = |x: f64, o: &Ours| o.interval.0 <= x && x <= o.interval.1;
        if inside(a.mean, b) && inside(b.mean, a) {
            Self::Tie
        } else if a.mean > b.mean {
            Self::Above
        } else {
            Self::Below
        }
    }

    fn sign(self) -> &'static str {
        match self {
            Self::Above => ">",
            Self::Below => "<",
            Self::Tie => "tie",
        }
    }
}

/// The pairing's outcome on one task.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TaskVerdict {
    /// Some model lacks a cell in one of the grids (the models named).
    Pending(Vec<String>),
    /// No pair ordered one way in one grid and the other way in the other.
    Unchanged,
    /// The pairs whose order flipped (`a`, `b`).
    Changed(Vec<(String, String)>),
}

/// One task of the pairing: every planned model's cells in both grids and the verdict.
#[derive(Debug, Clone)]
pub struct TaskPairing {
    /// The task.
    pub task: String,
    /// Per model: its cell in the other grid, then in this one.
    pub cells: Vec<(String, Option<Ours>, Option<Ours>)>,
    /// Every pair of models (in the order of `cells`) with its order in both grids.
    pub pairs: Vec<PairOrder>,
    /// The verdict.
    pub verdict: TaskVerdict,
}

/// Two models' order in the other grid and in this one (None: a cell is missing).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PairOrder {
    /// The first model.
    pub a: String,
    /// The second model.
    pub b: String,
    /// `a` against `b` in the other grid.
    pub before: Option<Order>,
    /// `a` against `b` in this grid.
    pub after: Option<Order>,
}

impl PairOrder {
    /// Whether the pair is ordered one way in one grid and the other way in the other.
    pub fn flipped(&self) -> bool {
        match (self.before, self.after) {
            (Some(x), Some(y)) => x != Order::Tie && y != Order::Tie && x != y,
            _ => false,
        }
    }
}

/// The runs `g` plans of `task` alone at its first demo count and seed: one per model, in plan
/// order.
fn planned(tables: &[TableSpec], g: &ScaleSpec, task: &str) -> Vec<RunKey> {
    let scaled: Vec<ScaledTable> = tables.iter().map(|t| ScaledTable::new(t.clone(), g)).collect();
    let mut keys: Vec<RunKey> = grid::plan(&scaled, g)
        .into_iter()
        .filter(|k| matches!(&k.family, Family::SingleTask { task: t } if t == task))
        .filter(|k| k.seed == g.seed)
        .collect();
    let first = keys.iter().map(|k| k.demos).min();
    keys.retain(|k| Some(k.demos) == first);
    keys
}

/// The pairing of `g` against the grid it names (`other`), from the runs under `root`
/// (`results/grid`); None when `g` pairs with no grid.
pub fn pair(
    root: &std::path::Path,
    tables: &[TableSpec],
    g: &ScaleSpec,
    other: &ScaleSpec,
) -> Result<Option<Vec<TaskPairing>>> {
    let Some(p) = &g.pairs_with else { return Ok(None) };
    let mut ours = Results::new(root).with_grid(g.clone());
    let mut theirs = Results::new(root).with_grid(other.clone());
    let mut out = Vec::new();
    for task in &p.tasks {
        let mut cells = Vec::new();
        for key in planned(tables, g, task) {
            let a = theirs.cell_at(other.scale, &key, Some(task), Over::L4)?;
            let b = ours.cell_at(g.scale, &key, Some(task), Over::L4)?;
            cells.push((key.model.clone(), a, b));
        }
        let order = |x: &Option<Ours>, y: &Option<Ours>| Some(Order::of(x.as_ref()?, y.as_ref()?));
        let mut pairs = Vec::new();
        for (i, (a, a0, a1)) in cells.iter().enumerate() {
            for (b, b0, b1) in &cells[i + 1..] {
                let (before, after) = (order(a0, b0), order(a1, b1));
                pairs.push(PairOrder { a: a.clone(), b: b.clone(), before, after });
            }
        }
        let missing: Vec<String> = cells
            .iter()
            .filter(|(_, a, b)| a.is_none() || b.is_none())
            .map(|(m, _, _)| m.clone())
            .collect();
        let flipped: Vec<(String, String)> =
            pairs.iter().filter(|p| p.flipped()).map(|p| (p.a.clone(), p.b.clone())).collect();
        let verdict = if !missing.is_empty() {
            TaskVerdict::Pending(missing)
        } else if flipped.is_empty() {
            TaskVerdict::Unchanged
        } else {
            TaskVerdict::Changed(flipped)
        };
        out.push(TaskPairing { task: task.clone(), cells, pairs, verdict });
    }
    Ok(Some(out))
}

fn cell_text(c: &Option<Ours>) -> String {
    match c {
        Some(o) => format!("{:.1} [{:.1}, {:.1}]", o.mean, o.interval.0, o.interval.1),
        None => "missing".into(),
    }
}

/// The rank of each model by mean in one grid (1 = highest; equal means share a rank).
fn ranks(cells: &[Option<&Ours>]) -> Vec<Option<usize>> {
    cells
        .iter()
        .map(|c| c.map(|o| 1 + cells.iter().flatten().filter(|other| other.mean > o.mean).count()))
        .collect()
}

/// `paper/<grid>-pairing.md`: per task, both grids' cells and ranks, every pair's order in
/// each grid, and the verdict.
pub fn document(g: &ScaleSpec, other: &ScaleSpec, tasks: &[TaskPairing]) -> String {
    let (ours, theirs) = (g.grid_name(), other.grid_name());
    let mut md = format!(
        "# {ours} against {theirs}: does the change order the models differently?\n\n\
         Generated by `tptf paper` from `results/grid/{ours}/` and `results/grid/{theirs}/` \
         (nothing typed by hand). {}\n\n\
         Each cell is a model's single-task L4 mean with its 95% interval (the tables'). Two \
         models are tied in a grid when each one's mean lies inside the other's interval; \
         otherwise the higher mean is above. The order changed when a pair is above one way in \
         one grid and the other way in the other; a tie in either grid is no change of order.\n\n",
        g.description.split_whitespace().collect::<Vec<_>>().join(" ")
    );
    md.push_str("| task | verdict |\n|---|---|\n");
    for t in tasks {
        let verdict = match &t.verdict {
            TaskVerdict::Pending(m) => format!("**pending** (no cell yet: {})", m.join(", ")),
            TaskVerdict::Unchanged => "**order unchanged**".into(),
            TaskVerdict::Changed(p) => {
                let pairs: Vec<String> = p.iter().map(|(a, b)| format!("{a} / {b}")).collect();
                format!("**order changed** ({})", pairs.join("; "))
            }
        };
        let _ = writeln!(md, "| {} | {verdict} |", t.task);
    }
    for t in tasks {
        let _ = write!(
            md,
            "\n## {}\n\n| model | {theirs}: L4 [95% CI] | rank | {ours}: L4 [95% CI] | rank |\n\
             |---|---|---|---|---|\n",
            t.task
        );
        let before: Vec<Option<&Ours>> = t.cells.iter().map(|(_, a, _)| a.as_ref()).collect();
        let after: Vec<Option<&Ours>> = t.cells.iter().map(|(_, _, b)| b.as_ref()).collect();
        let (r0, r1) = (ranks(&before), ranks(&after));
        let rank = |r: Option<usize>| r.map_or("-".to_string(), |r| r.to_string());
        for (i, (m, a, b)) in t.cells.iter().enumerate() {
            let _ = writeln!(
                md,
                "| {m} | {} | {} | {} | {} |",
                cell_text(a),
                rank(r0[i]),
                cell_text(b),
                rank(r1[i])
            );
        }
        let _ = write!(md, "\n| pair | {theirs} | {ours} | changed |\n|---|---|---|---|\n");
        for p in &t.pairs {
            let text = |o: Option<Order>| o.map_or("-", Order::sign);
            let changed = match (p.before, p.after) {
                (Some(_), Some(_)) if p.flipped() => "yes",
                (Some(_), Some(_)) => "no",
                _ => "-",
            };
            let _ = writeln!(
                md,
                "| {} / {} | {} | {} | {changed} |",
                p.a,
                p.b,
                text(p.before),
                text(p.after)
            );
        }
    }
    md
}
