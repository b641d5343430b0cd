//! Hyper-parameters of the Transporting Transformer family (thesis §3.3; the thesis publishes
//! none, see the crate docs for how these were chosen).

use serde::{Deserialize, Serialize};
use tptf_core::heads::{LogitScale, TransportConfig};
use tptf_core::CoreError;

/// The architecture shared by TpTf, TpTf-xs and SpTpTf: patch stem, encoder, three heads of
/// patch-expansion stages. The token mixer's own settings live beside it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackboneConfig {
    /// Observation rows the model is built for (320 in Ravens).
    pub height: i64,
    /// Observation columns the model is built for (160 in Ravens).
    pub width: i64,
    /// Side of the square non-overlapping patches of the convolutional stem.
    pub patch_size: i64,
    /// Embedding width of the encoder.
    pub dim: i64,
    /// Number of encoder blocks.
    pub depth: i64,
    /// Hidden width of the encoder MLPs as a multiple of `dim`.
    pub mlp_ratio: i64,
    /// Patch-expansion stages per head (each: 2×2 more tokens, half the width).
    pub head_stages: i64,
    /// Encoder blocks after each patch expansion.
    pub head_blocks: i64,
    /// How many head stages, counted from the first, carry the `head_blocks` blocks; the
    /// later ones are a patch expansion alone (default: every stage). Global attention at
    /// the second stage's 4x finer token grid costs a CPU ten times the whole one-stage
    /// iteration, so the head-stage ablation adds a second expansion without blocks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub head_block_stages: Option<i64>,
    /// Hidden width of the head MLPs as a multiple of the stage width.
    pub head_mlp_ratio: i64,
    /// Channels of the key and query maps (3, as the Transporter's).
    pub feature_channels: i64,
}

impl BackboneConfig {
    /// Token grid `(rows, cols)` of the encoder.
    pub fn grid(&self) -> (i64, i64) {
        (self.height / self.patch_size, self.width / self.patch_size)
    }

    /// Token grid of the key and query heads: the encoder grid padded by `pad / patch_size`
    /// tokens on every side, `pad` being the transport padding in pixels.
    pub fn padded_grid(&self, pad: i64) -> (i64, i64) {
        let (r, c) = self.grid();
        let q = pad / self.patch_size;
        (r + 2 * q, c + 2 * q)
    }

    /// Width of head stage `s` (stage 0 is the encoder width).
    pub fn stage_dim(&self, s: i64) -> i64 {
        self.dim >> s
    }

    /// Encoder blocks after head stage `s`'s patch expansion (stages count from 0).
    pub fn blocks_at_stage(&self, s: i64) -> i64 {
        if s < self.head_block_stages.unwrap_or(self.head_stages) {
            self.head_blocks
        } else {
            0
        }
    }

    /// Pixels per token after the last head stage: the bilinear upsampling factor.
    pub fn upsample_factor(&self) -> i64 {
        self.patch_size >> self.head_stages
    }

    /// Checks the ranges and the divisibility the token grids need; `pad` is the transport
    /// padding in pixels.
    pub fn validate(&self, field: &str, pad: i64) -> Result<(), CoreError> {
        let err = |name: &str, reason: String| CoreError::config(format!("{field}.{name}"), reason);
        for (name, v) in [
            ("height", self.height),
            ("width", self.width),
            ("patch_size", self.patch_size),
            ("dim", self.dim),
            ("depth", self.depth),
            ("mlp_ratio", self.mlp_ratio),
            ("head_mlp_ratio", self.head_mlp_ratio),
            ("feature_channels", self.feature_channels),
        ] {
            if v < 1 {
                return Err(err(name, format!("must be >= 1, got {v}")));
            }
        }
        if self.head_stages < 0 || self.head_blocks < 0 {
            return Err(err("head_stages/head_blocks", "must be >= 0".into()));
        }
        if let Some(n) = self.head_block_stages {
            if !(0..=self.head_stages).contains(&n) {
                return Err(err(
                    "head_block_stages",
                    format!("must be in 0..={} (head_stages), got {n}", self.head_stages),
                ));
            }
        }
        if self.height % self.patch_size != 0 || self.width % self.patch_size != 0 {
            return Err(err(
                "patch_size",
                format!("must divide {}x{}, got {}", self.height, self.width, self.patch_size),
            ));
        }
        if pad % self.patch_size != 0 {
            return Err(err(
                "patch_size",
                format!("must divide the transport padding {pad}, got {}", self.patch_size),
            ));
        }
        let scale = 1 << self.head_stages;
        if self.patch_size % scale != 0 || self.dim % scale != 0 {
            return Err(err(
                "head_stages",
                format!(
                    "2^head_stages = {scale} must divide patch_size {} and dim {}",
                    self.patch_size, self.dim
                ),
            ));
        }
        Ok(())
    }
}

