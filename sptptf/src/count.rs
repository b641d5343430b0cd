//! FLOP and MAC accounting of the spectral mixer (thesis Table 4.3; docs/complexity.md §3),
//! kept apart so that the model files read as models.

use crate::mixer::SpectralMixer;
use tptf_core::complexity::{Complexity, Counter, Shape};

impl Complexity for SpectralMixer {
    /// Nothing under the thesis convention (it does not count FFTs or complex products); the
    /// true count has one real-input forward transform, the complex products, and one complex
    /// inverse transform per sample.
    fn count(&self, counter: &mut Counter, x: Shape) -> Shape {
        let points = (x.h * x.w * x.c) as f64;
        counter.fft(x.n as f64, points, true);
        counter.complex_macs(x.n as f64 * points);
        counter.fft(x.n as f64, points, false);
        counter.elementwise(x.numel(), 1.0); // taking the real part
        x
    }
}
