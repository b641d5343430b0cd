//! The agent's observation-to-action path.

use tptf_core::agent::to_input;
use tptf_episode::Heightmap;

#[test]
fn model_input_is_rgb_then_three_heights() {
    let (rows, cols) = (4, 3);
    let color: Vec<u8> = (0..rows * cols * 3).map(|i| i as u8).collect();
    let height: Vec<f32> = (0..rows * cols).map(|i| i as f32 * 0.001).collect();
    let x = to_input(&Heightmap { rows, cols, color: color.clone(), height: height.clone() });
    assert_eq!(x.size(), [6, rows as i64, cols as i64]);
    assert_eq!(x.kind(), tch::Kind::Float);
    for r in 0..rows {
        for c in 0..cols {
            let p = r * cols + c;
            for ch in 0..3 {
                let v = x.double_value(&[ch as i64, r as i64, c as i64]);
                assert_eq!(v, color[p * 3 + ch] as f64);
            }
            for ch in 3..6 {
                let v = x.double_value(&[ch, r as i64, c as i64]);
                assert_eq!(v as f32, height[p]);
            }
        }
    }
}

/// A model whose logits are zero but for one peak of 10 in each map, at known places.
#[derive(Debug)]
struct Peaks {
    vs: tch::nn::VarStore,
    pick: tptf_episode::Pixel,
    place: (i64, tptf_episode::Pixel),
}

impl tptf_core::model::ForwardCounts for Peaks {
    fn forward_counts(
        &self,
        _: tptf_core::complexity::Convention,
        _: i64,
        _: i64,
    ) -> tptf_core::complexity::Counts {
        tptf_core::complexity::Counts { macs: 0.0, flops: 0.0 }
    }
}

impl tptf_core::model::PickPlaceModel for Peaks {
    fn name(&self) -> &str {
        "peaks"
    }
    fn var_store(&self) -> &tch::nn::VarStore {
        &self.vs
    }
    fn var_store_mut(&mut self) -> &mut tch::nn::VarStore {
        &mut self.vs
    }
    fn n_rotations(&self) -> i64 {
        4
    }
    fn forward_t(
        &self,
        obs: &tch::Tensor,
        pick: Option<tptf_episode::Pixel>,
        _train: bool,
    ) -> Result<tptf_core::model::Logits, tptf_core::CoreError> {
        let (h, w) = (obs.size()[1], obs.size()[2]);
        let opts = (tch::Kind::Float, tch::Device::Cpu);
        let pick_logits = tch::Tensor::zeros([1, h, w], opts);
        let _ = pick_logits.get(0).get(self.pick.row).get(self.pick.col).fill_(10.0);
        let place = tch::Tensor::zeros([4, h, w], opts);
        let (r, p) = self.place;
        let _ = place.get(r).get(p.row).get(p.col).fill_(10.0);
        Ok(tptf_core::model::Logits {
            pick: pick_logits,
            place,
            pick_pixel: pick.unwrap_or(self.pick),
        })
    }
    fn forward_batch_t(
        &self,
        obs: &tch::Tensor,
        picks: Option<&[tptf_episode::Pixel]>,
        train: bool,
    ) -> Result<tptf_core::model::BatchLogits, tptf_core::CoreError> {
        tptf_core::model::forward_each(self, obs, picks, train)
    }
}

#[test]
fn probes_measure_pick_place_and_rotation_errors_and_the_losses() {
    use tptf_core::augment::Sample;
    use tptf_core::decode::Labels;
    use tptf_core::Agent;
    use tptf_episode::{Pixel, AGENT};
    let (rows, cols) = (32, 16);
    let sample = Sample {
        map: Heightmap::zeros(rows, cols),
        labels: Labels { pick: Pixel::new(9, 4), place: Pixel::new(22, 11), rotation: 3 },
    };
    let model = Peaks {
        vs: tch::nn::VarStore::new(tch::Device::Cpu),
        pick: Pixel::new(12, 8),
        place: (0, Pixel::new(22, 15)),
    };
    let probe = Agent::new(Box::new(model), AGENT).probe(&sample).unwrap();
    assert_eq!(probe.pick_error_px, 5.0); // (3, 4) pixels away
    assert_eq!(probe.place_error_px, 4.0);
    assert_eq!(probe.rotation_error_bins, 1); // bin 0 against 3 of 4: one bin the short way
                                              // zero logit at the label, one 10 among n: −log(1 / (n − 1 + e^10))
    let ce = |n: f64| (n - 1.0 + 10f64.exp()).ln();
    let n = (rows * cols) as f64;
    assert!((probe.pick_loss - ce(n)).abs() < 1e-4, "{probe:?}");
    assert!((probe.place_loss - ce(4.0 * n)).abs() < 1e-4, "{probe:?}");
}

