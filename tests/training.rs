//! Training steps of every model at the smoke grid's sizes: a batch of one is the single-sample
//! step bit for bit, a batch (one batched pass) follows the mean loss of its samples, and bf16
//! stays close to fp32 over fp32 master weights.

use crate::configs::repo;
use tch::{Kind, Tensor};
use tptf_core::decode::Labels;
use tptf_core::model::PickPlaceModel;
use tptf_core::optim::Adam;
use tptf_core::precision::{autocast, Precision};
use tptf_core::testing::{observation, seeded};
use tptf_core::train;
use tptf_episode::Pixel;
use tptf_runner::config::MODEL_NAMES;
use tptf_runner::grid::{self, ScaleSpec};

/// Builds a fresh model, the same weights on every call.
type Build = Box<dyn Fn() -> Box<dyn PickPlaceModel>>;

/// The four models at the smoke grid's sizes, each built with the same seed.
fn smoke_models() -> Vec<(String, Build)> {
    let configs = repo().join("configs");
    let scale = ScaleSpec::from_yaml_file(&configs.join("grid/smoke.yaml")).unwrap();
    MODEL_NAMES
        .iter()
        .map(|&name| {
            let model = grid::model_at_scale(&scale, name, &configs).unwrap();
            // The transformers' input size is part of their config: 64×32 keeps these fast.
            let mut value = serde_yaml::to_value(&model).unwrap();
            if let Some(backbone) = value.get_mut("backbone") {
                backbone["height"] = 64.into();
                backbone["width"] = 32.into();
            }
            let model: tptf_runner::config::ModelConfig = serde_yaml::from_value(value).unwrap();
            let build: Build =
                Box::new(move || seeded(0, || model.build(tch::Device::Cpu)).unwrap());
            (name.to_string(), build)
        })
        .collect()
}

fn labels(k: i64) -> Labels {
    Labels { pick: Pixel::new(10 + k, 5 + k), place: Pixel::new(40 - k, 20 - k), rotation: k }
}

/// Every trainable variable of a model, by name.
fn weights(model: &dyn PickPlaceModel) -> Vec<(String, Tensor)> {
    let mut vars: Vec<(String, Tensor)> =
        model.var_store().variables().into_iter().map(|(n, t)| (n, t.detach().copy())).collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    vars
}

/// A freshly built model and Adam over it (lr 1e-3).
fn trainable(build: &Build) -> (Box<dyn PickPlaceModel>, Adam) {
    let model = build();
    let opt = train::adam(model.var_store(), 1e-3).unwrap();
    (model, opt)
}

fn max_abs_difference(a: &[(String, Tensor)], b: &[(String, Tensor)]) -> f64 {
    a.iter()
        .zip(b)
        .map(|((_, x), (_, y))| (x - y).abs().max().double_value(&[]))
        .fold(0.0, f64::max)
}

#[test]
fn a_batch_of_one_is_bit_identical_to_the_single_sample_step() {
    let obs = observation(64, 32, 1);
    for (name, build) in smoke_models() {
        let ((a, mut opt_a), (b, mut opt_b)) = (trainable(&build), trainable(&build));
        let la = train::train_step(a.as_ref(), &mut opt_a, &obs, &labels(1)).unwrap();
        let lb =
            train::train_batch_step(b.as_ref(), &mut opt_b, &[(obs.shallow_clone(), &labels(1))])
                .unwrap();
        assert_eq!(la, lb, "{name}: losses");
        for ((n, x), (_, y)) in weights(a.as_ref()).iter().zip(&weights(b.as_ref())) {
            assert!(x.equal(y), "{name}: {n} differs after one step");
        }
    }
}

