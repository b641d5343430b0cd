//! Padding, rotation and crop conventions.

use tch::{Kind, Tensor};
use tptf_core::geometry::{
    rotate, rotated_crops, rotated_windows, CropStrategy, Interp, Padding, Window,
};
use tptf_episode::Pixel;

fn ramp(c: i64, h: i64, w: i64) -> Tensor {
    Tensor::arange(c * h * w, (Kind::Float, tch::Device::Cpu)).view([c, h, w]) + 1.0
}

/// The module's formula evaluated pixel by pixel: out(q) = I(p + R(θ)(q − p)), nearest with
/// ties to even, zero outside.
fn naive_window(img: &Tensor, pivot: (f64, f64), theta: f64, win: Window) -> Tensor {
    let s = img.size();
    let (c, h, w) = (s[0], s[1], s[2]);
    let src: Vec<f32> = Vec::<f32>::try_from(img.flatten(0, -1)).unwrap();
    let mut out = vec![0f32; (c * win.height * win.width) as usize];
    let (sn, cs) = theta.sin_cos();
    for i in 0..win.height {
        for j in 0..win.width {
            let dx = (win.col0 + j) as f64 - pivot.0;
            let dy = (win.row0 + i) as f64 - pivot.1;
            let sx = (pivot.0 + cs * dx - sn * dy).round_ties_even() as i64;
            let sy = (pivot.1 + sn * dx + cs * dy).round_ties_even() as i64;
            if sx < 0 || sy < 0 || sx >= w || sy >= h {
                continue;
            }
            for k in 0..c {
                out[((k * win.height + i) * win.width + j) as usize] =
                    src[((k * h + sy) * w + sx) as usize];
            }
        }
    }
    Tensor::from_slice(&out).view([c, win.height, win.width])
}

#[test]
fn rotated_windows_match_a_naive_loop() {
    let img = ramp(2, 13, 11);
    let angles = [0.0, 0.37, 1.1, 2.05, 3.3, 4.4, 5.9];
    let win = Window { row0: 2, col0: 1, height: 7, width: 9 };
    let pivot = (5.0, 6.0);
    let got = rotated_windows(&img, pivot, &angles, win, Interp::Nearest).unwrap();
    assert_eq!(got.size(), [7, 2, 7, 9]);
    for (r, &theta) in angles.iter().enumerate() {
        let want = naive_window(&img, pivot, theta, win);
        assert!(got.get(r as i64).equal(&want), "angle {theta}");
    }
}

#[test]
fn four_quarter_turns_are_the_identity_and_one_is_rot90() {
    let img = ramp(3, 8, 8);
    let pivot = (3.5, 3.5);
    let quarter = |x: &Tensor| {
        rotate(x, pivot, &[std::f64::consts::FRAC_PI_2], Interp::Nearest).unwrap().squeeze_dim(0)
    };
    let once = quarter(&img);
    assert!(once.equal(&img.rot90(1, [1, 2])), "one quarter turn must equal rot90(k=1)");
    let four = quarter(&quarter(&quarter(&once)));
    assert!(four.equal(&img));
}

#[test]
fn window_crops_equal_full_image_rotation_then_slice() {
    let img = ramp(6, 24, 20);
    let angles: Vec<f64> = (0..8).map(|i| 0.785 * i as f64 + 0.01).collect();
    let center = Pixel::new(11, 9);
    let fast =
        rotated_crops(&img, center, &angles, 8, Interp::Nearest, CropStrategy::Window).unwrap();
    let full =
        rotated_crops(&img, center, &angles, 8, Interp::Nearest, CropStrategy::FullImage).unwrap();
    assert_eq!(fast.size(), [8, 6, 8, 8]);
    assert!(fast.equal(&full));
    // The pick pixel sits at crop index (size/2, size/2) for every rotation.
    for r in 0..8 {
        assert_eq!(fast.double_value(&[r, 0, 4, 4]), img.double_value(&[0, 11, 9]));
    }
}

