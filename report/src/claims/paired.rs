//! The statistics of the claims: a cross-task mean with its standard error ([`Estimate`]), and
//! per-task values per test seed ([`Sample`]) whose seedwise differences give the paired
//! intervals the rules read.

use super::Verdict;
use crate::stats::Z95;
use std::collections::BTreeMap;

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

    pub(super) fn text(&self) -> String {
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
