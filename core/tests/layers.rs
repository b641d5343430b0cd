//! The token layers (linear, layer norm), the channels-last layout of the convolutional
//! backbones and the crop-after-the-network place helper.

use tch::nn::Module;
use tch::{nn, Kind, Tensor};
use tptf_core::complexity::{Complexity, ConvSpec, Convention, Counter, Shape};
use tptf_core::correlate::{correlate, CorrelationMethod};
use tptf_core::count::count_place_from_maps;
use tptf_core::geometry::{rotated_crops, rotation_angles, CropStrategy, Interp};
use tptf_core::heads::{place_from_maps, TransportConfig};
use tptf_core::layers::{channels_last, Conv2d, ConvInit, LayerNorm, Linear};
use tptf_episode::Pixel;

#[test]
fn linear_acts_on_the_last_dimension_and_counts_weights_times_tokens() {
    tch::manual_seed(0);
    let vs = nn::VarStore::new(tch::Device::Cpu);
    let lin = Linear::new(vs.root() / "lin", 4, 3, true);
    let x = Tensor::randn([1, 2, 5, 4], (Kind::Float, tch::Device::Cpu));
    let y = lin.forward(&x);
    assert_eq!(y.size(), [1, 2, 5, 3]);
    let vars = vs.variables();
    let want = x.matmul(&vars["lin.weight"].tr()) + &vars["lin.bias"];
    assert!((y - want).abs().max().double_value(&[]) < 1e-6);
    let mut c = Counter::new(Convention::Thesis);
    let out = lin.count(&mut c, Shape::new(1, 4, 2, 5));
    assert_eq!(out, Shape::new(1, 3, 2, 5));
    // 10 tokens × 4 × 3 MACs; FLOPs 2·MACs + one add per output
    assert_eq!(c.counts().macs, 120.0);
    assert_eq!(c.counts().flops, 270.0);
}

#[test]
fn layer_norm_normalises_features_and_is_free_under_the_thesis_convention() {
    let vs = nn::VarStore::new(tch::Device::Cpu);
    let ln = LayerNorm::new(vs.root() / "norm", 4);
    let x = Tensor::from_slice(&[1f32, 2.0, 3.0, 4.0]).view([1, 1, 1, 4]);
    let y = ln.forward(&x);
    let want = Tensor::from_slice(&[-1.3416f32, -0.4472, 0.4472, 1.3416]).view([1, 1, 1, 4]);
    assert!((y - want).abs().max().double_value(&[]) < 1e-3);
    let mut thesis = Counter::new(Convention::Thesis);
    ln.count(&mut thesis, Shape::new(1, 4, 3, 3));
    assert_eq!(thesis.counts().flops, 0.0);
    let mut true_step = Counter::new(Convention::TrueStep);
    ln.count(&mut true_step, Shape::new(1, 4, 3, 3));
    assert_eq!(true_step.counts().flops, 5.0 * 36.0);
}

#[test]
fn place_from_maps_crops_the_query_map_around_the_padded_pick_and_correlates() {
    tch::manual_seed(3);
    let opts = (Kind::Float, tch::Device::Cpu);
    let cfg = TransportConfig { crop_size: 8, n_rotations: 4, ..TransportConfig::paper() };
    // a 16×12 scene padded by 4 on every side
    let key = Tensor::randn([1, 3, 24, 20], opts);
    let query = Tensor::randn([1, 3, 24, 20], opts);
    let pick = Pixel::new(5, 9);
    let got = place_from_maps(&key, &query, pick, &cfg).unwrap();
    assert_eq!(got.size(), [4, 16, 12]);
    let crops = rotated_crops(
        &query.squeeze_dim(0),
        Pixel::new(9, 13),
        &rotation_angles(4),
        8,
        Interp::Nearest,
        CropStrategy::FullImage,
    )
    .unwrap();
    let kernels = crops.constant_pad_nd([0, 1, 0, 1]);
    let want = correlate(&key, &kernels, CorrelationMethod::Conv).unwrap().squeeze_dim(0);
    assert!((got - want).abs().max().double_value(&[]) < 1e-4);
    assert!(place_from_maps(&key, &query.narrow(3, 0, 19), pick, &cfg).is_err());

    let mut c = Counter::new(Convention::Thesis);
    count_place_from_maps(&mut c, &cfg, Shape::new(1, 3, 24, 20));
    assert_eq!(c.counts().flops, 0.0, "FFTs are not counted under the thesis convention");
    let mut t = Counter::new(Convention::TrueStep);
    count_place_from_maps(&mut t, &cfg, Shape::new(1, 3, 24, 20));
    assert!(t.counts().macs > 0.0);
}

