//! TpTf on a tiny config: shapes, the shared crop/correlation/decoding conventions,
//! overfitting one sample, checkpoint round trip.

use tch::{Kind, Tensor};
use tptf::{Tptf, TptfConfig, TptfXsConfig};
use tptf_core::agent::act_on_input;
use tptf_core::correlate::{correlate, CorrelationMethod};
use tptf_core::decode::{argmax, Labels};
use tptf_core::geometry::{rotated_crops, rotation_angles, CropStrategy};
use tptf_core::model::PickPlaceModel;
use tptf_core::testing;
use tptf_episode::Pixel;
use tptf_episode::Workspace;

fn tiny(seed: i64) -> Tptf {
    tch::set_num_threads(1);
    testing::seeded(seed, || TptfConfig::tiny().build(tch::Device::Cpu).unwrap())
}

#[test]
fn logits_have_pick_and_rotation_shapes() {
    let m = tiny(0);
    let obs = testing::observation(32, 16, 1);
    let out = m.forward_t(&obs, Some(Pixel::new(10, 5)), false).unwrap();
    assert_eq!(out.pick.size(), [1, 32, 16]);
    assert_eq!(out.place.size(), [4, 32, 16]);
    let maps = m.maps(&obs).unwrap();
    assert_eq!(maps.key.size(), [1, 3, 40, 24], "key map of the scene padded by 4");
    let acting = m.forward_t(&obs, None, false).unwrap();
    assert_eq!(acting.pick_pixel, argmax(&acting.pick).pixel);
}

#[test]
fn bad_observations_and_configs_are_rejected() {
    let m = tiny(0);
    assert!(m
        .forward_t(&Tensor::zeros([6, 32, 20], (Kind::Float, tch::Device::Cpu)), None, false)
        .is_err());
    assert!(m
        .forward_t(&Tensor::zeros([4, 32, 16], (Kind::Float, tch::Device::Cpu)), None, false)
        .is_err());
    let mut cfg = TptfConfig::tiny();
    cfg.attention.head_dim = 5;
    assert!(cfg.validate().unwrap_err().to_string().contains("attention.head_dim"));
    let mut cfg = TptfConfig::tiny();
    cfg.backbone.patch_size = 3;
    assert!(cfg.validate().unwrap_err().to_string().contains("backbone.patch_size"));
}

#[test]
fn place_logits_use_the_shared_crop_and_correlation_conventions() {
    // The query map is rotated and cropped after the network with the core crate's
    // rotated_crops (here the original agent's full-image strategy) and correlated by conv2d.
    let m = tiny(2);
    let obs = testing::observation(32, 16, 3);
    let pick = Pixel::new(12, 7);
    let got = m.forward_t(&obs, Some(pick), false).unwrap().place;
    let maps = m.maps(&obs).unwrap();
    let crops = rotated_crops(
        &maps.query.squeeze_dim(0),
        Pixel::new(pick.row + 4, pick.col + 4),
        &rotation_angles(4),
        8,
        m.transport().interp,
        CropStrategy::FullImage,
    )
    .unwrap();
    let kernels = crops.constant_pad_nd([0, 1, 0, 1]);
    let want = correlate(&maps.key, &kernels, CorrelationMethod::Conv).unwrap().squeeze_dim(0);
    assert!((got - want).abs().max().double_value(&[]) < 1e-3);
}

