//! Action decoding, labels and the pixel maps.

use std::f64::consts::PI;
use tch::{Kind, Tensor};
use tptf_core::decode::{argmax, decode_action, rotation_index, Labels, MapIndex};
use tptf_episode::pose::{quaternion_yaw, yaw_quaternion};
use tptf_episode::{PickPlace, Pixel, Pose, AGENT};

#[test]
fn pixel_maps_round_trip_on_the_320_by_160_grid() {
    assert_eq!((AGENT.rows(), AGENT.cols()), (320, 160));
    for row in (0..320).step_by(7) {
        for col in (0..160).step_by(5) {
            let p = Pixel::new(row, col);
            assert_eq!(AGENT.xyz_to_pix(AGENT.pix_to_xyz(p, 0.01)), p);
        }
    }
    let xyz = AGENT.pix_to_xyz(Pixel::new(0, 0), 0.02);
    assert_eq!(xyz, [0.25, -0.5, 0.02]);
}

#[test]
fn yaw_round_trips_and_rotation_bins_wrap() {
    for yaw in [-3.0, -1.0, 0.0, 0.5, 2.9] {
        assert!((quaternion_yaw(yaw_quaternion(yaw)) - yaw).abs() < 1e-12);
    }
    assert_eq!(rotation_index(0.0, 36), 0);
    assert_eq!(rotation_index(10f64.to_radians(), 36), 1);
    assert_eq!(rotation_index(-10f64.to_radians(), 36), 35);
    assert_eq!(rotation_index(2.0 * PI, 36), 0);
}

#[test]
fn labels_and_decoding_are_inverse() {
    let heights = Tensor::zeros([320, 160], (Kind::Float, tch::Device::Cpu));
    let _ = heights.get(100).get(40).fill_(0.05);
    let place_logits = Tensor::zeros([36, 320, 160], (Kind::Float, tch::Device::Cpu));
    let _ = place_logits.get(3).get(200).get(120).fill_(1.0);
    let place = argmax(&place_logits);
    assert_eq!(place, MapIndex { rotation: 3, pixel: Pixel::new(200, 120) });
    let pick = MapIndex { rotation: 0, pixel: Pixel::new(100, 40) };
    let act = decode_action(&AGENT, &heights, pick, place, 36);
    assert!((act.pose0.position[2] - 0.05).abs() < 1e-6);
    // Rotation bin k turns the end effector by −k·10° between pick and place.
    assert!((quaternion_yaw(act.pose1.orientation) + 30f64.to_radians()).abs() < 1e-9);
    let labels = Labels::from_action(&AGENT, &act, 36);
    assert_eq!(
        labels,
        Labels { pick: Pixel::new(100, 40), place: Pixel::new(200, 120), rotation: 3 }
    );
    let expert = PickPlace {
        pose0: Pose { position: [0.5, 0.0, 0.0], orientation: yaw_quaternion(0.0) },
        pose1: Pose { position: [0.6, 0.1, 0.0], orientation: yaw_quaternion(PI / 2.0) },
    };
    // Δ = θ1 − θ0 = −π/2 → bin 27.
    assert_eq!(Labels::from_action(&AGENT, &expert, 36).rotation, 27);
}
