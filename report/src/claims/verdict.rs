//! The verdicts of the claims and the rules that give them: how a claim reads a difference
//! ([`Rule`]), one comparison row ([`Line`]) and its Markdown (table row and sentence).

use super::Estimate;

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

/// How a claim reads a difference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Rule {
    /// "A beats B": [`Estimate::beats`].
    Beats,
    /// "A is within δ of B": [`Estimate::within`].
    Within(f64),
}

impl Rule {
    /// The verdict on `diff`, pending unless every task had both sides.
    pub(super) fn verdict(self, diff: &Option<Estimate>, complete: bool) -> Verdict {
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
pub(super) struct Line {
    pub(super) setting: String,
    /// What A and B are, for the sentence ([`Line::sentence`]).
    pub(super) names: (String, String),
    pub(super) a: Option<Estimate>,
    pub(super) b: Option<Estimate>,
    pub(super) diff: Option<Estimate>,
    pub(super) rule: Rule,
    pub(super) verdict: Verdict,
}

/// One row a claim's verdict was read from, as another grid's document compares it: the
/// setting, the difference (`A − B`, with its interval) and the row's verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimRow {
    /// The setting (`single-task, 10 demos`, `multi-task κ = 1, 10 demos`, ...).
    pub setting: String,
    /// What is compared, `A − B`.
    pub compared: String,
    /// The difference as the document prints it (`+2.0 [−1.1, 5.1]`), if there is one.
    pub diff: Option<String>,
    /// The row's verdict.
    pub verdict: Verdict,
}

impl Line {
    /// The row as [`ClaimRow`].
    pub(super) fn summary(&self) -> ClaimRow {
        ClaimRow {
            setting: self.setting.clone(),
            compared: format!("{} − {}", self.names.0, self.names.1),
            diff: self.diff.map(|d| d.text()),
            verdict: self.verdict,
        }
    }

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
pub(super) fn in_words(lines: &[&Line]) -> String {
    let mut out = String::from("\nIn words (95% intervals, paired by seed):\n\n");
    lines.iter().for_each(|l| out.push_str(&format!("- {}\n", l.sentence())));
    out
}

/// A row of a claim's Markdown table: setting, tasks, both sides, the difference, the verdict.
pub(super) fn line_row(l: &Line) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_claim_over_settings_needs_every_setting_and_fails_on_any_contradiction() {
        use Verdict::*;
        assert_eq!(Verdict::all([Holds, Holds]), Holds);
        assert_eq!(Verdict::all([Holds, Undecided]), Undecided);
        assert_eq!(Verdict::all([Holds, DoesNotHold, Undecided]), DoesNotHold);
        assert_eq!(Verdict::all([DoesNotHold, Pending]), Pending);
        assert_eq!(Verdict::all([]), Pending);
    }
}