#[test]
fn a_batch_step_follows_the_mean_loss_of_its_samples() {
    let (o1, o2) = (observation(64, 32, 2), observation(64, 32, 3));
    let (l1, l2) = (labels(0), labels(2));
    for (name, build) in smoke_models() {
        // The batch step.
        let (batched, mut opt) = trainable(&build);
        let mean = train::train_batch_step(
            batched.as_ref(),
            &mut opt,
            &[(o1.shallow_clone(), &l1), (o2.shallow_clone(), &l2)],
        )
        .unwrap();
        // The reference: each sample's gradient on its own, averaged, then one Adam update.
        let (reference, mut ref_opt) = trainable(&build);
        let vars: Vec<Tensor> = reference.var_store().variables().into_values().collect();
        let mut grads: Vec<Tensor> = vars.iter().map(Tensor::zeros_like).collect();
        let mut losses = Vec::new();
        for (obs, l) in [(&o1, &l1), (&o2, &l2)] {
            ref_opt.zero_grad();
            let (pick, place) = train::losses(reference.as_ref(), obs, l, true).unwrap();
            (&pick + &place).backward();
            losses.push((pick.double_value(&[]), place.double_value(&[])));
            for (g, v) in grads.iter_mut().zip(&vars) {
                if v.grad().defined() {
                    *g = &*g + v.grad() * 0.5;
                }
            }
        }
        tch::no_grad(|| {
            for (g, v) in grads.iter().zip(&vars) {
                if v.grad().defined() {
                    v.grad().copy_(g);
                }
            }
        });
        ref_opt.update();
        let expect_pick = (losses[0].0 + losses[1].0) / 2.0;
        let expect_place = (losses[0].1 + losses[1].1) / 2.0;
        // Relative: the Transporter's fp32 place loss is large enough to round by several 1e-6.
        let close = |x: f64, y: f64| (x - y).abs() < 1e-5 * (1.0 + y.abs());
        assert!(close(mean.pick, expect_pick), "{name}: mean pick loss {mean:?}");
        assert!(close(mean.place, expect_place), "{name}: mean place loss {mean:?} {expect_place}");
        // One batched pass against per-sample passes: the same gradient up to rounding, and
        // the same step wherever the gradient is above rounding level (testing::step_difference).
        let d = tptf_core::testing::step_difference(batched.as_ref(), reference.as_ref());
        assert!(
            d.gradient < 1e-5 && d.weight < 1e-5,
            "{name}: the batch step is {d:?} from the mean-gradient step"
        );
        // And it is not the step of either sample alone.
        let (single, mut opt) = trainable(&build);
        train::train_step(single.as_ref(), &mut opt, &o1, &l1).unwrap();
        let d = max_abs_difference(&weights(batched.as_ref()), &weights(single.as_ref()));
        assert!(d > 1e-5, "{name}: a batch of two must not step like its first sample");
    }
}

/// How far bf16 logits may drift from fp32's, as a share of the fp32 logits' norm. bf16 keeps 8
/// significant bits (a rounding of 2^-8 = 0.4% per product); through the smoke models' layers
/// the drift measured 0.3–1.8% on an AVX512-BF16 CPU, and CPUs' bf16 kernels round
/// differently. A tenth is several times that and far below a broken cast or layer (order 1).
/// A loss is not a fair measure: the Transporter's raw correlation logits reach the hundreds,
/// so its place loss moved by 2.2% on one CPU and 5.1% on another.
const BF16_LOGIT_TOLERANCE: f64 = 0.1;

/// `(‖b − a‖₂ / ‖a‖₂, ‖b − a‖∞)` of two logit maps, in fp32: the drift of `b` from `a`.
fn drift(a: &Tensor, b: &Tensor) -> (f64, f64) {
    let (a, b) = (a.to_kind(Kind::Float), b.to_kind(Kind::Float));
    let d = &b - &a;
    (d.norm().double_value(&[]) / a.norm().double_value(&[]), d.abs().max().double_value(&[]))
}

#[test]
fn a_bf16_step_keeps_logits_within_bf16_rounding_of_fp32_over_fp32_master_weights() {
    let obs = observation(64, 32, 4);
    let labels = labels(1);
    for (name, build) in smoke_models() {
        // The logits of one training forward pass in each precision, each on fresh weights (a
        // training pass may update normalisation statistics).
        let forward = |precision| {
            let model = build();
            let _guard = autocast(precision);
            tch::no_grad(|| model.forward_t(&obs, Some(labels.pick), true).unwrap())
        };
        let (z32, z16) = (forward(Precision::Fp32), forward(Precision::Bf16));
        let mut sup = Vec::new();
        for (what, a, b) in [("pick", &z32.pick, &z16.pick), ("place", &z32.place, &z16.place)] {
            let (relative, largest) = drift(a, b);
            assert!(
                relative <= BF16_LOGIT_TOLERANCE,
                "{name}: bf16 {what} logits drift {relative} of their norm from fp32's"
            );
            sup.push(largest);
        }
        let ((a, mut opt_a), (b, mut opt_b)) = (trainable(&build), trainable(&build));
        let fp32 = train::train_step(a.as_ref(), &mut opt_a, &obs, &labels).unwrap();
        let bf16 = {
            let _bf16 = autocast(Precision::Bf16);
            train::train_step(b.as_ref(), &mut opt_b, &obs, &labels).unwrap()
        };
        // Softmax cross-entropy, log-sum-exp less one logit, moves by at most twice the
        // largest change of a logit; the losses are computed in fp32 (`tptf_core::loss`).
        for ((what, x, y), largest) in
            [("pick", fp32.pick, bf16.pick), ("place", fp32.place, bf16.place)].into_iter().zip(sup)
        {
            let allowed = 2.0 * largest + 1e-4 * (1.0 + x.abs());
            assert!(
                (x - y).abs() <= allowed,
                "{name}: bf16 {what} loss {y} against fp32 {x}, more than twice its logits' drift"
            );
        }
        assert_ne!(fp32, bf16, "{name}: the bf16 step must compute in bf16");
        for (n, t) in weights(b.as_ref()) {
            assert_eq!(t.kind(), Kind::Float, "{name}: master weight {n} must stay fp32");
        }
        assert_eq!(
            tptf_core::precision::current(),
            Precision::Fp32,
            "{name}: dropping the guard restores fp32"
        );
    }
}
