//! Training curves as SVG: the loss log (moving average) and the score of every checkpoint.

use anyhow::{anyhow, bail, Context, Result};
use plotters::prelude::*;
use std::path::Path;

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
        Some((_, h)) if h == crate::commands::train::LOSS_HEADER => false,
        Some((_, h)) if h == crate::commands::train::MULTI_TASK_LOSS_HEADER => true,
        Some((i, h)) => bail!("{} line {}: unknown loss-log header {h:?}", path.display(), i + 1),
        None => return Ok(Vec::new()),
    };
    let columns = if multi_task { 5 } else { 4 };
    lines
        .map(|(i, line)| {
            let f: Vec<&str> = line.split(',').collect();
            let bad = || {
                anyhow!(
                    "{} line {}: expected {columns} fields, got {line:?}",
                    path.display(),
                    i + 1
                )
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

/// Writes a two-panel SVG: losses (moving average over `window` iterations, log scale) and the
/// mean ± SD score (%) of each checkpoint.
pub fn training_curves(
    path: &Path,
    title: &str,
    losses: &[LossRow],
    scores: &[(u64, f64, f64)],
    window: usize,
) -> Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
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
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .y_desc("cross-entropy")
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
        for (series, colour, label) in [(&pick, BLUE, "pick"), (&place, RED, "place")] {
            chart
                .draw_series(LineSeries::new(series.iter().copied(), colour))
                .map_err(|e| anyhow!("plot: {e}"))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;

        let mut chart = ChartBuilder::on(&right)
            .caption("mean total reward on test episodes (± SD)", ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..max_it * 1.05, 0f64..105f64)
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .y_desc("%")
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
        let points: Vec<(f64, f64)> = scores.iter().map(|&(it, m, _)| (it as f64, m)).collect();
        chart
            .draw_series(LineSeries::new(points.iter().copied(), GREEN.stroke_width(2)))
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 4, GREEN.filled())))
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .draw_series(scores.iter().map(|&(it, m, sd)| {
                let x = it as f64;
                PathElement::new(vec![(x, (m - sd).max(0.0)), (x, (m + sd).min(100.0))], BLACK)
            }))
            .map_err(|e| anyhow!("plot: {e}"))?;
        root.present().map_err(|e| anyhow!("plot: {e}"))?;
    }
    Ok(tptf_episode::write_atomic(path, svg.as_bytes())?)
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

/// One series of [`score_curves`]: a label and `(iteration, mean %, low %, high %)` points.
pub type ScoreSeries = (String, Vec<(u64, f64, f64, f64)>);

/// Writes an SVG of test score against training iteration, one line per series with its
/// interval as error bars, and an 80% reference line.
pub fn score_curves(path: &Path, title: &str, series: &[ScoreSeries]) -> Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 440)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
        let max_it =
            series.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)).max().unwrap_or(1).max(1) as f64;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..max_it * 1.05, 0f64..105f64)
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .configure_mesh()
            .x_desc("training iteration")
            .y_desc("mean total reward on test episodes (%)")
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .draw_series(LineSeries::new([(0.0, 80.0), (max_it * 1.05, 80.0)], BLACK.mix(0.3)))
            .map_err(|e| anyhow!("plot: {e}"))?;
        for (k, (label, points)) in series.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let line: Vec<(f64, f64)> = points.iter().map(|p| (p.0 as f64, p.1)).collect();
            chart
                .draw_series(LineSeries::new(line.iter().copied(), colour.stroke_width(2)))
                .map_err(|e| anyhow!("plot: {e}"))?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
            chart
                .draw_series(line.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| anyhow!("plot: {e}"))?;
            chart
                .draw_series(points.iter().map(|&(it, _, lo, hi)| {
                    PathElement::new(vec![(it as f64, lo), (it as f64, hi)], colour)
                }))
                .map_err(|e| anyhow!("plot: {e}"))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
        root.present().map_err(|e| anyhow!("plot: {e}"))?;
    }
    Ok(tptf_episode::write_atomic(path, svg.as_bytes())?)
}
