//! SpTpTf on a tiny config (shapes, overfitting one sample, checkpoint round trip) and at the
//! paper input (Table 4.3's row).

use sptptf::{Sptptf, SptptfConfig};
use tch::{Kind, Tensor};
use tptf_core::agent::act_on_input;
use tptf_core::decode::Labels;
use tptf_core::model::PickPlaceModel;
use tptf_core::testing;
use tptf_episode::Pixel;
use tptf_episode::Workspace;

fn tiny(seed: i64) -> Sptptf {
    tch::set_num_threads(1);
    testing::seeded(seed, || SptptfConfig::tiny().build(tch::Device::Cpu).unwrap())
}

#[test]
fn logits_have_pick_and_rotation_shapes_and_filters_fit_the_grids() {
    let m = tiny(0);
    let out =
        m.forward_t(&testing::observation(32, 16, 1), Some(Pixel::new(10, 5)), false).unwrap();
    assert_eq!(out.pick.size(), [1, 32, 16]);
    assert_eq!(out.place.size(), [4, 32, 16]);
    let vars = m.var_store().variables();
    // encoder grid 8×4, width 16; key head after one expansion: (8 + 2)·2 × (4 + 2)·2, width 8
    assert_eq!(vars["encoder.blocks.0.mixer.filter"].size(), [8, 4, 16, 2]);
    assert_eq!(vars["key.stages.0.blocks.0.mixer.filter"].size(), [20, 12, 8, 2]);
    assert_eq!(vars["pick.stages.0.blocks.0.mixer.filter"].size(), [16, 8, 8, 2]);
    let other = Tensor::zeros([6, 16, 16], (Kind::Float, tch::Device::Cpu));
    assert!(m.forward_t(&other, None, false).is_err(), "filters are built for 32×16");
}

#[test]
fn one_sample_is_overfit_and_decoded_back_to_its_labels() {
    let m = tiny(4);
    let obs = testing::observation(32, 16, 5);
    let labels = Labels { pick: Pixel::new(9, 4), place: Pixel::new(22, 11), rotation: 3 };
    let (first, last) = testing::overfit(&m, &obs, &labels, 40, 1e-2).unwrap();
    assert!(
        last.pick < 0.2 * first.pick && last.place < 0.2 * first.place,
        "{first:?} -> {last:?}"
    );
    let ws = Workspace { x: [0.25, 0.75], y: [-0.5, 0.5], z: [0.0, 0.28], pixel_size: 1.0 / 32.0 };
    let action = act_on_input(&m, &ws, &obs, &obs.get(3)).unwrap();
    assert_eq!(Labels::from_action(&ws, &action, 4), labels);
}

#[test]
fn safetensors_checkpoint_round_trip_is_bit_identical() {
    testing::assert_checkpoint_round_trip("sptptf", tiny, 32, 16);
}

#[test]
fn paper_sptptf_is_within_3_percent_of_table_4_3() {
    let m = testing::seeded(0, || SptptfConfig::paper().build(tch::Device::Cpu).unwrap());
    testing::assert_table_4_3_row(&m, 0.03);
}

#[test]
fn a_batch_of_one_through_the_batched_forward_is_bit_identical_to_the_single_sample_path() {
    let obs = testing::observation(32, 16, 1);
    let labels = Labels { pick: Pixel::new(10, 5), place: Pixel::new(20, 12), rotation: 3 };
    testing::assert_batch_of_one_is_bit_identical("sptptf", tiny, &obs, &labels);
}

#[test]
fn a_batched_step_on_border_picks_is_within_1e_5_of_the_accumulated_per_sample_step() {
    let batch = testing::border_batch(32, 16, 4);
    testing::assert_batched_step_matches_accumulated("sptptf", tiny, &batch, 1e-5);
}
