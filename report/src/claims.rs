//! The thesis's five claims checked against one scale's exported runs
//! (`paper/<scale>-scale.md`, written by `tptf paper`; thesis §4.2–4.4, Tables 4.1–4.4):
//!
//! 1. TpTf matches or beats the Transporter single-task (Table 4.1);
//! 2. TpTf beats the Transporter multi-task, by more than single-task (Tables 4.2, 4.4);
//! 3. smaller κ is better than larger κ (Table 4.2's κ rows);
//! 4. SpTpTf is competitive with the Transporter at a fraction of the FLOPs (Tables 4.3, 4.4);
//! 5. TpTf-xs loses little against TpTf (Table 4.4).
//!
//! Every comparison is a difference of cross-task means of the last-checkpoints aggregate
//! (L4) over the tasks *both* sides have, at one demo count, with a 95% interval paired by
//! test seed. Every checkpoint of a run replays the same test seeds and every model plays the
//! same ones, so the seed is the independent unit: per task, each seed's mean over the L4
//! checkpoints ([`tptf_runner::scores::seed_means`]) on side A minus the same seed's on side B; the
//! task's difference is the mean of those, its standard error their sample SD over `√n`; across
//! `m` tasks, the mean of the task differences with standard error `√(Σ se_t²) / m`; the interval
//! is `d ± 1.96 · se`. Pairing removes what the seeds share (a scene hard for every model);
//! counting seeds rather than episodes keeps a seed's four checkpoints from passing for four
//! independent draws. The sides' own means and intervals are the tables' ([`crate::paper`]).
//! One training run per cell: the intervals measure test-episode noise, not training-seed
//! noise.
//!
//! A claim is decided only when every run it needs has been exported; until then it is
//! pending. The rules:
//!
//! * "beats" (2, 3): holds when the interval lies above 0; does not hold when it lies at or
//!   below 0; undecided when it contains 0 with room on both sides;
//! * "matches", "competitive", "loses little" (1, 4, 5): non-inferiority with a margin δ
//!   ([`MATCH_MARGIN`], [`COMPETITIVE_MARGIN`]): holds when the interval lies above −δ; does
//!   not hold when it lies below −δ; undecided otherwise.
//!
//! A claim over several settings (training modes, κ, demo counts) holds when it holds in every
//! one, does not hold when it fails in any, and is undecided otherwise.

use crate::paper::{ModelSize, Results, RunCost, ThesisValue};
use crate::plot::{Figure, Panel, Point, Series};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use tptf_runner::error::Result;
use tptf_runner::experiment::Scale;
use tptf_runner::grid::{Family, Over, RunKey, ScaleSpec};

/// Non-inferiority margin of "matches" and "loses little" (claims 1 and 5), percentage points.
pub const MATCH_MARGIN: f64 = 5.0;
/// Non-inferiority margin of "competitive" (claim 4), percentage points.
pub const COMPETITIVE_MARGIN: f64 = 10.0;
use crate::stats::Z95;

/// What the results say about a claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The interval supports it.
    Holds,
    /// The interval contradicts it.
    DoesNotHold,
    /// The interval allows both.
    Undecided,
    /// A run it needs has not been exported yet.
    Pending,
}

impl Verdict {
    /// The word the document prints.
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does not hold",
            Verdict::Undecided => "undecided",
            Verdict::Pending => "pending",
        }
    }

    /// Several settings' verdicts as one: pending if any is, then does-not-hold if any
    /// setting contradicts the claim, holds if all support it, else undecided.
    pub fn all(verdicts: impl IntoIterator<Item = Verdict>) -> Verdict {
        let v: Vec<Verdict> = verdicts.into_iter().collect();
        if v.is_empty() || v.contains(&Verdict::Pending) {
            Verdict::Pending
        } else if v.contains(&Verdict::DoesNotHold) {
            Verdict::DoesNotHold
        } else if v.iter().all(|&x| x == Verdict::Holds) {
            Verdict::Holds
        } else {
            Verdict::Undecided
        }
    }
}

/// A cross-task mean with its standard error, percent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The mean over tasks of the task means.
    pub mean: f64,
    /// Its standard error.
    pub se: f64,
    /// Tasks averaged.
    pub tasks: usize,
}

impl Estimate {
    /// `self − other`, independent errors (the tables' convention for unpaired cells).
    pub fn minus(&self, other: &Estimate) -> Estimate {
        Estimate {
            mean: self.mean - other.mean,
            se: self.se.hypot(other.se),
            tasks: self.tasks.min(other.tasks),
        }
    }

    /// The 95% interval.
    pub fn interval(&self) -> (f64, f64) {
        (self.mean - Z95 * self.se, self.mean + Z95 * self.se)
    }

    /// The "beats" rule on a difference.
    pub fn beats(&self) -> Verdict {
        let (lo, hi) = self.interval();
        if lo > 0.0 {
            Verdict::Holds
        } else if hi <= 0.0 {
            Verdict::DoesNotHold
        } else {
            Verdict::Undecided
        }
    }

    /// The non-inferiority rule on a difference, margin `delta`.
    pub fn within(&self, delta: f64) -> Verdict {
        let (lo, hi) = self.interval();
        if lo > -delta {
            Verdict::Holds
        } else if hi < -delta {
            Verdict::DoesNotHold
        } else {
            Verdict::Undecided
        }
    }

