//! The figures of a success-rate table: success against demonstrations or κ
//! ([`table_figure_panels`]) and against model size ([`size_figure_panels`]), ours beside the
//! thesis's.

use super::{ModelSize, Row};
use crate::plot::{model_colour, Panel, Point, Series};
use std::collections::BTreeMap;
use tptf_runner::error::Result;
use tptf_runner::experiment::Scale;
use tptf_runner::grid::{Over, TableSpec};

/// The figures of a success-rate table, as `(file stem, figure)` under `paper/figures/`:
/// a single-task table with several demo counts as success against demonstrations (log axis),
/// one panel per task (Table 4.1 as curves); a multi-task table with several κ as success
/// against κ (log axis), one panel per task and one figure per demo count, or, across tasks,
/// one panel per demo count (Table 4.2's ablation). Each model is a solid line of our numbers
/// (95% intervals as error bars; the label names the scales behind them) and a thin line with
/// hollow markers of the thesis's. Other tables get no figure.
pub fn table_figures(
    spec: &TableSpec,
    rows: &[Row],
    sizes: &BTreeMap<String, ModelSize>,
) -> Result<Vec<(String, crate::plot::Figure)>> {
    let mut figures = table_figure_panels(spec, rows);
    figures.extend(size_figure_panels(spec, rows, sizes));
    figures
        .into_iter()
        .map(|(file, title, panels)| {
            let cols = if panels.len() > 4 { 3 } else { panels.len().min(2) };
            Ok((file, crate::plot::panels_figure(&title, &panels, cols)?))
        })
        .collect()
}

/// The model-size figure of a table whose rows compare models at one demo count across
/// trainings (Table 4.4): success against parameters and against forward GFLOPs, one panel
/// per aggregate and axis, one series per training (single-task, each κ), a point per model.
/// The thesis's points sit at the thesis's Table 4.3 sizes; ours only for paper-scale cells,
/// at our counted sizes (a reduced scale trains smaller models than the ones counted).
pub fn size_figure_panels(
    spec: &TableSpec,
    rows: &[Row],
    sizes: &BTreeMap<String, ModelSize>,
) -> Vec<(String, String, Vec<crate::plot::Panel>)> {
    if !spec.single_task || spec.kappa.is_empty() || spec.per_task || sizes.is_empty() {
        return Vec::new();
    }
    let trainings: Vec<Option<u64>> =
        std::iter::once(None).chain(spec.kappa.iter().map(|&k| Some(k))).collect();
    let mut panels = Vec::new();
    for &over in &spec.aggregates {
        for (axis, ours_x, thesis_x) in [
            (
                "parameters (M)",
                (|s: &ModelSize| s.params_m) as fn(&ModelSize) -> f64,
                (|s: &ModelSize| s.thesis_params_m) as fn(&ModelSize) -> f64,
            ),
            (
                "forward GFLOPs",
                |s: &ModelSize| s.forward_gflops,
                |s: &ModelSize| s.thesis_forward_gflops,
            ),
        ] {
            panels.push(size_panel(rows, sizes, &trainings, over, axis, (ours_x, thesis_x)));
        }
    }
    let title =
        format!("Table {}: success against model size (the thesis's Table 4.3 sizes)", spec.table);
    vec![(format!("table-{}-size.svg", spec.table.to_lowercase()), title, panels)]
}

/// A size axis of [`size_figure_panels`]: a model's size, ours or the thesis's.
type SizeOf = fn(&ModelSize) -> f64;

/// One panel of [`size_figure_panels`]: success (`over`) against the size `axis` (ours and the
/// thesis's size of a model), one series per training of `trainings` and source, and each
/// model's name at the thesis's size.
fn size_panel(
    rows: &[Row],
    sizes: &BTreeMap<String, ModelSize>,
    trainings: &[Option<u64>],
    over: Over,
    axis: &str,
    (ours_x, thesis_x): (SizeOf, SizeOf),
) -> Panel {
    let mut series = Vec::new();
    for (k, kappa) in trainings.iter().enumerate() {
        let name = kappa.map_or("single-task".to_string(), |k| format!("multi-task κ={k}"));
        let of = |r: &&Row| r.kappa == *kappa && r.over == over && sizes.contains_key(&r.model);
        let mut ours: Vec<Point> = rows
            .iter()
            .filter(of)
            .filter_map(|r| {
                let o = r.ours.as_ref().filter(|o| o.scale == Scale::Paper)?;
                Some(Point { x: ours_x(&sizes[&r.model]), y: o.mean, interval: Some(o.interval) })
            })
            .collect();
        let mut thesis: Vec<Point> = rows
            .iter()
            .filter(of)
            .filter_map(|r| {
                r.thesis.map(|t| Point { x: thesis_x(&sizes[&r.model]), y: t.mean, interval: None })
            })
            .collect();
        for (points, reference, label) in [
            (&mut ours, false, format!("{name} (paper scale)")),
            (&mut thesis, true, format!("{name} (thesis)")),
        ] {
            points.sort_by(|a, b| a.x.total_cmp(&b.x));
            if !points.is_empty() {
                series.push(Series { label, colour: k, reference, points: points.clone() });
            }
        }
    }
    // The model at each of the thesis's sizes, staggered so that close ones stay legible.
    let mut at: Vec<(f64, &String)> = sizes.iter().map(|(m, s)| (thesis_x(s), m)).collect();
    at.sort_by(|a, b| a.0.total_cmp(&b.0));
    let notes = at
        .iter()
        .enumerate()
        .map(|(i, (x, m))| (*x, 34.0 + 5.0 * (i % 2) as f64, m.to_string()))
        .collect();
    Panel {
        title: format!("{} ({})", axis, over.label()),
        x_desc: axis.into(),
        y_desc: format!("success across tasks, {} (%)", over.label()),
        log_x: true,
        reference_y: None,
        series,
        notes,
    }
}

