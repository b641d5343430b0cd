//! FLOP and MAC accounting (thesis Table 4.3; `docs/complexity.md`).
//!
//! Every network block implements [`Complexity`], mirroring its forward pass op by op on
//! shapes only. A [`Counter`] accumulates the cost under one of two [`Convention`]s:
//!
//! * [`Convention::Thesis`] reproduces Table 4.3: the counting rules of the `calflops` tool
//!   (conv/linear = 2·MACs + one add per bias element; one FLOP per ReLU/GELU element; bilinear
//!   upsampling one FLOP per *input* element; residual additions, normalisation, softmax,
//!   attention matrix products and FFTs not counted) applied to each network run once on the
//!   unpadded observation. "Total" is 3 × forward.
//! * [`Convention::TrueStep`] counts what one training step executes: the padded inputs, the 36
//!   rotated crops, the correlation as computed (FFT at 5·N·log2 N real FLOPs per complex
//!   transform of N points, 2.5·N·log2 N for a real one), attention products, and every
//!   element-wise op (one FLOP per element). Backward is counted as twice the forward cost
//!   (gradients with respect to inputs and weights), so total = 3 × forward here too; the
//!   difference lies in what the forward contains.

use serde::Serialize;

/// Which counting rules a [`Counter`] applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Convention {
    /// The convention that reproduces the thesis's Table 4.3.
    Thesis,
    /// The true cost of what one training step executes.
    TrueStep,
}

/// Accumulated operation counts.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Counts {
    /// Multiply-accumulate operations.
    pub macs: f64,
    /// Floating-point operations.
    pub flops: f64,
}

impl std::ops::Add for Counts {
    type Output = Counts;
    fn add(self, o: Counts) -> Counts {
        Counts { macs: self.macs + o.macs, flops: self.flops + o.flops }
    }
}

impl std::ops::AddAssign for Counts {
    fn add_assign(&mut self, o: Counts) {
        *self = *self + o;
    }
}

/// An NCHW activation shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shape {
    /// Batch.
    pub n: i64,
    /// Channels.
    pub c: i64,
    /// Height.
    pub h: i64,
    /// Width.
    pub w: i64,
}

impl Shape {
    /// Builds `[n, c, h, w]`.
    pub fn new(n: i64, c: i64, h: i64, w: i64) -> Self {
        Self { n, c, h, w }
    }

    /// Number of elements.
    pub fn numel(&self) -> f64 {
        (self.n * self.c * self.h * self.w) as f64
    }
}

/// Parameters of a 2-D convolution, enough to count it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvSpec {
    /// Output channels.
    pub out_channels: i64,
    /// Square kernel side.
    pub kernel: i64,
    /// Stride.
    pub stride: i64,
    /// Zero padding on each side.
    pub padding: i64,
    /// Channel groups (`in_channels` for a depthwise convolution).
    pub groups: i64,
    /// Whether the convolution adds a bias.
    pub bias: bool,
}

/// Accumulates [`Counts`] for one [`Convention`].
#[derive(Debug, Clone)]
pub struct Counter {
    convention: Convention,
    counts: Counts,
}

impl Counter {
    /// A counter with nothing counted yet.
    pub fn new(convention: Convention) -> Self {
        Self { convention, counts: Counts::default() }
    }

    /// The convention being applied.
    pub fn convention(&self) -> Convention {
        self.convention
    }

