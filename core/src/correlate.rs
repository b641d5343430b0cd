//! Cross-correlation of the place (transport) module (docs/benchmark.md §12.6, thesis §3.2).
//!
//! The rotated query crops act as the output channels of one convolution filter applied to the
//! padded key features with "valid" padding and no kernel flip. The direct form runs
//! `conv2d`; the FFT form computes the same values as a circular correlation of zero-padded
//! spectra, `irfft2(rfft2(key) · conj(rfft2(kernel)))`, which is exact for every valid output
//! position because `i + u < H_key` there (no wrap-around). Its backward pass is much cheaper
//! than `conv2d`'s for 65×65 kernels.

use crate::precision;
use crate::CoreError;
use tch::Tensor;

/// How [`correlate`] is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CorrelationMethod {
    /// Through the 2-D real FFT (fast).
    #[default]
    Fft,
    /// Direct `conv2d` (the original agent's way).
    Conv,
}

/// Valid cross-correlation of `key` with each of `kernels`.
///
/// `out[0, r, i, j] = Σ_c Σ_u Σ_v key[0, c, i + u, j + v] · kernels[r, c, u, v]`.
///
/// # Shapes
/// `key`: `[1, C, H, W]`; `kernels`: `[R, C, kh, kw]`; returns `[1, R, H − kh + 1, W − kw + 1]`.
pub fn correlate(
    key: &Tensor,
    kernels: &Tensor,
    method: CorrelationMethod,
) -> Result<Tensor, CoreError> {
    let ks = key.size();
    let ws = kernels.size();
    let (&[1, c, h, w], &[_r, c2, kh, kw]) = (&ks[..], &ws[..]) else {
        return Err(CoreError::Shape {
            what: "correlate(key, kernels)",
            expected: "key [1, C, H, W] and kernels [R, C, kh, kw]".into(),
            got: [ks, ws].concat(),
        });
    };
    if c != c2 || kh > h || kw > w {
        return Err(CoreError::Shape {
            what: "correlate(key, kernels)",
            expected: format!("kernels [R, {c}, <= {h}, <= {w}]"),
            got: ws,
        });
    }
    let (oh, ow) = (h - kh + 1, w - kw + 1);
    Ok(match method {
        CorrelationMethod::Conv => {
            // A non-contiguous key makes conv2d's backward pass ~60x slower on CPU.
            // In fp32 under any precision: these are the place logits, whose raw sums reach the
            // hundreds, where bf16's 8 significant bits would round them by whole units.
            let (key, kernels) = (precision::full(key), precision::full(kernels));
            key.contiguous().conv2d::<Tensor>(&kernels.contiguous(), None, 1, 0, 1, 1)
        }
        CorrelationMethod::Fft => {
            // [1, C, H, W/2+1] and [R, C, H, W/2+1] complex spectra (kernels zero-padded to H×W)
            let (key, kernels) = (precision::full(key), precision::full(kernels));
            let kf = key.fft_rfft2(Some([h, w].as_slice()), [-2, -1], "backward");
            let wf = kernels.fft_rfft2(Some([h, w].as_slice()), [-2, -1], "backward");
            // Σ_c K_c · conj(W_rc): [R, C, H, W/2+1] -> [R, H, W/2+1]
            let prod = (kf * wf.conj()).sum_dim_intlist([1i64].as_slice(), false, None);
            let full = prod.fft_irfft2(Some([h, w].as_slice()), [-2, -1], "backward");
            // [R, H, W] -> [1, R, oh, ow]
            full.narrow(1, 0, oh).narrow(2, 0, ow).unsqueeze(0)
        }
    })
}

/// [`correlate`] of a batch: sample `b`'s key correlated with its own `R` kernels, in one
/// operation (a grouped convolution with `groups = B`, or one batched FFT product).
///
/// `out[b, r, i, j] = Σ_c Σ_u Σ_v key[b, c, i + u, j + v] · kernels[b·R + r, c, u, v]`.
/// A batch of one computes exactly what [`correlate`] does.
///
/// # Shapes
/// `key`: `[B, C, H, W]`; `kernels`: `[B·R, C, kh, kw]`, sample-major; returns
/// `[B, R, H − kh + 1, W − kw + 1]`.
pub fn correlate_batch(
    key: &Tensor,
    kernels: &Tensor,
    method: CorrelationMethod,
) -> Result<Tensor, CoreError> {
    let ks = key.size();
    let ws = kernels.size();
    let (&[b, c, h, w], &[br, c2, kh, kw]) = (&ks[..], &ws[..]) else {
        return Err(CoreError::Shape {
            what: "correlate_batch(key, kernels)",
            expected: "key [B, C, H, W] and kernels [B·R, C, kh, kw]".into(),
            got: [ks, ws].concat(),
        });
    };
    if b < 1 || br < b || br % b != 0 || c != c2 || kh > h || kw > w {
        return Err(CoreError::Shape {
            what: "correlate_batch(key, kernels)",
            expected: format!("kernels [{b}·R, {c}, <= {h}, <= {w}]"),
            got: ws,
        });
    }
    let (r, oh, ow) = (br / b, h - kh + 1, w - kw + 1);
    Ok(match method {
        CorrelationMethod::Conv => {
            // In fp32 and contiguous, as `correlate`. The B keys as the groups of one input:
            // [B, C, H, W] -> [1, B·C, H, W]; group b holds the kernels b·R .. (b + 1)·R.
            let (key, kernels) = (precision::full(key), precision::full(kernels));
            let key = key.contiguous().reshape([1, b * c, h, w]);
            let out = key.conv2d::<Tensor>(&kernels.contiguous(), None, 1, 0, 1, b);
            // [1, B·R, oh, ow] -> [B, R, oh, ow]
            out.reshape([b, r, oh, ow])
        }
        CorrelationMethod::Fft => {
            // [B, C, H, W/2+1] and [B·R, C, H, W/2+1] complex spectra (kernels zero-padded)
            let (key, kernels) = (precision::full(key), precision::full(kernels));
            let kf = key.fft_rfft2(Some([h, w].as_slice()), [-2, -1], "backward");
            let wf = kernels.fft_rfft2(Some([h, w].as_slice()), [-2, -1], "backward");
            let f = wf.size()[3];
            // Σ_c K_bc · conj(W_brc): [B, 1, C, H, W/2+1] · [B, R, C, H, W/2+1] -> [B, R, H, W/2+1]
            let prod = (kf.unsqueeze(1) * wf.reshape([b, r, c, h, f]).conj()).sum_dim_intlist(
                [2i64].as_slice(),
                false,
                None,
            );
            let full = prod.fft_irfft2(Some([h, w].as_slice()), [-2, -1], "backward");
            // [B, R, H, W] -> [B, R, oh, ow]
            full.narrow(2, 0, oh).narrow(3, 0, ow)
        }
    })
}
