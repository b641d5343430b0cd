//! The thesis's five claims checked against one grid's exported runs
//! (`paper/<grid>-scale.md`, written by `tptf paper`; thesis §4.2–4.4, Tables 4.1–4.4):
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
//! A cell the grid trains with several seeds ([`tptf_runner::grid::ScaleSpec::seeds`]) pools
//! them (a test seed's mean is over every training seed's L4 checkpoints), and the summary
//! gives each training seed's mean beside the interval; the intervals measure test-episode
//! noise, not training-seed noise.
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

mod cells;
mod cost;
mod figure;
mod five;
mod head_stages;
mod paired;
mod verdict;

pub use head_stages::Ablation;
pub use paired::{estimate, Estimate, Sample};
pub use verdict::{ClaimRow, Verdict};

use crate::paper::{ModelSize, Results, ThesisValue};
use crate::plot::{Figure, Panel};
use cells::{pairwise, sides, Cells, Compared, Setting};
use cost::{ablation_cost, builds_section, cost_section};
use figure::{panel, short};
use five::{claim_1, claim_2, claim_3, claim_4, claim_5, Claim};
use head_stages::{head_stages_section, HEAD_MODELS};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use tptf_runner::error::Result;
use tptf_runner::grid::{Over, ScaleSpec};
use verdict::{in_words, line_row, Line, Rule};

/// A claim's verdict at one grid and the rows it was read from, for the document of a grid
/// that supersedes it ([`Context::previous`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimVerdict {
    /// The claim's number (`1` to `5`).
    pub id: String,
    /// The claim.
    pub title: String,
    /// Its verdict at the grid.
    pub verdict: Verdict,
    /// The rows the verdict was read from.
    pub rows: Vec<ClaimRow>,
}

/// The grid a document's grid supersedes and the verdicts its own document gave.
#[derive(Debug, Clone, Copy)]
pub struct Previous<'a> {
    /// The superseded grid's name.
    pub grid: &'a str,
    /// Its verdicts ([`Claims::verdicts`] of its document).
    pub verdicts: &'a [ClaimVerdict],
}

/// Non-inferiority margin of "matches" and "loses little" (claims 1 and 5), percentage points.
pub const MATCH_MARGIN: f64 = 5.0;
/// Non-inferiority margin of "competitive" (claim 4), percentage points.
pub const COMPETITIVE_MARGIN: f64 = 10.0;

/// Everything the document needs besides the results.
pub struct Context<'a> {
    /// The scale file (tasks, demos, κ).
    pub scale: &'a ScaleSpec,
    /// The thesis's numbers of every table, merged.
    pub thesis: &'a BTreeMap<crate::paper::CellKey, ThesisValue>,
    /// Paper-size model sizes (Table 4.3).
    pub sizes: &'a BTreeMap<String, ModelSize>,
    /// The grid this one supersedes, if any: the document then says, claim by claim, whether
    /// the verdict changed from that grid's and from which rows.
    pub previous: Option<Previous<'a>>,
    /// The grid that supersedes this one, if any (named at the top of the document).
    pub superseded_by: Option<&'a str>,
    /// The grid's plan (`tptf grid plan`), whose hours per model the cost section sets beside
    /// the hours spent; None leaves the column out.
    pub plan: Option<&'a tptf_runner::grid::plan::Plan>,
}

impl<'a> Context<'a> {
    /// The context of a grid with no superseded or superseding grid and no plan.
    pub fn new(
        scale: &'a ScaleSpec,
        thesis: &'a BTreeMap<crate::paper::CellKey, ThesisValue>,
        sizes: &'a BTreeMap<String, ModelSize>,
    ) -> Self {
        Self { scale, thesis, sizes, previous: None, superseded_by: None, plan: None }
    }
}

/// The models the claims name, in the document's order.
const MODELS: [&str; 4] = ["tptf", "tptf-xs", "sptptf", "transporter"];

