//! The five claims, each decided from the cells at one scale: its comparison rows, verdict,
//! section body and panel of the figure.

use super::{
    in_words, line_row, pairwise, panel, Cells, ClaimRow, Compared, Context, Line, Rule, Setting,
    Verdict, COMPETITIVE_MARGIN, MATCH_MARGIN, MODELS,
};
use crate::plot::Panel;
use tptf_runner::error::Result;

/// One claim of the document: its number, statement, verdict at the scale, section body
/// (Markdown) and the rows its verdict was read from.
pub(super) struct Claim {
    pub(super) id: String,
    pub(super) title: String,
    pub(super) verdict: Verdict,
    pub(super) body: String,
    pub(super) rows: Vec<ClaimRow>,
}

/// The rows of `lines`, each labelled by its setting.
fn rows_of<'a>(lines: impl IntoIterator<Item = &'a Line>) -> Vec<ClaimRow> {
    lines.into_iter().map(Line::summary).collect()
}

/// The head of a claim's comparison table.
const HEADER: &str =
    "| setting | tasks | A | B | A − B [95% CI] | verdict |\n|---|---|---|---|---|---|\n";

/// Claim 1, "TpTf matches or beats the Transporter single-task": non-inferiority in every
/// single-task setting; its panel goes to `panels`.
pub(super) fn claim_1(
    cells: &mut Cells<'_>,
    single: &[Setting],
    panels: &mut Vec<Panel>,
) -> Result<Claim> {
    let lines = pairwise(
        cells,
        ("tptf", "transporter"),
        ("TpTf", "Transporter"),
        single,
        Rule::Within(MATCH_MARGIN),
    )?;
    let v = Verdict::all(lines.iter().map(|l| l.verdict));
    let mut body = format!(
        "A = TpTf, B = Transporter; non-inferiority, margin {MATCH_MARGIN} points.\n\n{HEADER}"
    );
    lines.iter().for_each(|l| body.push_str(&line_row(l)));
    body.push_str(&in_words(&lines.iter().collect::<Vec<_>>()));
    panels.push(panel("1. single-task", ("TpTf", "tptf"), ("Transporter", "transporter"), &lines));
    Ok(Claim {
        id: "1".into(),
        title: "TpTf matches or beats the Transporter single-task (Table 4.1)".into(),
        verdict: v,
        body,
        rows: rows_of(&lines),
    })
}

