//! The training samplers: the single-task episode subset and S(Φ, κ) of Algorithm 1.

use std::collections::{BTreeMap, BTreeSet};
use tptf_core::rng::Rng;
use tptf_core::sampler::{demo_subset, Draw, MultiTaskSampler};

#[test]
fn demo_subsets_are_distinct_seeds_independent_of_listing_order() {
    let seeds: Vec<u64> = (0..50).map(|i| 2 * i).collect();
    let mut reversed = seeds.clone();
    reversed.reverse();
    let a = demo_subset(&seeds, 10, &mut Rng::seed_from_u64(1)).unwrap();
    let b = demo_subset(&reversed, 10, &mut Rng::seed_from_u64(1)).unwrap();
    assert_eq!(a, b);
    let mut sorted = a.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), 10);
    assert!(a.iter().all(|s| seeds.contains(s)));
    let mut all = demo_subset(&seeds, 50, &mut Rng::seed_from_u64(2)).unwrap();
    all.sort_unstable();
    assert_eq!(all, seeds);
    assert!(demo_subset(&seeds, 51, &mut Rng::seed_from_u64(1)).is_err());
    assert!(demo_subset(&seeds, 0, &mut Rng::seed_from_u64(1)).is_err());
}

/// `m` tasks with `n` demonstrations each; task `t`'s seeds are `1000 t + 2 i`.
fn demos(m: usize, n: usize) -> Vec<Vec<u64>> {
    (0..m).map(|t| (0..n).map(|i| 1000 * t as u64 + 2 * i as u64).collect()).collect()
}

fn run(m: usize, n: usize, kappa: u64, iterations: usize, seed: u64) -> Vec<Draw> {
    let mut sampler = MultiTaskSampler::new(demos(m, n), kappa).unwrap();
    let mut rng = Rng::seed_from_u64(seed);
    (0..iterations).map(|_| sampler.next(&mut rng)).collect()
}

/// The draws cut into blocks of κ (the last one may be short).
fn blocks(draws: &[Draw], kappa: u64) -> Vec<&[Draw]> {
    draws.chunks(kappa as usize).collect()
}

#[test]
fn every_round_visits_every_task_exactly_once_and_a_block_is_one_task() {
    for (m, n, kappa) in [(10, 10, 1), (10, 10, 10), (4, 10, 3), (3, 1, 5), (10, 100, 100)] {
        let draws = run(m, n, kappa, 5000, 7);
        let blocks = blocks(&draws, kappa);
        for block in &blocks {
            assert!(block.iter().all(|d| d.task == block[0].task), "a block mixes tasks");
        }
        let tasks: Vec<usize> = blocks.iter().map(|b| b[0].task).collect();
        for round in tasks.chunks(m).filter(|r| r.len() == m) {
            let visited: BTreeSet<usize> = round.iter().copied().collect();
            assert_eq!(visited.len(), m, "m={m} kappa={kappa}: round {round:?}");
        }
        // The rounds are shuffled, not a fixed order.
        let orders: BTreeSet<&[usize]> = tasks.chunks(m).filter(|r| r.len() == m).collect();
        assert!(m < 3 || orders.len() > 1, "every round has the same order");
    }
}

#[test]
fn a_block_holds_kappa_distinct_demonstrations_when_kappa_fits() {
    // n = 7 with kappa = 3 makes pools run out in the middle of blocks.
    for (n, kappa) in [(10, 10), (10, 1), (7, 3), (5, 4), (100, 10)] {
        let draws = run(3, n, kappa, 3000, 11);
        for block in blocks(&draws, kappa).iter().filter(|b| b.len() == kappa as usize) {
            let seeds: BTreeSet<u64> = block.iter().map(|d| d.seed).collect();
            assert_eq!(seeds.len(), kappa as usize, "n={n} kappa={kappa}: {block:?}");
        }
    }
}

#[test]
fn kappa_above_n_demos_cycles_through_all_demonstrations_in_each_block() {
    // The documented rule: cycles of n distinct draws; each demo ⌊κ/n⌋ or one more times.
    for (n, kappa) in [(1, 100), (10, 100), (10, 25), (3, 7)] {
        let draws = run(2, n, kappa, 2000, 3);
        for block in blocks(&draws, kappa).iter().filter(|b| b.len() == kappa as usize) {
            for cycle in block.chunks(n) {
                let seeds: BTreeSet<u64> = cycle.iter().map(|d| d.seed).collect();
                assert_eq!(seeds.len(), cycle.len(), "n={n} kappa={kappa}: a cycle repeats");
            }
            let mut counts: BTreeMap<u64, u64> = BTreeMap::new();
            for d in block.iter() {
                *counts.entry(d.seed).or_default() += 1;
            }
            let lo = kappa / n as u64;
            assert!(counts.values().all(|&c| c == lo || c == lo + 1), "{counts:?}");
        }
    }
}

#[test]
fn pools_persist_across_blocks_so_each_pass_uses_every_demonstration_once() {
    let (n, kappa) = (10, 3);
    let draws = run(2, n, kappa, 600, 5);
    for task in 0..2 {
        let seq: Vec<u64> = draws.iter().filter(|d| d.task == task).map(|d| d.seed).collect();
        for pass in seq.chunks(n).filter(|p| p.len() == n) {
            let seen: BTreeSet<u64> = pass.iter().copied().collect();
            assert_eq!(seen.len(), n, "task {task}: a pass repeats a demonstration");
        }
    }
}

#[test]
fn the_total_is_respected_in_the_middle_of_a_block() {
    // T = 25 with κ = 10: two full blocks and five draws of the third.
    let draws = run(3, 10, 10, 25, 1);
    assert_eq!(draws.len(), 25);
    let mut sampler = MultiTaskSampler::new(demos(3, 10), 10).unwrap();
    let mut rng = Rng::seed_from_u64(1);
    for _ in 0..25 {
        sampler.next(&mut rng);
    }
    assert_eq!((sampler.position, sampler.block.len()), (2, 5));
    assert!(draws[20..].iter().all(|d| d.task == draws[20].task));
}

#[test]
fn task_frequencies_over_a_long_run_are_uniform() {
    // Whole rounds visit every task κ times, so the counts differ by at most one block.
    for kappa in [1, 10, 100] {
        let draws = run(10, 10, kappa, 40_000, 2);
        let mut counts = [0usize; 10];
        for d in &draws {
            counts[d.task] += 1;
        }
        let (lo, hi) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
        assert!(hi - lo <= kappa as usize, "kappa={kappa}: {counts:?}");
    }
}

#[test]
fn a_sampler_restored_from_its_state_continues_the_same_sequence() {
    let mut sampler = MultiTaskSampler::new(demos(4, 7), 3).unwrap();
    let mut rng = Rng::seed_from_u64(9);
    for _ in 0..50 {
        sampler.next(&mut rng);
    }
    let json = serde_json::to_string(&(&sampler, &rng)).unwrap();
    let (mut restored, mut rng2): (MultiTaskSampler, Rng) = serde_json::from_str(&json).unwrap();
    for _ in 0..100 {
        assert_eq!(sampler.next(&mut rng), restored.next(&mut rng2));
    }
}

#[test]
fn kappa_zero_and_a_task_without_demonstrations_are_refused() {
    assert!(MultiTaskSampler::new(demos(2, 3), 0).is_err());
    assert!(MultiTaskSampler::new(vec![vec![1], vec![]], 1).is_err());
    assert!(MultiTaskSampler::new(vec![], 1).is_err());
}
