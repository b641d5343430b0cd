//! FLOP and MAC accounting of the Transporter's networks (thesis Table 4.3; docs/complexity.md),
//! kept apart so that the model files read as models. The conventions are those of
//! [`tptf_core::complexity`].

use crate::resnet::{ConvBlock, IdentityBlock, ResNet43, Stage};
use crate::transporter::Transporter;
use tptf_core::complexity::{Complexity, Convention, Counter, Counts, Shape};
use tptf_core::layers::Conv2d;
use tptf_core::model::ForwardCounts;

/// Forward cost of one training step of the Transporter on an `h × w` observation: the
/// attention network, then the key and query networks and the correlation.
impl ForwardCounts for Transporter {
    fn forward_counts(&self, convention: Convention, h: i64, w: i64) -> Counts {
        let mut counter = Counter::new(convention);
        self.attention().count(&mut counter, h, w);
        self.transport().count(&mut counter, h, w);
        counter.counts()
    }
}

/// The bottleneck path shared by both blocks: 1×1 → ReLU → 3×3 → ReLU → 1×1; returns its
/// output shape (the caller adds the residual).
fn bottleneck(c: &mut Counter, convs: [&Conv2d; 3], x: Shape) -> Shape {
    let y = convs[0].count(c, x);
    c.activation(y.numel());
    let y = convs[1].count(c, y);
    c.activation(y.numel());
    convs[2].count(c, y)
}

/// The residual sum and the optional output ReLU.
fn residual(c: &mut Counter, y: Shape, out_relu: bool) -> Shape {
    c.elementwise(y.numel(), 1.0);
    if out_relu {
        c.activation(y.numel());
    }
    y
}

impl Complexity for ConvBlock {
    fn count(&self, c: &mut Counter, x: Shape) -> Shape {
        let y = bottleneck(c, [&self.conv1, &self.conv2, &self.conv3], x);
        self.shortcut.count(c, x);
        residual(c, y, self.out_relu)
    }
}

impl Complexity for IdentityBlock {
    fn count(&self, c: &mut Counter, x: Shape) -> Shape {
        let y = bottleneck(c, [&self.conv1, &self.conv2, &self.conv3], x);
        residual(c, y, self.out_relu)
    }
}

impl Complexity for Stage {
    fn count(&self, c: &mut Counter, x: Shape) -> Shape {
        let x = if self.upsample { c.upsample_bilinear(x, 2 * x.h, 2 * x.w) } else { x };
        let y = self.conv.count(c, x);
        self.identity.count(c, y)
    }
}

impl Complexity for ResNet43 {
    fn count(&self, c: &mut Counter, x: Shape) -> Shape {
        let y = self.stem.count(c, x);
        c.activation(y.numel());
        self.stages.iter().fold(y, |y, s| s.count(c, y))
    }
}
