//! The spectral mixer of SpTpTf (thesis §3.4, equations 3.8–3.10):
//!
//! ```text
//! X = F_seq(F_feature(x))          (3.8)
//! z = X ⊙ H                        (3.9)
//! y = F_feature⁻¹(F_seq⁻¹(z))      (3.10)
//! ```
//!
//! `x` is a block's `[B, rows, cols, C]` token grid; `F_seq` is the 2-D DFT over the token grid
//! (rows, cols) and `F_feature` the DFT over the `C` features (eq. 3.5 and 3.7, unnormalised
//! forward, `1/N` inverse). The multidimensional DFT is separable, so the three 1-D transforms
//! run as one `fftn` over dims (1, 2, 3), and their inverses as one `ifftn`. `H` is a learnable
//! complex tensor `[rows, cols, C]` (one filter per frequency, stored as `filter`
//! `[rows, cols, C, 2]` = real and imaginary parts), shared over the batch. The output is
//! real: `y = Re(ifftn(X ⊙ H))` ("y is the real-valued output obtained after the inverse
//! transforms").
//!
//! The filters are sized for the token grid the block runs on, so the model is built for one
//! observation size (the config's `height` × `width`).

use serde::{Deserialize, Serialize};
use tch::nn::{self, Module};
use tch::Tensor;
use tptf::blocks::{BlockConfig, TokenMixer};

/// Settings of the spectral mixer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpectralConfig {
    /// Standard deviation of the normal initialisation of the real and imaginary filter parts
    /// (0.02, as GFNet's global filters).
    pub init_std: f64,
}

impl Default for SpectralConfig {
    fn default() -> Self {
        Self { init_std: 0.02 }
    }
}

/// Learnable complex filters in the joint frequency domain of the token grid and the features.
#[derive(Debug)]
pub struct SpectralMixer {
    filter: Tensor,
}

impl SpectralMixer {
    /// The filter `H` as a complex `[rows, cols, C]` view of the `filter` variable.
    pub fn filter(&self) -> Tensor {
        self.filter.view_as_complex()
    }
}

impl TokenMixer for SpectralMixer {
    type Config = SpectralConfig;

    fn new(path: nn::Path, cfg: &SpectralConfig, block: &BlockConfig) -> Self {
        let (dim, grid) = (block.dim, block.grid);
        let init = nn::Init::Randn { mean: 0.0, stdev: cfg.init_std };
        Self { filter: path.var("filter", &[grid.0, grid.1, dim, 2], init) }
    }
}

impl Module for SpectralMixer {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let dims = [1i64, 2, 3];
        // eq. 3.8: [B, r, c, C] real -> [B, r, c, C] complex (the FFT always in fp32)
        let spectrum =
            tptf_core::precision::full(xs).fft_fftn(None::<&[i64]>, dims.as_slice(), "backward");
        // eq. 3.9: Hadamard product with H [r, c, C], broadcast over the batch
        let z = spectrum * self.filter();
        // eq. 3.10: [B, r, c, C] complex -> real part [B, r, c, C]
        z.fft_ifftn(None::<&[i64]>, dims.as_slice(), "backward").real()
    }
}
