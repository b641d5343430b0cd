//! FLOP and MAC accounting of the Transporting Transformer family (thesis Table 4.3;
//! docs/complexity.md §3), kept apart so that the model files read as models. The conventions
//! are those of [`tptf_core::complexity`].

use crate::blocks::{
    Attention, Block, Encoder, Head, Mlp, PatchEmbed, PatchExpand, Stage, TokenMixer,
};
use crate::model::TransportingTransformer;
use tptf_core::complexity::{Complexity, Convention, Counter, Counts, Shape};
use tptf_core::count::count_place_from_maps;
use tptf_core::model::ForwardCounts;
use tptf_core::preprocess;

/// Forward cost of one training step on an `h × w` observation. The thesis convention runs the
/// encoder and each head once on the unpadded observation (as it ran each Transporter network
/// once); the true count runs the key and query heads on the padded grid and adds the
/// correlation.
impl<M: TokenMixer> ForwardCounts for TransportingTransformer<M> {
    fn forward_counts(&self, convention: Convention, h: i64, w: i64) -> Counts {
        forward(self, convention, h, w)
    }
}

fn forward<M: TokenMixer>(
    model: &TransportingTransformer<M>,
    convention: Convention,
    h: i64,
    w: i64,
) -> Counts {
    let mut counter = Counter::new(convention);
    let cin = preprocess::IN_CHANNELS;
    counter.elementwise((cin * h * w) as f64, 2.0);
    let t = model.encoder.count(&mut counter, Shape::new(1, cin, h, w));
    model.pick.count(&mut counter, t);
    let padded = match convention {
        Convention::Thesis => t,
        Convention::TrueStep => {
            let q = model.transport().pad() / model.backbone().patch_size;
            Shape { h: t.h + 2 * q, w: t.w + 2 * q, ..t }
        }
    };
    let key = model.key.count(&mut counter, padded);
    model.query.count(&mut counter, padded);
    if convention == Convention::TrueStep {
        count_place_from_maps(&mut counter, model.transport(), key);
    }
    counter.counts()
}

impl Complexity for Attention {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        let (n, heads) = (x.h * x.w, x.c / self.head_dim);
        self.qkv.count(counter, x);
        // q k^T and attn v (true count only), softmax ~5 FLOPs per score
        counter.matmul(x.n * heads, n, self.head_dim, n);
        counter.elementwise((x.n * heads * n * n) as f64, 5.0);
        counter.matmul(x.n * heads, n, n, self.head_dim);
        self.proj.count(counter, x)
    }
}

impl Complexity for Mlp {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        let h = self.fc1.count(counter, x);
        self.dwconv.count(counter, h);
        counter.activation(h.numel());
        self.fc2.count(counter, h)
    }
}

impl<M: TokenMixer> Complexity for Block<M> {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        self.norm1.count(counter, x);
        self.mixer.count(counter, x);
        self.norm2.count(counter, x);
        self.mlp.count(counter, x);
        counter.elementwise(2.0 * x.numel(), 1.0);
        x
    }
}

impl Complexity for PatchEmbed {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        let t = self.conv.count(counter, x);
        self.norm.count(counter, t)
    }
}

impl Complexity for PatchExpand {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        let y = self.expand.count(counter, x);
        counter.elementwise(y.numel(), 1.0); // the rearranging copy
        self.norm.count(counter, Shape::new(x.n, x.c / 2, 2 * x.h, 2 * x.w))
    }
}

impl<M: TokenMixer> Complexity for Stage<M> {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        let y = self.expand.count(counter, x);
        self.blocks.iter().fold(y, |y, b| b.count(counter, y))
    }
}

impl<M: TokenMixer> Complexity for Head<M> {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        let y = self.stages.iter().fold(x, |y, s| s.count(counter, y));
        let y = self.norm.count(counter, y);
        let up = counter.upsample_bilinear(y, y.h * self.upsample, y.w * self.upsample);
        self.out.count(counter, up)
    }
}

impl<M: TokenMixer> Complexity for Encoder<M> {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        let t = self.stem.count(counter, x);
        let t = self.blocks.iter().fold(t, |t, b| b.count(counter, t));
        self.norm.count(counter, t)
    }
}
