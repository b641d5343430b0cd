//! ResNet43-8s (docs/benchmark.md §12.4): an encoder–decoder of bottleneck blocks without batch
//! normalisation that keeps the spatial size (H and W divisible by 8), with linear output.
//!
//! Widths scale with [`ResNet43Config::base_width`] (64 in the original): stages use
//! `b, b, 2b, 4b, 8b, 4b, 2b, b` channels and the last stage `b/4` inner channels.
//!
//! The network lays its input out channels-last ([`tptf_core::layers::channels_last`]), which
//! every layer after it keeps: the same function (up to the order of floating-point sums),
//! computed faster by CPU convolutions.

use serde::{Deserialize, Serialize};
use tch::nn::{self, Module};
use tch::Tensor;
use tptf_core::complexity::ConvSpec;
use tptf_core::layers::{channels_last, Conv2d, ConvInit};
use tptf_core::CoreError;

/// Hyper-parameters of one ResNet43-8s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResNet43Config {
    /// Input channels (6: RGB + three copies of height).
    pub in_channels: i64,
    /// Output channels (1 for attention, 3 for key and query).
    pub out_channels: i64,
    /// Width of the first stage (64 in the original).
    pub base_width: i64,
}

impl ResNet43Config {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), CoreError> {
        if self.base_width < 4 || self.base_width % 4 != 0 {
            return Err(CoreError::config(
                "base_width",
                format!("must be a positive multiple of 4, got {}", self.base_width),
            ));
        }
        if self.in_channels < 1 || self.out_channels < 1 {
            return Err(CoreError::config("in_channels/out_channels", "must be >= 1"));
        }
        Ok(())
    }
}

fn conv(path: nn::Path, cin: i64, cout: i64, kernel: i64, stride: i64) -> Conv2d {
    let spec =
        ConvSpec { out_channels: cout, kernel, stride, padding: kernel / 2, groups: 1, bias: true };
    Conv2d::new(path, cin, spec, ConvInit::GlorotUniform)
}

/// Filters `(f1, f2, f3)` of a bottleneck block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Filters(pub i64, pub i64, pub i64);

/// One stage of ResNet43-8s, a row of the layer table (docs/benchmark.md §12.4): its input
/// channels, the bottleneck filters, the conv block's stride, whether a ×2 bilinear upsampling
/// comes first, and whether the blocks end with a ReLU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct StageConfig {
    pub in_channels: i64,
    pub filters: Filters,
    pub stride: i64,
    pub upsample: bool,
    pub relu: bool,
}

/// Bottleneck conv block: 1×1 (stride s) → ReLU → 3×3 → ReLU → 1×1, plus a 1×1 (stride s)
/// shortcut, then an optional ReLU.
#[derive(Debug)]
pub(crate) struct ConvBlock {
    pub(crate) conv1: Conv2d,
    pub(crate) conv2: Conv2d,
    pub(crate) conv3: Conv2d,
    pub(crate) shortcut: Conv2d,
    pub(crate) out_relu: bool,
}

impl ConvBlock {
    fn new(path: nn::Path, cfg: &StageConfig) -> Self {
        let (cin, f, stride) = (cfg.in_channels, cfg.filters, cfg.stride);
        Self {
            conv1: conv(&path / "conv1", cin, f.0, 1, stride),
            conv2: conv(&path / "conv2", f.0, f.1, 3, 1),
            conv3: conv(&path / "conv3", f.1, f.2, 1, 1),
            shortcut: conv(&path / "shortcut", cin, f.2, 1, stride),
            out_relu: cfg.relu,
        }
    }
}

impl Module for ConvBlock {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let y = self.conv1.forward(xs).relu();
        let y = self.conv2.forward(&y).relu();
        let y = self.conv3.forward(&y) + self.shortcut.forward(xs);
        if self.out_relu {
            y.relu()
        } else {
            y
        }
    }
}

