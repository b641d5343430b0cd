//! Pick (attention) and place (transport) heads generic over a backbone network
//! (docs/benchmark.md §12.5–12.6; thesis §3.2, the Transporter formulation the thesis builds on).
//!
//! * [`Attention`] pads the observation to a square, normalises it, runs its backbone and
//!   removes the padding: one pick logit per pixel.
//! * [`Transport`] pads by half the crop size, runs the key backbone on the whole image and the
//!   query backbone on rotated crops around the pick (crops taken *before* the network, as the
//!   original), and cross-correlates the two into `[R, H, W]` place logits.
//!
//! Models that share one encoder (TpTf, thesis §3.3) compute key and query feature maps of the
//! padded scene with their own networks and take the rotated crops *after* the network:
//! [`place_from_maps`] applies the same geometry and correlation to those maps.

use crate::complexity::Complexity;
use crate::correlate::{correlate, correlate_batch, CorrelationMethod};
use crate::geometry::{
    rotated_crops, rotated_crops_batch, rotation_angles, CropStrategy, Interp, Padding,
};
use crate::{preprocess, CoreError};
use tch::nn::ModuleT;
use tch::Tensor;
use tptf_episode::Pixel;

/// A fully convolutional network usable as a head's backbone: `[N, C_in, H, W] → [N, C_out, H,
/// W]`, countable.
pub trait Backbone: ModuleT + Complexity {}
impl<T: ModuleT + Complexity> Backbone for T {}

/// The pick head: one logit per pixel.
#[derive(Debug)]
pub struct Attention<B> {
    /// The backbone (output 1 channel).
    pub net: B,
}

impl<B: Backbone> Attention<B> {
    /// Wraps a backbone with one output channel.
    pub fn new(net: B) -> Self {
        Self { net }
    }

    /// Pick logits.
    ///
    /// # Shapes
    /// `obs`: raw `[6, H, W]`; returns `[1, H, W]`.
    pub fn forward_t(&self, obs: &Tensor, train: bool) -> Tensor {
        let (h, w) = hw(obs);
        let pad = Padding::to_square(h, w);
        // [6, S, S] -> [1, 6, S, S]
        let x = preprocess::normalize(&pad.apply(obs)).unsqueeze(0);
        let y = self.net.forward_t(&x, train);
        // [1, 1, S, S] -> [1, H, W]
        pad.remove(&y).squeeze_dim(0)
    }

    /// Pick logits of a batch ([`Attention::forward_t`] of each sample, in one pass).
    ///
    /// # Shapes
    /// `obs`: raw `[B, 6, H, W]`; returns `[B, 1, H, W]`.
    pub fn forward_batch_t(&self, obs: &Tensor, train: bool) -> Tensor {
        let (h, w) = hw(obs);
        let pad = Padding::to_square(h, w);
        // [B, 6, S, S] -> [B, 1, S, S] -> [B, 1, H, W]
        let y = self.net.forward_t(&preprocess::normalize(&pad.apply(obs)), train);
        pad.remove(&y)
    }
}

/// Settings of the transport head.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransportConfig {
    /// Side of the square crop around the pick (64 in the original).
    pub crop_size: i64,
    /// Number of rotation bins (36 in the original).
    pub n_rotations: i64,
    /// Interpolation of the rotated crops (nearest in the original).
    pub interp: Interp,
    /// How the rotated crops are computed.
    #[serde(default)]
    pub crop_strategy: CropStrategy,
    /// How the correlation is computed.
    #[serde(default)]
    pub correlation: CorrelationMethod,
    /// How the correlation is scaled into place logits (none in the original and by default).
    #[serde(default)]
    pub logit_scale: LogitScale,
}

/// The scale of the place logits. Each logit sums `d = C · c²` products of key and query features
/// (`C` feature channels, crop side `c`); with smooth, unit-scale maps (TpTf's heads end in a
/// layer norm and a linear layer) the raw sums start in the thousands, the softmax over them is
/// all but one-hot and the place loss swings by hundreds from one step to the next. Dividing by
/// `√d`, as attention divides `q·k` by `√d_k`, is a choice the thesis does not state; it is
/// here to be tested (issue: "the TpTf family learns").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LogitScale {
    /// The raw correlation, as the original Transporter.
    #[default]
    None,
    /// The correlation divided by `√(C · c²)`.
    InvSqrtD,
}

impl LogitScale {
    /// The factor for `channels` feature channels and crop side `crop`.
    pub fn factor(self, channels: i64, crop: i64) -> f64 {
        match self {
            LogitScale::None => 1.0,
            LogitScale::InvSqrtD => 1.0 / ((channels * crop * crop) as f64).sqrt(),
        }
    }

