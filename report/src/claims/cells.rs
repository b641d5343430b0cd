//! Reading the cells the claims compare: one training setting of a scale ([`Setting`]), each
//! side's per-task aggregates and seed means ([`sides`]), a comparison of two sides
//! ([`Compared`]), and the pairwise claims' rows ([`pairwise`]).

use super::{estimate, Estimate, Line, Rule, Sample};
use crate::paper::Results;
use tptf_runner::error::Result;
use tptf_runner::experiment::Scale;
use tptf_runner::grid::{Family, Over, RunKey};

/// One training setting of a scale: demos, and κ for multi-task (None: single-task).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Setting {
    pub(super) demos: usize,
    pub(super) kappa: Option<u64>,
}

impl Setting {
    /// The setting in words (the documents' rows).
    pub(super) fn label(&self) -> String {
        match self.kappa {
            None => format!("single-task, {} demos", self.demos),
            Some(k) => format!("multi-task κ = {k}, {} demos", self.demos),
        }
    }

    /// The grid's family of `task`'s run in this setting.
    pub(super) fn family(&self, task: &str) -> Family {
        match self.kappa {
            None => Family::SingleTask { task: task.to_string() },
            Some(kappa) => Family::MultiTask { kappa },
        }
    }
}

/// A comparison `a − b`: each side's cross-task mean (the tables' estimate), the seedwise
/// difference (both over the tasks both sides have; None where there is none), and whether
/// every task of the scale had both.
pub(super) struct Compared {
    pub(super) a: Option<Estimate>,
    pub(super) b: Option<Estimate>,
    pub(super) diff: Option<Estimate>,
    /// The seedwise difference itself, for differences of differences (claim 2).
    pub(super) paired: Sample,
    pub(super) complete: bool,
}

/// Per task of `tasks`, `model`'s runs in `setting` at `scale` from `results`: the L4
/// aggregates (the tables' numbers) and the L4 seed means.
pub(super) fn sides(
    results: &mut Results,
    scale: Scale,
    tasks: &[String],
    model: &str,
    setting: Setting,
) -> Result<(Vec<Option<tptf_runner::scores::Aggregate>>, Sample)> {
    let (mut aggs, mut seeds) = (Vec::new(), Vec::new());
    for task in tasks {
        let key = RunKey {
            model: model.to_string(),
            family: setting.family(task),
            demos: setting.demos,
            seed: 0,
        };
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
pub(super) struct Cells<'a> {
    pub(super) results: &'a mut Results,
    pub(super) scale: Scale,
    pub(super) tasks: Vec<String>,
}

impl Cells<'_> {
    /// Per task, the L4 aggregate of `model` in `setting` (None where no run exported it).
    pub(super) fn per_task(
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
                seed: 0,
            };
            out.push(self.results.aggregate_at(self.scale, &key, &task, over)?);
        }
        Ok(out)
    }

    /// `model` in `setting`, per task: see [`sides`].
    pub(super) fn side(
        &mut self,
        model: &str,
        setting: Setting,
    ) -> Result<(Vec<Option<tptf_runner::scores::Aggregate>>, Sample)> {
        sides(self.results, self.scale, &self.tasks, model, setting)
    }

    /// `a` in `sa` minus `b` in `sb`.
    pub(super) fn difference_of(
        &mut self,
        a: &str,
        sa: Setting,
        b: &str,
        sb: Setting,
    ) -> Result<Compared> {
        Ok(compare(&self.side(a, sa)?, &self.side(b, sb)?))
    }

    /// `a − b`, both in `setting`.
    pub(super) fn difference(&mut self, a: &str, b: &str, setting: Setting) -> Result<Compared> {
        self.difference_of(a, setting, b, setting)
    }
}

/// A pairwise claim (1, 4, 5): `a − b` in every setting, by `rule`; `names` are the sides
/// in words.
pub(super) fn pairwise(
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