/// Claim 2, "TpTf beats the Transporter multi-task, by more than single-task": for every κ,
/// the multi-task margin and its gap over the single-task margin (seedwise); its panel goes
/// to `panels`.
pub(super) fn claim_2(
    cells: &mut Cells<'_>,
    multi: &[Setting],
    panels: &mut Vec<Panel>,
) -> Result<Claim> {
    let mut body = format!(
        "A = TpTf, B = Transporter. Holds when, for every κ, TpTf's margin multi-task is above \
         0 and above its single-task margin (both intervals above 0).\n\n{HEADER}"
    );
    let mut rows = Vec::new();
    let mut shown = Vec::new();
    for &m in multi {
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
    body.push_str(&thesis_qualifies_claim_2(multi));
    let verdicts: Vec<Verdict> = both.iter().map(|l| l.verdict).collect();
    panels.push(panel("2. multi-task", ("TpTf", "tptf"), ("Transporter", "transporter"), &shown));
    Ok(Claim {
        id: "2".into(),
        title: "TpTf beats the Transporter multi-task, by more than single-task (Tables 4.2, 4.4)"
            .into(),
        verdict: Verdict::all(verdicts),
        body,
        rows: rows_of(both),
    })
}

/// Where the thesis qualifies claim 2 itself (its discussion of Table 4.2), and whether the
/// multi-task settings of `multi` fall where the qualification applies.
fn thesis_qualifies_claim_2(multi: &[Setting]) -> String {
    let mut out = String::from(
        "\nThe thesis qualifies this claim itself (its discussion of Table 4.2): with 1 or 10 \
         demonstrations the Transporter may do better than TpTf multi-task, a trend it does not \
         see from 100 demonstrations on.",
    );
    if !multi.is_empty() && multi.iter().all(|s| s.demos <= 10) {
        out.push_str(
            " Every multi-task setting here has at most 10 demonstrations, where the thesis \
             allows the Transporter to lead; multi-task cells of 100 demonstrations would test \
             the claim where the thesis makes it without that reservation.",
        );
    }
    out.push('\n');
    out
}

/// Claim 3, "smaller κ is better than larger κ", for every model: the smallest of `kappas`
/// against the largest at each of `demos`; its panel goes to `panels` (none without
/// multi-task runs).
pub(super) fn claim_3(
    cells: &mut Cells<'_>,
    kappas: &[u64],
    demos: &[usize],
    panels: &mut Vec<Panel>,
) -> Result<Claim> {
    let mut body = String::new();
    let mut verdicts = Vec::new();
    let (mut shown, mut rows) = (Vec::new(), Vec::new());
    if let (Some(&small), Some(&large)) = (kappas.iter().min(), kappas.iter().max()) {
        body.push_str(&format!(
            "A = κ = {small}, B = κ = {large}, per model (the same model on both sides).\n\n\
             | model | setting | tasks | A | B | A − B [95% CI] | verdict |\n\
             |---|---|---|---|---|---|---|\n"
        ));
        for model in MODELS {
            for &d in demos {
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
                rows.push(ClaimRow { setting: format!("{model}, {d} demos"), ..line.summary() });
                shown.push(Line { setting: model.to_string(), ..line });
            }
        }
        body.push_str(&in_words(&shown.iter().collect::<Vec<_>>()));
        let (a, b) = (format!("κ = {small}"), format!("κ = {large}"));
        panels.push(panel("3. κ, per model", (&a, "tptf"), (&b, "transporter"), &shown));
    } else {
        body.push_str("This scale trains no multi-task runs.\n");
    }
    Ok(Claim {
        id: "3".into(),
        title: "Smaller κ is better than larger κ (Table 4.2)".into(),
        verdict: Verdict::all(verdicts),
        body,
        rows,
    })
}

/// Claim 4, "SpTpTf is competitive with the Transporter at a fraction of the FLOPs":
/// non-inferiority in `every` setting, with the sizes of `ctx`; its panel goes to `panels`.
pub(super) fn claim_4(
    cells: &mut Cells<'_>,
    every: &[Setting],
    ctx: &Context<'_>,
    panels: &mut Vec<Panel>,
) -> Result<Claim> {
    let lines = pairwise(
        cells,
        ("sptptf", "transporter"),
        ("SpTpTf", "Transporter"),
        every,
        Rule::Within(COMPETITIVE_MARGIN),
    )?;
    let mut body = format!(
        "A = SpTpTf, B = Transporter; non-inferiority, margin {COMPETITIVE_MARGIN} points, in every \
         setting.\n\n{HEADER}"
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
    Ok(Claim {
        id: "4".into(),
        title: "SpTpTf is competitive with the Transporter at a fraction of the FLOPs (Tables \
                4.3, 4.4)"
            .into(),
        verdict: Verdict::all(lines.iter().map(|l| l.verdict)),
        body,
        rows: rows_of(&lines),
    })
}

/// Claim 5, "TpTf-xs loses little against TpTf": non-inferiority in `every` setting; its
/// panel goes to `panels`.
pub(super) fn claim_5(
    cells: &mut Cells<'_>,
    every: &[Setting],
    panels: &mut Vec<Panel>,
) -> Result<Claim> {
    let lines = pairwise(
        cells,
        ("tptf-xs", "tptf"),
        ("TpTf-xs", "TpTf"),
        every,
        Rule::Within(MATCH_MARGIN),
    )?;
    let mut body = format!(
        "A = TpTf-xs, B = TpTf; non-inferiority, margin {MATCH_MARGIN} points, in every \
         setting.\n\n{HEADER}"
    );
    lines.iter().for_each(|l| body.push_str(&line_row(l)));
    body.push_str(&in_words(&lines.iter().collect::<Vec<_>>()));
    panels.push(panel("5. TpTf-xs", ("TpTf-xs", "tptf-xs"), ("TpTf", "tptf"), &lines));
    Ok(Claim {
        id: "5".into(),
        title: "TpTf-xs loses little against TpTf (Table 4.4)".into(),
        verdict: Verdict::all(lines.iter().map(|l| l.verdict)),
        body,
        rows: rows_of(&lines),
    })
}
