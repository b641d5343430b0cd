//! The Transporter on a tiny config: shapes, conventions shared with the core crate,
//! overfitting one sample, checkpoint round trip.

use tch::{Kind, Tensor};
use tptf_baselines::{Transporter, TransporterConfig};
use tptf_core::decode::{argmax, Labels};
use tptf_core::geometry::{rotated_crops, rotation_angles, CropStrategy, Padding};
use tptf_core::model::PickPlaceModel;
use tptf_core::{preprocess, testing};
use tptf_episode::Pixel;

fn tiny(seed: i64) -> Transporter {
    testing::seeded(seed, || {
        Transporter::new(&TransporterConfig::tiny(), tch::Device::Cpu).unwrap()
    })
}

#[test]
fn logits_have_pick_and_rotation_shapes() {
    let m = tiny(0);
    let obs = testing::observation(32, 16, 1);
    let out = m.forward_t(&obs, Some(Pixel::new(10, 5)), false).unwrap();
    assert_eq!(out.pick.size(), [1, 32, 16]);
    assert_eq!(out.place.size(), [4, 32, 16]);
    assert_eq!(out.pick_pixel, Pixel::new(10, 5));
    // Without a given pick the place map is conditioned on the pick argmax.
    let acting = m.forward_t(&obs, None, false).unwrap();
    assert_eq!(acting.pick_pixel, argmax(&acting.pick).pixel);
}

#[test]
fn bad_observation_sizes_are_rejected() {
    let m = tiny(0);
    let obs = Tensor::zeros([6, 30, 16], (Kind::Float, tch::Device::Cpu));
    assert!(m.forward_t(&obs, None, false).is_err());
    let obs = Tensor::zeros([4, 32, 16], (Kind::Float, tch::Device::Cpu));
    assert!(m.forward_t(&obs, None, false).is_err());
}

#[test]
fn transport_uses_the_shared_crop_and_correlation_conventions() {
    // The place logits equal correlating the key features with the query features of the
    // shared rotated crops, computed here by hand with the core crate's functions.
    let m = tiny(2);
    let obs = testing::observation(32, 16, 3);
    let pick = Pixel::new(12, 7);
    let got = m.forward_t(&obs, Some(pick), false).unwrap().place;
    let t = m.transport();
    let p = t.cfg.pad();
    let img = preprocess::normalize(&Padding::uniform(p).apply(&obs));
    let key = tptf_baselines::transporter::run_backbone(&t.key, &obs, Padding::uniform(p));
    let crops = rotated_crops(
        &img,
        Pixel::new(pick.row + p, pick.col + p),
        &rotation_angles(4),
        8,
        t.cfg.interp,
        CropStrategy::FullImage,
    )
    .unwrap();
    let kernels =
        tch::nn::ModuleT::forward_t(&t.query, &crops, false).constant_pad_nd([0, 1, 0, 1]);
    let want = key.contiguous().conv2d::<Tensor>(&kernels, None, 1, 0, 1, 1).squeeze_dim(0);
    assert!((got - want).abs().max().double_value(&[]) < 1e-3);
}

#[test]
fn one_sample_is_overfit_to_the_expert_pick_and_place() {
    let m = tiny(4);
    let obs = testing::observation(32, 16, 5);
    let labels = Labels { pick: Pixel::new(9, 4), place: Pixel::new(22, 11), rotation: 3 };
    let (first, last) = testing::overfit(&m, &obs, &labels, 60, 2e-3).unwrap();
    assert!(
        last.pick < 0.2 * first.pick && last.place < 0.2 * first.place,
        "{first:?} -> {last:?}"
    );
    let out = m.forward_t(&obs, None, false).unwrap();
    assert_eq!(out.pick_pixel, labels.pick);
    let place = argmax(&out.place);
    assert_eq!((place.pixel, place.rotation), (labels.place, labels.rotation));
}

#[test]
fn safetensors_checkpoint_round_trip_is_bit_identical() {
    testing::assert_checkpoint_round_trip("transporter", tiny, 32, 16);
}

/// The tiny Transporter with the direct correlation, full-image crops and bilinear sampling.
fn tiny_conv_full_image(seed: i64) -> Transporter {
    let mut cfg = TransporterConfig::tiny();
    cfg.transport.correlation = tptf_core::correlate::CorrelationMethod::Conv;
    cfg.transport.crop_strategy = CropStrategy::FullImage;
    cfg.transport.interp = tptf_core::geometry::Interp::Bilinear;
    testing::seeded(seed, || Transporter::new(&cfg, tch::Device::Cpu).unwrap())
}

#[test]
fn a_batch_of_one_through_the_batched_forward_is_bit_identical_to_the_single_sample_path() {
    let obs = testing::observation(32, 16, 1);
    let labels = Labels { pick: Pixel::new(10, 5), place: Pixel::new(20, 12), rotation: 3 };
    testing::assert_batch_of_one_is_bit_identical("transporter", tiny, &obs, &labels);
    testing::assert_batch_of_one_is_bit_identical(
        "transporter (conv, full image, bilinear)",
        tiny_conv_full_image,
        &obs,
        &labels,
    );
}

#[test]
fn a_batched_step_on_border_picks_is_within_1e_5_of_the_accumulated_per_sample_step() {
    let batch = testing::border_batch(32, 16, 4);
    testing::assert_batched_step_matches_accumulated("transporter", tiny, &batch, 1e-5);
    testing::assert_batched_step_matches_accumulated(
        "transporter (conv, full image, bilinear)",
        tiny_conv_full_image,
        &batch,
        1e-5,
    );
}

#[test]
fn a_batched_forward_rejects_unbatched_observations_and_miscounted_picks() {
    let m = tiny(0);
    let opts = (Kind::Float, tch::Device::Cpu);
    let one = testing::observation(32, 16, 1);
    assert!(m.forward_batch_t(&one, None, false).is_err(), "[6, H, W] is not a batch");
    let two = Tensor::stack(&[one.shallow_clone(), one.shallow_clone()], 0);
    let picks = [Pixel::new(1, 1)];
    assert!(m.forward_batch_t(&two, Some(&picks), false).is_err(), "two samples, one pick");
    assert!(m.forward_batch_t(&Tensor::zeros([0, 6, 32, 16], opts), None, false).is_err());
    assert!(m.forward_batch_t(&Tensor::zeros([2, 6, 30, 16], opts), None, false).is_err());
    assert_eq!(m.forward_batch_t(&two, None, false).unwrap().place.size(), [2, 4, 32, 16]);
}
