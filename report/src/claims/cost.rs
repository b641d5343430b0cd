//! What the runs cost and which builds and CPUs ran them: the cost sections of the claims'
//! document, from each run's own files ([`crate::paper::RunCost`]).

use super::{short, Ablation, Cells, Setting, HEAD_MODELS, MODELS};
use crate::paper::RunCost;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use tptf_runner::error::Result;
use tptf_runner::experiment::Scale;
use tptf_runner::grid::plan::Plan;
use tptf_runner::grid::{Family, RunKey};

/// The runs `plan` has of `model` (every model: None; exported or not) and the hours it prices
/// them at, if it prices all of them.
fn planned_hours(plan: &Plan, model: Option<&str>) -> (usize, Option<f64>) {
    let runs: Vec<_> = plan.runs.iter().filter(|r| model.is_none_or(|m| r.model == m)).collect();
    let seconds =
        runs.iter().map(|r| Some(r.train_seconds? + r.eval_seconds?)).sum::<Option<f64>>();
    (runs.len(), seconds.map(|s| s / 3600.0))
}

/// What the exported runs cost, per model and setting, in hours of the machine that ran them
/// ([`crate::paper::RunCost`]), with the CPUs that ran them, and beside them the hours `plan`
/// priced every run of the model at. Empty when no run is exported.
pub(super) fn cost_section(
    cells: &mut Cells<'_>,
    settings: &[Setting],
    plan: Option<&Plan>,
    runs: &mut Vec<(String, RunCost)>,
) -> Result<String> {
    let planned = |model: Option<&str>| -> String {
        let Some(p) = plan else { return String::new() };
        match planned_hours(p, model) {
            (n, Some(h)) if n > 0 => format!(" {h:.2} ({n}) |"),
            (n, _) => format!(" - ({n}) |"),
        }
    };
    let mut rows = String::new();
    let mut cpus = std::collections::BTreeSet::new();
    let mut total = (0.0, 0.0, 0usize);
    // Seconds with a steal record, and the stolen part of them, over every run.
    let mut steal = (0.0, 0.0);
    for model in MODELS {
        let mut cols = Vec::new();
        let mut sum = (0.0, 0.0, 0usize);
        for s in settings {
            let mut names = std::collections::BTreeSet::new();
            let mut h = (0.0, 0usize);
            let keys: Vec<RunKey> = cells
                .tasks
                .iter()
                .flat_map(|task| {
                    let family = s.family(task);
                    let seeds = cells.results.seeds(cells.scale, &family);
                    let model = model.to_string();
                    seeds.into_iter().map(move |seed| RunKey {
                        model: model.clone(),
                        family: family.clone(),
                        demos: s.demos,
                        seed,
                    })
                })
                .collect();
            for key in keys {
                // A multi-task run holds every task: count it once.
                let name = cells.results.run_name(cells.scale, &key);
                if !names.insert(name.clone()) {
                    continue;
                }
                if let Some(c) = cells.results.cost_at(cells.scale, &key)? {
                    h.0 += (c.train_seconds + c.eval_seconds) / 3600.0;
                    h.1 += 1;
                    sum.0 += c.train_seconds / 3600.0;
                    sum.1 += c.eval_seconds / 3600.0;
                    sum.2 += 1;
                    steal = (steal.0 + c.steal_recorded_seconds, steal.1 + c.stolen_seconds);
                    cpus.extend(c.cpus.iter().cloned());
                    runs.push((name, c));
                }
            }
            cols.push(if h.1 == 0 { "-".to_string() } else { format!("{:.2} ({})", h.0, h.1) });
        }
        total = (total.0 + sum.0, total.1 + sum.1, total.2 + sum.2);
        rows.push_str(&format!(
            "| {model} | {} | {:.2} | {:.2} | {:.2} ({}) |{}\n",
            cols.join(" | "),
            sum.0,
            sum.1,
            sum.0 + sum.1,
            sum.2,
            planned(Some(model))
        ));
    }
    if total.2 == 0 {
        return Ok(String::new());
    }
    let heads: Vec<String> = settings.iter().map(|s| short(&s.label())).collect();
    let stolen = if steal.0 > 0.0 {
        format!(
            " Of the {:.2} hours whose files record the hypervisor's steal, {:.2} ({:.0}%) \
             were stolen: on a shared VM those hours measure the host's other guests too.",
            steal.0 / 3600.0,
            steal.1 / 3600.0,
            100.0 * steal.1 / steal.0
        )
    } else {
        String::new()
    };
    let (planned_head, planned_rule, planned_text) = match plan {
        Some(_) => (
            " planned h (runs) |",
            "---|",
            format!(
                " Planned: the hours `tptf grid plan --scale {grid}` prices every run of the grid \
                 at, exported or not, from the measured times that `cost` in \
                 `configs/grid/{grid}.yaml` names (the plan lists them).",
                grid = cells.results.grid_name(cells.scale)
            ),
        ),
        None => ("", "", String::new()),
    };
    Ok(format!(
        "\n## What the runs cost\n\nHours of the machine that ran each run (every run used all \
         of its cores), from the runs' own files: the loss log's per-iteration times of the \
         iterations kept (over every call that trained the run) and every checkpoint \
         evaluation's time. Per setting: hours (runs exported). CPUs: {}.{stolen}{planned_text}\n\n\
         | model | {} | training h | evaluation h | total h (runs) |{planned_head}\n\
         |---|{}---|---|---|{planned_rule}\n{rows}\
         | all | {} | {:.2} | {:.2} | {:.2} ({}) |{}\n",
        cpus.into_iter().collect::<Vec<_>>().join("; "),
        heads.join(" | "),
        "---|".repeat(settings.len()),
        vec!["".to_string(); settings.len()].join(" | "),
        total.0,
        total.1,
        total.0 + total.1,
        total.2,
        planned(None)
    ))
}

