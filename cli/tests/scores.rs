//! Checkpoint scores and the thesis's aggregates (mean and population SD of total reward, in
//! percent; "L4" pools the episodes of the last four checkpoints).

use ravens_bridge::EpisodeResult;
use tptf_cli::commands::eval::Score;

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
