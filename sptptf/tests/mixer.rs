//! The spectral mixer (eq. 3.8–3.10) equals a reference built on `rustfft`, in values and in
//! gradients (central finite differences of the reference).

use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;
use sptptf::{SpectralConfig, SpectralMixer};
use tch::nn::{self, Module};
use tch::{Kind, Tensor};
use tptf::blocks::{BlockConfig, TokenMixer};

const R: usize = 2;
const C: usize = 3;
const F: usize = 4;
const N: usize = R * C * F;

/// In-place 1-D transforms of `data` (`[R, C, F]`, row-major) along every axis.
fn fft3(data: &mut [Complex64], inverse: bool) {
    let mut planner = FftPlanner::<f64>::new();
    for (len, stride) in [(F, 1), (C, F), (R, C * F)] {
        let fft =
            if inverse { planner.plan_fft_inverse(len) } else { planner.plan_fft_forward(len) };
        for start in 0..N {
            // the first element of each line along this axis
            if (start / stride) % len != 0 {
                continue;
            }
            let mut line: Vec<Complex64> = (0..len).map(|i| data[start + i * stride]).collect();
            fft.process(&mut line);
            for (i, v) in line.into_iter().enumerate() {
                data[start + i * stride] = v;
            }
        }
    }
}

/// y = Re(ifftn(fftn(x) ⊙ H)), `h` holding (re, im) pairs.
fn reference(x: &[f64], h: &[f64]) -> Vec<f64> {
    let mut d: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    fft3(&mut d, false);
    for (i, v) in d.iter_mut().enumerate() {
        *v *= Complex64::new(h[2 * i], h[2 * i + 1]);
    }
    fft3(&mut d, true);
    d.iter().map(|v| v.re / N as f64).collect()
}

fn to_vec(t: &Tensor) -> Vec<f64> {
    Vec::<f64>::try_from(t.flatten(0, -1)).unwrap()
}

fn setup() -> (nn::VarStore, SpectralMixer, Tensor) {
    tptf_core::testing::seeded(0, setup_unlocked)
}

fn setup_unlocked() -> (nn::VarStore, SpectralMixer, Tensor) {
    let mut vs = nn::VarStore::new(tch::Device::Cpu);
    let mixer = SpectralMixer::new(
        vs.root() / "mixer",
        &SpectralConfig { init_std: 0.5 },
        &BlockConfig { dim: F as i64, mlp_ratio: 1, grid: (R as i64, C as i64) },
    );
    vs.double();
    let x = Tensor::randn([1, R as i64, C as i64, F as i64], (Kind::Double, tch::Device::Cpu));
    (vs, mixer, x)
}

#[test]
fn spectral_mixer_equals_the_rustfft_reference() {
    let (vs, mixer, x) = setup();
    let y = mixer.forward(&x);
    assert_eq!(y.size(), [1, R as i64, C as i64, F as i64]);
    assert_eq!(y.kind(), Kind::Double, "the output is real");
    let h = to_vec(&vs.variables()["mixer.filter"]);
    let want = reference(&to_vec(&x), &h);
    for (a, b) in to_vec(&y).iter().zip(&want) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
}

#[test]
fn spectral_mixer_gradients_equal_finite_differences_of_the_reference() {
    let (vs, mixer, x) = setup();
    let x = x.set_requires_grad(true);
    let filter = vs.variables()["mixer.filter"].shallow_clone();
    let g = Tensor::randn([1, R as i64, C as i64, F as i64], (Kind::Double, tch::Device::Cpu));
    let loss = (mixer.forward(&x) * &g).sum(Kind::Double);
    let grads = Tensor::run_backward(&[loss], &[&x, &filter], false, false);
    let (gx, gh) = (to_vec(&grads[0]), to_vec(&grads[1]));

    let (xv, hv, gv) = (to_vec(&x), to_vec(&filter), to_vec(&g));
    let loss_ref =
        |x: &[f64], h: &[f64]| -> f64 { reference(x, h).iter().zip(&gv).map(|(y, g)| y * g).sum() };
    let eps = 1e-6;
    for i in 0..xv.len() {
        let (mut p, mut m) = (xv.clone(), xv.clone());
        p[i] += eps;
        m[i] -= eps;
        let fd = (loss_ref(&p, &hv) - loss_ref(&m, &hv)) / (2.0 * eps);
        assert!((fd - gx[i]).abs() < 1e-6, "d/dx[{i}]: {fd} vs {}", gx[i]);
    }
    for i in 0..hv.len() {
        let (mut p, mut m) = (hv.clone(), hv.clone());
        p[i] += eps;
        m[i] -= eps;
        let fd = (loss_ref(&xv, &p) - loss_ref(&xv, &m)) / (2.0 * eps);
        assert!((fd - gh[i]).abs() < 1e-6, "d/dH[{i}]: {fd} vs {}", gh[i]);
    }
}
