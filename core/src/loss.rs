//! Losses of the pick and place heads (docs/benchmark.md §12.5–12.6): a softmax taken jointly over
//! all pixels (and rotations) and the cross-entropy against a one-hot expert label.

use tch::{Kind, Tensor};
use tptf_episode::Pixel;

/// Flat index of `(rotation, pixel)` in a `[R, H, W]` logit map of width `width` and height
/// `height`.
pub fn flat_index(rotation: i64, pixel: Pixel, height: i64, width: i64) -> i64 {
    (rotation * height + pixel.row) * width + pixel.col
}

/// Softmax cross-entropy over every element of `logits` against a one-hot at flat `index`.
///
/// Equals `−log softmax(logits.flatten())[index]`; the mean over a batch of one.
pub fn cross_entropy(logits: &Tensor, index: i64) -> Tensor {
    // [..] -> [N]
    let flat = logits.flatten(0, -1);
    -flat.log_softmax(0, Kind::Float).get(index)
}

/// [`cross_entropy`] of each sample of a batch: sample `b`'s softmax over every element of
/// `logits[b]` against a one-hot at flat `indices[b]`.
///
/// # Shapes
/// `logits`: `[B, ..]` with `indices.len() = B`; returns `[B]`.
pub fn cross_entropy_batch(logits: &Tensor, indices: &[i64]) -> Tensor {
    // [B, ..] -> [B, N]
    let flat = logits.flatten(1, -1);
    let index = Tensor::from_slice(indices).to_device(logits.device()).unsqueeze(1);
    // [B, N] -> [B, 1] -> [B]
    -flat.log_softmax(1, Kind::Float).gather(1, &index, false).squeeze_dim(1)
}
