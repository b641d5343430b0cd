//! Counted MACs/FLOPs of small layers equal a brute-force count of the multiplications that a
//! naive implementation performs (and whose output matches libtorch's).

use tch::nn::Module;
use tch::{nn, Kind, Tensor};
use tptf_core::complexity::{Complexity, ConvSpec, Convention, Counter, Shape};
use tptf_core::layers::{Conv2d, ConvInit};

/// Naive convolution that counts its multiply-accumulates (padding taps included, as every
/// counter does) and bias additions.
fn naive_conv(x: &Tensor, w: &Tensor, b: &Tensor, spec: ConvSpec) -> (Tensor, u64, u64) {
    let s = x.size();
    let (n, cin, h, wd) = (s[0], s[1], s[2], s[3]);
    let (k, st, pd, g) = (spec.kernel, spec.stride, spec.padding, spec.groups);
    let (oh, ow) = ((h + 2 * pd - k) / st + 1, (wd + 2 * pd - k) / st + 1);
    let cout = spec.out_channels;
    let xs: Vec<f32> = Vec::try_from(x.flatten(0, -1)).unwrap();
    let ws: Vec<f32> = Vec::try_from(w.flatten(0, -1)).unwrap();
    let bs: Vec<f32> = Vec::try_from(b).unwrap();
    let (cin_g, cout_g) = (cin / g, cout / g);
    let mut out = vec![0f32; (n * cout * oh * ow) as usize];
    let (mut macs, mut adds) = (0u64, 0u64);
    for b_ in 0..n {
        for co in 0..cout {
            let grp = co / cout_g;
            for i in 0..oh {
                for j in 0..ow {
                    let mut acc = 0f32;
                    for ci in 0..cin_g {
                        for u in 0..k {
                            for v in 0..k {
                                macs += 1;
                                let (y, xx) = (i * st + u - pd, j * st + v - pd);
                                if y < 0 || xx < 0 || y >= h || xx >= wd {
                                    continue;
                                }
                                let cx = grp * cin_g + ci;
                                acc += xs[(((b_ * cin + cx) * h + y) * wd + xx) as usize]
                                    * ws[(((co * cin_g + ci) * k + u) * k + v) as usize];
                            }
                        }
                    }
                    if spec.bias {
                        acc += bs[co as usize];
                        adds += 1;
                    }
                    out[(((b_ * cout + co) * oh + i) * ow + j) as usize] = acc;
                }
            }
        }
    }
    (Tensor::from_slice(&out).view([n, cout, oh, ow]), macs, adds)
}

#[test]
fn conv_counts_equal_brute_force_for_strided_padded_and_depthwise_layers() {
    tch::manual_seed(7);
    let cases = [
        (4, ConvSpec { out_channels: 6, kernel: 3, stride: 1, padding: 1, groups: 1, bias: true }),
        (4, ConvSpec { out_channels: 2, kernel: 1, stride: 2, padding: 0, groups: 1, bias: true }),
        (6, ConvSpec { out_channels: 6, kernel: 3, stride: 1, padding: 1, groups: 6, bias: false }),
        (4, ConvSpec { out_channels: 8, kernel: 4, stride: 4, padding: 0, groups: 1, bias: true }),
    ];
    for (cin, spec) in cases {
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let conv = Conv2d::new(vs.root() / "c", cin, spec, ConvInit::GlorotUniform);
        let x = Tensor::randn([2, cin, 9, 8], (Kind::Float, tch::Device::Cpu));
        let vars = vs.variables();
        let w = &vars["c.weight"];
        let b = vars
            .get("c.bias")
            .map(|b| b.shallow_clone())
            .unwrap_or_else(|| Tensor::zeros([spec.out_channels], (Kind::Float, tch::Device::Cpu)));
        let (want, macs, adds) = naive_conv(&x, w, &b, spec);
        let got = conv.forward(&x);
        assert!((got - &want).abs().max().double_value(&[]) < 1e-4, "{spec:?}");
        for convention in [Convention::Thesis, Convention::TrueStep] {
            let mut c = Counter::new(convention);
            let out = conv.count(&mut c, Shape::new(2, cin, 9, 8));
            assert_eq!(want.size(), [out.n, out.c, out.h, out.w]);
            assert_eq!(c.counts().macs, macs as f64, "{spec:?}");
            assert_eq!(c.counts().flops, (2 * macs + adds) as f64, "{spec:?}");
        }
    }
}

#[test]
fn linear_counts_equal_brute_force() {
    // y = x W^T + b over 5 tokens of 7 features into 3: 5·7·3 multiplies, 5·3 bias adds.
    let mut c = Counter::new(Convention::Thesis);
    c.linear(5, 7, 3, true);
    let (mut macs, mut adds) = (0, 0);
    for _token in 0..5 {
        for _out in 0..3 {
            macs += 7;
            adds += 1;
        }
    }
    assert_eq!(c.counts().macs, macs as f64);
    assert_eq!(c.counts().flops, (2 * macs + adds) as f64);
}

#[test]
fn the_thesis_convention_ignores_what_the_true_count_sees() {
    let mut thesis = Counter::new(Convention::Thesis);
    let mut truth = Counter::new(Convention::TrueStep);
    for c in [&mut thesis, &mut truth] {
        c.matmul(2, 16, 8, 16);
        c.fft(3.0, 64.0, false);
        c.elementwise(100.0, 1.0);
    }
    assert_eq!(thesis.counts().flops, 0.0);
    assert_eq!(truth.counts().macs, (2 * 16 * 8 * 16) as f64);
    assert_eq!(truth.counts().flops, 2.0 * 4096.0 + 3.0 * 5.0 * 64.0 * 6.0 + 100.0);
}
