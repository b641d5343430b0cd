//! The interface every pick-and-place model implements (thesis §3.2: one pick map, one place
//! map per rotation bin), so that training, evaluation and complexity accounting are written
//! once.

use crate::complexity::{Convention, Counts};
use crate::CoreError;
use tch::{nn, Tensor};
use tptf_episode::Pixel;

/// Pick and place logits of one observation.
#[derive(Debug)]
pub struct Logits {
    /// `[1, H, W]` pick logits.
    pub pick: Tensor,
    /// `[R, H, W]` place logits, conditioned on [`Logits::pick_pixel`].
    pub place: Tensor,
    /// The pick pixel the place logits are conditioned on.
    pub pick_pixel: Pixel,
}

/// Pick and place logits of a batch of observations: [`Logits`] of each sample along a leading
/// batch dimension.
#[derive(Debug)]
pub struct BatchLogits {
    /// `[B, 1, H, W]` pick logits.
    pub pick: Tensor,
    /// `[B, R, H, W]` place logits, sample `b`'s conditioned on `pick_pixels[b]`.
    pub place: Tensor,
    /// The pick pixel each sample's place logits are conditioned on.
    pub pick_pixels: Vec<Pixel>,
}

impl BatchLogits {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.pick_pixels.len()
    }

    /// True for a batch of no samples (never returned by a model).
    pub fn is_empty(&self) -> bool {
        self.pick_pixels.is_empty()
    }

    /// The logits of sample `b` (views, no copy).
    pub fn sample(&self, b: usize) -> Logits {
        Logits {
            pick: self.pick.get(b as i64),
            place: self.place.get(b as i64),
            pick_pixel: self.pick_pixels[b],
        }
    }
}

/// The forward cost of a model (thesis Table 4.3), implemented in each model crate's `count`
/// module so that the model files read as models.
pub trait ForwardCounts {
    /// Forward cost of one training step on an `h × w` observation under `convention`.
    fn forward_counts(&self, convention: Convention, h: i64, w: i64) -> Counts;
}

/// A pick-and-place policy network over a fused `[6, H, W]` observation.
pub trait PickPlaceModel: ForwardCounts + std::fmt::Debug + Send {
    /// Short model name (`transporter`, `tptf`, ...).
    fn name(&self) -> &str;

    /// The var store holding every trainable parameter.
    fn var_store(&self) -> &nn::VarStore;

    /// Mutable access to the var store (for loading checkpoints).
    fn var_store_mut(&mut self) -> &mut nn::VarStore;

    /// Number of place rotation bins.
    fn n_rotations(&self) -> i64;

    /// Pick logits and place logits conditioned on `pick`: the expert pick while training,
    /// or, when `None`, the argmax of the pick logits (acting). A model with a shared encoder
    /// runs it once for both.
    ///
    /// # Shapes
    /// `obs`: raw `[6, H, W]`; returns `[1, H, W]` and `[R, H, W]`.
    fn forward_t(
        &self,
        obs: &Tensor,
        pick: Option<Pixel>,
        train: bool,
    ) -> Result<Logits, CoreError>;

    /// [`PickPlaceModel::forward_t`] on a batch in one pass: pick logits and place logits of
    /// each sample conditioned on `picks[b]` (the expert picks while training), or, when
    /// `None`, on the argmax of the sample's pick logits (acting). The per-sample steps (the
    /// crops around each pick, their rotations, the correlations) run as batched tensor
    /// operations; a batch of one computes exactly what [`PickPlaceModel::forward_t`] does,
    /// bit for bit.
    ///
    /// # Shapes
    /// `obs`: raw `[B, 6, H, W]`, `B >= 1`, and `picks` (if given) `B` long; returns
    /// `[B, 1, H, W]` and `[B, R, H, W]`. Anything else is [`CoreError::Shape`].
    fn forward_batch_t(
        &self,
        obs: &Tensor,
        picks: Option<&[Pixel]>,
        train: bool,
    ) -> Result<BatchLogits, CoreError>;
}

/// Checks a batched forward pass's inputs: `obs` `[B, C, H, W]` with `B >= 1` and, if given,
/// one pick per sample. Returns `B`.
pub fn check_batch(obs: &Tensor, picks: Option<&[Pixel]>) -> Result<usize, CoreError> {
    let size = obs.size();
    let b = match size[..] {
        [b, _, _, _] if b >= 1 => b as usize,
        _ => {
            return Err(CoreError::Shape {
                what: "batched observation",
                expected: "[B, 6, H, W] with B >= 1".into(),
                got: size,
            })
        }
    };
    match picks {
        Some(p) if p.len() != b => Err(CoreError::Shape {
            what: "batched picks",
            expected: format!("one pick per sample ({b})"),
            got: vec![p.len() as i64],
        }),
        _ => Ok(b),
    }
}

/// The fallback batched forward pass: [`PickPlaceModel::forward_t`] on each sample in turn,
/// the logits stacked. For models without a batched implementation (the test doubles of the
/// crates' tests) and as the reference the batched implementations are tested against; none
/// of the real models uses it, as it gains nothing from the batch.
///
/// # Shapes
/// As [`PickPlaceModel::forward_batch_t`].
pub fn forward_each(
    model: &(impl PickPlaceModel + ?Sized),
    obs: &Tensor,
    picks: Option<&[Pixel]>,
    train: bool,
) -> Result<BatchLogits, CoreError> {
    let b = check_batch(obs, picks)?;
    let mut out = Vec::with_capacity(b);
    for i in 0..b {
        out.push(model.forward_t(&obs.get(i as i64), picks.map(|p| p[i]), train)?);
    }
    Ok(BatchLogits {
        pick: Tensor::stack(&out.iter().map(|l| l.pick.shallow_clone()).collect::<Vec<_>>(), 0),
        place: Tensor::stack(&out.iter().map(|l| l.place.shallow_clone()).collect::<Vec<_>>(), 0),
        pick_pixels: out.iter().map(|l| l.pick_pixel).collect(),
    })
}
