//! The agent: one model's whole observation-to-action path and its training step, in one place,
//! as the original benchmark's `TransporterAgent` (get input, get sample, train step, act;
//! docs/benchmark.md §12.1–§12.8, thesis §3.2).
//!
//! * [`to_input`]: a fused [`Heightmap`] → the `[6, H, W]` input `[R, G, B, H, H, H]`;
//! * [`Agent::get_sample`]: a training sample of an episode (a uniform step, then the SE(2)
//!   augmentation when asked);
//! * [`Agent::train_step`]: one Adam step on the pick and place cross-entropies
//!   ([`Agent::train_batch`]: on their mean over several samples);
//! * [`Agent::act`]: the argmax pick, then the argmax place for that pick, decoded to poses on
//!   the current heightmap;
//! * [`Agent::probe`]: how far the argmaxes land from an expert's labels, pick and place apart;
//! * [`Agent::heatmaps`]: the pick and place distributions behind [`Agent::act`]'s action;
//! * [`Agent::grad_norms`]: the gradient norm of each block under each loss, at batch 1.
//!
//! Every forward pass runs in the agent's [`Precision`] ([`Agent::with_precision`]).

use crate::augment::{augment, sample_step_indexed, Sample};
use crate::checkpoint::{self, CheckpointPaths, CheckpointState};
use crate::decode::{argmax, decode_action, MapIndex};
use crate::model::PickPlaceModel;
use crate::optim::Adam;
use crate::precision::{autocast, Precision};
use crate::rng::Rng;
use crate::train::{self, StepLosses};
use crate::CoreError;
use tch::{Kind, Tensor};
use tptf_episode::{Episode, Heightmap, PickPlace, Pixel, Workspace};

/// The raw model input `[6, rows, cols]` float tensor `[R, G, B, H, H, H]` of a map (colour
/// 0–255 as float, height in metres, docs/benchmark.md §12.1), on the CPU; the layout
/// [`PickPlaceModel::forward_t`] expects before [`crate::preprocess::normalize`].
///
/// # Panics
///
/// If the map's buffers do not hold `rows·cols` cells ([`Heightmap::check`]).
pub fn to_input(map: &Heightmap) -> Tensor {
    if let Err(e) = map.check() {
        panic!("to_input: {e}");
    }
    let (r, c) = (map.rows as i64, map.cols as i64);
    // [H*W*3] -> [H, W, 3] -> [3, H, W]
    let color =
        Tensor::from_slice(&map.color).view([r, c, 3]).permute([2, 0, 1]).to_kind(Kind::Float);
    // [H*W] -> [1, H, W] -> [3, H, W]
    let height = Tensor::from_slice(&map.height).view([1, r, c]).repeat([3, 1, 1]);
    Tensor::cat(&[color, height], 0)
}

/// A map's heights as the `[H, W]` tensor (metres, CPU) that actions are decoded against.
fn heights(map: &Heightmap) -> Tensor {
    // [H*W] -> [H, W]
    Tensor::from_slice(&map.height).view([map.rows as i64, map.cols as i64])
}

/// Acts on a raw `[6, H, W]` input (docs/benchmark.md §12.8): argmax pick, then argmax place
/// for that pick, positions from `heights` (`[H, W]`, metres), yaw-only orientations.
pub fn act_on_input(
    model: &dyn PickPlaceModel,
    workspace: &Workspace,
    obs: &Tensor,
    heights: &Tensor,
) -> Result<PickPlace, CoreError> {
    let _guard = tch::no_grad_guard();
    let logits = model.forward_t(obs, None, false)?;
    let pick = MapIndex { rotation: 0, pixel: logits.pick_pixel };
    let place = argmax(&logits.place);
    Ok(decode_action(workspace, heights, pick, place, model.n_rotations()))
}

/// How close an agent's argmaxes come to an expert's labels on one sample, and its losses there
/// (no gradient): the pick map's argmax against the expert pick, and the place map conditioned
/// on the *expert* pick against the expert place and rotation, so that an error is located in
/// the pick head or in the place head.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Probe {
    /// Euclidean distance in pixels from the pick argmax to the expert pick.
    pub pick_error_px: f64,
    /// Euclidean distance in pixels from the place argmax (given the expert pick) to the expert
    /// place.
    pub place_error_px: f64,
    /// Rotation bins between the place argmax's bin and the expert's, the shorter way round.
    pub rotation_error_bins: i64,
    /// Pick cross-entropy.
    pub pick_loss: f64,
    /// Place cross-entropy.
    pub place_loss: f64,
}

