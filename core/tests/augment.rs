//! The training sample of an episode and the SE(2) augmentation.

use std::f64::consts::FRAC_PI_2;
use tptf_core::augment::{apply_transform, augment, sample_step, warp, Sample, Se2};
use tptf_core::decode::Labels;
use tptf_core::rng::Rng;
use tptf_episode::pose::yaw_quaternion;
use tptf_episode::{Episode, Heightmap, PickPlace, Pixel, Pose, Split, Step, AGENT};

fn textured(rows: usize, cols: usize, labels: Labels) -> Sample {
    Sample {
        map: Heightmap {
            rows,
            cols,
            color: (0..rows * cols * 3).map(|i| (i * 31 % 251) as u8).collect(),
            height: (0..rows * cols).map(|i| (i % 17) as f32 * 0.01).collect(),
        },
        labels,
    }
}

fn episode(t: usize) -> Episode {
    let (rows, cols) = (AGENT.rows() as usize, AGENT.cols() as usize);
    let steps = (0..=t)
        .map(|k| Step {
            map: Heightmap {
                rows,
                cols,
                color: vec![k as u8; rows * cols * 3],
                height: vec![k as f32 * 0.01; rows * cols],
            },
            action: (k < t).then(|| PickPlace {
                pose0: Pose {
                    position: [0.3 + 0.05 * k as f64, -0.3, 0.01],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                },
                pose1: Pose {
                    position: [0.6, 0.2, 0.01],
                    orientation: yaw_quaternion(-(k as f64) * 0.35),
                },
            }),
            reward: 0.0,
            info: None,
            raw: None,
        })
        .collect();
    Episode { task: "t".into(), split: Split::Train, seed: 0, rows, cols, steps }
}

#[test]
fn identity_transform_changes_nothing() {
    let labels = Labels { pick: Pixel::new(3, 4), place: Pixel::new(19, 0), rotation: 5 };
    let s = textured(20, 10, labels);
    let out = apply_transform(&s, &Se2::identity([5.0, 10.0])).unwrap();
    assert_eq!(out, s);
}

#[test]
fn a_quarter_turn_moves_a_lit_pixel_where_its_label_goes() {
    let (rows, cols) = (20, 10);
    let lit = Pixel::new(12, 6);
    let mut s = Sample {
        map: Heightmap::zeros(rows, cols),
        labels: Labels { pick: lit, place: Pixel::new(10, 5), rotation: 3 },
    };
    let i = lit.row as usize * cols + lit.col as usize;
    s.map.color[i * 3..i * 3 + 3].copy_from_slice(&[255, 128, 7]);
    s.map.height[i] = 0.5;
    let m = Se2 { theta: FRAC_PI_2, translation: [0.0, 0.0], pivot: [5.0, 10.0] };
    let out = apply_transform(&s, &m).unwrap();
    // (x, y) = (6, 12) → (−(12 − 10) + 5, (6 − 5) + 10) = (3, 11)
    assert_eq!(out.labels.pick, Pixel::new(11, 3));
    assert_eq!(out.labels.place, Pixel::new(10, 5));
    assert_eq!(out.labels.rotation, 3);
    let j = 11 * cols + 3;
    assert_eq!(&out.map.color[j * 3..j * 3 + 3], &[255, 128, 7]);
    assert_eq!(out.map.height[j], 0.5);
    assert_eq!(out.map.color.iter().map(|&v| v as u32).sum::<u32>(), 255 + 128 + 7);
    assert_eq!(out.map.height.iter().sum::<f32>(), 0.5);

    // a translation uncovers a band that becomes 0; the inverse map samples the source
    let shift = Se2 { theta: 0.0, translation: [2.0, -1.0], pivot: [5.0, 10.0] };
    let t = textured(rows, cols, s.labels);
    let (color, height) = warp(&t.map.color, &t.map.height, rows, cols, &shift);
    for r in 0..rows {
        for c in 0..cols {
            let (sr, sc) = (r as i64 + 1, c as i64 - 2);
            let d = r * cols + c;
            if sr >= rows as i64 || sc < 0 {
                assert_eq!((color[d * 3], height[d]), (0, 0.0));
            } else {
                let src = sr as usize * cols + sc as usize;
                assert_eq!(&color[d * 3..d * 3 + 3], &t.map.color[src * 3..src * 3 + 3]);
                assert_eq!(height[d], t.map.height[src]);
            }
        }
    }
    // a label pushed out of the image is an error
    let far = Se2 { theta: 0.0, translation: [100.0, 0.0], pivot: [5.0, 10.0] };
    assert!(apply_transform(&s, &far).is_err());
}

