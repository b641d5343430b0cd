//! The rows of a success-rate table, one per cell of the thesis's table, and their Markdown,
//! CSV and LaTeX.

use super::{read_thesis_csv, Ours, Results, ThesisValue};
use std::collections::BTreeMap;
use std::path::Path;
use tptf_runner::error::Result;
use tptf_runner::grid::{Family, Over, RunKey, TableSpec};

/// One rendered row.
#[derive(Debug, Clone)]
pub struct Row {
    /// Model.
    pub model: String,
    /// `single-task` or `multi-task`.
    pub training: String,
    /// Task, or `all` across tasks.
    pub task: String,
    /// Demos per task.
    pub demos: usize,
    /// κ of a multi-task cell.
    pub kappa: Option<u64>,
    /// Aggregate.
    pub over: Over,
    /// Ours.
    pub ours: Option<Ours>,
    /// The thesis's.
    pub thesis: Option<ThesisValue>,
}

/// The rows of a success-rate table: every cell of the thesis's table.
pub fn table_rows(spec: &TableSpec, tables_dir: &Path, results: &mut Results) -> Result<Vec<Row>> {
    let thesis = match &spec.thesis {
        Some(f) => read_thesis_csv(&tables_dir.join(f))?,
        None => BTreeMap::new(),
    };
    let mut families: Vec<(Option<u64>, Family)> = Vec::new();
    if spec.single_task {
        families.push((None, Family::SingleTask { task: String::new() }));
    }
    families.extend(spec.kappa.iter().map(|&k| (Some(k), Family::MultiTask { kappa: k })));
    let tasks: Vec<Option<&str>> = if spec.per_task {
        spec.tasks.iter().map(|t| Some(t.as_str())).collect()
    } else {
        vec![None]
    };
    // Models a scale trained beside the table's own (`extra_models`) get rows too.
    let mut models = spec.models.clone();
    for m in tptf_runner::config::MODEL_NAMES {
        if !models.iter().any(|x| x == m) && results.has_model(m)? {
            models.push(m.to_string());
        }
    }
    let mut rows = Vec::new();
    for model in &models {
        for (kappa, family) in &families {
            for task in &tasks {
                for &demos in &spec.demos {
                    for &over in &spec.aggregates {
                        let family = match (family, task) {
                            (Family::SingleTask { .. }, Some(t)) => {
                                Family::SingleTask { task: t.to_string() }
                            }
                            (f, _) => f.clone(),
                        };
                        let key = RunKey { model: model.clone(), family, demos, seed: 0 };
                        let ours = results.cell(&key, *task, over)?;
                        let task_name = task.unwrap_or("all").to_string();
                        let thesis = thesis
                            .get(&(model.clone(), task_name.clone(), demos, *kappa, over))
                            .copied();
                        rows.push(Row {
                            model: model.clone(),
                            training: if kappa.is_some() { "multi-task" } else { "single-task" }
                                .into(),
                            task: task_name,
                            demos,
                            kappa: *kappa,
                            over,
                            ours,
                            thesis,
                        });
                    }
                }
            }
        }
    }
    Ok(rows)
}

/// Our number's cells of a row: mean (SD), interval, episodes (and tasks), scale.
fn ours_text(o: &Option<Ours>) -> (String, String, String, String) {
    match o {
        Some(o) => (
            format!("{:.1} ({:.1})", o.mean, o.sd_thesis),
            if o.seed_means.is_empty() {
                format!("[{:.1}, {:.1}]", o.interval.0, o.interval.1)
            } else {
                let seeds: Vec<String> =
                    o.seed_means.iter().map(|(s, m)| format!("{m:.1} (seed {s})")).collect();
                format!("[{:.1}, {:.1}]; {}", o.interval.0, o.interval.1, seeds.join(", "))
            },
            if o.tasks > 1 {
                format!("{} ({} tasks)", o.episodes, o.tasks)
            } else {
                o.episodes.to_string()
            },
            o.grid.clone(),
        ),
        None => ("missing".into(), "-".into(), "-".into(), "-".into()),
    }
}

