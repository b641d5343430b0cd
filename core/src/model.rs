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
}
