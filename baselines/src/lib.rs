//! The Transporter Networks baseline (Zeng et al., CoRL 2020) as the thesis compares against
//! it (thesis §2.3 and Table 4.3; docs/benchmark.md §12).
//!
//! * [`resnet`]: the ResNet43-8s hourglass FCN (no batch normalisation, Glorot init).
//! * [`transporter`]: attention (6 → 1), key (6 → 3) and query (6 → 3) ResNet43-8s on the
//!   shared [`tptf_core::heads`], 36 rotations, crop 64; 29.50M parameters.
//! * `count`: their FLOP/MAC accounting (thesis Table 4.3).
#![deny(missing_docs)]

mod count;
pub mod resnet;
pub mod transporter;

pub use resnet::{ResNet43, ResNet43Config};
pub use transporter::{Transporter, TransporterConfig};
