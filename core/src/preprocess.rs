//! Input normalisation of the original Transporter agent (docs/benchmark.md §12.1).
//!
//! The observation is the fused 6-channel image `[R, G, B, H, H, H]` (colour 0–255, height in
//! metres, the height repeated three times). Normalisation is applied *after* zero padding, so
//! padded zeros become −2.594 (colour) and −0.563 (height).

use tch::{Kind, Tensor};

/// Colour mean, as a fraction of 255.
pub const COLOR_MEAN: f64 = 0.18877631;
/// Colour standard deviation, as a fraction of 255.
pub const COLOR_STD: f64 = 0.07276466;
/// Height mean in metres.
pub const HEIGHT_MEAN: f64 = 0.00509261;
/// Height standard deviation in metres.
pub const HEIGHT_STD: f64 = 0.00903967;

/// Channels of the model input.
pub const IN_CHANNELS: i64 = 6;

/// Normalises a raw `[.., 6, H, W]` image channel by channel.
pub fn normalize(x: &Tensor) -> Tensor {
    let mean = [COLOR_MEAN * 255.0; 3].into_iter().chain([HEIGHT_MEAN; 3]).collect::<Vec<_>>();
    let std = [COLOR_STD * 255.0; 3].into_iter().chain([HEIGHT_STD; 3]).collect::<Vec<_>>();
    // [6] -> [6, 1, 1], broadcast over H and W (and any leading batch dimension)
    let mean = Tensor::from_slice(&mean).to_kind(Kind::Float).to_device(x.device()).view([6, 1, 1]);
    let std = Tensor::from_slice(&std).to_kind(Kind::Float).to_device(x.device()).view([6, 1, 1]);
    (x - mean) / std
}
