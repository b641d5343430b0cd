//! FLOP and MAC accounting of the Transporter's networks (thesis Table 4.3; docs/complexity.md),
//! kept apart so that the model files read as models. The conventions are those of
//! [`tptf_core::complexity`].

use crate::resnet::{ConvBlock, IdentityBlock, ResNet43, Stage};
use crate::transporter::Transporter;
use tptf_core::complexity::{Complexity, Convention, Counter, Counts, Shape};

/// Forward cost of one training step of the Transporter on an `h × w` observation: the
/// attention network, then the key and query networks and the correlation.
pub(crate) fn transporter(model: &Transporter, convention: Convention, h: i64, w: i64) -> Counts {
    let mut counter = Counter::new(convention);
    model.attention().count(&mut counter, h, w);
    model.transport().count(&mut counter, h, w);
    counter.counts()
}

impl Complexity for ConvBlock {
    fn count(&self, c: &mut Counter, x: Shape) -> Shape {
        let y = self.conv1.count(c, x);
        c.activation(y.numel());
        let y = self.conv2.count(c, y);
        c.activation(y.numel());
        let y = self.conv3.count(c, y);
        self.shortcut.count(c, x);
        c.elementwise(y.numel(), 1.0);
        if self.out_relu {
            c.activation(y.numel());
        }
        y
    }
}

impl Complexity for IdentityBlock {
    fn count(&self, c: &mut Counter, x: Shape) -> Shape {
        let y = self.conv1.count(c, x);
        c.activation(y.numel());
        let y = self.conv2.count(c, y);
        c.activation(y.numel());
        let y = self.conv3.count(c, y);
        c.elementwise(y.numel(), 1.0);
        if self.out_relu {
            c.activation(y.numel());
        }
        y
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
