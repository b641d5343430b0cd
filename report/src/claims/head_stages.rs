//! The head-stages ablation (issue 14) as the claims' document reads it: two patch-expansion
//! stages per head against one, on the grid's demonstrations, decided on TpTf's tasks.

use super::{sides, Cells, Estimate, Sample, Setting, Verdict};
use crate::paper::Results;
use tptf_runner::error::Result;
use tptf_runner::experiment::Scale;
use tptf_runner::grid::RunKey;

/// The head-stage ablation (issue 14) as the claims read it: the runs of the head variant the
/// grid does not train, exported under `results/ablation/head-stages/<scale>/` with the grid's
/// run names (`results`), and the runs its configs plan (`configs/<scale>/ablation/head-stages/`).
/// The thesis's heads "iteratively expand patches"; the variants are one patch-expansion stage
/// with a 4x bilinear upsampling and two (the second without an encoder block) with a 2x one.
pub struct Ablation {
    /// The exported runs of the variant.
    pub results: Results,
    /// The runs the ablation's configs train: model and task (single-task, the grid's demos).
    pub planned: Vec<(String, String)>,
}

/// The family models the ablation may train, in the document's order; the decision is
/// TpTf's (the issue's), the others follow it.
pub(super) const HEAD_MODELS: [&str; 3] = ["tptf", "tptf-xs", "sptptf"];

/// Patch-expansion stages per head of an exported run's model (None: not a TpTf-family run).
fn head_stages(cfg: &tptf_runner::experiment::ExperimentConfig) -> Option<i64> {
    serde_yaml::to_value(&cfg.model).ok()?.get("backbone")?.get("head_stages")?.as_i64()
}

/// The stage count of `model`'s exported runs in `setting` over `tasks` (None: none exported);
/// an error where they mix variants (`side` names the results in the message).
fn stages_of(
    results: &mut Results,
    scale: Scale,
    tasks: &[String],
    model: &str,
    setting: Setting,
    side: &str,
) -> Result<Option<i64>> {
    let mut seen = std::collections::BTreeSet::new();
    for task in tasks {
        let key = RunKey {
            model: model.to_string(),
            family: setting.family(task),
            demos: setting.demos,
            seed: 0,
        };
        if let Some(cfg) = results.config_at(scale, &key)? {
            seen.extend(head_stages(&cfg));
        }
    }
    if seen.len() > 1 {
        tptf_runner::bail!("{side}: the {model} runs mix head variants ({seen:?} stages)");
    }
    Ok(seen.into_iter().next())
}

/// One side of the comparison as [`sides`] reads it: per task the L4 aggregate, and the L4
/// seed means.
type Side = (Vec<Option<tptf_runner::scores::Aggregate>>, Sample);

/// What TpTf's rows decide: the seed-paired difference across its tasks, the tasks still
/// without both runs (joined by "and"), and the stage count of the grid's runs.
type Decision = (Option<Estimate>, String, Option<i64>);

/// The section on two head stages against one: per model the ablation plans, its rows (see
/// [`model_rows`]), then TpTf's decision ([`decision_text`]).
pub(super) fn head_stages_section(
    cells: &mut Cells<'_>,
    ablation: &mut Ablation,
    demos: usize,
) -> Result<String> {
    if ablation.planned.is_empty() {
        return Ok("No head-stage ablation is configured at this scale.\n".to_string());
    }
    let setting = Setting { demos, kappa: None };
    let scale = cells.scale;
    let label = scale.label();
    let mut body = intro(label);
    let mut decision = None;
    for model in HEAD_MODELS {
        let Some(rows) = model_rows(cells, ablation, model, setting, &mut body)? else {
            continue;
        };
        if model == "tptf" {
            decision = Some(rows);
        }
    }
    let text = decision_text(decision, label);
    body.push_str(&format!("\nDecision (TpTf): {text}.\n"));
    Ok(body)
}

/// The section's opening at scale `label`: the variants, how they are compared, the table's
/// head.
fn intro(label: &str) -> String {
    format!(
        "The thesis says the heads \"iteratively expand patches\"; how many times is a guess. \
         One stage per head with a 4x bilinear upsampling, or two (the second without an \
         encoder block, `head_block_stages: 1`) with a 2x one. The grid trains the default \
         (`configs/grid/{label}.yaml`); `make ablation-head-stages` trains the other variant \
         (`configs/{label}/ablation/head-stages/`) on the same demonstrations, protocol and \
         seeds. A = two stages, B = one stage (L4; the difference paired by seed). The \
         decision is TpTf's, over its tasks; TpTf-xs and SpTpTf share the heads and follow \
         it, and their rows show what it did to them.\n\n\
         | model | task | A (two stages) | B (one stage) | A − B [95% CI] |\n|---|---|---|---|---|\n"
    )
}