#[test]
fn heatmaps_are_the_softmaxes_behind_the_action_act_takes() {
    use tptf_core::Agent;
    use tptf_episode::{Pixel, AGENT};
    let (rows, cols) = (32, 16);
    let map = Heightmap::zeros(rows, cols);
    let model = Peaks {
        vs: tch::nn::VarStore::new(tch::Device::Cpu),
        pick: Pixel::new(12, 8),
        place: (2, Pixel::new(22, 15)),
    };
    let agent = Agent::new(Box::new(model), AGENT);
    let maps = agent.heatmaps(&map).unwrap();
    assert_eq!(maps.action, agent.act(&map).unwrap());
    assert_eq!((maps.pick_pixel, maps.place_index.pixel), (Pixel::new(12, 8), Pixel::new(22, 15)));
    assert_eq!(maps.place_index.rotation, 2);
    assert_eq!((maps.pick.len(), maps.place.len()), (rows * cols, rows * cols));
    // One logit of 10 among n zeros: e^10 / (n − 1 + e^10) at the peak.
    let peak = |n: f64| 10f64.exp() / (n - 1.0 + 10f64.exp());
    let n = (rows * cols) as f64;
    assert!((f64::from(maps.pick[12 * cols + 8]) - peak(n)).abs() < 1e-5);
    assert!((maps.pick.iter().map(|&p| f64::from(p)).sum::<f64>() - 1.0).abs() < 1e-4);
    // Place: softmax over 4 rotations × pixels; the map keeps the largest per pixel.
    assert!((f64::from(maps.place[22 * cols + 15]) - peak(4.0 * n)).abs() < 1e-5);
    assert!((f64::from(maps.place[0]) - 1.0 / (4.0 * n - 1.0 + 10f64.exp())).abs() < 1e-7);
}

/// A model of two scalars: pick logits `a · x`, place logits `b · x` for a fixed map `x`.
#[derive(Debug)]
struct TwoScalars {
    vs: tch::nn::VarStore,
    a: tch::Tensor,
    b: tch::Tensor,
}

impl tptf_core::model::ForwardCounts for TwoScalars {
    fn forward_counts(
        &self,
        _: tptf_core::complexity::Convention,
        _: i64,
        _: i64,
    ) -> tptf_core::complexity::Counts {
        tptf_core::complexity::Counts { macs: 0.0, flops: 0.0 }
    }
}

impl tptf_core::model::PickPlaceModel for TwoScalars {
    fn name(&self) -> &str {
        "two-scalars"
    }
    fn var_store(&self) -> &tch::nn::VarStore {
        &self.vs
    }
    fn var_store_mut(&mut self) -> &mut tch::nn::VarStore {
        &mut self.vs
    }
    fn n_rotations(&self) -> i64 {
        2
    }
    fn forward_t(
        &self,
        obs: &tch::Tensor,
        pick: Option<tptf_episode::Pixel>,
        _train: bool,
    ) -> Result<tptf_core::model::Logits, tptf_core::CoreError> {
        let (h, w) = (obs.size()[1], obs.size()[2]);
        let x = tch::Tensor::arange(h * w, (tch::Kind::Float, tch::Device::Cpu)).view([1, h, w])
            / (h * w) as f64;
        Ok(tptf_core::model::Logits {
            pick: &x * &self.a,
            place: (&x * &self.b).repeat([2, 1, 1]),
            pick_pixel: pick.unwrap_or(tptf_episode::Pixel::new(0, 0)),
        })
    }
    fn forward_batch_t(
        &self,
        obs: &tch::Tensor,
        picks: Option<&[tptf_episode::Pixel]>,
        train: bool,
    ) -> Result<tptf_core::model::BatchLogits, tptf_core::CoreError> {
        tptf_core::model::forward_each(self, obs, picks, train)
    }
}

