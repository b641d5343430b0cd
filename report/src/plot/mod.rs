//! The project's figures, each drawn once by `plotters` onto two backends: an SVG document and
//! a PNG (the bitmap backend, text in the DejaVu Sans face compiled into the binary, so that a
//! machine without fonts draws the same labels). Training curves (the loss log's moving average
//! and the score of every checkpoint), panels of success rates, and bar charts.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;
use tptf_runner::error::{bail, Context, Result, RunError};

mod panels;

pub use panels::{panels_figure, Panel, Point, Series};

/// One figure in both formats.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The SVG document.
    pub svg: String,
    /// The same drawing as PNG bytes.
    pub png: Vec<u8>,
}

impl Figure {
    /// The figure's two files for `stem` (a path without extension, or with `.svg`):
    /// `(stem.svg, SVG bytes)` and `(stem.png, PNG bytes)`.
    pub fn into_files(self, stem: &Path) -> [(std::path::PathBuf, Vec<u8>); 2] {
        [
            (stem.with_extension("svg"), self.svg.into_bytes()),
            (stem.with_extension("png"), self.png),
        ]
    }

    /// Writes both files (see [`Figure::into_files`]), each atomically.
    pub fn write(&self, stem: &Path) -> Result<()> {
        tptf_episode::write_atomic(&stem.with_extension("svg"), self.svg.as_bytes())?;
        Ok(tptf_episode::write_atomic(&stem.with_extension("png"), &self.png)?)
    }
}

/// A drawing that can be put on any `plotters` backend.
trait Drawing {
    /// Width and height in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws onto `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Registers the compiled-in font under the family name every figure uses, once per process.
fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        bail!("plot: the compiled-in DejaVu Sans font could not be parsed")
    }
}

/// The width a figure needs for its 18-pixel title on one line (DejaVu Sans averages under
/// 10 pixels per character at that size).
fn title_width(title: &str) -> u32 {
    10 * title.chars().count() as u32 + 40
}

/// Draws `drawing` as SVG and as PNG.
fn render(drawing: &impl Drawing) -> Result<Figure> {
    register_font()?;
    let (w, h) = drawing.size();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        drawing.draw(&root)?;
        root.present().map_err(|e| RunError::invalid(format!("plot: {e}")))?;
    }
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        drawing.draw(&root)?;
        root.present().map_err(|e| RunError::invalid(format!("plot: {e}")))?;
    }
    let png = crate::raster::encode_png(w as usize, h as usize, &rgb)?;
    Ok(Figure { svg, png })
}

/// One row of `loss.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct LossRow {
    /// Iteration.
    pub iteration: u64,
    /// Task of the iteration (multi-task runs only).
    pub task: Option<String>,
    /// Pick cross-entropy.
    pub pick: f64,
    /// Place cross-entropy.
    pub place: f64,
}

/// Parses `loss.csv`: `#` comment lines, then a single-task run's
/// `iteration,pick_loss,place_loss,seconds` or a multi-task run's
/// `iteration,task,pick_loss,place_loss,seconds` (the header says which).
pub fn read_losses(path: &Path) -> Result<Vec<LossRow>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines().enumerate().filter(|(_, line)| !line.starts_with('#'));
    let multi_task = match lines.next() {
        Some((_, h)) if h == tptf_runner::loss_log::LOSS_HEADER => false,
        Some((_, h)) if h == tptf_runner::loss_log::MULTI_TASK_LOSS_HEADER => true,
        Some((i, h)) => bail!("{} line {}: unknown loss-log header {h:?}", path.display(), i + 1),
        None => return Ok(Vec::new()),
    };
    let columns = if multi_task { 5 } else { 4 };
    lines
        .map(|(i, line)| {
            let f: Vec<&str> = line.split(',').collect();
            let bad = || {
                RunError::invalid(format!(
                    "{} line {}: expected {columns} fields, got {line:?}",
                    path.display(),
                    i + 1
                ))
            };
            if f.len() != columns {
                return Err(bad());
            }
            let (task, numbers) =
                if multi_task { (Some(f[1].to_string()), &f[2..]) } else { (None, &f[1..]) };
            Ok(LossRow {
                iteration: f[0].parse().map_err(|_| bad())?,
                task,
                pick: numbers[0].parse().map_err(|_| bad())?,
                place: numbers[1].parse().map_err(|_| bad())?,
            })
        })
        .collect()
}