/// `model`'s rows of the section's table, appended to `body`: per task the ablation plans for
/// it ([`task_rows`]), then the difference across those tasks where there are several; with
/// what they decide. None where the ablation plans no run of `model` at this scale.
fn model_rows(
    cells: &mut Cells<'_>,
    ablation: &mut Ablation,
    model: &str,
    setting: Setting,
    body: &mut String,
) -> Result<Option<Decision>> {
    let scale = cells.scale;
    let label = scale.label();
    let tasks: Vec<String> = ablation
        .planned
        .iter()
        .filter(|(m, _)| m == model)
        .map(|(_, t)| t.clone())
        .filter(|t| cells.tasks.contains(t))
        .collect();
    if tasks.is_empty() {
        return Ok(None);
    }
    let variant = sides(&mut ablation.results, scale, &cells.tasks, model, setting)?;
    let default = cells.side(model, setting)?;
    let v_stages = stages_of(
        &mut ablation.results,
        scale,
        &tasks,
        model,
        setting,
        &format!("results/ablation/head-stages/{label}/"),
    )?;
    let d_stages =
        stages_of(cells.results, scale, &tasks, model, setting, &format!("results/grid/{label}/"))?;
    let variant_is_two = variant_has_two(model, label, v_stages, d_stages)?;
    let (two, one) = if variant_is_two { (&variant, &default) } else { (&default, &variant) };
    // Seedwise two − one, on the tasks the ablation plans for this model only.
    let mut paired = two.1.minus(&one.1);
    let missing = task_rows(&cells.tasks, &tasks, model, (two, one), &mut paired, body);
    let pooled = paired.estimate();
    if let Some(d) = pooled.filter(|d| d.tasks > 1) {
        body.push_str(&format!("| {model} | across {} task(s) | | | {} |\n", d.tasks, d.text()));
    }
    Ok(Some((pooled, missing.join(" and "), d_stages)))
}

/// Which side is two stages: the variant's runs say, else the default's; an error where the
/// ablation's `model` runs train the grid's variant (`v_stages`, `d_stages`: the stage counts
/// of the ablation's and the grid's runs at scale `label`).
fn variant_has_two(
    model: &str,
    label: &str,
    v_stages: Option<i64>,
    d_stages: Option<i64>,
) -> Result<bool> {
    Ok(match (v_stages, d_stages) {
        (Some(v), Some(d)) if v == d => tptf_runner::bail!(
            "the head-stage ablation's {model} runs train {v} stage(s), as the grid's do: \
             results/ablation/head-stages/{label}/ must hold the other variant"
        ),
        (Some(v), _) => v == 2,
        (None, Some(d)) => d != 2,
        (None, None) => true,
    })
}

/// Per task of the scale (`all`) that the ablation plans for `model` (`tasks`), the row of
/// both sides and their seed-paired difference, appended to `body`; `paired` (two − one)
/// keeps only those tasks. Returns the planned tasks without a difference yet.
fn task_rows<'t>(
    all: &'t [String],
    tasks: &[String],
    model: &str,
    (two, one): (&Side, &Side),
    paired: &mut Sample,
    body: &mut String,
) -> Vec<&'t str> {
    let mut missing = Vec::new();
    for (i, task) in all.iter().enumerate() {
        if !tasks.contains(task) {
            paired.0[i] = None;
            continue;
        }
        let cell = |side: &(Vec<Option<tptf_runner::scores::Aggregate>>, Sample)| {
            side.0[i].as_ref().map_or("pending".to_string(), |a| format!("{:.1}", a.mean_percent))
        };
        let d = Sample(vec![paired.0[i].clone()]).estimate();
        if d.is_none() {
            missing.push(task.as_str());
        }
        body.push_str(&format!(
            "| {model} | {task} | {} | {} | {} |\n",
            cell(two),
            cell(one),
            d.map_or("-".to_string(), |d| d.text())
        ));
    }
    missing
}

/// TpTf's decision in words (`decision`: what its rows decide; None: the ablation plans no
/// TpTf run), naming the grid file of scale `label`.
fn decision_text(decision: Option<Decision>, label: &str) -> String {
    match decision {
        None => "pending: the ablation plans no TpTf run".to_string(),
        Some((_, missing, _)) if !missing.is_empty() => {
            format!("pending until {missing} has both runs")
        }
        Some((None, _, _)) => "pending".to_string(),
        Some((Some(d), _, default)) => {
            let numbers = format!("{} over {} task(s)", d.text(), d.tasks);
            let grid = format!("`configs/grid/{label}.yaml`");
            let grid_two = default == Some(2);
            match (d.beats() == Verdict::Holds, grid_two) {
                (true, true) => format!(
                    "two stages are better beyond the interval ({numbers}): they are the \
                     default, and the grid trains them ({grid})"
                ),
                (true, false) => format!(
                    "two stages are better beyond the interval ({numbers}): they should be the \
                     default, but the grid still trains one stage ({grid})"
                ),
                (false, true) => format!(
                    "the difference ({numbers}) is not outside the interval in favour of two \
                     stages, yet the grid trains them: one stage should be the default ({grid})"
                ),
                (false, false) => format!(
                    "the difference ({numbers}) is not outside the interval in favour of two \
                     stages: one stage stays the default ({grid})"
                ),
            }
        }
    }
}