/// The thesis's number's cell of a row: mean (SD), or the mean alone.
fn thesis_text(t: &Option<ThesisValue>) -> String {
    match t {
        Some(ThesisValue { mean, sd: Some(sd) }) => format!("{mean:.1} ({sd:.1})"),
        Some(ThesisValue { mean, sd: None }) => format!("{mean:.1}"),
        None => "-".into(),
    }
}

/// The three renderings (Markdown, CSV, LaTeX) of a success-rate table.
pub fn render(spec: &TableSpec, rows: &[Row]) -> (String, String, String) {
    let head = [
        "model",
        "training",
        "task",
        "demos",
        "κ",
        "over",
        "ours: mean (SD)",
        "95% CI",
        "episodes",
        "scale",
        "thesis: mean (SD)",
    ];
    let have = rows.iter().filter(|r| r.ours.is_some()).count();
    let mut md = format!(
        "# Table {}: {}\n\nOurs: mean (SD, the thesis's convention: the mean of the per-checkpoint SDs) \
         of the total reward in percent, its 95% interval and episode count, and the scale of \
         the run; \"thesis\" is the thesis's own number. {have} of {} cells have a run. \
         Generated by `tptf paper` from `results/grid/`.\n\n| {} |\n|{}|\n",
        spec.table,
        spec.title,
        rows.len(),
        head.join(" | "),
        head.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    let mut csv = String::from(
        "model,training,task,demos,kappa,aggregate,ours_mean,ours_sd_thesis,ours_ci_low,ours_ci_high,episodes,tasks,scale,thesis_mean,thesis_sd\n",
    );
    let mut tex = format!(
        "% Table {} ({}): generated by `tptf paper`; ours beside the thesis's numbers.\n\
         \\begin{{tabular}}{{lllrrlllrll}}\n\\hline\nmodel & training & task & demos & $\\kappa$ & over & ours & 95\\% CI & episodes & scale & thesis \\\\\n\\hline\n",
        spec.table, spec.title
    );
    for r in rows {
        let (o, ci, n, scale) = ours_text(&r.ours);
        let kappa = r.kappa.map_or("-".to_string(), |k| k.to_string());
        let th = thesis_text(&r.thesis);
        md.push_str(&format!(
            "| {} | {} | {} | {} | {kappa} | {} | {o} | {ci} | {n} | {scale} | {th} |\n",
            r.model,
            r.training,
            r.task,
            r.demos,
            r.over.label()
        ));
        let num = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.4}"));
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.model,
            r.training,
            r.task,
            r.demos,
            r.kappa.map_or(String::new(), |k| k.to_string()),
            r.over.label(),
            num(r.ours.as_ref().map(|o| o.mean)),
            num(r.ours.as_ref().map(|o| o.sd_thesis)),
            num(r.ours.as_ref().map(|o| o.interval.0)),
            num(r.ours.as_ref().map(|o| o.interval.1)),
            r.ours.as_ref().map_or(String::new(), |o| o.episodes.to_string()),
            r.ours.as_ref().map_or(String::new(), |o| o.tasks.to_string()),
            r.ours.as_ref().map_or(String::new(), |o| o.grid.clone()),
            num(r.thesis.map(|t| t.mean)),
            num(r.thesis.and_then(|t| t.sd)),
        ));
        tex.push_str(&format!(
            "{} & {} & {} & {} & {kappa} & {} & {o} & {} & {n} & {scale} & {th} \\\\\n",
            r.model,
            r.training,
            r.task,
            r.demos,
            r.over.label(),
            ci.replace('[', "$[").replace(']', "]$")
        ));
    }
    tex.push_str("\\hline\n\\end{tabular}\n");
    (md, csv, tex)
}