#[test]
fn crop_outside_the_image_is_an_error() {
    let img = ramp(1, 10, 10);
    let err =
        rotated_crops(&img, Pixel::new(1, 5), &[0.0], 8, Interp::Nearest, CropStrategy::Window);
    assert!(err.is_err());
}

#[test]
fn bilinear_sampling_of_a_linear_ramp_is_exact_inside() {
    // I(y, x) = 10·y + x is reproduced exactly by bilinear interpolation at any interior point.
    let img = (Tensor::arange(10, (Kind::Float, tch::Device::Cpu)).view([10, 1]) * 10.0
        + Tensor::arange(10, (Kind::Float, tch::Device::Cpu)).view([1, 10]))
    .unsqueeze(0);
    let theta: f64 = 0.3;
    let win = Window { row0: 3, col0: 3, height: 3, width: 3 };
    let got = rotated_windows(&img, (4.5, 4.5), &[theta], win, Interp::Bilinear).unwrap();
    let (s, c) = theta.sin_cos();
    for i in 0..3 {
        for j in 0..3 {
            let (dx, dy) = ((3 + j) as f64 - 4.5, (3 + i) as f64 - 4.5);
            let (x, y) = (4.5 + c * dx - s * dy, 4.5 + s * dx + c * dy);
            let v = got.double_value(&[0, 0, i, j]);
            assert!((v - (10.0 * y + x)).abs() < 1e-4, "({i},{j}): {v}");
        }
    }
}

#[test]
fn padding_to_square_and_back_round_trips() {
    let img = ramp(6, 32, 16);
    let pad = Padding::to_square(32, 16);
    assert_eq!(pad, Padding { left: 8, right: 8, top: 0, bottom: 0 });
    let p = pad.apply(&img);
    assert_eq!(p.size(), [6, 32, 32]);
    assert_eq!(p.double_value(&[0, 0, 0]), 0.0);
    assert!(pad.remove(&p).equal(&img));
}

#[test]
fn batched_crops_are_each_samples_own_crops_around_its_own_centre() {
    // Three different images, three centres (two touching the image's corners), every
    // strategy and interpolation: sample b's rows b·R .. (b + 1)·R are its own crops, exactly.
    let images =
        Tensor::stack(&[ramp(2, 24, 20), ramp(2, 24, 20) * -1.0, ramp(2, 24, 20).sqrt()], 0);
    let centers = [Pixel::new(4, 4), Pixel::new(19, 15), Pixel::new(11, 9)];
    let angles: Vec<f64> = (0..4).map(|i| std::f64::consts::FRAC_PI_2 * i as f64 + 0.2).collect();
    for interp in [Interp::Nearest, Interp::Bilinear] {
        for strategy in [CropStrategy::Window, CropStrategy::FullImage] {
            let crops = tptf_core::geometry::rotated_crops_batch(
                &images, &centers, &angles, 8, interp, strategy,
            )
            .unwrap();
            assert_eq!(crops.size(), [12, 2, 8, 8]);
            for (b, &center) in centers.iter().enumerate() {
                let want =
                    rotated_crops(&images.get(b as i64), center, &angles, 8, interp, strategy)
                        .unwrap();
                let got = crops.narrow(0, 4 * b as i64, 4);
                assert!(got.equal(&want), "{interp:?} {strategy:?}: sample {b}");
            }
        }
    }
    // a centre whose crop leaves the image, or a centre missing, is an error
    let err = tptf_core::geometry::rotated_crops_batch(
        &images,
        &[centers[0], Pixel::new(1, 5), centers[2]],
        &angles,
        8,
        Interp::Nearest,
        CropStrategy::Window,
    );
    assert!(err.is_err());
    let err = tptf_core::geometry::rotated_crops_batch(
        &images,
        &centers[..2],
        &angles,
        8,
        Interp::Nearest,
        CropStrategy::Window,
    );
    assert!(err.is_err());
}
