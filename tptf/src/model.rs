//! The Transporting Transformer as a [`PickPlaceModel`] (thesis §3.3, Figure 3.2), generic over
//! the token mixer: [`Tptf`] with self-attention; SpTpTf instantiates it with its spectral mixer.

use crate::blocks::{Attention, Encoder, Head, TokenMixer};
use crate::config::{AttentionConfig, BackboneConfig, TptfConfig, TptfXsConfig};
use tch::nn::{self, Module};
use tch::{Device, Tensor};
use tptf_core::decode::{argmax, argmax_each};
use tptf_core::heads::{place_from_maps, place_from_maps_batch, TransportConfig};
use tptf_core::model::{check_batch, BatchLogits, Logits, PickPlaceModel};
use tptf_core::{preprocess, CoreError};
use tptf_episode::Pixel;

/// The maps of one forward pass, before the rotate-crop-correlate step: of one observation
/// ([`TransportingTransformer::maps`]), or with a leading batch dimension `B` of a batch
/// ([`TransportingTransformer::maps_batch`]: pick `[B, 1, H, W]`, key and query `[B, C_f, ..]`).
#[derive(Debug)]
pub struct Maps {
    /// `[1, H, W]` pick logits.
    pub pick: Tensor,
    /// `[1, C_f, H + 2p, W + 2p]` key map of the padded scene.
    pub key: Tensor,
    /// `[1, C_f, H + 2p, W + 2p]` query map of the padded scene (cropped after the network).
    pub query: Tensor,
}

/// The Transporting Transformer with token mixer `M`: one encoder, three heads (`encoder`,
/// `pick`, `key`, `query` in the var store).
#[derive(Debug)]
pub struct TransportingTransformer<M> {
    vs: nn::VarStore,
    name: String,
    backbone: BackboneConfig,
    transport: TransportConfig,
    pub(crate) encoder: Encoder<M>,
    pub(crate) pick: Head<M>,
    pub(crate) key: Head<M>,
    pub(crate) query: Head<M>,
}

/// TpTf and TpTf-xs: the Transporting Transformer with multi-head self-attention.
pub type Tptf = TransportingTransformer<Attention>;

/// The config of one member of the Transporting Transformer family: its backbone, the
/// settings of its token mixer `M`, and the transport settings.
pub trait FamilyConfig<M: TokenMixer> {
    /// Stem, encoder and heads.
    fn backbone(&self) -> &BackboneConfig;
    /// The token mixer's settings.
    fn mixer(&self) -> &M::Config;
    /// Crop, rotations, interpolation, correlation.
    fn transport(&self) -> &TransportConfig;
}

impl FamilyConfig<Attention> for TptfConfig {
    fn backbone(&self) -> &BackboneConfig {
        &self.backbone
    }
    fn mixer(&self) -> &AttentionConfig {
        &self.attention
    }
    fn transport(&self) -> &TransportConfig {
        &self.transport
    }
}

impl TptfConfig {
    /// Builds TpTf with fresh weights on `device` (seeded by `tch::manual_seed`).
    pub fn build(&self, device: Device) -> Result<Tptf, CoreError> {
        self.validate()?;
        Ok(TransportingTransformer::new("tptf", self, device))
    }
}

impl TptfXsConfig {
    /// Builds TpTf-xs with fresh weights on `device` (seeded by `tch::manual_seed`).
    pub fn build(&self, device: Device) -> Result<Tptf, CoreError> {
        self.0.validate()?;
        Ok(TransportingTransformer::new("tptf-xs", &self.0, device))
    }
}

impl<M: TokenMixer> TransportingTransformer<M> {
    /// Builds the model named `name` from a validated config, with fresh weights on `device`
    /// (initialisation follows libtorch's global seed, see `tch::manual_seed`).
    pub fn new(name: &str, cfg: &impl FamilyConfig<M>, device: Device) -> Self {
        let (backbone, mixer, transport) = (cfg.backbone(), cfg.mixer(), cfg.transport());
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let (grid, padded) = (backbone.grid(), backbone.padded_grid(transport.pad()));
        let f = backbone.feature_channels;
        let encoder = Encoder::new(&root / "encoder", backbone, mixer);
        let pick = Head::new(&root / "pick", backbone, mixer, grid, 1);
        let key = Head::new(&root / "key", backbone, mixer, padded, f);
        let query = Head::new(&root / "query", backbone, mixer, padded, f);
        Self {
            vs,
            name: name.to_string(),
            backbone: *backbone,
            transport: *transport,
            encoder,
            pick,
            key,
            query,
        }
    }