/// What [`table_figures`] draws: per figure its file name, title and panels.
pub fn table_figure_panels(
    spec: &TableSpec,
    rows: &[Row],
) -> Vec<(String, String, Vec<crate::plot::Panel>)> {
    let by_kappa = !spec.single_task && spec.kappa.len() > 1;
    let by_demos = spec.kappa.is_empty() && spec.demos.len() > 1;
    if !by_kappa && !by_demos {
        return Vec::new();
    }
    let figures = group_rows(spec, rows, by_kappa);
    let mut out = Vec::new();
    for (file, title, panels) in figures {
        let panels: Vec<Panel> =
            panels.into_iter().map(|(name, rows)| rows_panel(name, &rows, by_kappa)).collect();
        out.push((file, title, panels));
    }
    out
}

/// A figure's panels as [`table_figure_panels`] groups the rows: per panel its name and rows.
type Panels<'r> = Vec<(String, Vec<&'r Row>)>;

/// The rows of [`table_figure_panels`] by figure (file name, title) and panel: by κ (`by_kappa`)
/// one figure per demo count with a panel per task, or, across tasks, a panel per demo count;
/// by demonstrations a panel per task.
fn group_rows<'r>(
    spec: &TableSpec,
    rows: &'r [Row],
    by_kappa: bool,
) -> Vec<(String, String, Panels<'r>)> {
    let id = spec.table.to_lowercase();
    // Figures, then panels, in the order of the rows.
    let mut figures: Vec<(String, String, Panels)> = Vec::new();
    for r in rows {
        let (file, title, panel) = if by_kappa && spec.per_task {
            (
                format!("table-{id}-kappa-{}demos.svg", r.demos),
                format!("Table {}, {} demos: success against κ", spec.table, r.demos),
                r.task.clone(),
            )
        } else if by_kappa {
            let file = format!("table-{id}-kappa.svg");
            (file, format!("Table {}: success against κ", spec.table), format!("{} demos", r.demos))
        } else {
            let title = format!("Table {}: success against demonstrations", spec.table);
            (format!("table-{id}-demos.svg"), title, r.task.clone())
        };
        let at = match figures.iter().position(|f| f.0 == file) {
            Some(i) => i,
            None => {
                figures.push((file, title, Vec::new()));
                figures.len() - 1
            }
        };
        let panels = &mut figures[at].2;
        match panels.iter_mut().find(|p| p.0 == panel) {
            Some(p) => p.1.push(r),
            None => panels.push((panel, vec![r])),
        }
    }
    figures
}

/// One panel of [`table_figure_panels`], `name`, from its `rows`: per model a solid line of
/// ours (the label naming the scales) and a reference line of the thesis's, against κ
/// (`by_kappa`) or demonstrations.
fn rows_panel(name: String, rows: &[&Row], by_kappa: bool) -> Panel {
    let x_of = |r: &Row| if by_kappa { r.kappa.unwrap_or(1) as f64 } else { r.demos as f64 };
    let mut models: Vec<&str> = Vec::new();
    for r in rows {
        if !models.contains(&r.model.as_str()) {
            models.push(&r.model);
        }
    }
    let mut series = Vec::new();
    for m in models {
        let of: Vec<&&Row> = rows.iter().filter(|r| r.model == m).collect();
        let ours: Vec<Point> = of
            .iter()
            .filter_map(|r| {
                r.ours.as_ref().map(|o| Point { x: x_of(r), y: o.mean, interval: Some(o.interval) })
            })
            .collect();
        let mut scales: Vec<&str> =
            of.iter().filter_map(|r| r.ours.as_ref().map(|o| o.scale.label())).collect();
        scales.sort_unstable();
        scales.dedup();
        if !ours.is_empty() {
            series.push(Series {
                label: format!("{m} ({} scale)", scales.join("/")),
                colour: model_colour(m),
                reference: false,
                points: ours,
            });
        }
        let thesis: Vec<Point> = of
            .iter()
            .filter_map(|r| r.thesis.map(|t| Point { x: x_of(r), y: t.mean, interval: None }))
            .collect();
        if !thesis.is_empty() {
            series.push(Series {
                label: format!("{m} (thesis)"),
                colour: model_colour(m),
                reference: true,
                points: thesis,
            });
        }
    }
    Panel {
        title: name,
        x_desc: if by_kappa { "κ".into() } else { "demonstrations per task".into() },
        y_desc: format!("success, {} (%)", rows[0].over.label()),
        log_x: true,
        reference_y: None,
        series,
        notes: Vec::new(),
    }
}
