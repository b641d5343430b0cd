//! The blocks of the Transporting Transformer (thesis §3.3), generic over the token mixer so
//! that SpTpTf (thesis §3.4) reuses them with its spectral mixer.
//!
//! Tokens travel as channels-last grids `[B, rows, cols, C]`: the token grid is never lost, so
//! the depthwise convolution of the MLP, the grid padding of the key/query heads, the patch
//! expansion and the spectral filters act on it directly, and every tensor stays contiguous.

use crate::config::{AttentionConfig, BackboneConfig};
use tch::nn::{self, Module};
use tch::Tensor;
use tptf_core::complexity::{Complexity, ConvSpec};
use tptf_core::layers::{Conv2d, ConvInit, LayerNorm, Linear};
use tptf_core::preprocess;

/// A token grid `(rows, cols)`.
pub type Grid = (i64, i64);

/// Where an encoder block sits and how wide its MLP is: what a [`Block`], its [`Mlp`] and its
/// [`TokenMixer`] are built from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockConfig {
    /// Token width `C`.
    pub dim: i64,
    /// Hidden width of the MLP as a multiple of `dim`.
    pub mlp_ratio: i64,
    /// The token grid the block runs on.
    pub grid: Grid,
}

/// The token-mixing half of an encoder block: `[B, rows, cols, C] → [B, rows, cols, C]`.
pub trait TokenMixer: Module + Complexity + Sized {
    /// Mixer-specific settings.
    type Config: std::fmt::Debug + Clone;

    /// The mixer of `block` (its width and token grid), variables under `path`.
    fn new(path: nn::Path, cfg: &Self::Config, block: &BlockConfig) -> Self;
}

/// Vanilla multi-head self-attention (thesis eq. 3.2–3.4), `MHA(Q, K, V) = concat(h_1, …,
/// h_h) W^O`, `h_i = softmax(Q W_i^Q (K W_i^K)^T / √d_k) V W_i^V`, over all tokens of the grid.
///
/// The projections `W^Q, W^K, W^V` are one `qkv` linear layer; the products run through
/// libtorch's fused `scaled_dot_product_attention` (no `N × N` matrix is kept for backward).
#[derive(Debug)]
pub struct Attention {
    pub(crate) qkv: Linear,
    pub(crate) proj: Linear,
    pub(crate) head_dim: i64,
}

impl TokenMixer for Attention {
    type Config = AttentionConfig;

    fn new(path: nn::Path, cfg: &AttentionConfig, block: &BlockConfig) -> Self {
        let dim = block.dim;
        Self {
            qkv: Linear::new(&path / "qkv", dim, 3 * dim, true),
            proj: Linear::new(&path / "proj", dim, dim, true),
            head_dim: cfg.head_width(dim),
        }
    }
}

impl Module for Attention {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let (b, r, c, dim) = xs.size4().expect("Attention input must be [B, rows, cols, C]");
        let (n, heads) = (r * c, dim / self.head_dim);
        // [B, r, c, 3C] -> [B, N, 3, heads, d_k] -> [3, B, heads, N, d_k]
        let qkv =
            self.qkv.forward(xs).view([b, n, 3, heads, self.head_dim]).permute([2, 0, 3, 1, 4]);
        let (q, k, v) = (qkv.get(0), qkv.get(1), qkv.get(2));
        // [B, heads, N, d_k]
        let y = Tensor::scaled_dot_product_attention(
            &q,
            &k,
            &v,
            None::<Tensor>,
            0.0,
            false,
            None,
            false,
        );
        // [B, heads, N, d_k] -> [B, N, heads, d_k] -> [B, r, c, C]
        let y = y.transpose(1, 2).reshape([b, r, c, dim]);
        self.proj.forward(&y)
    }
}

/// The MLP of an encoder block with a depthwise convolution (thesis §3.3: "the MLP layer
/// incorporates depthwise convolutions to facilitate close proximity interactions across
/// channels"): `fc1 → depthwise 3×3 conv on the token grid → GELU → fc2`.
#[derive(Debug)]
pub struct Mlp {
    pub(crate) fc1: Linear,
    pub(crate) dwconv: Conv2d,
    pub(crate) fc2: Linear,
}

impl Mlp {
    /// The MLP `dim → mlp_ratio·dim → dim` of `block`, under `path`.
    pub fn new(path: nn::Path, block: &BlockConfig) -> Self {
        let (dim, hidden) = (block.dim, block.mlp_ratio * block.dim);
        let spec = ConvSpec {
            out_channels: hidden,
            kernel: 3,
            stride: 1,
            padding: 1,
            groups: hidden,
            bias: true,
        };
        Self {
            fc1: Linear::new(&path / "fc1", dim, hidden, true),
            dwconv: Conv2d::new(&path / "dwconv", hidden, spec, ConvInit::Default),
            fc2: Linear::new(&path / "fc2", hidden, dim, true),
        }
    }
}