    /// The backbone config.
    pub fn backbone(&self) -> &BackboneConfig {
        &self.backbone
    }

    /// The transport settings.
    pub fn transport(&self) -> &TransportConfig {
        &self.transport
    }

    /// The encoder.
    pub fn encoder(&self) -> &Encoder<M> {
        &self.encoder
    }

    /// `obs` `[6, H, W]` at the config's size, or `[B, 6, H, W]` where `batched`.
    fn check_input(&self, obs: &Tensor, batched: bool) -> Result<(), CoreError> {
        let size = obs.size();
        let (h, w) = (self.backbone.height, self.backbone.width);
        let sample = if batched { size.get(1..).unwrap_or_default() } else { &size[..] };
        if sample != [preprocess::IN_CHANNELS, h, w] || (batched && size.len() != 4) {
            return Err(CoreError::Shape {
                what: "Transporting Transformer observation",
                expected: format!(
                    "[{}6, {h}, {w}] (the size in the config)",
                    if batched { "B, " } else { "" }
                ),
                got: size,
            });
        }
        Ok(())
    }

    /// Runs the encoder once on the scene and the three heads on its tokens (thesis §3.3: "Two
    /// of these layers restructure the features into a grid, pad and reflatten them back into
    /// tokens to account for k discrete rotational bins").
    ///
    /// # Shapes
    /// `obs`: raw `[6, H, W]`; see [`Maps`].
    pub fn maps(&self, obs: &Tensor) -> Result<Maps, CoreError> {
        self.check_input(obs, false)?;
        // [6, H, W] -> [1, 6, H, W]
        let maps = self.encode(&preprocess::normalize(obs).unsqueeze(0));
        // [1, 1, H, W] -> [1, H, W]
        Ok(Maps { pick: maps.pick.squeeze_dim(0), ..maps })
    }

    /// [`TransportingTransformer::maps`] of a batch, in one pass.
    ///
    /// # Shapes
    /// `obs`: raw `[B, 6, H, W]`; returns pick `[B, 1, H, W]`, key and query
    /// `[B, C_f, H + 2p, W + 2p]`.
    pub fn maps_batch(&self, obs: &Tensor) -> Result<Maps, CoreError> {
        self.check_input(obs, true)?;
        Ok(self.encode(&preprocess::normalize(obs)))
    }

    /// The encoder and the three heads on normalised `[B, 6, H, W]` observations; the pick
    /// map `[B, 1, H, W]`.
    fn encode(&self, x: &Tensor) -> Maps {
        // [B, 6, H, W] -> [B, r, c, C]
        let tokens = self.encoder.forward(x);
        // [B, 1, H, W]
        let pick = self.pick.forward(&tokens);
        // zero tokens around the grid: [B, r, c, C] -> [B, r + 2q, c + 2q, C]
        let q = self.transport.pad() / self.backbone.patch_size;
        let padded = tokens.constant_pad_nd([0, 0, q, q, q, q]);
        let key = self.key.forward(&padded);
        let query = self.query.forward(&padded);
        Maps { pick, key, query }
    }
}

impl<M: TokenMixer> PickPlaceModel for TransportingTransformer<M> {
    fn name(&self) -> &str {
        &self.name
    }

    fn var_store(&self) -> &nn::VarStore {
        &self.vs
    }

    fn var_store_mut(&mut self) -> &mut nn::VarStore {
        &mut self.vs
    }

    fn n_rotations(&self) -> i64 {
        self.transport.n_rotations
    }

    fn forward_t(
        &self,
        obs: &Tensor,
        pick: Option<Pixel>,
        _train: bool,
    ) -> Result<Logits, CoreError> {
        let maps = self.maps(obs)?;
        let pick_pixel = pick.unwrap_or_else(|| argmax(&maps.pick).pixel);
        let place = place_from_maps(&maps.key, &maps.query, pick_pixel, &self.transport)?;
        Ok(Logits { pick: maps.pick, place, pick_pixel })
    }

    fn forward_batch_t(
        &self,
        obs: &Tensor,
        picks: Option<&[Pixel]>,
        _train: bool,
    ) -> Result<BatchLogits, CoreError> {
        check_batch(obs, picks)?;
        let maps = self.maps_batch(obs)?;
        let pick_pixels = match picks {
            Some(p) => p.to_vec(),
            None => argmax_each(&maps.pick)?.into_iter().map(|m| m.pixel).collect(),
        };
        let place = place_from_maps_batch(&maps.key, &maps.query, &pick_pixels, &self.transport)?;
        Ok(BatchLogits { pick: maps.pick, place, pick_pixels })
    }
}