/// The claims at one scale: `paper/<scale>-scale.md` and its figure
/// (`paper/figures/<scale>-scale.{svg,png}`).
pub struct Claims {
    /// The document.
    pub markdown: String,
    /// One panel per claim: both sides across its settings.
    pub figure: Figure,
    /// Each claim's verdict and rows, for a grid that supersedes this one.
    pub verdicts: Vec<ClaimVerdict>,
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

    let Some(summary) = summary_table(&mut cells, ctx, &every, &tasks)? else {
        return Ok(None);
    };

    let mut panels: Vec<Panel> = Vec::new();
    let claims: Vec<Claim> = vec![
        claim_1(&mut cells, &single, &mut panels)?,
        claim_2(&mut cells, &multi, &mut panels)?,
        claim_3(&mut cells, &kappas, &demos, &mut panels)?,
        claim_4(&mut cells, &every, ctx, &mut panels)?,
        claim_5(&mut cells, &every, &mut panels)?,
    ];

    let label = ctx.scale.grid_name();
    let mut out = front(ctx, label, &claims, &summary);
    let _ = write!(
        out,
        "\n## The weakest architectural guess: two head stages against one\n\n{}",
        head_stages_section(&mut cells, ablation, demos[0])?
    );
    let mut runs = Vec::new();
    out.push_str(&cost_section(&mut cells, &every, ctx.plan, &mut runs)?);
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
    let verdicts = claims
        .into_iter()
        .map(|c| ClaimVerdict { id: c.id, title: c.title, verdict: c.verdict, rows: c.rows })
        .collect();
    Ok(Some(Claims { markdown: out, figure, verdicts }))
}

