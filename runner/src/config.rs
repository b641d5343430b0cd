//! Model configs: a tagged enum over the model kinds, read from YAML and validated.

use crate::error::{Context, Result};
use serde::{Deserialize, Serialize};
use sptptf::SptptfConfig;
use std::path::{Path, PathBuf};
use tch::Device;
use tptf::{TptfConfig, TptfXsConfig};
use tptf_baselines::TransporterConfig;
use tptf_core::model::PickPlaceModel;

/// Every model the project can build, tagged by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum ModelConfig {
    /// The Transporter Networks baseline.
    Transporter(TransporterConfig),
    /// The Transporting Transformer (thesis §3.3).
    Tptf(TptfConfig),
    /// TpTf with a smaller embedding (same schema as `tptf`).
    TptfXs(TptfXsConfig),
    /// The Spectral Transporting Transformer (thesis §3.4).
    Sptptf(SptptfConfig),
}

/// The model names `tptf complexity` knows, in Table 4.3's order of `configs/models/`.
pub const MODEL_NAMES: &[&str] = &["tptf", "tptf-xs", "sptptf", "transporter"];

impl ModelConfig {
    /// The model's short name.
    pub fn name(&self) -> &'static str {
        match self {
            ModelConfig::Transporter(_) => "transporter",
            ModelConfig::Tptf(_) => "tptf",
            ModelConfig::TptfXs(_) => "tptf-xs",
            ModelConfig::Sptptf(_) => "sptptf",
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        match self {
            ModelConfig::Transporter(c) => c.validate()?,
            ModelConfig::Tptf(c) => c.validate()?,
            ModelConfig::TptfXs(c) => c.validate()?,
            ModelConfig::Sptptf(c) => c.validate()?,
        }
        Ok(())
    }

    /// Builds the model with fresh weights (each kind's config builds its own model; the
    /// initialisation follows libtorch's global seed).
    pub fn build(&self, device: Device) -> Result<Box<dyn PickPlaceModel>> {
        Ok(match self {
            ModelConfig::Transporter(c) => Box::new(c.build(device)?),
            ModelConfig::Tptf(c) => Box::new(c.build(device)?),
            ModelConfig::TptfXs(c) => Box::new(c.build(device)?),
            ModelConfig::Sptptf(c) => Box::new(c.build(device)?),
        })
    }

    /// Parses and validates a YAML model config.
    pub fn from_yaml_file(path: &Path) -> Result<Self> {
        read_yaml(path, Self::validate)
    }

    /// `configs/models/<name>.yaml` under `config_dir`.
    pub fn path_for(config_dir: &Path, name: &str) -> PathBuf {
        config_dir.join("models").join(format!("{name}.yaml"))
    }
}

/// Reads a YAML file into `T` and checks it with `validate`; errors name the file (and, from
/// serde or `validate`, the field).
pub fn read_yaml<T: serde::de::DeserializeOwned>(
    path: &Path,
    validate: impl FnOnce(&T) -> Result<()>,
) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let cfg: T =
        serde_yaml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    validate(&cfg).with_context(|| format!("validating {}", path.display()))?;
    Ok(cfg)
}