impl Module for Mlp {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let h = self.fc1.forward(xs);
        // [B, r, c, H] -> [B, H, r, c] (a channels-last view) -> conv -> [B, r, c, H]
        let h = self.dwconv.forward(&h.permute([0, 3, 1, 2])).permute([0, 2, 3, 1]);
        self.fc2.forward(&h.gelu("none"))
    }
}

/// A pre-norm encoder block: `x + mixer(norm1(x))`, then `x + mlp(norm2(x))` (thesis §3.3:
/// "alternating layers of self-attention and multilayer perceptrons, with residual connections
/// between them").
#[derive(Debug)]
pub struct Block<M> {
    pub(crate) norm1: LayerNorm,
    pub(crate) mixer: M,
    pub(crate) norm2: LayerNorm,
    pub(crate) mlp: Mlp,
}

impl<M: TokenMixer> Block<M> {
    /// The block `cfg` with mixer settings `mixer`, under `path`.
    pub fn new(path: nn::Path, mixer: &M::Config, cfg: &BlockConfig) -> Self {
        Self {
            norm1: LayerNorm::new(&path / "norm1", cfg.dim),
            mixer: M::new(&path / "mixer", mixer, cfg),
            norm2: LayerNorm::new(&path / "norm2", cfg.dim),
            mlp: Mlp::new(&path / "mlp", cfg),
        }
    }

    /// The token mixer.
    pub fn mixer(&self) -> &M {
        &self.mixer
    }
}

impl<M: TokenMixer> Module for Block<M> {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let xs = xs + self.mixer.forward(&self.norm1.forward(xs));
        &xs + self.mlp.forward(&self.norm2.forward(&xs))
    }
}

/// The convolutional stem (thesis §3.3: "a convolutional stem that divides the input into
/// Transformer-style tokens"): a `p × p` convolution of stride `p`, then a layer norm.
#[derive(Debug)]
pub struct PatchEmbed {
    pub(crate) conv: Conv2d,
    pub(crate) norm: LayerNorm,
}

impl PatchEmbed {
    /// The stem `6 → dim` with patches of side `patch_size` of `cfg`, under `path`.
    pub fn new(path: nn::Path, cfg: &BackboneConfig) -> Self {
        let (dim, patch) = (cfg.dim, cfg.patch_size);
        let spec = ConvSpec {
            out_channels: dim,
            kernel: patch,
            stride: patch,
            padding: 0,
            groups: 1,
            bias: true,
        };
        Self {
            conv: Conv2d::new(&path / "conv", preprocess::IN_CHANNELS, spec, ConvInit::Default),
            norm: LayerNorm::new(&path / "norm", dim),
        }
    }
}

impl Module for PatchEmbed {
    fn forward(&self, xs: &Tensor) -> Tensor {
        // [B, 6, H, W] -> [B, C, H/p, W/p] -> [B, H/p, W/p, C]
        let t = self.conv.forward(xs).permute([0, 2, 3, 1]).contiguous();
        self.norm.forward(&t)
    }
}

/// Patch expansion (thesis §3.3: the upsampling encoder layers "iteratively expand patches while
/// reducing embedding dimensionality"): a linear layer `C → 2C` whose output is rearranged into
/// 2×2 tokens of width `C/2`, then a layer norm. Four times the tokens, half the width.
#[derive(Debug)]
pub struct PatchExpand {
    pub(crate) expand: Linear,
    pub(crate) norm: LayerNorm,
}

impl PatchExpand {
    /// The expansion of width-`dim` tokens under `path`.
    pub fn new(path: nn::Path, dim: i64) -> Self {
        Self {
            expand: Linear::new(&path / "expand", dim, 2 * dim, false),
            norm: LayerNorm::new(&path / "norm", dim / 2),
        }
    }
}

impl Module for PatchExpand {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let (b, r, c, dim) = xs.size4().expect("PatchExpand input must be [B, rows, cols, C]");
        let y = self.expand.forward(xs);
        // [B, r, c, 2C] -> [B, r, c, 2, 2, C/2] -> [B, r, 2, c, 2, C/2] -> [B, 2r, 2c, C/2]
        let y = y.view([b, r, c, 2, 2, dim / 2]).permute([0, 1, 3, 2, 4, 5]).reshape([
            b,
            2 * r,
            2 * c,
            dim / 2,
        ]);
        self.norm.forward(&y)
    }
}

/// One head stage: a patch expansion, then encoder blocks at the new width.
#[derive(Debug)]
pub struct Stage<M> {
    pub(crate) expand: PatchExpand,
    pub(crate) blocks: Vec<Block<M>>,
}

