//! The FFT correlation equals the direct conv2d correlation, values and gradients.

use tch::{Kind, Tensor};
use tptf_core::correlate::{correlate, CorrelationMethod};

fn max_abs(a: &Tensor, b: &Tensor) -> f64 {
    (a - b).abs().max().double_value(&[])
}

#[test]
fn fft_correlation_equals_conv2d_in_values_and_gradients() {
    tch::manual_seed(1);
    let opts = (Kind::Float, tch::Device::Cpu);
    let key = Tensor::randn([1, 3, 24, 16], opts).set_requires_grad(true);
    let ker = Tensor::randn([4, 3, 9, 9], opts).set_requires_grad(true);
    let conv = correlate(&key, &ker, CorrelationMethod::Conv).unwrap();
    let fft = correlate(&key, &ker, CorrelationMethod::Fft).unwrap();
    assert_eq!(fft.size(), [1, 4, 16, 8]);
    assert!(max_abs(&conv, &fft) < 1e-4, "values differ by {}", max_abs(&conv, &fft));

    let weights = Tensor::randn([1, 4, 16, 8], opts);
    let grads = |out: &Tensor| {
        let g =
            Tensor::run_backward(&[(out * &weights).sum(Kind::Float)], &[&key, &ker], false, false);
        (g[0].shallow_clone(), g[1].shallow_clone())
    };
    let (gk_conv, gw_conv) = grads(&conv);
    let (gk_fft, gw_fft) = grads(&fft);
    assert!(max_abs(&gk_conv, &gk_fft) < 1e-3);
    assert!(max_abs(&gw_conv, &gw_fft) < 1e-3);
}

#[test]
fn a_delta_kernel_shifts_the_key() {
    let key = Tensor::arange(2 * 10 * 12, (Kind::Float, tch::Device::Cpu)).view([1, 2, 10, 12]);
    let ker = Tensor::zeros([1, 2, 5, 5], (Kind::Float, tch::Device::Cpu));
    let _ = ker.get(0).get(1).get(2).get(3).fill_(1.0);
    for method in [CorrelationMethod::Conv, CorrelationMethod::Fft] {
        let out = correlate(&key, &ker, method).unwrap();
        // out[i, j] = key[1, i + 2, j + 3]: no kernel flip.
        let want = key.get(0).get(1).narrow(0, 2, 6).narrow(1, 3, 8);
        assert!(max_abs(&out.get(0).get(0), &want) < 1e-3, "{method:?}");
    }
}

#[test]
fn mismatched_channels_are_rejected() {
    let key = Tensor::zeros([1, 3, 10, 10], (Kind::Float, tch::Device::Cpu));
    let ker = Tensor::zeros([2, 4, 3, 3], (Kind::Float, tch::Device::Cpu));
    assert!(correlate(&key, &ker, CorrelationMethod::Fft).is_err());
}

#[test]
fn batched_correlation_of_one_sample_is_bit_identical_in_values_and_gradients() {
    let opts = (Kind::Float, tch::Device::Cpu);
    let (key, ker) = tptf_core::testing::seeded(5, || {
        (Tensor::randn([1, 3, 24, 16], opts), Tensor::randn([4, 3, 9, 9], opts))
    });
    let weights = tptf_core::testing::seeded(6, || Tensor::randn([1, 4, 16, 8], opts));
    for method in [CorrelationMethod::Conv, CorrelationMethod::Fft] {
        let run = |batched: bool| {
            let (k, w) = (key.copy().set_requires_grad(true), ker.copy().set_requires_grad(true));
            let out = if batched {
                tptf_core::correlate::correlate_batch(&k, &w, method).unwrap()
            } else {
                correlate(&k, &w, method).unwrap()
            };
            let g = Tensor::run_backward(
                &[(&out * &weights).sum(Kind::Float)],
                &[&k, &w],
                false,
                false,
            );
            (out, g[0].shallow_clone(), g[1].shallow_clone())
        };
        let (a, b) = (run(false), run(true));
        assert!(a.0.equal(&b.0), "{method:?}: values");
        assert!(a.1.equal(&b.1) && a.2.equal(&b.2), "{method:?}: gradients");
    }
}

#[test]
fn batched_correlation_correlates_each_key_with_its_own_kernels_only() {
    let opts = (Kind::Float, tch::Device::Cpu);
    let (key, ker) = tptf_core::testing::seeded(7, || {
        (Tensor::randn([3, 2, 20, 12], opts), Tensor::randn([3 * 4, 2, 7, 7], opts))
    });
    for method in [CorrelationMethod::Conv, CorrelationMethod::Fft] {
        let out = tptf_core::correlate::correlate_batch(&key, &ker, method).unwrap();
        assert_eq!(out.size(), [3, 4, 14, 6]);
        for b in 0..3 {
            let want = correlate(&key.narrow(0, b, 1), &ker.narrow(0, 4 * b, 4), method).unwrap();
            let d = max_abs(&out.narrow(0, b, 1), &want);
            assert!(d < 1e-4, "{method:?}: sample {b} differs by {d}");
        }
    }
    // kernels that do not split into B groups are a shape error, not a libtorch panic
    let bad = Tensor::zeros([5, 2, 7, 7], opts);
    assert!(tptf_core::correlate::correlate_batch(&key, &bad, CorrelationMethod::Conv).is_err());
}
