//! Mixed precision: the dtype the countable layers ([`crate::layers`]) compute in.
//!
//! The thesis trains in fp32 (§4.1). Under [`Precision::Bf16`] every [`crate::layers::Conv2d`]
//! and [`crate::layers::Linear`] casts its input and its weights to bfloat16 for the product,
//! while layer norms, softmaxes, FFTs and the losses run in fp32: the rule of PyTorch's CPU
//! autocast, which `tch` does not expose. The weights themselves stay fp32 in the var store
//! (the cast is an autograd op, so their gradients arrive in fp32) and Adam's moments stay
//! fp32 ([`crate::optim`]): fp32 master weights, so a checkpoint is the same file in either
//! precision and a bf16 run resumes or evaluates in fp32 and back.
//!
//! The precision is a per-thread setting, entered with [`autocast`] around a forward pass
//! (the backward pass replays the casts the forward recorded). Under [`Precision::Fp32`]
//! nothing is cast, so an fp32 step is bit-identical to one without any guard.

use std::cell::Cell;
use tch::{Kind, Tensor};

/// The dtype of the layers' products.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// Everything in fp32 (the thesis's setting).
    #[default]
    Fp32,
    /// Convolutions and linear layers in bfloat16 over fp32 master weights.
    Bf16,
}

impl Precision {
    /// The tensor kind of the layers' products.
    pub fn kind(self) -> Kind {
        match self {
            Precision::Fp32 => Kind::Float,
            Precision::Bf16 => Kind::BFloat16,
        }
    }

    /// `fp32` or `bf16`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::Fp32 => "fp32",
            Precision::Bf16 => "bf16",
        }
    }
}

thread_local! {
    static CURRENT: Cell<Precision> = const { Cell::new(Precision::Fp32) };
}

/// Restores the previous precision of its thread when dropped ([`autocast`]).
#[derive(Debug)]
#[must_use = "the precision is reset when the guard is dropped"]
pub struct AutocastGuard {
    previous: Precision,
}

impl Drop for AutocastGuard {
    fn drop(&mut self) {
        CURRENT.with(|c| c.set(self.previous));
    }
}

/// Computes this thread's layers in `precision` until the guard is dropped.
pub fn autocast(precision: Precision) -> AutocastGuard {
    AutocastGuard { previous: CURRENT.with(|c| c.replace(precision)) }
}

/// This thread's precision.
pub fn current() -> Precision {
    CURRENT.with(Cell::get)
}

/// `x` in the current precision's kind for a layer's product: unchanged under fp32 (whatever
/// its kind, f64 included) and for tensors that are not floating-point.
pub fn cast(x: &Tensor) -> Tensor {
    let precision = current();
    let kind = precision.kind();
    if precision == Precision::Fp32 || x.kind() == kind || !x.is_floating_point() {
        x.shallow_clone()
    } else {
        x.to_kind(kind)
    }
}

/// `x` widened to fp32 where it is a half-precision tensor (bf16, fp16): the inputs of the
/// operations autocast keeps in full precision (layer norm, FFT, the correlation). Any other
/// kind (fp32, f64) is unchanged.
pub fn full(x: &Tensor) -> Tensor {
    if matches!(x.kind(), Kind::BFloat16 | Kind::Half) {
        x.to_kind(Kind::Float)
    } else {
        x.shallow_clone()
    }
}