#[test]
fn gradient_norms_are_per_block_and_per_loss() {
    use tptf_core::agent::block_of;
    use tptf_core::augment::Sample;
    use tptf_core::decode::Labels;
    use tptf_core::Agent;
    use tptf_episode::{Pixel, AGENT};
    assert_eq!(block_of("encoder.blocks.0.mlp.fc1.weight"), "encoder.blocks.0");
    assert_eq!(block_of("pick.out.weight"), "pick.out");
    assert_eq!(block_of("pick.w"), "pick");
    let vs = tch::nn::VarStore::new(tch::Device::Cpu);
    let a = vs.root().sub("pick").var("w", &[1], tch::nn::Init::Const(1.0));
    let b = vs.root().sub("place").var("w", &[1], tch::nn::Init::Const(1.0));
    let agent = Agent::new(Box::new(TwoScalars { vs, a, b }), AGENT);
    let sample = Sample {
        map: Heightmap::zeros(8, 4),
        labels: Labels { pick: Pixel::new(7, 3), place: Pixel::new(0, 0), rotation: 1 },
    };
    let norms = agent.grad_norms(&sample).unwrap();
    assert_eq!(norms.keys().collect::<Vec<_>>(), ["pick", "place"]);
    // Each loss reaches only its own parameter.
    assert!(norms["pick"].pick > 0.0 && norms["pick"].place == 0.0, "{norms:?}");
    assert!(norms["place"].place > 0.0 && norms["place"].pick == 0.0, "{norms:?}");
    // d CE / d a = x_label − E[x] (softmax of a·x): the label is the largest x, so below 1.
    let x: Vec<f64> = (0..32).map(|i| f64::from(i) / 32.0).collect();
    let z: f64 = x.iter().map(|v| v.exp()).sum();
    let expect = (x.iter().map(|v| v * v.exp()).sum::<f64>() / z - x[31]).abs();
    assert!((norms["pick"].pick - expect).abs() < 1e-5, "{norms:?} against {expect}");
}

/// A one-parameter model: both logit maps are `w` times the first height channel.
#[derive(Debug)]
struct Scaled {
    vs: tch::nn::VarStore,
    w: tch::Tensor,
}

impl Scaled {
    fn new(w: f64) -> Self {
        let vs = tch::nn::VarStore::new(tch::Device::Cpu);
        let w = vs.root().var("w", &[1], tch::nn::Init::Const(w));
        Self { vs, w }
    }
}

impl tptf_core::model::ForwardCounts for Scaled {
    fn forward_counts(
        &self,
        _: tptf_core::complexity::Convention,
        _: i64,
        _: i64,
    ) -> tptf_core::complexity::Counts {
        tptf_core::complexity::Counts { macs: 0.0, flops: 0.0 }
    }
}

impl tptf_core::model::PickPlaceModel for Scaled {
    fn name(&self) -> &str {
        "scaled"
    }
    fn var_store(&self) -> &tch::nn::VarStore {
        &self.vs
    }
    fn var_store_mut(&mut self) -> &mut tch::nn::VarStore {
        &mut self.vs
    }
    fn n_rotations(&self) -> i64 {
        2
    }
    fn forward_t(
        &self,
        obs: &tch::Tensor,
        pick: Option<tptf_episode::Pixel>,
        _train: bool,
    ) -> Result<tptf_core::model::Logits, tptf_core::CoreError> {
        let map = obs.get(3).unsqueeze(0) * &self.w;
        Ok(tptf_core::model::Logits {
            place: map.repeat([2, 1, 1]),
            pick: map,
            pick_pixel: pick.unwrap_or(tptf_episode::Pixel::new(0, 0)),
        })
    }
    fn forward_batch_t(
        &self,
        obs: &tch::Tensor,
        picks: Option<&[tptf_episode::Pixel]>,
        train: bool,
    ) -> Result<tptf_core::model::BatchLogits, tptf_core::CoreError> {
        tptf_core::model::forward_each(self, obs, picks, train)
    }
}

