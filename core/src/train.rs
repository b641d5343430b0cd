//! The losses and one optimisation step (docs/benchmark.md §12.7); checkpoints are
//! [`crate::checkpoint`]'s.
//!
//! The original trains attention and transport with two Adam optimisers (lr 1e-4, ε = 1e-7) on
//! the same sample. Adam is element-wise, so one Adam over the union of both parameter sets
//! stepping on the summed loss performs exactly the same update; models with a shared encoder
//! need the single optimiser anyway.

use crate::decode::Labels;
use crate::loss::{cross_entropy, cross_entropy_batch, flat_index};
use crate::model::{BatchLogits, Logits, PickPlaceModel};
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
    check_labels(labels, h, w, logits.place.size()[0])?;
    let pick = cross_entropy(&logits.pick, flat_index(0, labels.pick, h, w));
    let place = cross_entropy(&logits.place, flat_index(labels.rotation, labels.place, h, w));
    Ok((pick, place))
}

/// A label outside an `h × w` map or beyond `n_rotations` bins is an error naming it.
fn check_labels(labels: &Labels, h: i64, w: i64, n_rotations: i64) -> Result<(), CoreError> {
    for p in [labels.pick, labels.place] {
        if !(0..h).contains(&p.row) || !(0..w).contains(&p.col) {
            return Err(CoreError::PixelOutOfRange { row: p.row, col: p.col, height: h, width: w });
        }
    }
    if !(0..n_rotations).contains(&labels.rotation) {
        return Err(CoreError::RotationOutOfRange { rotation: labels.rotation, n_rotations });
    }
    Ok(())
}

/// Each sample's pick and place cross-entropies of batched logits whose place maps are
/// conditioned on the samples' `labels[b].pick`, as [`logit_losses`] of each sample.
///
/// # Shapes
/// `logits`: `[B, 1, H, W]` and `[B, R, H, W]` with `labels.len() = B`; returns two `[B]`.
pub fn batch_logit_losses(
    logits: &BatchLogits,
    labels: &[&Labels],
) -> Result<(Tensor, Tensor), CoreError> {
    let (ps, qs) = (logits.pick.size(), logits.place.size());
    let (&[b, 1, h, w], &[b2, n_rotations, h2, w2]) = (&ps[..], &qs[..]) else {
        return Err(CoreError::Shape {
            what: "batch_logit_losses(logits)",
            expected: "pick [B, 1, H, W] and place [B, R, H, W]".into(),
            got: [ps, qs].concat(),
        });
    };
    if (b2, h2, w2) != (b, h, w) || labels.len() as i64 != b {
        return Err(CoreError::Shape {
            what: "batch_logit_losses(logits, labels)",
            expected: format!("place [{b}, R, {h}, {w}] and {b} labels ({})", labels.len()),
            got: [ps, qs].concat(),
        });
    }
    let (mut pick, mut place) = (Vec::with_capacity(labels.len()), Vec::new());
    for l in labels {
        check_labels(l, h, w, n_rotations)?;
        pick.push(flat_index(0, l.pick, h, w));
        place.push(flat_index(l.rotation, l.place, h, w));
    }
    Ok((cross_entropy_batch(&logits.pick, &pick), cross_entropy_batch(&logits.place, &place)))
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

/// One Adam step on the mean loss of a batch of labelled observations: one batched forward
/// pass ([`PickPlaceModel::forward_batch_t`], the place maps conditioned on the expert
/// picks), one backward pass of the mean of the samples' `pick + place` cross-entropies, one
/// update. A batch of one is exactly [`train_step`], bit for bit. Returns the mean losses; a
/// sample whose loss is not finite is an error naming its index (the first such), and no
/// update is made.
///
/// # Shapes
/// Every observation raw `[6, H, W]`, of one size.
pub fn train_batch_step(
    model: &dyn PickPlaceModel,
    opt: &mut Adam,
    batch: &[(Tensor, &Labels)],
) -> Result<StepLosses, CoreError> {
    if batch.is_empty() {
        return Err(CoreError::config("train", "a training batch needs at least one sample"));
    }
    let sizes: Vec<Vec<i64>> = batch.iter().map(|(obs, _)| obs.size()).collect();
    if sizes.iter().any(|s| s.len() != 3 || *s != sizes[0]) {
        return Err(CoreError::Shape {
            what: "training batch",
            expected: "observations [6, H, W], all of one size".into(),
            got: sizes.concat(),
        });
    }
    // [B, 6, H, W]
    let obs = Tensor::stack(&batch.iter().map(|(o, _)| o.shallow_clone()).collect::<Vec<_>>(), 0);
    let labels: Vec<&Labels> = batch.iter().map(|(_, l)| *l).collect();
    let picks: Vec<_> = labels.iter().map(|l| l.pick).collect();
    let logits = model.forward_batch_t(&obs, Some(&picks), true)?;
    let (pick, place) = batch_logit_losses(&logits, &labels)?;
    let to_vec = |t: &Tensor| Vec::<f64>::try_from(&t.detach().to_kind(tch::Kind::Double));
    let (pick_v, place_v) = (to_vec(&pick)?, to_vec(&place)?);
    if let Some(index) =
        (0..batch.len()).find(|&i| !(pick_v[i].is_finite() && place_v[i].is_finite()))
    {
        let sample = logits.sample(index);
        let cause = if !all_finite(&batch[index].0) {
            NonFiniteCause::Input
        } else if !(all_finite(&sample.pick) && all_finite(&sample.place)) {
            NonFiniteCause::Logits
        } else {
            NonFiniteCause::Loss
        };
        return Err(CoreError::NonFinite {
            pick: pick_v[index],
            place: place_v[index],
            sample: index,
            cause,
        });
    }
    let n = batch.len() as f64;
    opt.backward_step(&((pick + place).sum(tch::Kind::Float) / n));
    let mut mean = StepLosses { pick: 0.0, place: 0.0 };
    for (p, q) in pick_v.iter().zip(&place_v) {
        mean.pick += p / n;
        mean.place += q / n;
    }
    Ok(mean)
}