/// Bottleneck identity block: 1×1 → ReLU → 3×3 → ReLU → 1×1, plus the input, then an optional
/// ReLU. Needs input channels = f3.
#[derive(Debug)]
pub(crate) struct IdentityBlock {
    pub(crate) conv1: Conv2d,
    pub(crate) conv2: Conv2d,
    pub(crate) conv3: Conv2d,
    pub(crate) out_relu: bool,
}

impl IdentityBlock {
    fn new(path: nn::Path, cfg: &StageConfig) -> Self {
        let f = cfg.filters;
        Self {
            conv1: conv(&path / "conv1", f.2, f.0, 1, 1),
            conv2: conv(&path / "conv2", f.0, f.1, 3, 1),
            conv3: conv(&path / "conv3", f.1, f.2, 1, 1),
            out_relu: cfg.relu,
        }
    }
}

impl Module for IdentityBlock {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let y = self.conv1.forward(xs).relu();
        let y = self.conv2.forward(&y).relu();
        let y = self.conv3.forward(&y) + xs;
        if self.out_relu {
            y.relu()
        } else {
            y
        }
    }
}

/// One stage: a conv block followed by an identity block, optionally preceded by a ×2
/// bilinear upsampling.
#[derive(Debug)]
pub(crate) struct Stage {
    pub(crate) upsample: bool,
    pub(crate) conv: ConvBlock,
    pub(crate) identity: IdentityBlock,
}

impl Stage {
    fn new(path: nn::Path, cfg: &StageConfig) -> Self {
        Self {
            upsample: cfg.upsample,
            conv: ConvBlock::new(&path / "conv", cfg),
            identity: IdentityBlock::new(&path / "identity", cfg),
        }
    }
}

impl Module for Stage {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let x = if self.upsample {
            let s = xs.size();
            // [N, C, H, W] -> [N, C, 2H, 2W], half-pixel centres
            xs.upsample_bilinear2d([2 * s[2], 2 * s[3]], false, None, None)
        } else {
            xs.shallow_clone()
        };
        self.identity.forward(&self.conv.forward(&x))
    }
}

/// The ResNet43-8s network: 3×3 stem + ReLU and eight stages (three stride-2 down, three ×2
/// bilinear up).
#[derive(Debug)]
pub struct ResNet43 {
    pub(crate) stem: Conv2d,
    pub(crate) stages: Vec<Stage>,
}

impl ResNet43 {
    /// Builds the network under `path` (stem at `path/stem`, stages at `path/stages/i`).
    pub fn new(path: nn::Path, cfg: &ResNet43Config) -> Self {
        let b = cfg.base_width;
        let stem = conv(&path / "stem", cfg.in_channels, b, 3, 1);
        // (filters, stride, upsample first, output ReLU): rows 2–20 of the layer table.
        let plan = [
            (Filters(b, b, b), 1, false, true),
            (Filters(2 * b, 2 * b, 2 * b), 2, false, true),
            (Filters(4 * b, 4 * b, 4 * b), 2, false, true),
            (Filters(8 * b, 8 * b, 8 * b), 2, false, true),
            (Filters(4 * b, 4 * b, 4 * b), 1, false, true),
            (Filters(2 * b, 2 * b, 2 * b), 1, true, true),
            (Filters(b, b, b), 1, true, true),
            (Filters(b / 4, b / 4, cfg.out_channels), 1, true, false),
        ];
        let stages_path = &path / "stages";
        let mut in_channels = b;
        let mut stages = Vec::with_capacity(plan.len());
        for (i, (filters, stride, upsample, relu)) in plan.into_iter().enumerate() {
            let stage = StageConfig { in_channels, filters, stride, upsample, relu };
            stages.push(Stage::new(&stages_path / i, &stage));
            in_channels = filters.2;
        }
        Self { stem, stages }
    }
}

impl nn::ModuleT for ResNet43 {
    fn forward_t(&self, xs: &Tensor, _train: bool) -> Tensor {
        let x = self.stem.forward(&channels_last(xs)).relu();
        self.stages.iter().fold(x, |x, s| s.forward(&x))
    }
}
