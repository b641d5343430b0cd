//! The Transporter agent's networks (docs/benchmark.md §12.5–12.7): attention ResNet43-8s (6 → 1)
//! on the observation padded to a square; key ResNet43-8s (6 → 3) on the observation padded
//! by half the crop; query ResNet43-8s (6 → 3) on the R rotated crops around the pick;
//! cross-correlation into `[R, H, W]` place logits.

use crate::resnet::{ResNet43, ResNet43Config};
use serde::{Deserialize, Serialize};
use tch::nn::{self, ModuleT};
use tch::{Device, Tensor};
use tptf_core::decode::{argmax, argmax_each};
use tptf_core::geometry::Padding;
use tptf_core::heads::{Attention, Transport, TransportConfig};
use tptf_core::model::{check_batch, BatchLogits, Logits, PickPlaceModel};
use tptf_core::{preprocess, CoreError};
use tptf_episode::Pixel;

/// Hyper-parameters of the Transporter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransporterConfig {
    /// Width of the first ResNet43-8s stage (64 in the original).
    pub base_width: i64,
    /// Output channels of the key and query networks (3 in the original).
    pub feature_channels: i64,
    /// Crop, rotations, interpolation and the implementation of the crop and correlation.
    pub transport: TransportConfig,
}

impl TransporterConfig {
    /// The original agent: width 64, 3 feature channels, crop 64, 36 rotations.
    pub fn paper() -> Self {
        Self { base_width: 64, feature_channels: 3, transport: TransportConfig::paper() }
    }

    /// The smallest config touching every code path (tests): width 8, crop 8, 4 rotations.
    pub fn tiny() -> Self {
        Self {
            base_width: 8,
            feature_channels: 3,
            transport: TransportConfig { crop_size: 8, n_rotations: 4, ..TransportConfig::paper() },
        }
    }

    /// Builds the Transporter with fresh weights on `device` (initialisation follows
    /// libtorch's global seed, see `tch::manual_seed`).
    pub fn build(&self, device: Device) -> Result<Transporter, CoreError> {
        Transporter::new(self, device)
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), CoreError> {
        self.resnet(1).validate()?;
        if self.feature_channels < 1 {
            return Err(CoreError::config("feature_channels", "must be >= 1"));
        }
        self.transport.validate("transport")?;
        if self.transport.crop_size % 8 != 0 {
            return Err(CoreError::config(
                "transport.crop_size",
                format!("ResNet43-8s needs a multiple of 8, got {}", self.transport.crop_size),
            ));
        }
        Ok(())
    }

    fn resnet(&self, out_channels: i64) -> ResNet43Config {
        ResNet43Config {
            in_channels: preprocess::IN_CHANNELS,
            out_channels,
            base_width: self.base_width,
        }
    }
}

/// The Transporter: three ResNet43-8s in one var store (`attention/net`, `transport/key`,
/// `transport/query`).
#[derive(Debug)]
pub struct Transporter {
    vs: nn::VarStore,
    cfg: TransporterConfig,
    attention: Attention<ResNet43>,
    transport: Transport<ResNet43, ResNet43>,
}

impl Transporter {
    /// Builds the model with fresh weights on `device` (initialisation follows libtorch's
    /// global seed, see `tch::manual_seed`).
    pub fn new(cfg: &TransporterConfig, device: Device) -> Result<Self, CoreError> {
        cfg.validate()?;
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let attention = Attention::new(ResNet43::new(&root / "attention" / "net", &cfg.resnet(1)));
        let f = cfg.feature_channels;
        let transport = Transport::new(
            ResNet43::new(&root / "transport" / "key", &cfg.resnet(f)),
            ResNet43::new(&root / "transport" / "query", &cfg.resnet(f)),
            cfg.transport,
        );
        Ok(Self { vs, cfg: *cfg, attention, transport })
    }

    /// The config the model was built from.
    pub fn config(&self) -> &TransporterConfig {
        &self.cfg
    }

    /// The attention (pick) head.
    pub fn attention(&self) -> &Attention<ResNet43> {
        &self.attention
    }

    /// The transport (place) head.
    pub fn transport(&self) -> &Transport<ResNet43, ResNet43> {
        &self.transport
    }

    /// ResNet43-8s halves the size three times: every padded input must divide by 8.
    /// `obs` `[6, H, W]`, or `[B, 6, H, W]` where `batched`.
    fn check_input(&self, obs: &Tensor, batched: bool) -> Result<(i64, i64), CoreError> {
        let size = obs.size();
        let bad = || CoreError::Shape {
            what: "Transporter observation",
            expected: format!(
                "[{}6, H, W] with max(H, W) and H + {p}, W + {p} divisible by 8",
                if batched { "B, " } else { "" },
                p = self.cfg.transport.crop_size
            ),
            got: size.clone(),
        };
        let ((&[6, h, w], false) | (&[_, 6, h, w], true)) = (&size[..], batched) else {
            return Err(bad());
        };
        let c = self.cfg.transport.crop_size;
        if h.max(w) % 8 != 0 || (h + c) % 8 != 0 || (w + c) % 8 != 0 {
            return Err(bad());
        }
        Ok((h, w))
    }
}

impl PickPlaceModel for Transporter {
    fn name(&self) -> &str {
        "transporter"
    }

    fn var_store(&self) -> &nn::VarStore {
        &self.vs
    }

    fn var_store_mut(&mut self) -> &mut nn::VarStore {
        &mut self.vs
    }

    fn n_rotations(&self) -> i64 {
        self.cfg.transport.n_rotations
    }

    fn forward_t(
        &self,
        obs: &Tensor,
        pick: Option<Pixel>,
        train: bool,
    ) -> Result<Logits, CoreError> {
        self.check_input(obs, false)?;
        let pick_logits = self.attention.forward_t(obs, train);
        let pick_pixel = pick.unwrap_or_else(|| argmax(&pick_logits).pixel);
        let place = self.transport.forward_t(obs, pick_pixel, train)?;
        Ok(Logits { pick: pick_logits, place, pick_pixel })
    }

    fn forward_batch_t(
        &self,
        obs: &Tensor,
        picks: Option<&[Pixel]>,
        train: bool,
    ) -> Result<BatchLogits, CoreError> {
        check_batch(obs, picks)?;
        self.check_input(obs, true)?;
        let pick = self.attention.forward_batch_t(obs, train);
        let pick_pixels = match picks {
            Some(p) => p.to_vec(),
            None => argmax_each(&pick)?.into_iter().map(|m| m.pixel).collect(),
        };
        let place = self.transport.forward_batch_t(obs, &pick_pixels, train)?;
        Ok(BatchLogits { pick, place, pick_pixels })
    }
}

/// Runs one backbone alone on a padded, normalised input (benchmarks of the parts).
pub fn run_backbone(net: &ResNet43, obs: &Tensor, pad: Padding) -> Tensor {
    net.forward_t(&preprocess::normalize(&pad.apply(obs)).unsqueeze(0), true)
}