#[test]
fn augmented_labels_always_stay_inside() {
    let (rows, cols) = (32, 16);
    let mut rng = Rng::seed_from_u64(9);
    let corners = [(0, 0), (31, 15), (0, 15), (31, 0), (16, 8)];
    for (k, &(r0, c0)) in corners.iter().enumerate() {
        for rotate in [true, false] {
            let labels = Labels {
                pick: Pixel::new(r0, c0),
                place: Pixel::new(12 + r0 / 4, 6 + c0 / 4),
                rotation: k as i64,
            };
            let s = textured(rows, cols, labels);
            for _ in 0..40 {
                let out = augment(&s, rotate, &mut rng).unwrap();
                for p in [out.labels.pick, out.labels.place] {
                    assert!((0..rows as i64).contains(&p.row) && (0..cols as i64).contains(&p.col));
                }
                assert_eq!(out.labels.rotation, k as i64);
                assert_eq!(
                    (out.map.color.len(), out.map.height.len()),
                    (rows * cols * 3, rows * cols)
                );
            }
        }
    }
    // without rotation the image is only translated: the pick offset equals the place offset
    let s = textured(
        rows,
        cols,
        Labels { pick: Pixel::new(5, 5), place: Pixel::new(20, 10), rotation: 0 },
    );
    for _ in 0..20 {
        let out = augment(&s, false, &mut rng).unwrap();
        let d0 = (out.labels.pick.row - 5, out.labels.pick.col - 5);
        let d1 = (out.labels.place.row - 20, out.labels.place.col - 10);
        assert!((d0.0 - d1.0).abs() <= 1 && (d0.1 - d1.1).abs() <= 1, "{d0:?} {d1:?}");
    }
    // an impossible request gives up with an error
    let s = textured(
        rows,
        cols,
        Labels { pick: Pixel::new(-500, 0), place: Pixel::new(0, 0), rotation: 0 },
    );
    assert!(augment(&s, true, &mut rng).is_err());
}

#[test]
fn same_seed_gives_the_same_sample() {
    let ep = episode(4);
    let draw = |seed| {
        let mut rng = Rng::seed_from_u64(seed);
        let s = sample_step(&ep, &AGENT, 36, &mut rng).unwrap();
        (augment(&s, true, &mut rng).unwrap(), rng.state())
    };
    let (a, sa) = draw(3);
    let (b, sb) = draw(3);
    assert_eq!(a, b);
    assert_eq!(sa, sb);
    let mut differs = false;
    for seed in 4..8 {
        differs |= draw(seed).0 != a;
    }
    assert!(differs);
}

#[test]
fn steps_are_drawn_from_the_actions_with_their_labels() {
    let ep = episode(3);
    let mut rng = Rng::seed_from_u64(0);
    let mut seen = [false; 3];
    for _ in 0..60 {
        let s = sample_step(&ep, &AGENT, 36, &mut rng).unwrap();
        let k = s.map.color[0] as usize; // the fixture's colour encodes the step
        assert!(k < 3, "drew the final entry");
        seen[k] = true;
        assert_eq!(s.labels, Labels::from_action(&AGENT, &ep.steps[k].action.unwrap(), 36));
        assert_eq!(s.map.height[0], k as f32 * 0.01);
    }
    assert_eq!(seen, [true; 3]);
    assert!(sample_step(&episode(0), &AGENT, 36, &mut rng).is_err());
}

/// Issue "every scored task learned": towers-of-hanoi's 7 moves are drawn uniformly by the
/// training loop's sequence of draws (the step, then the SE(2) augmentation, from one
/// generator), so no move is starved of updates. Chi-square over 2 100 draws, 6 degrees of
/// freedom, below its 0.1% tail (22.46); a sampler that skipped or favoured a step (drawing
/// from `0..T-1`, say) is far above it.
#[test]
fn the_seven_moves_of_a_towers_episode_are_drawn_uniformly() {
    let ep = episode(7);
    let mut rng = Rng::seed_from_u64(0);
    let mut counts = [0usize; 7];
    let n = 2100;
    for _ in 0..n {
        let (k, s) = tptf_core::augment::sample_step_indexed(&ep, &AGENT, 36, &mut rng).unwrap();
        assert_eq!(s.map.color[0] as usize, k, "the index names the step drawn");
        augment(&s, true, &mut rng).unwrap();
        counts[k] += 1;
    }
    let expected = n as f64 / 7.0;
    let chi2: f64 = counts.iter().map(|&c| (c as f64 - expected).powi(2) / expected).sum();
    assert!(chi2 < 22.46, "step counts {counts:?}: chi-square {chi2:.1}");
}
