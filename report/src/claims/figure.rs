//! The claims' figure: one panel per claim, both sides across its settings.

use super::{Estimate, Line};
use crate::plot::{Panel, Point, Series};

/// A claim's panel: both sides' cross-task means with their 95% intervals, one x position per
/// setting of `lines` (numbered 1, 2, …, named in the axis label), coloured as the models.
pub(super) fn panel(title: &str, a: (&str, &str), b: (&str, &str), lines: &[Line]) -> Panel {
    // A a little left of its setting, B a little right, so that equal means stay visible.
    let points = |pick: fn(&Line) -> Option<Estimate>, dx: f64| -> Vec<Point> {
        lines
            .iter()
            .enumerate()
            .filter_map(|(i, l)| {
                let e = pick(l)?;
                let (lo, hi) = e.interval();
                Some(Point {
                    x: (i + 1) as f64 + dx,
                    y: e.mean,
                    interval: Some((lo.max(0.0), hi.min(100.0))),
                })
            })
            .collect()
    };
    let series = |(label, model): (&str, &str), pts: Vec<Point>| Series {
        label: label.to_string(),
        colour: crate::plot::model_colour(model),
        reference: false,
        points: pts,
    };
    Panel {
        title: title.to_string(),
        x_desc: lines
            .iter()
            .enumerate()
            .map(|(i, l)| format!("{} = {}", i + 1, short(&l.setting)))
            .collect::<Vec<_>>()
            .join(", "),
        y_desc: "L4 mean across tasks (%)".into(),
        log_x: false,
        reference_y: None,
        series: vec![series(a, points(|l| l.a, -0.1)), series(b, points(|l| l.b, 0.1))],
        // An empty note at every setting keeps the x axis at 1..n while points are missing.
        notes: (1..=lines.len()).map(|x| (x as f64, 0.0, String::new())).collect(),
    }
}

/// A setting's label short enough to sit under its point.
pub(super) fn short(setting: &str) -> String {
    setting.replace("multi-task ", "").replace("single-task", "single")
}