/// The Table 4.4-style summary: every model and setting, L4 and all checkpoints, beside the
/// thesis's (None: no run at this scale).
fn summary_table(
    cells: &mut Cells<'_>,
    ctx: &Context<'_>,
    every: &[Setting],
    tasks: &[String],
) -> Result<Option<String>> {
    let mut summary = String::new();
    let mut any_run = false;
    summary.push_str(
        "| model | setting | tasks | L4: mean (SD) [95% CI] | all: mean (SD) [95% CI] | thesis \
         L4 (ten tasks) | thesis all (ten tasks) |\n|---|---|---|---|---|---|---|\n",
    );
    for model in MODELS {
        for s in every {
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
                // A cell of several training seeds: each seed's cross-task mean beside it.
                let family = s.family(&tasks[0]);
                let key = tptf_runner::grid::RunKey {
                    model: model.to_string(),
                    family,
                    demos: s.demos,
                    seed: 0,
                };
                if let Some(o) = cells.results.cell(&key, None, over)? {
                    if !o.seed_means.is_empty() {
                        let seeds: Vec<String> = o
                            .seed_means
                            .iter()
                            .map(|(seed, m)| format!("{m:.1} (seed {seed})"))
                            .collect();
                        let last = text.len() - 1;
                        text[last].push_str(&format!("; {}", seeds.join(", ")));
                    }
                }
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
    Ok(Some(summary))
}

/// How the document's intervals treat training seeds, in words.
fn seeds_sentence(scale: &tptf_runner::grid::ScaleSpec) -> String {
    let several: Vec<String> = scale
        .seeds
        .iter()
        .filter(|(_, seeds)| seeds.len() > 1)
        .map(|(key, seeds)| {
            let seeds: Vec<String> = seeds.iter().map(u64::to_string).collect();
            format!("{key} (seeds {})", seeds.join(", "))
        })
        .collect();
    if several.is_empty() {
        return "Each cell is one training run, so the intervals hold the test episodes' noise, \
                not a second training seed's."
            .to_string();
    }
    format!(
        "The cells of {} pool one run per training seed: a side's per-test-seed mean is over \
         every seed's L4 checkpoints, so the intervals still hold only the test episodes' \
         noise; the summary table gives each seed's own mean beside them (the between-seed \
         spread). Every other cell is one training run.",
        several.join(", ")
    )
}

/// The verdict table of grid `label`, which supersedes `p.grid`: each claim's verdict in both
/// grids and whether it changed, then per claim the rows it was read from in both grids (the
/// reason it changed or not).
fn changed_table(label: &str, claims: &[Claim], p: Previous<'_>) -> String {
    let old = p.grid;
    let mut out = format!(
        "| claim | at the {old} grid | at the {label} scale | changed |\n|---|---|---|---|\n"
    );
    let mut why = format!(
        "\nWhy each verdict changed or did not: the rows it is read from (A − B, 95% interval \
         paired by seed, the row's verdict) at the {old} grid and here.\n\n"
    );
    for c in claims {
        let before = p.verdicts.iter().find(|v| v.id == c.id);
        let changed = match before {
            None => "new",
            Some(_) if c.verdict == Verdict::Pending => "pending",
            Some(b) if b.verdict == c.verdict => "unchanged",
            Some(_) => "changed",
        };
        let (then, now) = (before.map_or("-", |b| b.verdict.label()), c.verdict.label());
        let mark = if changed == "changed" { "**" } else { "" };
        let _ =
            writeln!(out, "| {}. {} | {then} | **{now}** | {mark}{changed}{mark} |", c.id, c.title);
        let row = |r: Option<&ClaimRow>| {
            r.map_or("no such row".to_string(), |r| {
                format!(
                    "{} ({})",
                    r.diff.as_deref().unwrap_or("no difference yet"),
                    r.verdict.label()
                )
            })
        };
        let _ = writeln!(
            why,
            "- **{}. {}**: {then} (at the {old} grid), {now} here, {changed}.",
            c.id, c.title
        );
        for r in &c.rows {
            let then = before.and_then(|b| b.rows.iter().find(|o| o.setting == r.setting));
            let _ = writeln!(
                why,
                "  - {}, {}: {} at {old}; {} here.",
                r.setting,
                r.compared,
                row(then),
                row(Some(r))
            );
        }
    }
    out.push_str(&why);
    out
}

/// The document up to the head-stages section at scale `label`: the title, how the claims are
/// read, each claim's verdict, the figure, the summary table (`summary`), and each claim's
/// section.
fn front(ctx: &Context<'_>, label: &str, claims: &[Claim], summary: &str) -> String {
    let mut out = String::new();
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
         episodes) are the sample. The sides' own intervals are the tables'. {seeds} Rules: a \"beats\" claim holds \
         when the interval lies above 0 and does not hold when it lies at or below 0; a \
         \"matches\" or \"loses little\" claim holds when the interval lies above −{MATCH_MARGIN} \
         points and does not hold when it lies below it (\"competitive\": −{COMPETITIVE_MARGIN}); \
         anything else is undecided, and a claim whose runs are not all exported is pending. A \
         claim over several settings holds only when it holds in every one.\n\n\
         {superseded}",
        ctx.scale.description.trim().replace('\n', " "),
        ctx.scale.last,
        superseded = ctx.superseded_by.map_or(String::new(), |new| format!(
            "This grid is superseded by {new}, whose document (`{new}-scale.md`) decides the \
             claims again under its protocol; these verdicts stay as the record of this one.\n\n"
        )),
        seeds = seeds_sentence(ctx.scale),
    );
    match ctx.previous {
        None => {
            let _ = write!(out, "| claim | verdict at the {label} scale |\n|---|---|\n");
            for c in claims {
                let _ = writeln!(out, "| {}. {} | **{}** |", c.id, c.title, c.verdict.label());
            }
        }
        Some(p) => out.push_str(&changed_table(label, claims, p)),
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
    for c in claims {
        let _ = write!(out, "\n## {}. {}: {}\n\n{}", c.id, c.title, c.verdict.label(), c.body);
    }
    out
}
