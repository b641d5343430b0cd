//! The reports of tptf, from what the runs wrote (`results/`): nothing here trains or
//! simulates.
//!
//! * [`site`]: `paper/` as a whole, rendered from `results/` and `configs/tables/`;
//! * [`paper`]: loading a grid's results and the thesis's tables, the table rows and their
//!   Markdown, CSV and LaTeX, the complexity table, the learning-curve figures;
//! * [`claims`]: the thesis's five claims decided from the results (`paper/claims.md`);
//! * [`pairing`]: whether a paired grid (a smaller width) orders the models as the grid it
//!   pairs with does (`paper/<grid>-pairing.md`);
//! * [`stats`]: the z-value and interval estimators every report shares;
//! * [`dataset`]: a demonstration dataset's statistics and sampled steps;
//! * [`speed`]: the training-speed reports (`paper/speed.md`);
//! * [`plot`] and [`raster`]: the figures (SVG and PNG) and images;
//! * [`viz`]: the figures of `tptf viz` and `tptf scenes`.
//!
//! Errors are the runner's [`tptf_runner::error::RunError`]: a report fails on what a run
//! wrote, and says which file.

pub mod claims;
pub mod dataset;
pub mod pairing;
pub mod paper;
pub mod plot;
pub mod raster;
pub mod site;
pub mod speed;
pub mod stats;
pub mod viz;