/// Settings of the multi-head self-attention mixer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttentionConfig {
    /// Width of each attention head; a block of width `C` has `C / head_dim` heads. It must
    /// divide the encoder's width; a head stage whose width it does not divide uses
    /// [`AttentionConfig::head_width`].
    pub head_dim: i64,
}

impl AttentionConfig {
    /// The head width of a block of width `width`: `head_dim` where it divides `width`, else
    /// the largest divisor of `width` below it (e.g. 36, two heads, for a 72-wide second head
    /// stage under `head_dim: 48`).
    pub fn head_width(&self, width: i64) -> i64 {
        (1..=self.head_dim.min(width)).rev().find(|d| width % d == 0).unwrap_or(1)
    }
}

/// TpTf and TpTf-xs (thesis §3.3): the backbone with self-attention, and the transport settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TptfConfig {
    /// Stem, encoder and heads.
    pub backbone: BackboneConfig,
    /// Attention heads.
    pub attention: AttentionConfig,
    /// Crop, rotations, interpolation, correlation.
    pub transport: TransportConfig,
}

impl TptfConfig {
    /// TpTf at the Ravens input (320×160): patch 8, width 576, 4 encoder blocks (MLP ratio 5),
    /// heads of one patch expansion and one block (MLP ratio 2), attention heads of width 48;
    /// crop 64, 36 rotations, place logits scaled by `1/√(C c²)` (see the crate docs). 22.99M
    /// parameters, 23.24 GMACs (thesis: 23.05M, 23.33G).
    pub fn paper() -> Self {
        Self {
            backbone: BackboneConfig {
                height: 320,
                width: 160,
                patch_size: 8,
                dim: 576,
                depth: 4,
                mlp_ratio: 5,
                head_stages: 1,
                head_blocks: 1,
                head_block_stages: None,
                head_mlp_ratio: 2,
                feature_channels: 3,
            },
            attention: AttentionConfig { head_dim: 48 },
            transport: TransportConfig {
                logit_scale: LogitScale::InvSqrtD,
                ..TransportConfig::paper()
            },
        }
    }

    /// TpTf-xs: [`TptfConfig::paper`] with a 2/3 embedding width (384). 10.31M parameters,
    /// 10.42 GMACs (thesis: 10.41M, 10.50G).
    pub fn paper_xs() -> Self {
        let mut cfg = Self::paper();
        cfg.backbone.dim = 384;
        cfg
    }

    /// The smallest config touching every code path (tests): a 32×16 input, patch 4, width 16,
    /// one block everywhere, crop 8, 4 rotations.
    pub fn tiny() -> Self {
        Self {
            backbone: tiny_backbone(),
            attention: AttentionConfig { head_dim: 8 },
            transport: TransportConfig { crop_size: 8, n_rotations: 4, ..TransportConfig::paper() },
        }
    }

    /// Checks the ranges, the grid divisibility and that the encoder's width splits into heads.
    pub fn validate(&self) -> Result<(), CoreError> {
        self.transport.validate("transport")?;
        self.backbone.validate("backbone", self.transport.pad())?;
        let hd = self.attention.head_dim;
        if hd < 1 || self.backbone.dim % hd != 0 {
            return Err(CoreError::config(
                "attention.head_dim",
                format!("must divide the encoder width {}, got {hd}", self.backbone.dim),
            ));
        }
        Ok(())
    }
}

/// TpTf-xs (thesis §3.3, Table 4.3): the schema of [`TptfConfig`] under its own name, so that
/// the model it builds is named `tptf-xs`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct TptfXsConfig(pub TptfConfig);

impl TptfXsConfig {
    /// TpTf-xs at the Ravens input ([`TptfConfig::paper_xs`]).
    pub fn paper() -> Self {
        Self(TptfConfig::paper_xs())
    }

    /// Checks the fields (those of [`TptfConfig`]).
    pub fn validate(&self) -> Result<(), CoreError> {
        self.0.validate()
    }
}

/// The backbone of the tiny test configs (shared with SpTpTf's).
pub fn tiny_backbone() -> BackboneConfig {
    BackboneConfig {
        height: 32,
        width: 16,
        patch_size: 4,
        dim: 16,
        depth: 1,
        mlp_ratio: 2,
        head_stages: 1,
        head_blocks: 1,
        head_block_stages: None,
        head_mlp_ratio: 2,
        feature_channels: 3,
    }
}