    /// The counts so far.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    fn is_true(&self) -> bool {
        self.convention == Convention::TrueStep
    }

    /// A convolution; returns the output shape.
    pub fn conv2d(&mut self, x: Shape, spec: ConvSpec) -> Shape {
        let out = Shape::new(
            x.n,
            spec.out_channels,
            (x.h + 2 * spec.padding - spec.kernel) / spec.stride + 1,
            (x.w + 2 * spec.padding - spec.kernel) / spec.stride + 1,
        );
        let per_output = (x.c / spec.groups * spec.kernel * spec.kernel) as f64;
        let macs = out.numel() * per_output;
        let bias = if spec.bias { out.numel() } else { 0.0 };
        self.counts += Counts { macs, flops: 2.0 * macs + bias };
        out
    }

    /// A linear layer applied to `tokens` vectors of `in_features`.
    pub fn linear(&mut self, tokens: i64, in_features: i64, out_features: i64, bias: bool) {
        let macs = (tokens * in_features * out_features) as f64;
        let bias = if bias { (tokens * out_features) as f64 } else { 0.0 };
        self.counts += Counts { macs, flops: 2.0 * macs + bias };
    }

    /// A ReLU/GELU-style activation over `elements` values (counted in both conventions).
    pub fn activation(&mut self, elements: f64) {
        self.counts.flops += elements;
    }

    /// Bilinear upsampling of `x` to `h × w`; returns the output shape. The thesis convention
    /// counts one FLOP per input element, the true count ~4 multiply-adds per output element.
    pub fn upsample_bilinear(&mut self, x: Shape, h: i64, w: i64) -> Shape {
        let out = Shape::new(x.n, x.c, h, w);
        if self.is_true() {
            self.counts += Counts { macs: 4.0 * out.numel(), flops: 8.0 * out.numel() };
        } else {
            self.counts.flops += x.numel();
        }
        out
    }

    /// Element-wise arithmetic (residual additions, scaling, normalisation arithmetic) over
    /// `elements` values, `flops_per_element` each; only the true count sees it.
    pub fn elementwise(&mut self, elements: f64, flops_per_element: f64) {
        if self.is_true() {
            self.counts.flops += elements * flops_per_element;
        }
    }

    /// A batched matrix product `[b, m, k] × [b, k, n]` that is not a weight layer (attention
    /// products); only the true count sees it.
    pub fn matmul(&mut self, b: i64, m: i64, k: i64, n: i64) {
        if self.is_true() {
            let macs = (b * m * k * n) as f64;
            self.counts += Counts { macs, flops: 2.0 * macs };
        }
    }

    /// `transforms` complex FFTs of `points` points each (`real = true`: real-input or
    /// real-output transforms, half the cost); only the true count sees it.
    pub fn fft(&mut self, transforms: f64, points: f64, real: bool) {
        if self.is_true() {
            let per = 5.0 * points * points.log2() * if real { 0.5 } else { 1.0 };
            self.counts.flops += transforms * per;
        }
    }

    /// Complex multiply-accumulates (4 real MACs each); only the true count sees them.
    pub fn complex_macs(&mut self, n: f64) {
        if self.is_true() {
            self.counts += Counts { macs: 4.0 * n, flops: 8.0 * n };
        }
    }

    /// Adds `counts` measured by another counter.
    pub fn add(&mut self, counts: Counts) {
        self.counts += counts;
    }
}

/// A block whose forward cost can be counted from its input shape.
pub trait Complexity {
    /// Counts one forward pass on an input of shape `x`; returns the output shape.
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape;
}

/// A model's row of Table 4.3 under one convention.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ComplexityRow {
    /// Counting convention.
    pub convention: Convention,
    /// Forward GFLOPs.
    pub forward_gflops: f64,
    /// Forward + backward GFLOPs.
    pub total_gflops: f64,
    /// Forward GMACs.
    pub forward_gmacs: f64,
    /// Forward + backward GMACs.
    pub total_gmacs: f64,
}

impl ComplexityRow {
    /// A row from forward counts (total = 3 × forward, see the module docs).
    pub fn from_forward(convention: Convention, forward: Counts) -> Self {
        Self {
            convention,
            forward_gflops: forward.flops / 1e9,
            total_gflops: 3.0 * forward.flops / 1e9,
            forward_gmacs: forward.macs / 1e9,
            total_gmacs: 3.0 * forward.macs / 1e9,
        }
    }
}

/// Number of trainable parameters of a var store.
pub fn parameter_count(vs: &tch::nn::VarStore) -> i64 {
    vs.trainable_variables().iter().map(|t| t.numel() as i64).sum()
}

/// fp32 size of `params` parameters in MiB (Table 4.3's "Size (MB)").
pub fn fp32_mib(params: i64) -> f64 {
    params as f64 * 4.0 / (1024.0 * 1024.0)
}