/// The distributions behind one action ([`Agent::heatmaps`]), for figures: row-major `rows ×
/// cols` maps of probabilities.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmaps {
    /// Map rows.
    pub rows: usize,
    /// Map columns.
    pub cols: usize,
    /// Softmax of the pick logits over the pixels.
    pub pick: Vec<f32>,
    /// Softmax of the place logits (for the chosen pick) over rotations and pixels, the largest
    /// over rotations per pixel.
    pub place: Vec<f32>,
    /// The pick argmax.
    pub pick_pixel: Pixel,
    /// The place argmax: pixel and rotation bin.
    pub place_index: MapIndex,
    /// The action the two argmaxes decode to (the one [`Agent::act`] takes).
    pub action: PickPlace,
}

/// The gradient norm of one parameter block under each loss ([`Agent::grad_norms`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GradNorms {
    /// Under the pick loss.
    pub pick: f64,
    /// Under the place loss.
    pub place: f64,
}

/// The block a parameter belongs to: its name without the leaf (`weight`, `bias`, ...), cut
/// to the first three components (`encoder.blocks.0.mlp.fc1.weight` → `encoder.blocks.0`,
/// `pick.out.weight` → `pick.out`).
pub fn block_of(name: &str) -> String {
    let parts: Vec<&str> = name.split('.').collect();
    let keep = parts.len().saturating_sub(1).clamp(1, 3);
    parts[..keep].join(".")
}

/// A model, the workspace its pixels map to, and (when training) its optimiser.
#[derive(Debug)]
pub struct Agent {
    model: Box<dyn PickPlaceModel>,
    workspace: Workspace,
    optimizer: Option<Adam>,
    precision: Precision,
}

impl Agent {
    /// An agent that acts with `model` on `workspace` (no optimiser).
    pub fn new(model: Box<dyn PickPlaceModel>, workspace: Workspace) -> Self {
        Self { model, workspace, optimizer: None, precision: Precision::Fp32 }
    }

    /// The same agent computing its forward passes in `precision` (fp32 master weights either
    /// way, [`crate::precision`]).
    pub fn with_precision(mut self, precision: Precision) -> Self {
        self.precision = precision;
        self
    }

    /// The precision of the agent's forward passes.
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// The same agent with an Adam optimiser at learning rate `lr` (docs/benchmark.md §12.7).
    pub fn with_optimizer(mut self, lr: f64) -> Self {
        self.optimizer = Some(Adam::new(self.model.var_store(), lr));
        self
    }

    /// The model.
    pub fn model(&self) -> &dyn PickPlaceModel {
        self.model.as_ref()
    }

    /// The optimiser, if the agent trains.
    pub fn optimizer(&self) -> Option<&Adam> {
        self.optimizer.as_ref()
    }

