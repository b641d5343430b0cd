//! Countable layers shared by the backbones: a 2-D convolution that knows its [`ConvSpec`], and
//! the token layers of the transformer backbones (thesis §3.3–3.4): a [`Linear`] layer and a
//! [`LayerNorm`] over the last (feature) dimension.
//!
//! Token tensors are channels-last grids `[B, H, W, C]`; their [`crate::complexity::Shape`] is counted as
//! `Shape { n: B, c: C, h: H, w: W }`, so the same counter serves convolutions and tokens.

use crate::complexity::ConvSpec;
use crate::precision::{self, Precision};
use tch::{nn, Tensor};

/// Weight initialisation of a [`Conv2d`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConvInit {
    /// Glorot (Xavier) uniform kernels and zero biases, as the original Keras networks.
    GlorotUniform,
    /// libtorch's default (Kaiming uniform).
    Default,
}

/// A 2-D convolution with its spec, so that it can be counted.
#[derive(Debug)]
pub struct Conv2d {
    pub(crate) conv: nn::Conv2D,
    pub(crate) spec: ConvSpec,
}

impl Conv2d {
    /// A convolution from `in_channels` under `path`, variables `weight` and `bias`.
    pub fn new(path: nn::Path, in_channels: i64, spec: ConvSpec, init: ConvInit) -> Self {
        let mut cfg = nn::ConvConfig {
            stride: spec.stride,
            padding: spec.padding,
            groups: spec.groups,
            bias: spec.bias,
            ..Default::default()
        };
        if init == ConvInit::GlorotUniform {
            let rf = spec.kernel * spec.kernel;
            let fan_in = in_channels / spec.groups * rf;
            let fan_out = spec.out_channels / spec.groups * rf;
            let limit = (6.0 / (fan_in + fan_out) as f64).sqrt();
            cfg.ws_init = nn::Init::Uniform { lo: -limit, up: limit };
            cfg.bs_init = nn::Init::Const(0.0);
        }
        let conv = nn::conv2d(path, in_channels, spec.out_channels, spec.kernel, cfg);
        Self { conv, spec }
    }

    /// The convolution's spec.
    pub fn spec(&self) -> ConvSpec {
        self.spec
    }
}

impl nn::Module for Conv2d {
    /// The convolution, in the thread's [`crate::precision`] (bf16: input, kernel and bias cast,
    /// output bf16).
    ///
    /// A strided 1×1 convolution without padding reads every `stride`-th pixel, so it runs as
    /// that subsampling followed by a 1×1 convolution of stride 1: the same values, and it
    /// keeps clear of libtorch 2.11's oneDNN kernel for the weight gradient of strided 1×1
    /// convolutions of channels-last inputs, which writes out of bounds for some channel
    /// counts (8 or 12 input channels at 64×48 crashed the process; 4, 16 and more did not).
    fn forward(&self, xs: &Tensor) -> Tensor {
        let s = self.spec;
        let (xs, stride) = if s.kernel == 1 && s.stride > 1 && s.padding == 0 {
            // [N, C, H, W] -> [N, C, ⌈H/s⌉, ⌈W/s⌉]
            (xs.slice(2, 0, None, s.stride).slice(3, 0, None, s.stride), 1)
        } else {
            (xs.shallow_clone(), s.stride)
        };
        precision::cast(&xs).conv2d(
            &precision::cast(&self.conv.ws),
            self.conv.bs.as_ref().map(precision::cast).as_ref(),
            [stride, stride],
            [s.padding, s.padding],
            [1, 1],
            s.groups,
        )
    }
}

/// `xs` `[N, C, H, W]` laid out channels-last (NHWC strides): the same shape and values, in the
/// memory order oneDNN's CPU convolutions run fastest in (`make hotpath` times the
/// Transporter's step, whose three ResNet43-8s use it). A convolution of
/// such a tensor returns one laid out the same way, and so do ReLUs, sums and bilinear
/// upsamplings, so converting a network's input once carries the layout through the network.
pub fn channels_last(xs: &Tensor) -> Tensor {
    // [N, C, H, W] -> [N, H, W, C] (contiguous) -> [N, C, H, W] with strides (HWC, 1, WC, C)
    xs.permute([0, 2, 3, 1]).contiguous().permute([0, 3, 1, 2])
}

/// A linear layer over the last dimension of `[.., in_features]`, countable.
///
/// Initialisation is libtorch's default (Kaiming uniform weights, uniform biases), as
/// `tch::nn::linear`. Variables `weight` `[out, in]` and, if `bias`, `bias` `[out]`.
#[derive(Debug)]
pub struct Linear {
    pub(crate) linear: nn::Linear,
    pub(crate) in_features: i64,
    pub(crate) out_features: i64,
    pub(crate) bias: bool,
}

impl Linear {
    /// A linear layer `in_features → out_features` under `path`.
    pub fn new(path: nn::Path, in_features: i64, out_features: i64, bias: bool) -> Self {
        let cfg = nn::LinearConfig { bias, ..Default::default() };
        let linear = nn::linear(path, in_features, out_features, cfg);
        Self { linear, in_features, out_features, bias }
    }

    /// Input features.
    pub fn in_features(&self) -> i64 {
        self.in_features
    }

    /// Output features.
    pub fn out_features(&self) -> i64 {
        self.out_features
    }
}

impl nn::Module for Linear {
    /// The product, in the thread's [`crate::precision`] (bf16: input, weight and bias cast,
    /// output bf16).
    fn forward(&self, xs: &Tensor) -> Tensor {
        if precision::current() == Precision::Fp32 {
            return xs.apply(&self.linear);
        }
        let bias = self.linear.bs.as_ref().map(precision::cast);
        precision::cast(xs).linear(&precision::cast(&self.linear.ws), bias.as_ref())
    }
}

/// Layer normalisation over the last dimension (ε = 1e-5, affine), countable: not counted under
/// the thesis convention (the `calflops` rules ignore normalisation), ~5 FLOPs per element in the
/// true count (mean, variance, normalise, scale, shift). Variables `weight` and `bias`.
#[derive(Debug)]
pub struct LayerNorm {
    pub(crate) norm: nn::LayerNorm,
}

impl LayerNorm {
    /// A layer norm over `dim` features under `path`.
    pub fn new(path: nn::Path, dim: i64) -> Self {
        Self { norm: nn::layer_norm(path, vec![dim], Default::default()) }
    }
}

impl nn::Module for LayerNorm {
    /// The normalisation, always in fp32 (a bf16 input is widened first, as autocast does).
    fn forward(&self, xs: &Tensor) -> Tensor {
        precision::full(xs).apply(&self.norm)
    }
}