    fn text(&self) -> String {
        let (lo, hi) = self.interval();
        format!("{:+.1} [{:+.1}, {:+.1}]", self.mean, lo, hi)
    }
}

/// Per task of a scale, a value per test seed (None where the task has no run): one side's
/// L4 seed means, or a seedwise difference of such sides.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample(pub Vec<Option<BTreeMap<u64, f64>>>);

impl Sample {
    /// Seedwise `self − other`, per task, over the seeds both have (None where either side
    /// lacks the task or they share no seed).
    pub fn minus(&self, other: &Sample) -> Sample {
        Sample(
            self.0
                .iter()
                .zip(&other.0)
                .map(|(a, b)| {
                    let (a, b) = (a.as_ref()?, b.as_ref()?);
                    let d: BTreeMap<u64, f64> =
                        a.iter().filter_map(|(seed, x)| Some((*seed, x - b.get(seed)?))).collect();
                    (!d.is_empty()).then_some(d)
                })
                .collect(),
        )
    }

    /// The cross-task mean over the tasks present, seeds the unit: per task the mean of its
    /// seed values with standard error `SD / √n` (sample SD; infinite with one seed, which
    /// leaves any rule undecided), across tasks `√(Σ se_t²) / m`. None without a task.
    pub fn estimate(&self) -> Option<Estimate> {
        let tasks: Vec<(f64, f64)> = self
            .0
            .iter()
            .flatten()
            .map(|v| {
                let n = v.len() as f64;
                let mean = v.values().sum::<f64>() / n;
                let var = v.values().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
                let se = if v.len() > 1 { (var / n).sqrt() } else { f64::INFINITY };
                (mean, se)
            })
            .collect();
        if tasks.is_empty() {
            return None;
        }
        let m = tasks.len() as f64;
        Some(Estimate {
            mean: tasks.iter().map(|t| t.0).sum::<f64>() / m,
            se: tasks.iter().map(|t| t.1 * t.1).sum::<f64>().sqrt() / m,
            tasks: tasks.len(),
        })
    }
}

/// One training setting of a scale: demos, and κ for multi-task (None: single-task).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Setting {
    demos: usize,
    kappa: Option<u64>,
}

impl Setting {
    fn label(&self) -> String {
        match self.kappa {
            None => format!("single-task, {} demos", self.demos),
            Some(k) => format!("multi-task κ = {k}, {} demos", self.demos),
        }
    }

    fn family(&self, task: &str) -> Family {
        match self.kappa {
            None => Family::SingleTask { task: task.to_string() },
            Some(kappa) => Family::MultiTask { kappa },
        }
    }
}

/// A comparison `a − b`: each side's cross-task mean (the tables' estimate), the seedwise
/// difference (both over the tasks both sides have; None where there is none), and whether
/// every task of the scale had both.
struct Compared {
    a: Option<Estimate>,
    b: Option<Estimate>,
    diff: Option<Estimate>,
    /// The seedwise difference itself, for differences of differences (claim 2).
    paired: Sample,
    complete: bool,
}

/// Per task of `tasks`, `model`'s runs in `setting` at `scale` from `results`: the L4
/// aggregates (the tables' numbers) and the L4 seed means.
fn sides(
    results: &mut Results,
    scale: Scale,
    tasks: &[String],
    model: &str,
    setting: Setting,
) -> Result<(Vec<Option<tptf_runner::scores::Aggregate>>, Sample)> {
    let (mut aggs, mut seeds) = (Vec::new(), Vec::new());
    for task in tasks {
        let key =
            RunKey { model: model.to_string(), family: setting.family(task), demos: setting.demos };
        let evals = results.evals_at(scale, &key, task, Over::L4)?;
        aggs.push(evals.as_deref().map(tptf_runner::scores::Aggregate::of));
        seeds.push(evals.as_deref().map(tptf_runner::scores::seed_means));
    }
    Ok((aggs, Sample(seeds)))
}

/// `a − b` from both sides' [`sides`]: the tables' estimates of each over the tasks both
/// have, and the seed-paired difference.
fn compare(
    a: &(Vec<Option<tptf_runner::scores::Aggregate>>, Sample),
    b: &(Vec<Option<tptf_runner::scores::Aggregate>>, Sample),
) -> Compared {
    let both: Vec<_> =
        a.0.iter().zip(&b.0).filter_map(|(x, y)| Some((x.as_ref()?, y.as_ref()?))).collect();
    let complete = both.len() == a.0.len();
    let paired = a.1.minus(&b.1);
    if both.is_empty() {
        return Compared { a: None, b: None, diff: None, paired, complete: false };
    }
    Compared {
        a: Some(estimate(both.iter().map(|(x, _)| *x))),
        b: Some(estimate(both.iter().map(|(_, y)| *y))),
        diff: paired.estimate(),
        paired,
        complete,
    }
}

/// Reads the cells the claims compare, at one scale.
struct Cells<'a> {
    results: &'a mut Results,
    scale: Scale,
    tasks: Vec<String>,
}