    /// `logits` scaled (returned as they are for [`LogitScale::None`]).
    pub fn apply(self, logits: Tensor, channels: i64, crop: i64) -> Tensor {
        match self {
            LogitScale::None => logits,
            LogitScale::InvSqrtD => logits * self.factor(channels, crop),
        }
    }
}

impl TransportConfig {
    /// The original agent's settings, with the fast crop and correlation.
    pub fn paper() -> Self {
        Self {
            crop_size: 64,
            n_rotations: 36,
            interp: Interp::Nearest,
            crop_strategy: CropStrategy::Window,
            correlation: CorrelationMethod::Fft,
            logit_scale: LogitScale::None,
        }
    }

    /// Checks the ranges.
    pub fn validate(&self, field: &str) -> Result<(), CoreError> {
        if self.crop_size < 2 || self.crop_size % 2 != 0 {
            return Err(CoreError::config(
                format!("{field}.crop_size"),
                format!("must be even and >= 2, got {}", self.crop_size),
            ));
        }
        if self.n_rotations < 1 {
            return Err(CoreError::config(
                format!("{field}.n_rotations"),
                format!("must be >= 1, got {}", self.n_rotations),
            ));
        }
        Ok(())
    }

    /// Zero padding around the observation: half the crop.
    pub fn pad(&self) -> i64 {
        self.crop_size / 2
    }
}

/// The place head of the Transporter: key and query backbones with rotate-crop-correlate.
#[derive(Debug)]
pub struct Transport<K, Q> {
    /// Backbone on the whole padded image (the original's Φ).
    pub key: K,
    /// Backbone on the rotated crops (the original's Ψ).
    pub query: Q,
    /// Settings.
    pub cfg: TransportConfig,
}

impl<K: Backbone, Q: Backbone> Transport<K, Q> {
    /// Assembles the head.
    pub fn new(key: K, query: Q, cfg: TransportConfig) -> Self {
        Self { key, query, cfg }
    }

    /// Place logits for a pick at `pick`.
    ///
    /// # Shapes
    /// `obs`: raw `[6, H, W]`; returns `[R, H, W]`.
    pub fn forward_t(&self, obs: &Tensor, pick: Pixel, train: bool) -> Result<Tensor, CoreError> {
        let p = self.cfg.pad();
        let c = self.cfg.crop_size;
        // [6, H + 2p, W + 2p]
        let img = preprocess::normalize(&Padding::uniform(p).apply(obs));
        // [1, 6, H + 2p, W + 2p] -> [1, C_f, H + 2p, W + 2p]
        let key = self.key.forward_t(&img.unsqueeze(0), train);
        let center = Pixel::new(pick.row + p, pick.col + p);
        let angles = rotation_angles(self.cfg.n_rotations);
        // [R, 6, c, c]
        let crops =
            rotated_crops(&img, center, &angles, c, self.cfg.interp, self.cfg.crop_strategy)?;
        // [R, C_f, c, c] -> [R, C_f, c + 1, c + 1]: one zero row below, one zero column right
        let kernels = self.query.forward_t(&crops, train).constant_pad_nd([0, 1, 0, 1]);
        // [1, R, H, W] -> [R, H, W]
        let logits = correlate(&key, &kernels, self.cfg.correlation)?.squeeze_dim(0);
        Ok(self.cfg.logit_scale.apply(logits, kernels.size()[1], c))
    }

    /// Place logits of a batch, sample `b`'s for a pick at `picks[b]` ([`Transport::forward_t`]
    /// of each sample, in one pass: one key pass over the batch, one query pass over every
    /// sample's rotated crops, one grouped correlation).
    ///
    /// # Shapes
    /// `obs`: raw `[B, 6, H, W]` with `picks.len() = B`; returns `[B, R, H, W]`.
    pub fn forward_batch_t(
        &self,
        obs: &Tensor,
        picks: &[Pixel],
        train: bool,
    ) -> Result<Tensor, CoreError> {
        let p = self.cfg.pad();
        let c = self.cfg.crop_size;
        // [B, 6, H + 2p, W + 2p]
        let img = preprocess::normalize(&Padding::uniform(p).apply(obs));
        // [B, C_f, H + 2p, W + 2p]
        let key = self.key.forward_t(&img, train);
        let centers: Vec<Pixel> = picks.iter().map(|q| Pixel::new(q.row + p, q.col + p)).collect();
        let angles = rotation_angles(self.cfg.n_rotations);
        // [B·R, 6, c, c]
        let crops = rotated_crops_batch(
            &img,
            &centers,
            &angles,
            c,
            self.cfg.interp,
            self.cfg.crop_strategy,
        )?;
        // [B·R, C_f, c, c] -> [B·R, C_f, c + 1, c + 1]: one zero row below, one zero column right
        let kernels = self.query.forward_t(&crops, train).constant_pad_nd([0, 1, 0, 1]);
        // [B, R, H, W]
        let logits = correlate_batch(&key, &kernels, self.cfg.correlation)?;
        Ok(self.cfg.logit_scale.apply(logits, kernels.size()[1], c))
    }
}

