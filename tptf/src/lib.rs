//! The Transporting Transformer (TpTf) and its compact variant TpTf-xs (thesis §3.3,
//! Figure 3.2), on the shared transport machinery of [`tptf_core`].
//!
//! # Architecture, block by block
//!
//! | block | thesis §3.3 | here |
//! |---|---|---|
//! | stem | "a convolutional stem that divides the input into Transformer-style tokens" | [`blocks::PatchEmbed`]: `p × p` conv of stride `p` on the normalised `[6, H, W]` observation, then LayerNorm |
//! | encoder | "alternating layers of self-attention and multilayer perceptrons, with residual connections between them, following the conventional architecture of a Transformer encoder" | [`blocks::Encoder`] of pre-norm [`blocks::Block`]s: `x + mixer(LN(x))`, `x + mlp(LN(x))`, final LN |
//! | mixer | "the attention layer employs vanilla self-attention" (eq. 3.2–3.4) | [`blocks::Attention`]: multi-head scaled dot-product attention over all tokens |
//! | MLP | "the MLP layer incorporates depthwise convolutions to facilitate close proximity interactions across channels" | [`blocks::Mlp`]: `fc1 → 3×3 depthwise conv on the token grid → GELU → fc2`; it also gives the tokens their position (no position embedding, so no table tied to one grid) |
//! | one encoder pass | "A single transformer encoder processes a single scene copy to produce dense features" | [`TransportingTransformer::maps`] runs the encoder once on the unpadded scene |
//! | heads | "three smaller upsampling encoder layers with patch expansion ... iteratively expand patches while reducing embedding dimensionality" | three [`blocks::Head`]s (`pick`, `key`, `query`), each of [`blocks::Stage`]s = [`blocks::PatchExpand`] (linear `C → 2C`, rearranged into 2×2 tokens of width `C/2`) + blocks |
//! | grid padding | "Two of these layers restructure the features into a grid, pad and reflatten them back into tokens to account for k discrete rotational bins" | the key and query heads take the token grid zero-padded by `pad / p` tokens per side (the transport padding, 32 px) |
//! | output | "This process culminates in bilinear upsampling followed by a linear layer" | LN, bilinear upsampling (half-pixel centres) to pixels, linear to 1 (pick) or 3 (key, query) channels |
//! | crops | "one of the padded action-value maps is rotated according to discrete rotation bins and partially cropped around the pick coordinates, after the pick coordinates are computed as the argument that maximizes the pick action-value map" | [`tptf_core::heads::place_from_maps`]: the query map is cropped (64 × 64, 36 rotations) with the shared [`tptf_core::geometry::rotated_crops`] around the expert pick (training) or the pick argmax (acting) |
//! | correlation | "This cropped map is then correlated with the full padded action-value map through cross-correlation" | the shared [`tptf_core::correlate::correlate`] (FFT) into `[36, H, W]` place logits |
//! | losses, decoding | "The TpTf adheres to the rules defined by the Transporter Network" | the shared [`tptf_core::loss`], [`tptf_core::train`] and [`tptf_core::decode`], unchanged |
//!
//! The blocks are generic over [`blocks::TokenMixer`], so SpTpTf (the `sptptf` crate) reuses
//! every one of them with its spectral mixer.
//!
//! # Hyper-parameters, and why
//!
//! The thesis publishes none; [`TptfConfig::paper`] and [`TptfConfig::paper_xs`] were chosen
//! so that, under the thesis's counting convention (each network run once on the unpadded
//! 320×160 observation; only weights × tokens counted, see [`tptf_core::complexity`]), the
//! parameters and forward MACs land on Table 4.3, and so that a real training step is cheap:
//!
//! | | TpTf | TpTf-xs | SpTpTf |
//! |---|---|---|---|
//! | patch, width, encoder depth × MLP ratio | 8, 576, 4 × 5 | 8, 384, 4 × 5 | 8, 384, 4 × 5 |
//! | heads: stages × (expansion + blocks × MLP ratio) | 1 × (1 + 1 × 2) | same | same |
//! | params (Table 4.3) | 22.96M (23.05M) | 10.30M (10.41M) | 15.30M (15.12M) |
//! | forward GMACs, thesis convention (Table 4.3) | 23.24 (23.33) | 10.42 (10.50) | 7.12 (7.12) |
//!
//! * **TpTf-xs is TpTf at 2/3 of the width** ("the same with a smaller embedding"): every
//!   configuration family that fits both rows has that ratio.
//! * **SpTpTf is exactly TpTf-xs with attention replaced** (thesis §3.4: it "extends the TpTf
//!   architecture by altering the token-mixing mechanism"): dropping the attention projections
//!   takes 10.42 GMACs to 7.12, and the complex filters over the token grids add the
//!   parameters that take 10.30M to 15.30M. A full-width TpTf with attention swapped out would
//!   leave 12–17 GMACs.
//! * **Patch 8 and a single head stage keep attention affordable.** Counted MACs do not see the
//!   attention products `q kᵀ` and `attn v`; the thesis warns that attention "as tokens grow to
//!   resemble the final output map shape" costs quadratically. The encoder attends over 800
//!   tokens, the head stages over 3,200 (pick) and 5,376 (padded key/query) tokens; the final
//!   4× is bilinear. Three head stages at patch 16 (12,800 tokens in the last stage) fit the
//!   counts too but train 2.5× slower than the Transporter on a CPU. The true per-step count
//!   (attention products, padded key/query grids, FFT correlation) is 69 GMACs against the
//!   Transporter's 152.
//! * **The crops come after the network**: the query head runs once on the padded grid and its
//!   map is cropped, instead of running a network on 36 crops; the correlation uses the shared
//!   FFT path, and every map reaching it is contiguous.
//! * Attention heads of width 48 divide every stage width (576, 288, 384, 192).
//!
//! # A choice the thesis does not state: the scale of the place logits
//!
//! Each place logit is a correlation, a sum of `d = C · c²` products of key and query features
//! (3 channels, a 64 × 64 crop: `d` = 12 288). The Transporter's ResNets start with small,
//! rough features; the heads here end in a LayerNorm and a linear layer, so their maps start at
//! unit scale and smooth, and the raw sums reach the thousands: the softmax over the place
//! logits is all but one-hot from the first step, and the place loss swings by hundreds from one
//! iteration to the next (SpTpTf at the paper size: 3 506 at the first iteration). The presets of
//! all three models (TpTf, TpTf-xs, SpTpTf) therefore divide the correlation by `√d`, as
//! attention divides `q · kᵀ` by `√d_k` (`transport.logit_scale: inv-sqrt-d`,
//! [`tptf_core::heads::LogitScale`]); the Transporter keeps the original's raw correlation.
//! The choice was made on held-out train-split episodes (`tptf probe`), never on test seeds:
//! `results/diagnosis/summary.md` has the runs with and without it.
#![deny(missing_docs)]

pub mod blocks;
pub mod config;
mod count;
pub mod model;

pub use config::{AttentionConfig, BackboneConfig, TptfConfig, TptfXsConfig};
pub use model::{FamilyConfig, Maps, Tptf, TransportingTransformer};