impl Cells<'_> {
    /// Per task, the L4 aggregate of `model` in `setting` (None where no run exported it).
    fn per_task(
        &mut self,
        model: &str,
        setting: Setting,
        over: Over,
    ) -> Result<Vec<Option<tptf_runner::scores::Aggregate>>> {
        let mut out = Vec::new();
        for task in self.tasks.clone() {
            let key = RunKey {
                model: model.to_string(),
                family: setting.family(&task),
                demos: setting.demos,
            };
            out.push(self.results.aggregate_at(self.scale, &key, &task, over)?);
        }
        Ok(out)
    }

    /// `model` in `setting`, per task: see [`sides`].
    fn side(
        &mut self,
        model: &str,
        setting: Setting,
    ) -> Result<(Vec<Option<tptf_runner::scores::Aggregate>>, Sample)> {
        sides(self.results, self.scale, &self.tasks, model, setting)
    }

    /// `a` in `sa` minus `b` in `sb`.
    fn difference_of(&mut self, a: &str, sa: Setting, b: &str, sb: Setting) -> Result<Compared> {
        Ok(compare(&self.side(a, sa)?, &self.side(b, sb)?))
    }

    /// `a − b`, both in `setting`.
    fn difference(&mut self, a: &str, b: &str, setting: Setting) -> Result<Compared> {
        self.difference_of(a, setting, b, setting)
    }
}

/// The cross-task mean of per-task aggregates with its standard error.
pub fn estimate<'a>(
    per_task: impl IntoIterator<Item = &'a tptf_runner::scores::Aggregate>,
) -> Estimate {
    let all: Vec<&tptf_runner::scores::Aggregate> = per_task.into_iter().collect();
    let m = all.len().max(1) as f64;
    let mean = all.iter().map(|a| a.mean_percent).sum::<f64>() / m;
    let var: f64 = all.iter().map(|a| a.sd_percent.powi(2) / a.episodes.max(1) as f64).sum();
    Estimate { mean, se: var.sqrt() / m, tasks: all.len() }
}

/// How a claim reads a difference.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rule {
    /// "A beats B": [`Estimate::beats`].
    Beats,
    /// "A is within δ of B": [`Estimate::within`].
    Within(f64),
}

impl Rule {
    /// The verdict on `diff`, pending unless every task had both sides.
    fn verdict(self, diff: &Option<Estimate>, complete: bool) -> Verdict {
        match (diff, complete, self) {
            (Some(d), true, Rule::Beats) => d.beats(),
            (Some(d), true, Rule::Within(delta)) => d.within(delta),
            _ => Verdict::Pending,
        }
    }

    /// Why the interval gives `v`, in words.
    fn reason(self, v: Verdict) -> String {
        match (self, v) {
            (Rule::Beats, Verdict::Holds) => "the interval lies above 0".into(),
            (Rule::Beats, Verdict::DoesNotHold) => "the interval lies at or below 0".into(),
            (Rule::Beats, _) => "the interval contains 0".into(),
            (Rule::Within(d), Verdict::Holds) => format!("the interval lies above −{d}"),
            (Rule::Within(d), Verdict::DoesNotHold) => format!("the interval lies below −{d}"),
            (Rule::Within(d), _) => format!("the interval contains −{d}"),
        }
    }
}

/// One comparison row of a claim.
struct Line {
    setting: String,
    /// What A and B are, for the sentence ([`Line::sentence`]).
    names: (String, String),
    a: Option<Estimate>,
    b: Option<Estimate>,
    diff: Option<Estimate>,
    rule: Rule,
    verdict: Verdict,
}

impl Line {
    /// The row in words, every number from the row.
    fn sentence(&self) -> String {
        let (a, b) = (&self.names.0, &self.names.1);
        match (self.verdict, &self.diff) {
            (Verdict::Pending, None) => {
                format!("{}: no task has both runs yet (pending).", self.setting)
            }
            (Verdict::Pending, Some(d)) => format!(
                "{}: {a} − {b} = {} over the {} task(s) with both runs so far; pending until \
                 every task has both.",
                self.setting,
                d.text(),
                d.tasks
            ),
            (v, Some(d)) => format!(
                "{}: {a} − {b} = {} points over {} task(s); {}, so {}.",
                self.setting,
                d.text(),
                d.tasks,
                self.rule.reason(v),
                match v {
                    Verdict::Holds => "it holds",
                    Verdict::DoesNotHold => "it does not hold",
                    _ => "it is undecided",
                }
            ),
            (_, None) => format!("{}: no difference to read.", self.setting),
        }
    }
}

/// The "in words" list of a claim's rows.
fn in_words(lines: &[&Line]) -> String {
    let mut out = String::from("\nIn words (95% intervals, paired by seed):\n\n");
    lines.iter().for_each(|l| out.push_str(&format!("- {}\n", l.sentence())));
    out
}

fn line_row(l: &Line) -> String {
    let cell = |e: &Option<Estimate>| e.map_or("-".to_string(), |e| format!("{:.1}", e.mean));
    format!(
        "| {} | {} | {} | {} | {} | {} |\n",
        l.setting,
        l.diff.map_or("0".to_string(), |d| d.tasks.to_string()),
        cell(&l.a),
        cell(&l.b),
        l.diff.map_or("-".to_string(), |d| d.text()),
        l.verdict.label()
    )
}

