//! Countable layers shared by the backbones: a 2-D convolution that knows its [`ConvSpec`].

use crate::complexity::{Complexity, ConvSpec, Counter, Shape};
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
    conv: nn::Conv2D,
    spec: ConvSpec,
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
    fn forward(&self, xs: &Tensor) -> Tensor {
        xs.apply(&self.conv)
    }
}

impl Complexity for Conv2d {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        counter.conv2d(x, self.spec)
    }
}