/// What the head-stage ablation's runs cost (they are not grid runs, but the machine spent
/// them), per model, in the units of [`cost_section`]; empty when none is exported.
pub(super) fn ablation_cost(
    scale: Scale,
    ablation: &mut Ablation,
    demos: usize,
    runs: &mut Vec<(String, RunCost)>,
) -> Result<String> {
    let mut rows = String::new();
    let mut total = (0.0, 0.0, 0usize);
    for model in HEAD_MODELS {
        let mut sum = (0.0, 0.0, 0usize);
        for (m, task) in ablation.planned.clone() {
            if m != model {
                continue;
            }
            let key = RunKey {
                model: model.into(),
                family: Family::SingleTask { task: task.clone() },
                demos,
                seed: 0,
            };
            if let Some(c) = ablation.results.cost_at(scale, &key)? {
                sum =
                    (sum.0 + c.train_seconds / 3600.0, sum.1 + c.eval_seconds / 3600.0, sum.2 + 1);
                runs.push((format!("ablation: {}", ablation.results.run_name(scale, &key)), c));
            }
        }
        if sum.2 > 0 {
            rows.push_str(&format!(
                "| {model} | {:.2} | {:.2} | {:.2} ({}) |\n",
                sum.0,
                sum.1,
                sum.0 + sum.1,
                sum.2
            ));
            total = (total.0 + sum.0, total.1 + sum.1, total.2 + sum.2);
        }
    }
    if total.2 == 0 {
        return Ok(String::new());
    }
    Ok(format!(
        "\nThe head-stage ablation's runs (`results/ablation/head-stages/{}/`), counted the same \
         way:\n\n| model | training h | evaluation h | total h (runs) |\n|---|---|---|---|\n{rows}\
         | all | {:.2} | {:.2} | {:.2} ({}) |\n",
        scale.label(),
        total.0,
        total.1,
        total.0 + total.1,
        total.2
    ))
}

