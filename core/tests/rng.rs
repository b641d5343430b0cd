//! The deterministic generator: golden values, distributions, state round trip.

use tptf_core::rng::Rng;

/// splitmix64 as published by Vigna (<https://prng.di.unimi.it/splitmix64.c>).
fn reference_splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E3779B97F4A7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
    z ^ (z >> 31)
}

/// xoshiro256** 1.0 as published by Blackman and Vigna
/// (<https://prng.di.unimi.it/xoshiro256starstar.c>).
fn reference_xoshiro_next(s: &mut [u64; 4]) -> u64 {
    // written as in the C source, independently of `u64::rotate_left`
    #[allow(clippy::manual_rotate)]
    fn rotl(x: u64, k: u32) -> u64 {
        (x << k) | (x >> (64 - k))
    }
    let result = rotl(s[1].wrapping_mul(5), 7).wrapping_mul(9);
    let t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    result
}

#[test]
fn seed_zero_matches_the_reference_algorithm_and_published_values() {
    // published first output of splitmix64 from state 0
    let mut x = 0u64;
    let seeded = [(); 4].map(|_| reference_splitmix64(&mut x));
    assert_eq!(seeded[0], 0xe220a8397b1dcdaf);

    let mut rng = Rng::seed_from_u64(0);
    assert_eq!(rng.state(), seeded);
    let mut reference = seeded;
    for _ in 0..100 {
        assert_eq!(rng.next_u64(), reference_xoshiro_next(&mut reference));
    }
    assert_eq!(rng.state(), reference);
}

#[test]
fn xoshiro_matches_the_published_reference_outputs_of_state_1_2_3_4() {
    // the outputs of the C reference from s = {1, 2, 3, 4} (also rand_xoshiro's test vector)
    let mut rng = Rng::from_state([1, 2, 3, 4]);
    let expected: [u64; 6] =
        [11520, 0, 1509978240, 1215971899390074240, 1216172134540287360, 607988272756665600];
    for e in expected {
        assert_eq!(rng.next_u64(), e);
    }
}

#[test]
fn state_round_trips_through_json_and_resumes_identically() {
    let mut rng = Rng::seed_from_u64(42);
    for _ in 0..17 {
        rng.normal();
    }
    let json = serde_json::to_string(&rng).unwrap();
    let mut restored: Rng = serde_json::from_str(&json).unwrap();
    let mut from_words = Rng::from_state(rng.state());
    for _ in 0..50 {
        let a = rng.next_u64();
        assert_eq!(restored.next_u64(), a);
        assert_eq!(from_words.next_u64(), a);
    }
    assert_ne!(Rng::seed_from_u64(1), Rng::seed_from_u64(2));
}

#[test]
fn uniform_and_normal_have_the_right_moments() {
    let mut rng = Rng::seed_from_u64(7);
    let n = 100_000;
    let (mut su, mut sn, mut sn2) = (0.0, 0.0, 0.0);
    for _ in 0..n {
        let u = rng.uniform();
        assert!((0.0..1.0).contains(&u));
        su += u;
        let z = rng.normal();
        assert!(z.is_finite());
        sn += z;
        sn2 += z * z;
    }
    let n = n as f64;
    assert!((su / n - 0.5).abs() < 0.005, "uniform mean {}", su / n);
    let mean = sn / n;
    let var = sn2 / n - mean * mean;
    assert!(mean.abs() < 0.015, "normal mean {mean}");
    assert!((var - 1.0).abs() < 0.02, "normal variance {var}");
}

#[test]
fn below_stays_in_range_and_covers_it() {
    let mut rng = Rng::seed_from_u64(3);
    for n in [1u64, 2, 3, 7, 10, 1000, u64::MAX / 3 * 2] {
        for _ in 0..2000 {
            assert!(rng.below(n) < n);
        }
    }
    let mut counts = [0usize; 6];
    for _ in 0..60_000 {
        counts[rng.below(6) as usize] += 1;
    }
    for c in counts {
        assert!((c as f64 - 10_000.0).abs() < 500.0, "counts {counts:?}");
    }
}

#[test]
fn sampling_without_replacement_gives_distinct_indices() {
    let mut rng = Rng::seed_from_u64(11);
    for (n, k) in [(10, 10), (1000, 100), (5, 0), (1, 1), (100, 37)] {
        let mut s = rng.sample_without_replacement(n, k);
        assert_eq!(s.len(), k);
        assert!(s.iter().all(|&i| i < n));
        s.sort_unstable();
        s.dedup();
        assert_eq!(s.len(), k);
    }
    // deterministic given the seed
    let a = Rng::seed_from_u64(5).sample_without_replacement(50, 10);
    let b = Rng::seed_from_u64(5).sample_without_replacement(50, 10);
    assert_eq!(a, b);
}