    /// The workspace.
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }

    /// The input tensor of a map on the model's device.
    pub fn get_input(&self, map: &Heightmap) -> Tensor {
        to_input(map).to_device(self.model.var_store().device())
    }

    /// A training sample of `episode` (docs/benchmark.md §10.3, §12.2): a uniform step with
    /// its labels, SE(2)-augmented when `augment`. All randomness comes from `rng`.
    pub fn get_sample(
        &self,
        episode: &Episode,
        augment_sample: bool,
        rng: &mut Rng,
    ) -> Result<Sample, CoreError> {
        self.get_sample_indexed(episode, augment_sample, rng).map(|(_, sample)| sample)
    }

    /// [`Agent::get_sample`] with the index of the step it drew (the same draws).
    pub fn get_sample_indexed(
        &self,
        episode: &Episode,
        augment_sample: bool,
        rng: &mut Rng,
    ) -> Result<(usize, Sample), CoreError> {
        let (k, sample) =
            sample_step_indexed(episode, &self.workspace, self.model.n_rotations(), rng)?;
        if augment_sample {
            Ok((k, augment(&sample, true, rng)?))
        } else {
            Ok((k, sample))
        }
    }

    /// One Adam step on `sample`'s pick and place losses; fails if the agent has no optimiser
    /// or a loss is not finite.
    pub fn train_step(&mut self, sample: &Sample) -> Result<StepLosses, CoreError> {
        self.train_batch(std::slice::from_ref(sample))
    }

    /// One Adam step on the mean pick and place losses of `samples` (a batch; one sample is
    /// exactly [`Agent::train_step`]); returns the mean losses. Fails if the agent has no
    /// optimiser, the batch is empty or a loss is not finite.
    pub fn train_batch(&mut self, samples: &[Sample]) -> Result<StepLosses, CoreError> {
        let _precision = autocast(self.precision);
        let batch: Vec<(Tensor, &crate::decode::Labels)> =
            samples.iter().map(|s| (self.get_input(&s.map), &s.labels)).collect();
        let opt = self.optimizer.as_mut().ok_or_else(|| {
            CoreError::config("agent", "train_step needs an optimiser (Agent::with_optimizer)")
        })?;
        train::train_batch_step(self.model.as_ref(), opt, &batch)
    }

    /// Acts on a fused map (docs/benchmark.md §12.8): [`act_on_input`] with the map's input
    /// and heights.
    pub fn act(&self, map: &Heightmap) -> Result<PickPlace, CoreError> {
        let _precision = autocast(self.precision);
        let obs = self.get_input(map);
        act_on_input(self.model.as_ref(), &self.workspace, &obs, &heights(map))
    }

    /// The pick and place distributions of one forward pass on `map`, their argmaxes and the
    /// action they decode to: what [`Agent::act`] does, with the maps kept.
    pub fn heatmaps(&self, map: &Heightmap) -> Result<Heatmaps, CoreError> {
        let _guard = tch::no_grad_guard();
        let _precision = autocast(self.precision);
        let obs = self.get_input(map);
        let logits = self.model.forward_t(&obs, None, false)?;
        // [1, H, W] -> [H*W]
        let pick = logits.pick.reshape([-1]).softmax(0, Kind::Float);
        let size = logits.place.size();
        // [R, H, W] -> [R*H*W] -> softmax -> [R, H, W] -> max over R -> [H*W]
        let place = logits.place.reshape([-1]).softmax(0, Kind::Float).reshape(size.as_slice());
        let place = place.amax([0i64].as_slice(), false).reshape([-1]);
        let to_vec = |t: &Tensor| {
            Vec::<f32>::try_from(t.to_device(tch::Device::Cpu)).map_err(CoreError::from)
        };
        let place_index = argmax(&logits.place);
        let pick_index = MapIndex { rotation: 0, pixel: logits.pick_pixel };
        let action = decode_action(
            &self.workspace,
            &heights(map),
            pick_index,
            place_index,
            self.model.n_rotations(),
        );
        Ok(Heatmaps {
            rows: map.rows,
            cols: map.cols,
            pick: to_vec(&pick)?,
            place: to_vec(&place)?,
            pick_pixel: logits.pick_pixel,
            place_index,
            action,
        })
    }

    /// The L2 norm of the gradient of each parameter block ([`block_of`]) under the pick
    /// loss and under the place loss of `sample` (no augmentation, no update; each loss
    /// back-propagated on its own forward pass), by block name. Where an optimiser's step is
    /// dominated by one loss or one block, this shows it.
    pub fn grad_norms(
        &self,
        sample: &Sample,
    ) -> Result<std::collections::BTreeMap<String, GradNorms>, CoreError> {
        let _precision = autocast(self.precision);
        let obs = self.get_input(&sample.map);
        let vars: Vec<(String, Tensor)> = self
            .model
            .var_store()
            .variables()
            .into_iter()
            .filter(|(_, t)| t.requires_grad())
            .collect();
        let zero_grads = || {
            for (_, t) in &vars {
                t.shallow_clone().zero_grad();
            }
        };
        let mut out: std::collections::BTreeMap<String, GradNorms> = Default::default();
        for which in [0, 1] {
            zero_grads();
            let (pick, place) = train::losses(self.model.as_ref(), &obs, &sample.labels, true)?;
            if which == 0 { pick } else { place }.backward();
            let mut squares: std::collections::BTreeMap<String, f64> = Default::default();
            for (name, t) in &vars {
                let g = t.grad();
                if g.defined() {
                    *squares.entry(block_of(name)).or_default() +=
                        g.square().sum(Kind::Double).double_value(&[]);
                }
            }
            for (block, sq) in squares {
                let entry = out.entry(block).or_default();
                if which == 0 {
                    entry.pick = sq.sqrt();
                } else {
                    entry.place = sq.sqrt();
                }
            }
        }
        zero_grads();
        Ok(out)
    }

    /// Compares the agent's argmaxes with `sample`'s labels ([`Probe`]).
    pub fn probe(&self, sample: &Sample) -> Result<Probe, CoreError> {
        let _guard = tch::no_grad_guard();
        let _precision = autocast(self.precision);
        let obs = self.get_input(&sample.map);
        let labels = &sample.labels;
        let logits = self.model.forward_t(&obs, Some(labels.pick), false)?;
        let (pick_loss, place_loss) = train::logit_losses(&logits, labels)?;
        let distance = |a: Pixel, b: Pixel| ((a.row - b.row) as f64).hypot((a.col - b.col) as f64);
        let pick = argmax(&logits.pick).pixel;
        let place = argmax(&logits.place);
        let r = self.model.n_rotations();
        let bins = (place.rotation - labels.rotation).rem_euclid(r);
        Ok(Probe {
            pick_error_px: distance(pick, labels.pick),
            place_error_px: distance(place.pixel, labels.place),
            rotation_error_bins: bins.min(r - bins),
            pick_loss: pick_loss.double_value(&[]),
            place_loss: place_loss.double_value(&[]),
        })
    }

    /// Writes a complete checkpoint of the weights, the optimiser and `state`.
    pub fn save_checkpoint(
        &self,
        paths: &CheckpointPaths,
        state: &CheckpointState,
    ) -> Result<(), CoreError> {
        let opt = self.optimizer.as_ref().ok_or_else(|| {
            CoreError::config("agent", "a training checkpoint needs an optimiser")
        })?;
        checkpoint::save(paths, self.model.var_store(), opt, state)
    }

    /// Restores the weights and the optimiser from a complete checkpoint, each file checked
    /// against its marker's digest ([`checkpoint::load`]); returns its state.
    pub fn load_checkpoint(
        &mut self,
        paths: &CheckpointPaths,
    ) -> Result<CheckpointState, CoreError> {
        let opt = self
            .optimizer
            .as_mut()
            .ok_or_else(|| CoreError::config("agent", "resuming training needs an optimiser"))?;
        checkpoint::load(paths, self.model.var_store_mut(), opt)
    }

    /// Sets this agent's weights to `source`'s, value for value, from memory (no file read,
    /// nothing verified again): a replica of an agent for a second thread, since a tensor is
    /// not shared between threads. Fails naming the first variable `source` lacks or holds
    /// in another shape (the two must be the same architecture).
    pub fn copy_weights_from(&mut self, source: &Agent) -> Result<(), CoreError> {
        let theirs = source.model.var_store().variables();
        let ours = self.model.var_store_mut().variables();
        if ours.len() != theirs.len() {
            return Err(CoreError::config(
                "agent",
                format!(
                    "copying weights: {} variables here, {} in the source",
                    ours.len(),
                    theirs.len()
                ),
            ));
        }
        for (name, mut mine) in ours {
            let Some(src) = theirs.get(&name) else {
                return Err(CoreError::config(
                    "agent",
                    format!("the source has no variable {name}"),
                ));
            };
            if src.size() != mine.size() {
                return Err(CoreError::Shape {
                    what: "copied variable",
                    expected: format!("{name} of shape {:?}", mine.size()),
                    got: src.size(),
                });
            }
            tch::no_grad(|| mine.f_copy_(src))?;
        }
        Ok(())
    }

    /// Loads only the weights of a complete checkpoint (for acting), checked against the
    /// digest its marker records ([`checkpoint::load_weights_verified`]); returns that
    /// digest and whether the check was made.
    pub fn load_weights(
        &mut self,
        paths: &CheckpointPaths,
    ) -> Result<(Option<checkpoint::FileDigest>, checkpoint::Verification), CoreError> {
        checkpoint::load_weights_verified(paths, self.model.var_store_mut())
    }
}
