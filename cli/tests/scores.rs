//! Checkpoint scores and the thesis's aggregates (mean and population SD of total reward, in
//! percent; "L4" pools the episodes of the last four checkpoints; the thesis's SD convention;
//! the cross-task means).

use ravens_bridge::EpisodeResult;
use tptf_runner::scores::{seed_means, Aggregate, CheckpointEval, CrossTask, Score};

fn episode(seed: u64, total_reward: f64) -> EpisodeResult {
    EpisodeResult {
        seed,
        total_reward,
        steps: 1,
        rewards: vec![total_reward],
        done: total_reward > 0.99,
        timed_out: false,
    }
}

#[test]
fn score_is_mean_and_population_sd_in_percent() {
    let eps = [episode(1, 1.0), episode(3, 0.0), episode(5, 1.0), episode(7, 0.5)];
    let s = Score::of(&eps);
    assert_eq!(s.episodes, 4);
    assert!((s.mean_percent - 62.5).abs() < 1e-12, "{s:?}");
    // population SD of (100, 0, 100, 50) around 62.5
    let sd = ((37.5f64.powi(2) * 2.0 + 62.5f64.powi(2) + 12.5f64.powi(2)) / 4.0).sqrt();
    assert!((s.sd_percent - sd).abs() < 1e-12, "{s:?}");
}

#[test]
fn partial_credit_counts_as_its_fraction_and_a_solved_set_has_zero_spread() {
    let s = Score::of(&[episode(1, 1.0), episode(3, 1.0)]);
    assert_eq!((s.mean_percent, s.sd_percent), (100.0, 0.0));
    let s = Score::of(&[episode(1, 1.0 / 6.0)]);
    assert!((s.mean_percent - 100.0 / 6.0).abs() < 1e-12);
}

fn checkpoint(iteration: u64, rewards: &[f64]) -> CheckpointEval {
    let episodes: Vec<EpisodeResult> =
        rewards.iter().enumerate().map(|(i, &r)| episode(2 * i as u64 + 1, r)).collect();
    CheckpointEval {
        iteration,
        score: Score::of(&episodes),
        seconds: 0.0,
        steal_fraction: None,
        episodes,
        episode_seconds: Vec::new(),
        provenance: None,
        weights: None,
    }
}

#[test]
fn the_thesis_sd_is_the_mean_of_per_checkpoint_sds_beside_the_pooled_sd() {
    // Two checkpoints with no spread of their own, one solved and one failed: the pooled SD is
    // 50, the thesis's convention 0 (how "99.5 (3.5)" arises from near-perfect checkpoints).
    let evals = [checkpoint(1000, &[1.0, 1.0]), checkpoint(2000, &[0.0, 0.0])];
    let a = Aggregate::of(&evals);
    assert_eq!((a.episodes, a.checkpoints), (4, 2));
    assert!((a.mean_percent - 50.0).abs() < 1e-12, "{a:?}");
    assert!((a.sd_percent - 50.0).abs() < 1e-12, "{a:?}");
    assert!(a.sd_thesis_percent.abs() < 1e-12, "{a:?}");
    let evals = [checkpoint(1000, &[1.0, 0.0]), checkpoint(2000, &[1.0, 0.5])];
    let a = Aggregate::of(&evals);
    assert!((a.sd_thesis_percent - (50.0 + 25.0) / 2.0).abs() < 1e-12, "{a:?}");
}

#[test]
fn cross_task_aggregates_average_the_task_means_and_the_task_sds() {
    let task_a = Aggregate::of(&[checkpoint(10, &[1.0, 0.0]), checkpoint(20, &[1.0, 1.0])]);
    let task_b = Aggregate::of(&[checkpoint(10, &[0.0, 0.0, 0.0, 0.0]), checkpoint(20, &[0.5; 4])]);
    let x = CrossTask::of([&task_a, &task_b]);
    assert_eq!(x.tasks, 2);
    // Task means 75 and 25, whatever the episode counts.
    assert!((x.mean_percent - 50.0).abs() < 1e-12, "{x:?}");
    assert!(
        (x.sd_thesis_percent - (task_a.sd_thesis_percent + task_b.sd_thesis_percent) / 2.0).abs()
            < 1e-12
    );
    assert!((x.sd_pooled_percent - (task_a.sd_percent + task_b.sd_percent) / 2.0).abs() < 1e-12);
}

#[test]
fn a_seed_mean_averages_that_seed_over_the_checkpoints_that_played_it() {
    // Seeds 1, 3 at the first checkpoint; 1, 3, 5 at the second.
    let evals = [checkpoint(1, &[1.0, 0.0]), checkpoint(2, &[0.5, 0.0, 0.25])];
    let m = seed_means(&evals);
    assert_eq!(m.into_iter().collect::<Vec<_>>(), vec![(1, 75.0), (3, 0.0), (5, 25.0)]);
}
