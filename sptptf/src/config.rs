//! Hyper-parameters of SpTpTf (thesis §3.4; the thesis publishes none, see the crate docs).

use crate::mixer::{SpectralConfig, SpectralMixer};
use serde::{Deserialize, Serialize};
use tch::Device;
use tptf::config::tiny_backbone;
use tptf::{BackboneConfig, FamilyConfig, TptfConfig, TransportingTransformer};
use tptf_core::heads::TransportConfig;
use tptf_core::CoreError;

/// SpTpTf: the Transporting Transformer with spectral mixers.
pub type Sptptf = TransportingTransformer<SpectralMixer>;

/// SpTpTf (thesis §3.4): TpTf's backbone, spectral mixers, transport settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SptptfConfig {
    /// Stem, encoder and heads (TpTf's).
    pub backbone: BackboneConfig,
    /// The spectral filters.
    pub spectral: SpectralConfig,
    /// Crop, rotations, interpolation, correlation.
    pub transport: TransportConfig,
}

impl SptptfConfig {
    /// SpTpTf at the Ravens input: exactly TpTf-xs ([`TptfConfig::paper_xs`], width 384) with
    /// every attention mixer replaced by a spectral mixer. 15.32M parameters, 7.12 GMACs
    /// (thesis: 15.12M, 7.12G).
    pub fn paper() -> Self {
        let xs = TptfConfig::paper_xs();
        Self { backbone: xs.backbone, spectral: SpectralConfig::default(), transport: xs.transport }
    }

    /// The smallest config touching every code path (tests): TpTf's tiny backbone.
    pub fn tiny() -> Self {
        Self {
            backbone: tiny_backbone(),
            spectral: SpectralConfig::default(),
            transport: TransportConfig { crop_size: 8, n_rotations: 4, ..TransportConfig::paper() },
        }
    }

    /// Checks the ranges and the grid divisibility.
    pub fn validate(&self) -> Result<(), CoreError> {
        self.transport.validate("transport")?;
        self.backbone.validate("backbone", self.transport.pad())?;
        if !(self.spectral.init_std > 0.0 && self.spectral.init_std.is_finite()) {
            return Err(CoreError::config(
                "spectral.init_std",
                format!("must be positive, got {}", self.spectral.init_std),
            ));
        }
        Ok(())
    }

    /// Builds SpTpTf with fresh weights on `device` (seeded by `tch::manual_seed`).
    pub fn build(&self, device: Device) -> Result<Sptptf, CoreError> {
        self.validate()?;
        Ok(Sptptf::new("sptptf", self, device))
    }
}

impl FamilyConfig<SpectralMixer> for SptptfConfig {
    fn backbone(&self) -> &BackboneConfig {
        &self.backbone
    }
    fn mixer(&self) -> &SpectralConfig {
        &self.spectral
    }
    fn transport(&self) -> &TransportConfig {
        &self.transport
    }
}