/// A commit as the tables show it: its first 7 hex digits, `-dirty` kept.
fn short_commit(commit: &str) -> String {
    let (sha, dirty) = commit.split_once("-dirty").map_or((commit, ""), |(sha, _)| (sha, "-dirty"));
    format!("{}{dirty}", &sha[..sha.len().min(7)])
}

/// A build as the tables show it: the binary's commit, else (a record written before the
/// binary was) the work tree's, marked so.
fn build_label(binary: Option<&str>, commit: &str) -> String {
    match binary {
        Some(b) => short_commit(b),
        None => format!("tree {} (binary not recorded)", short_commit(commit)),
    }
}

/// Which builds and CPUs trained and evaluated the exported `runs` (grid and ablation, as
/// [`cost_section`] and [`ablation_cost`] found them): per run, the iterations it kept
/// ([`RunCost::kept_calls`]) with the build and machine of the call that trained them, and the
/// builds of its evaluations. Empty when no run is exported.
pub(super) fn builds_section(runs: &[(String, RunCost)]) -> String {
    if runs.is_empty() {
        return String::new();
    }
    let mut rows = String::new();
    // Each build, with the runs it trained iterations of.
    let mut trained_by: BTreeMap<String, BTreeSet<&str>> = BTreeMap::new();
    let (mut one_build, mut discarded) = (0, 0);
    for (name, cost) in runs {
        let kept = cost.kept_calls();
        discarded += cost.calls.len() - kept.len();
        // Consecutive iterations of one build on one machine, merged: (first, last, build, CPU).
        let mut spans: Vec<(u64, u64, String, String)> = Vec::new();
        for (first, last, call) in kept {
            let build = build_label(call.binary.as_deref(), &call.commit);
            let threads = match call.torch_threads {
                1 => "1 thread".to_string(),
                n => format!("{n} threads"),
            };
            let machine = format!("{} ({threads})", call.cpu);
            trained_by.entry(build.clone()).or_default().insert(name);
            match spans.last_mut() {
                Some(s) if s.2 == build && s.3 == machine && s.1 + 1 == first => s.1 = last,
                _ => spans.push((first, last, build, machine)),
            }
        }
        let builds: BTreeSet<&str> = spans.iter().map(|s| s.2.as_str()).collect();
        one_build += usize::from(builds.len() == 1);
        let spans: Vec<String> = spans
            .iter()
            .map(|(first, last, build, machine)| format!("{first}–{last}: {build}, {machine}"))
            .collect();
        let evals: BTreeSet<String> =
            cost.eval_builds.iter().map(|(b, c)| build_label(b.as_deref(), c)).collect();
        let evals = if evals.is_empty() {
            "-".to_string()
        } else {
            evals.into_iter().collect::<Vec<_>>().join(", ")
        };
        let _ =
            writeln!(rows, "| {name} | {} | {} | {evals} |", spans.join("; "), cost.calls.len());
    }
    let builds: Vec<String> = trained_by
        .iter()
        .map(|(build, names)| format!("{build} ({} run(s))", names.len()))
        .collect();
    format!(
        "\n## Which builds and CPUs trained the runs\n\nFrom each run's own files: its loss log \
         names every training call's commit, binary and machine, its evaluation files the \
         build that evaluated each checkpoint. Per run, the iterations it kept, with the build \
         and CPU (torch threads) of the call that trained them; a call whose iterations a \
         later restart discarded is counted but not shown. A build is the commit the binary \
         was built from (`-dirty`: with uncommitted edits); calls written before the loss log \
         recorded the binary name only the work tree's commit (\"tree\"), which need not be \
         the binary's. Runs: {}; builds that trained them: {} ({}); runs trained by one \
         build throughout: {one_build}; training calls discarded by a restart: {discarded}. \
         The comparisons above set these runs against each other: a change between builds \
         that altered training or evaluation would confound them.\n\n| run | iterations: \
         build, CPU | training calls | evaluated by |\n|---|---|---|---|\n{rows}",
        runs.len(),
        trained_by.len(),
        builds.join("; ")
    )
}