/// A claim's panel: both sides' cross-task means with their 95% intervals, one x position per
/// setting of `lines` (numbered 1, 2, …, named in the axis label), coloured as the models.
fn panel(title: &str, a: (&str, &str), b: (&str, &str), lines: &[Line]) -> Panel {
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
fn short(setting: &str) -> String {
    setting.replace("multi-task ", "").replace("single-task", "single")
}

/// A pairwise claim (1, 4, 5): `a − b` in every setting, by `rule`; `names` are the sides
/// in words.
fn pairwise(
    cells: &mut Cells<'_>,
    (a, b): (&str, &str),
    names: (&str, &str),
    settings: &[Setting],
    rule: Rule,
) -> Result<Vec<Line>> {
    let mut lines = Vec::new();
    for &s in settings {
        let Compared { a: ea, b: eb, diff, complete, .. } = cells.difference(a, b, s)?;
        lines.push(Line {
            setting: s.label(),
            names: (names.0.to_string(), names.1.to_string()),
            a: ea,
            b: eb,
            verdict: rule.verdict(&diff, complete),
            diff,
            rule,
        });
    }
    Ok(lines)
}

/// Everything the document needs besides the results.
pub struct Context<'a> {
    /// The scale file (tasks, demos, κ).
    pub scale: &'a ScaleSpec,
    /// The thesis's numbers of every table, merged.
    pub thesis: &'a BTreeMap<crate::paper::CellKey, ThesisValue>,
    /// Paper-size model sizes (Table 4.3).
    pub sizes: &'a BTreeMap<String, ModelSize>,
}

/// The models the claims name, in the document's order.
const MODELS: [&str; 4] = ["tptf", "tptf-xs", "sptptf", "transporter"];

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
const HEAD_MODELS: [&str; 3] = ["tptf", "tptf-xs", "sptptf"];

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
        let key =
            RunKey { model: model.to_string(), family: setting.family(task), demos: setting.demos };
        if let Some(cfg) = results.config_at(scale, &key)? {
            seen.extend(head_stages(&cfg));
        }
    }
    if seen.len() > 1 {
        tptf_runner::bail!("{side}: the {model} runs mix head variants ({seen:?} stages)");
    }
    Ok(seen.into_iter().next())
}

