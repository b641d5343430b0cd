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
use crate::{CoreError, NonFiniteCause};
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

/// True when every element of `t` is finite.
fn all_finite(t: &Tensor) -> bool {
    t.isfinite().all().int64_value(&[]) != 0
}

/// The differentiable losses of sample `index` of a batch and their values, or, when a loss
/// is not finite, [`CoreError::NonFinite`] saying whether the input, the logits or only the
/// loss holds the first non-finite value (checked before any gradient is taken).
fn checked_losses(
    model: &dyn PickPlaceModel,
    obs: &Tensor,
    labels: &Labels,
    index: usize,
) -> Result<(Tensor, Tensor, StepLosses), CoreError> {
    let logits = model.forward_t(obs, Some(labels.pick), true)?;
    let (pick, place) = logit_losses(&logits, labels)?;
    let values = StepLosses { pick: pick.double_value(&[]), place: place.double_value(&[]) };
    if values.pick.is_finite() && values.place.is_finite() {
        return Ok((pick, place, values));
    }
    let cause = if !all_finite(obs) {
        NonFiniteCause::Input
    } else if !(all_finite(&logits.pick) && all_finite(&logits.place)) {
        NonFiniteCause::Logits
    } else {
        NonFiniteCause::Loss
    };
    Err(CoreError::NonFinite { pick: values.pick, place: values.place, sample: index, cause })
}

/// One Adam step on one labelled observation; a non-finite loss is an error
/// ([`CoreError::NonFinite`]) and leaves the weights and Adam's state as they were.
pub fn train_step(
    model: &dyn PickPlaceModel,
    opt: &mut Adam,
    obs: &Tensor,
    labels: &Labels,
) -> Result<StepLosses, CoreError> {
    let (pick, place, values) = checked_losses(model, obs, labels, 0)?;
    opt.backward_step(&(&pick + &place));
    Ok(values)
}

/// One Adam step on the mean loss of a batch of labelled observations: each sample's forward
/// and backward pass in turn, `(pick + place) / B` accumulating into the gradients, then one
/// update (the gradient of the mean; the models take one observation, so the batch is not one
/// tensor). A batch of one is exactly [`train_step`]. Returns the mean losses; a sample
/// whose loss is not finite is an error naming its index, and no update is made.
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
            for (index, (obs, labels)) in batch.iter().enumerate() {
                let (pick, place, values) = checked_losses(model, obs, labels, index)?;
                ((&pick + &place) / n).backward();
                mean.pick += values.pick / n;
                mean.place += values.place / n;
            }
            opt.update();
            Ok(mean)
        }
    }
}