#[test]
fn inv_sqrt_d_divides_the_place_logits_by_the_root_of_the_products_summed() {
    use tptf_core::heads::LogitScale;
    tch::manual_seed(4);
    let opts = (Kind::Float, tch::Device::Cpu);
    let raw = TransportConfig { crop_size: 8, n_rotations: 4, ..TransportConfig::paper() };
    let scaled = TransportConfig { logit_scale: LogitScale::InvSqrtD, ..raw };
    let key = Tensor::randn([1, 3, 24, 20], opts);
    let query = Tensor::randn([1, 3, 24, 20], opts);
    let pick = Pixel::new(5, 9);
    let a = place_from_maps(&key, &query, pick, &raw).unwrap();
    let b = place_from_maps(&key, &query, pick, &scaled).unwrap();
    let d = (3 * 8 * 8) as f64; // feature channels × crop²
    assert!((b * d.sqrt() - a).abs().max().double_value(&[]) < 1e-3);
    assert_eq!(LogitScale::None.factor(3, 8), 1.0);
}

#[test]
fn channels_last_keeps_shape_and_values_and_a_convolution_keeps_the_layout() {
    tch::manual_seed(0);
    let x = Tensor::randn([2, 3, 5, 4], (Kind::Float, tch::Device::Cpu));
    let y = channels_last(&x);
    assert_eq!(y.size(), x.size());
    // NHWC strides: channels adjacent, then columns, rows, images.
    assert_eq!(y.stride(), [5 * 4 * 3, 1, 4 * 3, 3]);
    assert!(y.equal(&x));
    let vs = nn::VarStore::new(tch::Device::Cpu);
    let spec =
        ConvSpec { out_channels: 6, kernel: 3, stride: 1, padding: 1, groups: 1, bias: true };
    let conv = Conv2d::new(vs.root() / "conv", 3, spec, ConvInit::GlorotUniform);
    let (a, b) = (conv.forward(&x), conv.forward(&y));
    assert_eq!(b.stride(), [5 * 4 * 6, 1, 4 * 6, 6], "the output stays channels-last");
    assert!((a - b).abs().max().double_value(&[]) < 1e-5);
}

#[test]
fn a_strided_one_by_one_convolution_of_a_channels_last_input_matches_the_strided_reference() {
    // 8 input channels at 64×48: the shape whose channels-last weight gradient crashed
    // libtorch 2.11's strided 1×1 kernel.
    tch::manual_seed(0);
    let vs = nn::VarStore::new(tch::Device::Cpu);
    let spec =
        ConvSpec { out_channels: 16, kernel: 1, stride: 2, padding: 0, groups: 1, bias: true };
    let conv = Conv2d::new(vs.root() / "conv", 8, spec, ConvInit::GlorotUniform);
    let x = Tensor::randn([1, 8, 64, 48], (Kind::Float, tch::Device::Cpu)).set_requires_grad(true);
    let y = conv.forward(&channels_last(&x));
    assert_eq!(y.size(), [1, 16, 32, 24]);
    let vars = vs.variables();
    let (w, b) = (&vars["conv.weight"], &vars["conv.bias"]);
    let reference = x.conv2d(w, Some(b), [2, 2], [0, 0], [1, 1], 1);
    assert!((&y - &reference).abs().max().double_value(&[]) < 1e-5);
    let grads = |t: &Tensor| {
        let g = Tensor::run_backward(&[t.sum(Kind::Float)], &[&x, w], false, false);
        (g[0].copy(), g[1].copy())
    };
    let ((gx, gw), (rx, rw)) = (grads(&y), grads(&reference));
    assert!((gx - rx).abs().max().double_value(&[]) < 1e-5);
    assert!((gw - rw).abs().max().double_value(&[]) < 1e-4);
}
