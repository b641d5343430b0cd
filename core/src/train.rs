//! One optimisation step and checkpoint I/O (Ravens spec §12.7).
//!
//! The original trains attention and transport with two Adam optimisers (lr 1e-4, ε = 1e-7) on
//! the same sample. Adam is element-wise, so one Adam over the union of both parameter sets
//! stepping on the summed loss performs exactly the same update; models with a shared encoder
//! need the single optimiser anyway.

use crate::decode::Labels;
use crate::loss::{cross_entropy, flat_index};
use crate::model::PickPlaceModel;
use crate::optim::Adam;
use crate::CoreError;
use std::path::{Path, PathBuf};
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
    let (h, w) = (logits.pick.size()[1], logits.pick.size()[2]);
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

/// Saves `vs` to a `.safetensors` file atomically (temporary file, then rename).
pub fn save_checkpoint(vs: &nn::VarStore, path: &Path) -> Result<(), CoreError> {
    let tmp = temp_sibling(path);
    vs.save(&tmp).map_err(|source| CoreError::Checkpoint { path: path.into(), source })?;
    std::fs::rename(&tmp, path).map_err(|source| CoreError::Io { path: path.into(), source })
}

/// Loads a `.safetensors` checkpoint into `vs`; every variable must be present.
pub fn load_checkpoint(vs: &mut nn::VarStore, path: &Path) -> Result<(), CoreError> {
    vs.load(path).map_err(|source| CoreError::Checkpoint { path: path.into(), source })
}

/// `dir/.name.tmp.safetensors` for `dir/name.safetensors` (tch picks the format from the
/// extension, so the temporary file keeps it).
pub(crate) fn temp_sibling(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp.safetensors"))
}
