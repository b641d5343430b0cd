//! Panels of success rates ([`panels_figure`]): charts of lines with error bars, ours solid and
//! the thesis's hollow, on a grid.

use super::{render, title_width, Drawing, Figure, PALETTE};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use tptf_runner::error::{Result, RunError};

/// One point of a [`Series`]: x, y and an optional interval for y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Position on the x axis (before any log transform).
    pub x: f64,
    /// Value, percent.
    pub y: f64,
    /// 95% interval of the value, drawn as an error bar.
    pub interval: Option<(f64, f64)>,
}

/// One line of a [`Panel`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub label: String,
    /// Colour index into the palette: a model keeps its colour across panels and figures.
    pub colour: usize,
    /// A reference series (the thesis's numbers): thin line, hollow markers.
    pub reference: bool,
    /// The points, in x order.
    pub points: Vec<Point>,
}

/// One chart of a [`panels_figure`] figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption.
    pub title: String,
    /// Axis descriptions.
    pub x_desc: String,
    /// Axis descriptions.
    pub y_desc: String,
    /// Plot x on a log₁₀ axis (demonstrations, κ).
    pub log_x: bool,
    /// A horizontal reference line (80% for success rates).
    pub reference_y: Option<f64>,
    /// The lines.
    pub series: Vec<Series>,
    /// Text drawn at `(x, y)` (x before any log transform), e.g. the model at each size.
    pub notes: Vec<(f64, f64, String)>,
}

/// A figure of panels on a grid of `cols` columns, each a 0–105% chart of its series (mean
/// with error bars; reference series hollow). Every plotting function of the crate goes
/// through it or [`bars_figure`](super::bars_figure).
pub fn panels_figure(title: &str, panels: &[Panel], cols: usize) -> Result<Figure> {
    render(&Panels { title, panels, cols: cols.clamp(1, panels.len().max(1)) })
}

/// The drawing behind [`panels_figure`].
struct Panels<'a> {
    title: &'a str,
    panels: &'a [Panel],
    cols: usize,
}

impl Drawing for Panels<'_> {
    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(self.cols).max(1);
        (
            (360 * self.cols as u32 + 20).max(720).max(title_width(self.title)),
            300 * rows as u32 + 50,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let rows = self.panels.len().div_ceil(self.cols).max(1);
        let root = root
            .titled(self.title, ("sans-serif", 18))
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
        for (panel, area) in self.panels.iter().zip(&root.split_evenly((rows, self.cols))) {
            draw_panel(area, panel)?;
        }
        Ok(())
    }
}

/// Draws `panel` onto `area`: its axes (x range from [`x_range`], ticks from
/// [`x_tick_label`]), the reference line, every series ([`draw_line_series`]), the notes and
/// the legend.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let fx = |x: f64| if panel.log_x { x.max(1e-9).log10() } else { x };
    let (lo, hi) = x_range(panel, &fx);
    let pad = ((hi - lo) * 0.08).max(if panel.log_x { 0.2 } else { 0.5 });
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(42)
        .build_cartesian_2d((lo - pad)..(hi + pad), 0f64..105f64)
        .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
    let log_x = panel.log_x;
    let label_x = move |x: &f64| x_tick_label(log_x, x);
    chart
        .configure_mesh()
        .x_desc(panel.x_desc.as_str())
        .y_desc(panel.y_desc.as_str())
        .x_label_formatter(&label_x)
        .draw()
        .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
    if let Some(y) = panel.reference_y {
        chart
            .draw_series(LineSeries::new([(lo - pad, y), (hi + pad, y)], BLACK.mix(0.3)))
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
    }
    for s in &panel.series {
        draw_line_series(&mut chart, s, &fx)?;
    }
    chart
        .draw_series(panel.notes.iter().map(|(x, y, text)| {
            Text::new(text.clone(), (fx(*x), *y), ("sans-serif", 10).into_font())
        }))
        .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
    if !panel.series.is_empty() {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 11))
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
    }
    Ok(())
}

/// The x range of `panel` in drawn coordinates (`fx`: log10 on a log axis), 0..1 when it has
/// neither points nor notes.
fn x_range(panel: &Panel, fx: &dyn Fn(f64) -> f64) -> (f64, f64) {
    // The x range holds every point and every note (notes sit in data coordinates).
    let xs: Vec<f64> = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| fx(p.x)))
        .chain(panel.notes.iter().map(|n| fx(n.0)))
        .collect();
    let (lo, hi) =
        xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    if lo.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

/// The label of the x axis's tick at `x` (drawn coordinates; `log_x`: a log axis).
fn x_tick_label(log_x: bool, x: &f64) -> String {
    if log_x {
        // Decades only: 1, 10, 100, 1000.
        let near = (x - x.round()).abs() < 0.02;
        if near {
            format!("{}", 10f64.powf(x.round()))
        } else {
            String::new()
        }
    } else {
        // Two decimals at most, without trailing zeros (no 1.2999999 from float steps).
        let text = format!("{x:.2}");
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// The drawing area of a panel: linear f64 axes (x already in drawn coordinates).
type PanelChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws one series of a panel on `chart` (`fx`: x to drawn coordinates): its line, thin with
/// hollow markers for a reference, else solid with filled ones, its legend entry, and its
/// intervals as error bars.
fn draw_line_series<DB: DrawingBackend>(
    chart: &mut PanelChart<'_, DB>,
    s: &Series,
    fx: &dyn Fn(f64) -> f64,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let colour = PALETTE[s.colour % PALETTE.len()];
    let line: Vec<(f64, f64)> = s.points.iter().map(|p| (fx(p.x), p.y)).collect();
    let style = if s.reference { colour.mix(0.6).stroke_width(1) } else { colour.stroke_width(2) };
    chart
        .draw_series(LineSeries::new(line.iter().copied(), style))
        .map_err(|e| RunError::invalid(format!("plot: {e}")))?
        .label(s.label.as_str())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    if s.reference {
        chart
            .draw_series(line.iter().map(|&p| Circle::new(p, 4, colour.stroke_width(1))))
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
    } else {
        chart
            .draw_series(line.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
    }
    chart
        .draw_series(s.points.iter().filter_map(|p| {
            p.interval.map(|(a, b)| PathElement::new(vec![(fx(p.x), a), (fx(p.x), b)], colour))
        }))
        .map_err(|e| RunError::invalid(format!("plot: {e}")))?;
    Ok(())
}
