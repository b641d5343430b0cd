//! The FLOP/MAC accounting of the shared layers and heads (thesis Table 4.3;
//! docs/complexity.md), kept apart so that the layer and head files read as models. The
//! conventions and the counter are [`crate::complexity`]'s.

use crate::complexity::{Complexity, Convention, Counter, Counts, Shape};
use crate::correlate::CorrelationMethod;
use crate::heads::{Attention, Backbone, Transport, TransportConfig};
use crate::layers::{Conv2d, LayerNorm, Linear};
use crate::preprocess;

impl<B: Backbone> Attention<B> {
    /// Forward cost on a `h × w` observation. The thesis convention runs the backbone on the
    /// unpadded observation; the true count on the padded square one.
    pub fn count(&self, counter: &mut Counter, h: i64, w: i64) {
        let x = match counter.convention() {
            Convention::Thesis => Shape::new(1, preprocess::IN_CHANNELS, h, w),
            Convention::TrueStep => {
                let s = h.max(w);
                counter.elementwise((preprocess::IN_CHANNELS * s * s) as f64, 2.0);
                Shape::new(1, preprocess::IN_CHANNELS, s, s)
            }
        };
        self.net.count(counter, x);
    }
}

impl<K: Backbone, Q: Backbone> Transport<K, Q> {
    /// Forward cost on a `h × w` observation. The thesis convention runs key and query once
    /// each on the unpadded observation; the true count adds the padding, the R crops and the
    /// correlation as computed.
    pub fn count(&self, counter: &mut Counter, h: i64, w: i64) {
        let cin = preprocess::IN_CHANNELS;
        match counter.convention() {
            Convention::Thesis => {
                self.key.count(counter, Shape::new(1, cin, h, w));
                self.query.count(counter, Shape::new(1, cin, h, w));
            }
            Convention::TrueStep => {
                let (p, c, r) = (self.cfg.pad(), self.cfg.crop_size, self.cfg.n_rotations);
                let (hp, wp) = (h + 2 * p, w + 2 * p);
                counter.elementwise((cin * hp * wp) as f64, 2.0);
                let kf = self.key.count(counter, Shape::new(1, cin, hp, wp));
                let qf = self.query.count(counter, Shape::new(r, cin, c, c));
                count_correlation(counter, self.cfg.correlation, kf, qf.n, c + 1);
            }
        }
    }
}

/// Counts [`crate::heads::place_from_maps`] on a `key` feature map of the padded scene (the rotated crops
/// are lookups and are not counted, as in [`Transport::count`]).
pub fn count_place_from_maps(counter: &mut Counter, cfg: &TransportConfig, key: Shape) {
    count_correlation(counter, cfg.correlation, key, cfg.n_rotations, cfg.crop_size + 1);
}

/// Counts [`crate::correlate::correlate`] of a `key` feature map with `r` kernels of side `k`.
pub fn count_correlation(
    counter: &mut Counter,
    method: CorrelationMethod,
    key: Shape,
    r: i64,
    k: i64,
) {
    let (oh, ow) = (key.h - k + 1, key.w - k + 1);
    match method {
        CorrelationMethod::Conv => {
            let macs = (r * oh * ow * key.c * k * k) as f64;
            counter.add(Counts { macs, flops: 2.0 * macs });
        }
        CorrelationMethod::Fft => {
            let points = (key.h * key.w) as f64;
            let bins = (key.h * (key.w / 2 + 1)) as f64;
            // rfft2 of the key channels and of every kernel channel, irfft2 of every output.
            counter.fft((key.c + r * key.c + r) as f64, points, true);
            counter.complex_macs(r as f64 * key.c as f64 * bins);
        }
    }
}

impl Complexity for Conv2d {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        counter.conv2d(x, self.spec)
    }
}

impl Complexity for Linear {
    /// `x` is a channels-last token grid: `x.c` features on each of `x.n · x.h · x.w` tokens.
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        counter.linear(x.n * x.h * x.w, self.in_features, self.out_features, self.bias);
        Shape { c: self.out_features, ..x }
    }
}

impl Complexity for LayerNorm {
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        counter.elementwise(x.numel(), 5.0);
        x
    }
}
