//! The thesis's tables rendered from `results/` (`tptf paper`, `make paper`): nothing is run.
//!
//! Each table of `configs/tables/` becomes `paper/table-<id>.{md,csv,tex}`, one row per cell
//! of the thesis's table (model × training × task × demos [× κ] × aggregate), with our number
//! beside the thesis's. Our number comes from the grid's exported runs
//! (`results/grid/<scale>/<run>/`), at the largest scale that has the run (paper, then cpu,
//! then smoke), and carries that scale; a cell no run covers is shown as missing.
//!
//! Our numbers are recomputed from the per-checkpoint episode files of each run, so every
//! export renders the same way:
//!
//! * per task: mean total reward over the pooled episodes of the aggregate's checkpoints (L4:
//!   the last `eval.last`; all: every one), as SD the thesis's convention (the mean of the
//!   per-checkpoint SDs), and a 95% interval for the mean from the pooled episodes (normal
//!   approximation, `± 1.96 · SD_pooled / √n`; the episodes of one seed at several checkpoints
//!   are not independent, so it is optimistic when checkpoints agree);
//! * across tasks: the mean over tasks of the task means, the mean over tasks of the task SDs
//!   (the thesis's convention; it reproduces Table A.5's "50.9 (20.3)" from Table 4.1's cells),
//!   and the interval `± 1.96 · √(Σ SD_i² / n_i) / m` over the `m` tasks the scale has (fewer
//!   than ten below the paper scale: the row says how many).
//!
//! Table 4.3 comes from `results/complexity/*.json` (`tptf complexity --out`), with the thesis's
//! row that each report carries.

mod complexity;
mod curves;
mod figures;
mod results;
mod table;
mod thesis;

pub use complexity::{complexity_figure, model_sizes, render_complexity, ModelSize};
pub use curves::{curve_study, learning_curves, plateau, Plateau, PLATEAU_RISE, PLATEAU_WINDOW};
pub use figures::{size_figure_panels, table_figure_panels, table_figures};
pub use results::{Ours, Results, RunCost};
pub use table::{render, table_rows, Row};
pub use thesis::{read_all_thesis_csvs, read_thesis_csv, CellKey, ThesisValue};

use tptf_runner::experiment::Scale;

/// Scales in the order a cell prefers them.
pub const SCALES: [Scale; 3] = [Scale::Paper, Scale::Cpu, Scale::Smoke];