/// Place logits from key and query feature maps of the scene padded by `cfg.pad()`, with the
/// rotated crops taken *after* the network (thesis §3.3: "one of the padded action-value maps is
/// rotated according to discrete rotation bins and partially cropped around the pick
/// coordinates ... then correlated with the full padded action-value map").
///
/// The query map is cropped with [`rotated_crops`] around the pick (shifted by the padding),
/// padded by one zero row and column into `(c + 1)²` kernels exactly as [`Transport`] does, and
/// cross-correlated with the key map.
///
/// # Shapes
/// `key`, `query`: `[1, C, H + 2p, W + 2p]`; returns `[R, H, W]`.
pub fn place_from_maps(
    key: &Tensor,
    query: &Tensor,
    pick: Pixel,
    cfg: &TransportConfig,
) -> Result<Tensor, CoreError> {
    let (ks, qs) = (key.size(), query.size());
    if ks.len() != 4 || ks[0] != 1 || ks != qs {
        return Err(CoreError::Shape {
            what: "place_from_maps(key, query)",
            expected: "key and query both [1, C, H + 2p, W + 2p]".into(),
            got: [ks, qs].concat(),
        });
    }
    let p = cfg.pad();
    let center = Pixel::new(pick.row + p, pick.col + p);
    let angles = rotation_angles(cfg.n_rotations);
    // [1, C, Hp, Wp] -> [C, Hp, Wp] -> [R, C, c, c]
    let crops = rotated_crops(
        &query.squeeze_dim(0),
        center,
        &angles,
        cfg.crop_size,
        cfg.interp,
        cfg.crop_strategy,
    )?;
    // [R, C, c, c] -> [R, C, c + 1, c + 1]: one zero row below, one zero column right
    let kernels = crops.constant_pad_nd([0, 1, 0, 1]);
    // [1, R, H, W] -> [R, H, W]
    let logits = correlate(&key.contiguous(), &kernels, cfg.correlation)?.squeeze_dim(0);
    Ok(cfg.logit_scale.apply(logits, kernels.size()[1], cfg.crop_size))
}

/// [`place_from_maps`] of a batch: sample `b`'s place logits for a pick at `picks[b]`, the
/// crops of every sample taken in one call and correlated in one operation.
///
/// # Shapes
/// `key`, `query`: `[B, C, H + 2p, W + 2p]` with `picks.len() = B`; returns `[B, R, H, W]`.
pub fn place_from_maps_batch(
    key: &Tensor,
    query: &Tensor,
    picks: &[Pixel],
    cfg: &TransportConfig,
) -> Result<Tensor, CoreError> {
    let (ks, qs) = (key.size(), query.size());
    if ks.len() != 4 || ks[0] != picks.len() as i64 || ks != qs {
        return Err(CoreError::Shape {
            what: "place_from_maps_batch(key, query)",
            expected: format!("key and query both [{}, C, H + 2p, W + 2p]", picks.len()),
            got: [ks, qs].concat(),
        });
    }
    let p = cfg.pad();
    let centers: Vec<Pixel> = picks.iter().map(|q| Pixel::new(q.row + p, q.col + p)).collect();
    let angles = rotation_angles(cfg.n_rotations);
    // [B, C, Hp, Wp] -> [B·R, C, c, c]
    let crops = rotated_crops_batch(
        query,
        &centers,
        &angles,
        cfg.crop_size,
        cfg.interp,
        cfg.crop_strategy,
    )?;
    // [B·R, C, c, c] -> [B·R, C, c + 1, c + 1]: one zero row below, one zero column right
    let kernels = crops.constant_pad_nd([0, 1, 0, 1]);
    // [B, R, H, W]
    let logits = correlate_batch(&key.contiguous(), &kernels, cfg.correlation)?;
    Ok(cfg.logit_scale.apply(logits, kernels.size()[1], cfg.crop_size))
}

fn hw(x: &Tensor) -> (i64, i64) {
    let s = x.size();
    (s[s.len() - 2], s[s.len() - 1])
}
