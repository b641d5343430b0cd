//! The losses and one optimisation step (docs/benchmark.md §12.7); checkpoints are
//! [`crate::checkpoint`]'s.
//!
//! The original trains attention and transport with two Adam optimisers (lr 1e-4, ε = 1e-7) on
//! the same sample. Adam is element-wise, so one Adam over the union of both parameter sets
//! stepping on the summed loss performs exactly the same update; models with a shared encoder
//! need the single optimiser anyway.

use crate::decode::Labels;
use crate::loss::{cross_entropy, flat_index};
use crate::model::{Logits, PickPlaceModel};
use crate::optim::Adam;
use crate::CoreError;
use tch::nn;
use tch::Tensor;

/// Adam with the original agent's moments and ε (checkpointable, see [`crate::optim`]).
pub fn adam(vs: &nn::VarStore, lr: f64) -> Result<Adam, CoreError> {
    Ok(Adam::new(vs, lr))
}

/// The two losses of one step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepLosses {
    /// Pick (attention) cross-entropy.
    pub pick: f64,
    /// Place (transport) cross-entropy.
    pub place: f64,
}

/// Pick and place losses of one labelled observation, as differentiable scalars.
pub fn losses(
    model: &dyn PickPlaceModel,
    obs: &Tensor,
    labels: &Labels,
    train: bool,
) -> Result<(Tensor, Tensor), CoreError> {
    let logits = model.forward_t(obs, Some(labels.pick), train)?;
    logit_losses(&logits, labels)
}

/// Pick and place cross-entropies of logits whose place map is conditioned on `labels.pick`.
///
/// A label outside its map (a pixel off the image, a rotation beyond the place map's bins)
/// is an error naming it, not a libtorch index panic.
pub fn logit_losses(logits: &Logits, labels: &Labels) -> Result<(Tensor, Tensor), CoreError> {
    let (h, w) = (logits.pick.size()[1], logits.pick.size()[2]);
    let n_rotations = logits.place.size()[0];
    for p in [labels.pick, labels.place] {
        if !(0..h).contains(&p.row) || !(0..w).contains(&p.col) {
            return Err(CoreError::PixelOutOfRange { row: p.row, col: p.col, height: h, width: w });
        }
    }
    if !(0..n_rotations).contains(&labels.rotation) {
        return Err(CoreError::RotationOutOfRange { rotation: labels.rotation, n_rotations });
    }
    let pick = cross_entropy(&logits.pick, flat_index(0, labels.pick, h, w));
    let place = cross_entropy(&logits.place, flat_index(labels.rotation, labels.place, h, w));
    Ok((pick, place))
}

/// One Adam step on one labelled observation.
pub fn train_step(
    model: &dyn PickPlaceModel,
    opt: &mut Adam,
    obs: &Tensor,
    labels: &Labels,
) -> Result<StepLosses, CoreError> {
    let (pick, place) = losses(model, obs, labels, true)?;
    opt.backward_step(&(&pick + &place));
    Ok(StepLosses { pick: pick.double_value(&[]), place: place.double_value(&[]) })
}

/// One Adam step on the mean loss of a batch of labelled observations: each sample's forward
/// and backward pass in turn, `(pick + place) / B` accumulating into the gradients, then one
/// update (the gradient of the mean; the models take one observation, so the batch is not one
/// tensor). A batch of one is exactly [`train_step`]. Returns the mean losses.
pub fn train_batch_step(
    model: &dyn PickPlaceModel,
    opt: &mut Adam,
    batch: &[(Tensor, &Labels)],
) -> Result<StepLosses, CoreError> {
    match batch {
        [] => Err(CoreError::config("train", "a training batch needs at least one sample")),
        [(obs, labels)] => train_step(model, opt, obs, labels),
        _ => {
            let n = batch.len() as f64;
            opt.zero_grad();
            let mut mean = StepLosses { pick: 0.0, place: 0.0 };
            for (obs, labels) in batch {
                let (pick, place) = losses(model, obs, labels, true)?;
                ((&pick + &place) / n).backward();
                mean.pick += pick.double_value(&[]) / n;
                mean.place += place.double_value(&[]) / n;
            }
            opt.update();
            Ok(mean)
        }
    }
}