fn moving_average(values: &[(f64, f64)], window: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(values.len());
    let mut sum = 0.0;
    for (i, &(x, y)) in values.iter().enumerate() {
        sum += y;
        if i >= window {
            sum -= values[i - window].1;
        }
        out.push((x, sum / (i + 1).min(window) as f64));
    }
    out
}

/// The two panels of a run's training curves.
struct TrainingCurves<'a> {
    title: &'a str,
    losses: &'a [LossRow],
    scores: &'a [(u64, f64, f64)],
    window: usize,
}

/// Writes a two-panel figure (`path` as SVG, and beside it as PNG): losses (moving average over
/// `window` iterations, log scale) and the mean ± SD score (%) of each checkpoint.
pub fn training_curves(
    path: &Path,
    title: &str,
    losses: &[LossRow],
    scores: &[(u64, f64, f64)],
    window: usize,
) -> Result<()> {
    render(&TrainingCurves { title, losses, scores, window })?.write(path)
}

impl Drawing for TrainingCurves<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 420)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (title, losses, scores, window) = (self.title, self.losses, self.scores, self.window);
        let (left, right) = root.split_horizontally(500);
        let max_it = losses.last().map(|r| r.iteration).unwrap_or(1).max(1) as f64;
        let pick: Vec<(f64, f64)> = losses.iter().map(|r| (r.iteration as f64, r.pick)).collect();
        let place: Vec<(f64, f64)> = losses.iter().map(|r| (r.iteration as f64, r.place)).collect();
        let (pick, place) = (moving_average(&pick, window), moving_average(&place, window));
        let all = pick.iter().chain(&place).map(|p| p.1).filter(|v| *v > 0.0);
        let (lo, hi) = all.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let (lo, hi) = if lo.is_finite() { (lo * 0.8, hi * 1.25) } else { (0.1, 10.0) };
        let mut chart = ChartBuilder::on(&left)
            .caption(format!("{title}: loss (moving average of {window})"), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..max_it, (lo..hi).log_scale())
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .y_desc("cross-entropy")
            .draw()
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        for (series, colour, label) in [(&pick, BLUE, "pick"), (&place, RED, "place")] {
            chart
                .draw_series(LineSeries::new(series.iter().copied(), colour))
                .map_err(|e| RunError::invalid(format!("plot: {e}")))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .draw()
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;

        let mut chart = ChartBuilder::on(&right)
            .caption("mean total reward on test episodes (± SD)", ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..max_it * 1.05, 0f64..105f64)
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .y_desc("%")
            .draw()
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        let points: Vec<(f64, f64)> = scores.iter().map(|&(it, m, _)| (it as f64, m)).collect();
        chart
            .draw_series(LineSeries::new(points.iter().copied(), GREEN.stroke_width(2)))
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 4, GREEN.filled())))
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        chart
            .draw_series(scores.iter().map(|&(it, m, sd)| {
                let x = it as f64;
                PathElement::new(vec![(x, (m - sd).max(0.0)), (x, (m + sd).min(100.0))], BLACK)
            }))
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        Ok(())
    }
}

/// Draws the score curves an evaluation changed ([`tptf_runner::eval::Evaluation::curves`]),
/// each beside its run's loss log ([`run_curves`]).
pub fn draw_curves(curves: &[tptf_runner::eval::Curve]) -> Result<()> {
    for c in curves {
        run_curves(&c.run_dir, c.only.as_deref(), &c.title, &c.scores, &c.path)?;
    }
    Ok(())
}

/// `curves.svg` of a run titled `title`: its loss log (only the iterations of task `only`,
/// when given) and the `(iteration, mean %, SD %)` score of each evaluated checkpoint.
pub fn run_curves(
    run_dir: &Path,
    only: Option<&str>,
    title: &str,
    scores: &[(u64, f64, f64)],
    out: &Path,
) -> Result<()> {
    let mut losses = read_losses(&run_dir.join("loss.csv"))?;
    if let Some(task) = only {
        losses.retain(|r| r.task.as_deref() == Some(task));
    }
    let window = (losses.len() / 40).clamp(1, 100);
    training_curves(out, title, &losses, scores, window)
}

/// A palette for one series per model.
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// The palette index of a model: its place in [`tptf_runner::config::MODEL_NAMES`], so that a model
/// has one colour in every figure (other labels take the next free colours).
pub fn model_colour(model: &str) -> usize {
    let names = tptf_runner::config::MODEL_NAMES;
    names.iter().position(|m| *m == model).unwrap_or(names.len())
}