#[test]
fn a_non_finite_loss_names_its_sample_and_cause_and_updates_nothing() {
    use tptf_core::augment::Sample;
    use tptf_core::decode::Labels;
    use tptf_core::{Agent, CoreError, NonFiniteCause};
    use tptf_episode::{Pixel, AGENT};
    let sample = |height: f32| {
        let mut map = Heightmap::zeros(8, 4);
        map.height[5] = height;
        Sample {
            map,
            labels: Labels { pick: Pixel::new(1, 1), place: Pixel::new(2, 3), rotation: 1 },
        }
    };
    let weight =
        |agent: &Agent| agent.model().var_store().root().get("w").unwrap().double_value(&[0]);
    let cases = [
        (1.0, vec![sample(0.1), sample(f32::NAN)], 1, NonFiniteCause::Input),
        (f64::INFINITY, vec![sample(0.0)], 0, NonFiniteCause::Logits),
    ];
    for (w, batch, at, expected) in cases {
        let mut agent = Agent::new(Box::new(Scaled::new(w)), AGENT).with_optimizer(0.1);
        match agent.train_batch(&batch) {
            Err(CoreError::NonFinite { sample, cause, .. }) => {
                assert_eq!((sample, cause), (at, expected), "w = {w}");
            }
            other => panic!("w = {w}: expected a non-finite loss, got {other:?}"),
        }
        assert_eq!(weight(&agent), w, "the failed step made no update");
        let err = agent.train_batch(&batch).unwrap_err().to_string();
        assert!(err.contains(&format!("sample {at} of the batch: {expected}")), "{err}");
    }
    // a finite batch still trains
    let mut agent = Agent::new(Box::new(Scaled::new(1.0)), AGENT).with_optimizer(0.1);
    assert!(agent.train_batch(&[sample(0.1)]).unwrap().pick.is_finite());
    assert_ne!(weight(&agent), 1.0);
}

#[test]
fn a_replica_takes_its_sources_weights_and_then_acts_as_it_does() {
    use tptf_core::Agent;
    use tptf_episode::AGENT;
    let mut map = Heightmap::zeros(8, 4);
    map.height[5] = 0.1; // the highest cell: the argmax where w > 0
    map.height[30] = -0.1; // the lowest: the argmax where w < 0
    let source = Agent::new(Box::new(Scaled::new(2.0)), AGENT);
    let mut replica = Agent::new(Box::new(Scaled::new(-1.0)), AGENT);
    assert_ne!(replica.act(&map).unwrap(), source.act(&map).unwrap(), "differ before the copy");
    replica.copy_weights_from(&source).unwrap();
    let w = |a: &Agent| a.model().var_store().root().get("w").unwrap().double_value(&[0]);
    assert_eq!(w(&replica), 2.0);
    assert_eq!(replica.act(&map).unwrap(), source.act(&map).unwrap());
    // The copy is of values: training the source later leaves the replica as it was.
    let _ = source.model().var_store().root().get("w").unwrap().detach().fill_(5.0);
    assert_eq!((w(&source), w(&replica)), (5.0, 2.0));
}

#[test]
fn weights_are_not_copied_between_different_architectures() {
    use tptf_core::Agent;
    use tptf_episode::AGENT;
    let vs = tch::nn::VarStore::new(tch::Device::Cpu);
    let a = vs.root().sub("pick").var("w", &[1], tch::nn::Init::Const(1.0));
    let b = vs.root().sub("place").var("w", &[1], tch::nn::Init::Const(1.0));
    let mut two = Agent::new(Box::new(TwoScalars { vs, a, b }), AGENT);
    let one = Agent::new(Box::new(Scaled::new(3.0)), AGENT);
    let err = two.copy_weights_from(&one).unwrap_err().to_string();
    assert!(err.contains("2 variables here, 1 in the source"), "{err}");
}
