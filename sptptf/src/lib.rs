//! The Spectral Transporting Transformer (SpTpTf, thesis §3.4, Figure 3.3).
//!
//! "The Spectral Transporting Transformer (SpTpTf) extends the TpTf architecture by altering the
//! token-mixing mechanism employed in its encoder blocks": [`Sptptf`] is the `tptf` crate's
//! [`tptf::TransportingTransformer`] instantiated with [`SpectralMixer`], so the stem, the
//! pre-norm blocks with their depthwise-convolution MLPs, the patch-expansion heads, the grid
//! padding, the crops after the network, the FFT correlation, the losses and the decoding are
//! TpTf's, unchanged.
//!
//! The mixer implements eq. 3.8–3.10: "performing discrete Fourier transforms (DFTs) along both
//! the feature and the spatial-grid (sequence) dimensions ... multiplied element-wise (Hadamard
//! product) with learnable complex-valued filter weights, and the result is transformed back to
//! the spatial domain via inverse DFTs" (see [`mixer`]). It costs `O(N log N)` per block, where
//! attention costs `O(N²)`.
//!
//! # Hyper-parameters, and why
//!
//! [`SptptfConfig::paper`] is TpTf-xs (`tptf::TptfConfig::paper_xs`: patch 8, width 384, 4
//! encoder blocks of MLP ratio 5, heads of one patch expansion and one block of MLP ratio 2)
//! with every attention mixer replaced. Under the thesis convention the attention projections'
//! MACs disappear (10.42 → 7.12 GMACs; Table 4.3: 7.12), and so do their 2.8M parameters,
//! while the filters, one complex value per (row, column, feature) of each block's token grid,
//! add 7.8M, of which 4.1M sit in the key and query heads' padded 96×56 grids (10.30M → 15.30M;
//! Table 4.3: 15.12M). FFTs and complex products are not counted by that convention; the true
//! per-step count includes them.
//!
//! Like TpTf's presets, the place logits are divided by `√(C · c²)`, a choice the thesis does
//! not state (the `tptf` crate docs give the reason; `results/diagnosis/summary.md` the runs
//! with and without it).
#![deny(missing_docs)]

pub mod config;
mod count;
pub mod mixer;

pub use config::{Sptptf, SptptfConfig};
pub use mixer::{SpectralConfig, SpectralMixer};