fn head_stages_section(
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
    let mut body = format!(
        "The thesis says the heads \"iteratively expand patches\"; how many times is a guess. \
         One stage per head with a 4x bilinear upsampling, or two (the second without an \
         encoder block, `head_block_stages: 1`) with a 2x one. The grid trains the default \
         (`configs/grid/{label}.yaml`); `make ablation-head-stages` trains the other variant \
         (`configs/{label}/ablation/head-stages/`) on the same demonstrations, protocol and \
         seeds. A = two stages, B = one stage (L4; the difference paired by seed). The \
         decision is TpTf's, over its tasks; TpTf-xs and SpTpTf share the heads and follow \
         it, and their rows show what it did to them.\n\n\
         | model | task | A (two stages) | B (one stage) | A − B [95% CI] |\n|---|---|---|---|---|\n"
    );
    let mut decision = None;
    for model in HEAD_MODELS {
        let tasks: Vec<String> = ablation
            .planned
            .iter()
            .filter(|(m, _)| m == model)
            .map(|(_, t)| t.clone())
            .filter(|t| cells.tasks.contains(t))
            .collect();
        if tasks.is_empty() {
            continue;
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
        let d_stages = stages_of(
            cells.results,
            scale,
            &tasks,
            model,
            setting,
            &format!("results/grid/{label}/"),
        )?;
        // Which side is two stages: the variant's runs say, else the default's.
        let variant_is_two = match (v_stages, d_stages) {
            (Some(v), Some(d)) if v == d => tptf_runner::bail!(
                "the head-stage ablation's {model} runs train {v} stage(s), as the grid's do: \
                 results/ablation/head-stages/{label}/ must hold the other variant"
            ),
            (Some(v), _) => v == 2,
            (None, Some(d)) => d != 2,
            (None, None) => true,
        };
        let (two, one) = if variant_is_two { (&variant, &default) } else { (&default, &variant) };
        // Seedwise two − one, on the tasks the ablation plans for this model only.
        let mut paired = two.1.minus(&one.1);
        let mut missing = Vec::new();
        for (i, task) in cells.tasks.iter().enumerate() {
            if !tasks.contains(task) {
                paired.0[i] = None;
                continue;
            }
            let cell = |side: &(Vec<Option<tptf_runner::scores::Aggregate>>, Sample)| {
                side.0[i]
                    .as_ref()
                    .map_or("pending".to_string(), |a| format!("{:.1}", a.mean_percent))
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
        let pooled = paired.estimate();
        if let Some(d) = pooled.filter(|d| d.tasks > 1) {
            body.push_str(&format!(
                "| {model} | across {} task(s) | | | {} |\n",
                d.tasks,
                d.text()
            ));
        }
        if model == "tptf" {
            decision = Some((pooled, missing.join(" and "), d_stages));
        }
    }
    let text = match decision {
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
    };
    body.push_str(&format!("\nDecision (TpTf): {text}.\n"));
    Ok(body)
}

/// What the exported runs cost, per model and setting, in hours of the machine that ran them
/// ([`crate::paper::RunCost`]), with the CPUs that ran them. Empty when no run is exported.
fn cost_section(
    cells: &mut Cells<'_>,
    settings: &[Setting],
    runs: &mut Vec<(String, RunCost)>,
) -> Result<String> {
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
            for task in cells.tasks.clone() {
                let key = RunKey { model: model.into(), family: s.family(&task), demos: s.demos };
                // A multi-task run holds every task: count it once.
                if !names.insert(key.name(cells.scale)) {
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
                    runs.push((key.name(cells.scale), c));
                }
            }
            cols.push(if h.1 == 0 { "-".to_string() } else { format!("{:.2} ({})", h.0, h.1) });
        }
        total = (total.0 + sum.0, total.1 + sum.1, total.2 + sum.2);
        rows.push_str(&format!(
            "| {model} | {} | {:.2} | {:.2} | {:.2} ({}) |\n",
            cols.join(" | "),
            sum.0,
            sum.1,
            sum.0 + sum.1,
            sum.2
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
    Ok(format!(
        "\n## What the runs cost\n\nHours of the machine that ran each run (every run used all \
         of its cores), from the runs' own files: the loss log's per-iteration times of the \
         iterations kept (over every call that trained the run) and every checkpoint \
         evaluation's time. Per setting: hours (runs exported). CPUs: {}.{stolen}\n\n\
         | model | {} | training h | evaluation h | total h (runs) |\n|---|{}---|---|---|\n{rows}\
         | all | {} | {:.2} | {:.2} | {:.2} ({}) |\n",
        cpus.into_iter().collect::<Vec<_>>().join("; "),
        heads.join(" | "),
        "---|".repeat(settings.len()),
        vec!["".to_string(); settings.len()].join(" | "),
        total.0,
        total.1,
        total.0 + total.1,
        total.2
    ))
}

/// What the head-stage ablation's runs cost (they are not grid runs, but the machine spent
/// them), per model, in the units of [`cost_section`]; empty when none is exported.
fn ablation_cost(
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
            };
            if let Some(c) = ablation.results.cost_at(scale, &key)? {
                sum =
                    (sum.0 + c.train_seconds / 3600.0, sum.1 + c.eval_seconds / 3600.0, sum.2 + 1);
                runs.push((format!("ablation: {}", key.name(scale)), c));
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

/// The claims at one scale: `paper/<scale>-scale.md` and its figure
/// (`paper/figures/<scale>-scale.{svg,png}`).
pub struct Claims {
    /// The document.
    pub markdown: String,
    /// One panel per claim: both sides across its settings.
    pub figure: Figure,
}

/// The verdict of each claim at `ctx`'s scale (None: no run at this scale); `ablation` is the
/// head-stage ablation at that scale. The document links the figure as
/// `figures/<scale>-scale.svg`.
pub fn document(
    results: &mut Results,
    ablation: &mut Ablation,
    ctx: &Context<'_>,
) -> Result<Option<Claims>> {
    let scale = ctx.scale.scale;
    let tasks = ctx.scale.tasks.clone().unwrap_or_default();
    let demos = ctx.scale.demos.clone().unwrap_or_default();
    let kappas = ctx.scale.kappa.clone().unwrap_or_default();
    if tasks.is_empty() || demos.is_empty() {
        return Ok(None);
    }
    let mut cells = Cells { results, scale, tasks: tasks.clone() };
    let single: Vec<Setting> = demos.iter().map(|&d| Setting { demos: d, kappa: None }).collect();
    let multi: Vec<Setting> = demos
        .iter()
        .flat_map(|&d| kappas.iter().map(move |&k| Setting { demos: d, kappa: Some(k) }))
        .collect();
    let every: Vec<Setting> = single.iter().chain(&multi).copied().collect();

    // The Table 4.4-style summary: every model and setting, L4 and all checkpoints.
    let mut summary = String::new();
    let mut any_run = false;
    summary.push_str(
        "| model | setting | tasks | L4: mean (SD) [95% CI] | all: mean (SD) [95% CI] | thesis \
         L4 (ten tasks) | thesis all (ten tasks) |\n|---|---|---|---|---|---|---|\n",
    );
    for model in MODELS {
        for s in &every {
            let mut text = Vec::new();
            let mut n = 0;
            for over in [Over::L4, Over::All] {
                let per: Vec<_> = cells.per_task(model, *s, over)?.into_iter().flatten().collect();
                n = per.len();
                if per.is_empty() {
                    text.push("missing".to_string());
                    continue;
                }
                any_run = true;
                let e = estimate(per.iter());
                let sd = tptf_runner::scores::CrossTask::of(per.iter()).sd_thesis_percent;
                let (lo, hi) = e.interval();
                text.push(format!(
                    "{:.1} ({sd:.1}) [{:.1}, {:.1}]",
                    e.mean,
                    lo.max(0.0),
                    hi.min(100.0)
                ));
            }
            let thesis = |over| {
                ctx.thesis
                    .get(&(model.to_string(), "all".to_string(), s.demos, s.kappa, over))
                    .map_or("-".to_string(), |t| match t.sd {
                        Some(sd) => format!("{:.1} ({sd:.1})", t.mean),
                        None => format!("{:.1}", t.mean),
                    })
            };
            summary.push_str(&format!(
                "| {model} | {} | {n} of {} | {} | {} | {} | {} |\n",
                s.label(),
                tasks.len(),
                text[0],
                text[1],
                thesis(Over::L4),
                thesis(Over::All)
            ));
        }
    }
    if !any_run {
        return Ok(None);
    }

    let mut claims: Vec<(String, String, Verdict, String)> = Vec::new();
    let mut panels: Vec<Panel> = Vec::new();
    let header =
        "| setting | tasks | A | B | A − B [95% CI] | verdict |\n|---|---|---|---|---|---|\n";

    // 1. TpTf matches or beats the Transporter single-task.
    let lines = pairwise(
        &mut cells,
        ("tptf", "transporter"),
        ("TpTf", "Transporter"),
        &single,
        Rule::Within(MATCH_MARGIN),
    )?;
    let v = Verdict::all(lines.iter().map(|l| l.verdict));
    let mut body = format!(
        "A = TpTf, B = Transporter; non-inferiority, margin {MATCH_MARGIN} points.\n\n{header}"
    );
    lines.iter().for_each(|l| body.push_str(&line_row(l)));
    body.push_str(&in_words(&lines.iter().collect::<Vec<_>>()));
    panels.push(panel("1. single-task", ("TpTf", "tptf"), ("Transporter", "transporter"), &lines));
    claims.push((
        "1".into(),
        "TpTf matches or beats the Transporter single-task (Table 4.1)".into(),
        v,
        body,
    ));

    // 2. TpTf beats the Transporter multi-task, by more than single-task.
    let mut body = format!(
        "A = TpTf, B = Transporter. Holds when, for every κ, TpTf's margin multi-task is above \
         0 and above its single-task margin (both intervals above 0).\n\n{header}"
    );
    let mut rows = Vec::new();
    let mut shown = Vec::new();
    for &m in &multi {
        let Compared { a: ea, b: eb, diff: dm, paired: pm, complete: cm } =
            cells.difference("tptf", "transporter", m)?;
        let Compared { paired: ps, complete: cs, .. } =
            cells.difference("tptf", "transporter", Setting { kappa: None, ..m })?;
        let line = Line {
            setting: m.label(),
            names: ("TpTf".into(), "Transporter".into()),
            a: ea,
            b: eb,
            verdict: Rule::Beats.verdict(&dm, cm),
            diff: dm,
            rule: Rule::Beats,
        };
        // Seedwise: (A − B multi-task) − (A − B single-task), per task and seed.
        let gap = pm.minus(&ps).estimate();
        let k = m.kappa.unwrap_or_default();
        rows.push(Line {
            setting: format!("margin multi-task κ = {k} minus single-task"),
            names: (format!("TpTf's margin at κ = {k}"), "its single-task margin".into()),
            a: None,
            b: None,
            verdict: Rule::Beats.verdict(&gap, cm && cs),
            diff: gap,
            rule: Rule::Beats,
        });
        shown.push(line);
    }
    // Each κ's multi-task line, then its gap line.
    let both: Vec<&Line> = shown.iter().zip(&rows).flat_map(|(l, g)| [l, g]).collect();
    both.iter().for_each(|l| body.push_str(&line_row(l)));
    body.push_str(&in_words(&both));
    let verdicts: Vec<Verdict> = both.iter().map(|l| l.verdict).collect();
    panels.push(panel("2. multi-task", ("TpTf", "tptf"), ("Transporter", "transporter"), &shown));
    claims.push((
        "2".into(),
        "TpTf beats the Transporter multi-task, by more than single-task (Tables 4.2, 4.4)".into(),
        Verdict::all(verdicts),
        body,
    ));

    // 3. Smaller κ is better than larger κ, for every model.
    let mut body = String::new();
    let mut verdicts = Vec::new();
    let mut shown = Vec::new();
    if let (Some(&small), Some(&large)) = (kappas.iter().min(), kappas.iter().max()) {
        body.push_str(&format!(
            "A = κ = {small}, B = κ = {large}, per model (the same model on both sides).\n\n\
             | model | setting | tasks | A | B | A − B [95% CI] | verdict |\n\
             |---|---|---|---|---|---|---|\n"
        ));
        for model in MODELS {
            for &d in &demos {
                let sa = Setting { demos: d, kappa: Some(small) };
                let sb = Setting { demos: d, kappa: Some(large) };
                let Compared { a, b, diff, complete, .. } =
                    cells.difference_of(model, sa, model, sb)?;
                let v = Rule::Beats.verdict(&diff, complete);
                verdicts.push(v);
                let line = Line {
                    setting: format!("{d} demos"),
                    names: (format!("{model} at κ = {small}"), format!("at κ = {large}")),
                    a,
                    b,
                    diff,
                    rule: Rule::Beats,
                    verdict: v,
                };
                body.push_str(&format!("| {model} {}", line_row(&line)));
                shown.push(Line { setting: model.to_string(), ..line });
            }
        }
        body.push_str(&in_words(&shown.iter().collect::<Vec<_>>()));
        let (a, b) = (format!("κ = {small}"), format!("κ = {large}"));
        panels.push(panel("3. κ, per model", (&a, "tptf"), (&b, "transporter"), &shown));
    } else {
        body.push_str("This scale trains no multi-task runs.\n");
    }
    claims.push((
        "3".into(),
        "Smaller κ is better than larger κ (Table 4.2)".into(),
        Verdict::all(verdicts),
        body,
    ));

    // 4. SpTpTf is competitive with the Transporter at a fraction of the FLOPs.
    let lines = pairwise(
        &mut cells,
        ("sptptf", "transporter"),
        ("SpTpTf", "Transporter"),
        &every,
        Rule::Within(COMPETITIVE_MARGIN),
    )?;
    let mut body = format!(
        "A = SpTpTf, B = Transporter; non-inferiority, margin {COMPETITIVE_MARGIN} points, in every \
         setting.\n\n{header}"
    );
    lines.iter().for_each(|l| body.push_str(&line_row(l)));
    body.push_str(&in_words(&lines.iter().collect::<Vec<_>>()));
    panels.push(panel("4. SpTpTf", ("SpTpTf", "sptptf"), ("Transporter", "transporter"), &lines));
    if let (Some(sp), Some(tr)) = (ctx.sizes.get("sptptf"), ctx.sizes.get("transporter")) {
        body.push_str(&format!(
            "\nForward GFLOPs at the paper size (Table 4.3's convention, `results/complexity/`): \
             SpTpTf {:.1}, Transporter {:.1}, a fraction of {:.3} (the thesis's Table 4.3: \
             {:.1} and {:.1}, {:.3}).\n",
            sp.forward_gflops,
            tr.forward_gflops,
            sp.forward_gflops / tr.forward_gflops,
            sp.thesis_forward_gflops,
            tr.thesis_forward_gflops,
            sp.thesis_forward_gflops / tr.thesis_forward_gflops
        ));
    }
    claims.push((
        "4".into(),
        "SpTpTf is competitive with the Transporter at a fraction of the FLOPs (Tables 4.3, 4.4)"
            .into(),
        Verdict::all(lines.iter().map(|l| l.verdict)),
        body,
    ));

    // 5. TpTf-xs loses little against TpTf.
    let lines = pairwise(
        &mut cells,
        ("tptf-xs", "tptf"),
        ("TpTf-xs", "TpTf"),
        &every,
        Rule::Within(MATCH_MARGIN),
    )?;
    let mut body = format!(
        "A = TpTf-xs, B = TpTf; non-inferiority, margin {MATCH_MARGIN} points, in every \
         setting.\n\n{header}"
    );
    lines.iter().for_each(|l| body.push_str(&line_row(l)));
    body.push_str(&in_words(&lines.iter().collect::<Vec<_>>()));
    panels.push(panel("5. TpTf-xs", ("TpTf-xs", "tptf-xs"), ("TpTf", "tptf"), &lines));
    claims.push((
        "5".into(),
        "TpTf-xs loses little against TpTf (Table 4.4)".into(),
        Verdict::all(lines.iter().map(|l| l.verdict)),
        body,
    ));

    let mut out = String::new();
    let label = scale.label();
    let _ = write!(
        out,
        "# The thesis's claims at the {label} scale\n\n\
         Generated by `tptf paper` from `results/grid/{label}/` (nothing typed by hand). Scale: \
         {}\n\n\
         Every number is ours, from runs at the {label} scale, except the columns and \
         sentences marked as the thesis's (its ten tasks at the paper scale). A comparison is \
         a difference of cross-task means of the last {} checkpoints (L4) over the tasks both \
         sides have, with a 95% interval paired by test seed: every checkpoint replays the same \
         test seeds and every model plays the same ones, so per task each seed's L4 mean on \
         one side is set against the same seed's on the other, and the seeds (not the \
         episodes) are the sample. The sides' own intervals are the tables'. Each cell is one \
         training run, so the intervals hold the test episodes' noise, not a second training \
         seed's. Rules: a \"beats\" claim holds \
         when the interval lies above 0 and does not hold when it lies at or below 0; a \
         \"matches\" or \"loses little\" claim holds when the interval lies above −{MATCH_MARGIN} \
         points and does not hold when it lies below it (\"competitive\": −{COMPETITIVE_MARGIN}); \
         anything else is undecided, and a claim whose runs are not all exported is pending. A \
         claim over several settings holds only when it holds in every one.\n\n\
         | claim | verdict at the {label} scale |\n|---|---|\n",
        ctx.scale.description.trim().replace('\n', " "),
        ctx.scale.last
    );
    for (id, title, v, _) in &claims {
        let _ = writeln!(out, "| {id}. {title} | **{}** |", v.label());
    }
    let _ = write!(
        out,
        "\n![Both sides of every claim](figures/{label}-scale.svg) ([png](figures/{label}-scale.png))\n"
    );
    let _ = write!(
        out,
        "\n## Across tasks (a Table 4.4-style summary)\n\nMean (SD: the thesis's convention, the \
         mean of the per-task SDs) and 95% interval of the cross-task mean, percent.\n\n{summary}"
    );
    for (id, title, v, body) in &claims {
        let _ = write!(out, "\n## {id}. {title}: {}\n\n{body}", v.label());
    }
    let _ = write!(
        out,
        "\n## The weakest architectural guess: two head stages against one\n\n{}",
        head_stages_section(&mut cells, ablation, demos[0])?
    );
    let mut runs = Vec::new();
    out.push_str(&cost_section(&mut cells, &every, &mut runs)?);
    out.push_str(&ablation_cost(cells.scale, ablation, demos[0], &mut runs)?);
    out.push_str(&builds_section(&runs));
    let _ = write!(
        out,
        "\nPer-task cells: `table-4.1.md` and `table-a.2.md` (single-task), `table-4.2.md` and \
         `table-a.3.md` (multi-task), every cell labelled with its scale.\n"
    );
    let figure = crate::plot::panels_figure(
        &format!(
            "The thesis's claims at the {label} scale: both sides, L4 across tasks, 95% intervals"
        ),
        &panels,
        3,
    )?;
    Ok(Some(Claims { markdown: out, figure }))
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
fn builds_section(runs: &[(String, RunCost)]) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn diff(mean: f64, se: f64) -> Estimate {
        Estimate { mean, se, tasks: 4 }
    }

    #[test]
    fn beats_needs_the_whole_interval_above_zero_and_fails_at_or_below_it() {
        assert_eq!(diff(5.0, 1.0).beats(), Verdict::Holds);
        assert_eq!(diff(1.0, 1.0).beats(), Verdict::Undecided);
        assert_eq!(diff(0.0, 0.0).beats(), Verdict::DoesNotHold, "saturated: no difference");
        assert_eq!(diff(-5.0, 1.0).beats(), Verdict::DoesNotHold);
    }

    #[test]
    fn non_inferiority_compares_the_interval_with_minus_the_margin() {
        assert_eq!(diff(-2.0, 1.0).within(5.0), Verdict::Holds);
        assert_eq!(diff(-5.0, 1.0).within(5.0), Verdict::Undecided);
        assert_eq!(diff(-9.0, 1.0).within(5.0), Verdict::DoesNotHold);
        assert_eq!(diff(0.0, 0.0).within(5.0), Verdict::Holds);
    }

    #[test]
    fn a_claim_over_settings_needs_every_setting_and_fails_on_any_contradiction() {
        use Verdict::*;
        assert_eq!(Verdict::all([Holds, Holds]), Holds);
        assert_eq!(Verdict::all([Holds, Undecided]), Undecided);
        assert_eq!(Verdict::all([Holds, DoesNotHold, Undecided]), DoesNotHold);
        assert_eq!(Verdict::all([DoesNotHold, Pending]), Pending);
        assert_eq!(Verdict::all([]), Pending);
    }

    fn sample(tasks: &[&[(u64, f64)]]) -> Sample {
        Sample(tasks.iter().map(|t| Some(t.iter().copied().collect())).collect())
    }

    #[test]
    fn pairing_by_seed_removes_what_the_seeds_share() {
        // Seed difficulty varies a lot, but A is 10 points above B on every seed: the paired
        // difference is exactly 10 with no spread, so "beats" holds.
        let a = sample(&[&[(1, 100.0), (3, 60.0), (5, 20.0)]]);
        let b = sample(&[&[(1, 90.0), (3, 50.0), (5, 10.0)]]);
        let d = a.minus(&b).estimate().unwrap();
        assert_eq!((d.mean, d.se, d.tasks), (10.0, 0.0, 1));
        assert_eq!(d.beats(), Verdict::Holds);
    }

    #[test]
    fn a_paired_difference_uses_the_shared_seeds_and_tasks_and_the_sample_sd() {
        // Task 1: seeds 1 and 3 shared (7 only on A); differences 20 and 0: mean 10, sample
        // SD √200, se 10. Task 2 is missing on B: left out.
        let a = Sample(vec![
            Some([(1, 50.0), (3, 50.0), (7, 0.0)].into_iter().collect()),
            Some([(1, 10.0)].into_iter().collect()),
        ]);
        let b = Sample(vec![Some([(1, 30.0), (3, 50.0)].into_iter().collect()), None]);
        let d = a.minus(&b);
        assert_eq!(d.0[1], None);
        let e = d.estimate().unwrap();
        assert_eq!(e.tasks, 1);
        assert!((e.mean - 10.0).abs() < 1e-12 && (e.se - 10.0).abs() < 1e-12, "{e:?}");
        // Two tasks: √(se₁² + se₂²) / 2.
        let two = sample(&[&[(1, 20.0), (3, 0.0)], &[(1, 20.0), (3, 0.0)]]).estimate().unwrap();
        assert!((two.se - (200.0f64).sqrt() / 2.0).abs() < 1e-12, "{two:?}");
        // One seed has no spread to estimate: the interval is unbounded, the rule undecided.
        let one = sample(&[&[(1, 30.0)]]).estimate().unwrap();
        assert_eq!(one.beats(), Verdict::Undecided);
        assert_eq!(Sample(vec![None]).estimate(), None);
    }

    #[test]
    fn a_difference_adds_the_errors_in_quadrature() {
        let d = diff(80.0, 3.0).minus(&diff(70.0, 4.0));
        assert_eq!((d.mean, d.se), (10.0, 5.0));
        let (lo, hi) = d.interval();
        assert!((lo - 0.2).abs() < 1e-9 && (hi - 19.8).abs() < 1e-9);
    }
}