/// One series of [`score_curves`]: a label and `(iteration, mean %, low %, high %)` points.
pub type ScoreSeries = (String, Vec<(u64, f64, f64, f64)>);

/// Writes a figure (`path` as SVG, and beside it as PNG) of test score against training
/// iteration, one line per series with its interval as error bars, and an 80% reference line.
/// A series named after a model has the model's colour; where two series would share one
/// (two seeds or machines of one model), every series takes the colour of its position.
pub fn score_curves(path: &Path, title: &str, series: &[ScoreSeries]) -> Result<()> {
    let mut colours: Vec<usize> = series.iter().map(|(label, _)| model_colour(label)).collect();
    let mut distinct = colours.clone();
    distinct.sort_unstable();
    distinct.dedup();
    if distinct.len() < colours.len() {
        colours = (0..series.len()).collect();
    }
    let panel = Panel {
        title: String::new(),
        x_desc: "training iteration".into(),
        y_desc: "mean total reward on test episodes (%)".into(),
        log_x: false,
        reference_y: Some(80.0),
        notes: Vec::new(),
        series: series
            .iter()
            .zip(colours)
            .map(|((label, points), colour)| Series {
                label: label.clone(),
                colour,
                reference: false,
                points: points
                    .iter()
                    .map(|&(it, y, lo, hi)| Point { x: it as f64, y, interval: Some((lo, hi)) })
                    .collect(),
            })
            .collect(),
    };
    panels_figure(title, &[panel], 1)?.write(path)
}

/// One group of bars of a [`bars_figure`] panel: a label per bar set and one value per category.
#[derive(Debug, Clone, PartialEq)]
pub struct Bars {
    /// Legend entry ("ours", "thesis").
    pub label: String,
    /// One value per category (None: not known, no bar).
    pub values: Vec<Option<f64>>,
}

/// A figure of bar panels, one per `(title, bar sets)`: the categories (models) along x, one
/// bar per set side by side.
pub fn bars_figure(
    title: &str,
    categories: &[String],
    panels: &[(String, Vec<Bars>)],
    cols: usize,
) -> Result<Figure> {
    render(&BarPanels { title, categories, panels, cols: cols.clamp(1, panels.len().max(1)) })
}

/// The drawing behind [`bars_figure`].
struct BarPanels<'a> {
    title: &'a str,
    categories: &'a [String],
    panels: &'a [(String, Vec<Bars>)],
    cols: usize,
}

impl Drawing for BarPanels<'_> {
    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(self.cols).max(1);
        ((420 * self.cols as u32 + 20).max(title_width(self.title)), 300 * rows as u32 + 50)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (categories, panels, cols) = (self.categories, self.panels, self.cols);
        let rows = panels.len().div_ceil(cols).max(1);
        let root = root
            .titled(self.title, ("sans-serif", 18))
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        for ((caption, sets), area) in panels.iter().zip(&root.split_evenly((rows, cols))) {
            let top =
                sets.iter().flat_map(|s| s.values.iter().flatten()).fold(0f64, |a, &v| a.max(v));
            let n = categories.len().max(1);
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 14))
                .margin(8)
                .x_label_area_size(32)
                .y_label_area_size(48)
                .build_cartesian_2d(0f64..n as f64, 0f64..(top * 1.15).max(1e-9))
                .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
            let names = categories.to_vec();
            let label = move |x: &f64| {
                let k = x.floor() as usize;
                if (x - k as f64 - 0.5).abs() < 1e-6 {
                    names.get(k).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            };
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(2 * n + 1)
                .x_label_formatter(&label)
                .draw()
                .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
            let width = 0.8 / sets.len().max(1) as f64;
            for (j, set) in sets.iter().enumerate() {
                let colour = PALETTE[j % PALETTE.len()];
                let style = if j == 0 { colour.filled() } else { colour.mix(0.5).filled() };
                chart
                    .draw_series(set.values.iter().enumerate().filter_map(|(k, v)| {
                        v.map(|v| {
                            let x0 = k as f64 + 0.1 + j as f64 * width;
                            Rectangle::new([(x0, 0.0), (x0 + width * 0.95, v)], style)
                        })
                    }))
                    .map_err(|e| RunError::invalid(format!("plot: {e}")))?
                    .label(set.label.as_str())
                    .legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 12, y + 4)], style));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .label_font(("sans-serif", 11))
                .border_style(BLACK)
                .background_style(WHITE.mix(0.8))
                .draw()
                .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        }
        Ok(())
    }
}