impl<M: TokenMixer> Stage<M> {
    /// A stage taking width-`dim` tokens on `grid` to width `dim/2` on `2·grid`, with
    /// `blocks` encoder blocks after the expansion.
    pub fn new(
        path: nn::Path,
        cfg: &BackboneConfig,
        mixer: &M::Config,
        dim: i64,
        grid: Grid,
        blocks: i64,
    ) -> Self {
        let block = BlockConfig {
            dim: dim / 2,
            mlp_ratio: cfg.head_mlp_ratio,
            grid: (2 * grid.0, 2 * grid.1),
        };
        let blocks = (0..blocks).map(|i| Block::new(&path / "blocks" / i, mixer, &block)).collect();
        Self { expand: PatchExpand::new(&path / "expand", dim), blocks }
    }
}

impl<M: TokenMixer> Module for Stage<M> {
    fn forward(&self, xs: &Tensor) -> Tensor {
        self.blocks.iter().fold(self.expand.forward(xs), |x, b| b.forward(&x))
    }
}

/// One of the three smaller heads (pick, key, query): patch-expansion stages, a layer norm, then
/// "bilinear upsampling followed by a linear layer" (thesis §3.3) to `out` channels per pixel.
///
/// # Shapes
/// `[B, rows, cols, C]` → `[B, out, rows·p, cols·p]`, `p` the patch size.
#[derive(Debug)]
pub struct Head<M> {
    pub(crate) stages: Vec<Stage<M>>,
    pub(crate) norm: LayerNorm,
    pub(crate) out: Linear,
    pub(crate) upsample: i64,
}

impl<M: TokenMixer> Head<M> {
    /// A head on a `grid` of encoder tokens with `out` output channels.
    pub fn new(
        path: nn::Path,
        cfg: &BackboneConfig,
        mixer: &M::Config,
        grid: Grid,
        out: i64,
    ) -> Self {
        let stages = (0..cfg.head_stages)
            .map(|s| {
                let g = (grid.0 << s, grid.1 << s);
                Stage::new(
                    &path / "stages" / s,
                    cfg,
                    mixer,
                    cfg.stage_dim(s),
                    g,
                    cfg.blocks_at_stage(s),
                )
            })
            .collect();
        let last = cfg.stage_dim(cfg.head_stages);
        Self {
            stages,
            norm: LayerNorm::new(&path / "norm", last),
            out: Linear::new(&path / "out", last, out, true),
            upsample: cfg.upsample_factor(),
        }
    }
}

impl<M: TokenMixer> Module for Head<M> {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let y = self.stages.iter().fold(xs.shallow_clone(), |x, s| s.forward(&x));
        let y = self.norm.forward(&y);
        let (_, r, c, _) = y.size4().expect("Head tokens must be [B, rows, cols, C]");
        let (h, w) = (r * self.upsample, c * self.upsample);
        // [B, r, c, C] -> [B, C, r, c] (channels-last view) -> [B, C, h, w] -> [B, h, w, C]
        let up = y
            .permute([0, 3, 1, 2])
            .upsample_bilinear2d([h, w], false, None, None)
            .permute([0, 2, 3, 1]);
        // [B, h, w, out] -> [B, out, h, w]
        self.out.forward(&up).permute([0, 3, 1, 2]).contiguous()
    }
}

/// The single encoder (thesis §3.3: "A single transformer encoder processes a single scene
/// copy to produce dense features"): stem, pre-norm blocks, a final layer norm.
///
/// # Shapes
/// `[B, 6, H, W]` (normalised) → `[B, H/p, W/p, C]`.
#[derive(Debug)]
pub struct Encoder<M> {
    pub(crate) stem: PatchEmbed,
    pub(crate) blocks: Vec<Block<M>>,
    pub(crate) norm: LayerNorm,
}

impl<M: TokenMixer> Encoder<M> {
    /// The encoder of `cfg` under `path`.
    pub fn new(path: nn::Path, cfg: &BackboneConfig, mixer: &M::Config) -> Self {
        let block = BlockConfig { dim: cfg.dim, mlp_ratio: cfg.mlp_ratio, grid: cfg.grid() };
        let blocks =
            (0..cfg.depth).map(|i| Block::new(&path / "blocks" / i, mixer, &block)).collect();
        Self {
            stem: PatchEmbed::new(&path / "stem", cfg),
            blocks,
            norm: LayerNorm::new(&path / "norm", cfg.dim),
        }
    }

    /// The encoder blocks.
    pub fn blocks(&self) -> &[Block<M>] {
        &self.blocks
    }
}

impl<M: TokenMixer> Module for Encoder<M> {
    fn forward(&self, xs: &Tensor) -> Tensor {
        let t = self.blocks.iter().fold(self.stem.forward(xs), |t, b| b.forward(&t));
        self.norm.forward(&t)
    }
}