/// TpTf's tiny model and, built as TpTf-xs, a smaller-embedding variant of it (each seeded 4).
fn tiny_variants() -> [(&'static str, Tptf); 2] {
    let mut xs = TptfConfig::tiny();
    xs.backbone.dim = 12;
    xs.attention.head_dim = 6;
    let cpu = tch::Device::Cpu;
    [
        ("tptf", testing::seeded(4, || TptfConfig::tiny().build(cpu).unwrap())),
        ("tptf-xs", testing::seeded(4, || TptfXsConfig(xs).build(cpu).unwrap())),
    ]
}

#[test]
fn one_sample_is_overfit_and_decoded_back_to_its_labels() {
    tch::set_num_threads(1);
    for (name, m) in tiny_variants() {
        let obs = testing::observation(32, 16, 5);
        let labels = Labels { pick: Pixel::new(9, 4), place: Pixel::new(22, 11), rotation: 3 };
        let (first, last) = testing::overfit(&m, &obs, &labels, 60, 1e-2).unwrap();
        assert!(
            last.pick < 0.2 * first.pick && last.place < 0.2 * first.place,
            "{name}: {first:?} -> {last:?}"
        );
        // The shared decoding (agent::act_on_input) maps the argmaxes back to the labels.
        let ws =
            Workspace { x: [0.25, 0.75], y: [-0.5, 0.5], z: [0.0, 0.28], pixel_size: 1.0 / 32.0 };
        let action = act_on_input(&m, &ws, &obs, &obs.get(3)).unwrap();
        assert_eq!(Labels::from_action(&ws, &action, 4), labels, "{name}");
    }
}

#[test]
fn safetensors_checkpoint_round_trip_is_bit_identical() {
    testing::assert_checkpoint_round_trip("tptf", tiny, 32, 16);
}

#[test]
fn a_head_stage_that_head_dim_does_not_divide_gets_the_widest_heads_that_fit() {
    let a = tptf::AttentionConfig { head_dim: 48 };
    assert_eq!([288, 144, 72, 7].map(|w| a.head_width(w)), [48, 48, 36, 7]);
    let mut cfg = TptfConfig::tiny();
    cfg.backbone.head_stages = cfg.backbone.patch_size.trailing_zeros() as i64;
    cfg.attention.head_dim = cfg.backbone.dim;
    cfg.validate().expect("every stage narrower than head_dim still splits into heads");
}

#[test]
fn head_block_stages_leaves_the_later_stages_an_expansion_alone_and_names_bad_values() {
    let mut cfg = TptfConfig::tiny();
    cfg.backbone.head_stages = 2;
    cfg.backbone.head_block_stages = Some(1);
    cfg.validate().unwrap();
    assert_eq!([0, 1].map(|s| cfg.backbone.blocks_at_stage(s)), [cfg.backbone.head_blocks, 0]);
    let fewer = testing::seeded(0, || cfg.build(tch::Device::Cpu).unwrap());
    cfg.backbone.head_block_stages = None;
    let all = testing::seeded(0, || cfg.build(tch::Device::Cpu).unwrap());
    let count = |m: &Tptf| m.var_store().variables().len();
    assert!(count(&fewer) < count(&all), "the second stage's blocks are gone");
    cfg.backbone.head_block_stages = Some(3);
    assert!(cfg.validate().unwrap_err().to_string().contains("backbone.head_block_stages"));
}

/// The tiny TpTf with the direct correlation and full-image crops of the query map.
fn tiny_conv_full_image(seed: i64) -> Tptf {
    let mut cfg = TptfConfig::tiny();
    cfg.transport.correlation = CorrelationMethod::Conv;
    cfg.transport.crop_strategy = CropStrategy::FullImage;
    tch::set_num_threads(1);
    testing::seeded(seed, || cfg.build(tch::Device::Cpu).unwrap())
}

#[test]
fn a_batch_of_one_through_the_batched_forward_is_bit_identical_to_the_single_sample_path() {
    let obs = testing::observation(32, 16, 1);
    let labels = Labels { pick: Pixel::new(10, 5), place: Pixel::new(20, 12), rotation: 3 };
    testing::assert_batch_of_one_is_bit_identical("tptf", tiny, &obs, &labels);
    testing::assert_batch_of_one_is_bit_identical(
        "tptf (conv, full image)",
        tiny_conv_full_image,
        &obs,
        &labels,
    );
}

#[test]
fn a_batched_step_on_border_picks_is_within_1e_5_of_the_accumulated_per_sample_step() {
    let batch = testing::border_batch(32, 16, 4);
    testing::assert_batched_step_matches_accumulated("tptf", tiny, &batch, 1e-5);
    testing::assert_batched_step_matches_accumulated(
        "tptf (conv, full image)",
        tiny_conv_full_image,
        &batch,
        1e-5,
    );
}

#[test]
fn a_batched_forward_rejects_observations_off_the_config_size_and_miscounted_picks() {
    let m = tiny(0);
    let opts = (Kind::Float, tch::Device::Cpu);
    let one = testing::observation(32, 16, 1);
    assert!(m.forward_batch_t(&one, None, false).is_err(), "[6, H, W] is not a batch");
    let two = Tensor::stack(&[one.shallow_clone(), one.shallow_clone()], 0);
    assert!(m.forward_batch_t(&two, Some(&[Pixel::new(1, 1)]), false).is_err());
    assert!(m.forward_batch_t(&Tensor::zeros([2, 6, 32, 20], opts), None, false).is_err());
    assert_eq!(m.forward_batch_t(&two, None, false).unwrap().place.size(), [2, 4, 32, 16]);
}
