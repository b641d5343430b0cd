//! One Transporter training iteration at the paper input (320×160, crop 64, 36 rotations) and
//! its parts, forward + backward each, with the fast path (window crops, FFT correlation) and
//! the original's path (full-image rotation, conv2d correlation).
//!
//! `cargo bench -p tptf-baselines --bench transporter` (release). Each iteration takes seconds
//! on a CPU, hence the small sample sizes.

use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Duration;
use tch::nn::ModuleT;
use tch::{Kind, Tensor};
use tptf_baselines::transporter::run_backbone;
use tptf_baselines::{Transporter, TransporterConfig};
use tptf_core::correlate::{correlate, CorrelationMethod};
use tptf_core::geometry::{rotated_crops, rotation_angles, CropStrategy, Interp, Padding};
use tptf_core::loss::{cross_entropy, flat_index};
use tptf_core::{preprocess, testing, train};
use tptf_episode::Pixel;

fn model(crop_strategy: CropStrategy, correlation: CorrelationMethod) -> Transporter {
    tch::manual_seed(0);
    let mut cfg = TransporterConfig::paper();
    cfg.transport.crop_strategy = crop_strategy;
    cfg.transport.correlation = correlation;
    Transporter::new(&cfg, tch::Device::Cpu).unwrap()
}

fn backward(t: &Tensor) {
    t.sum(Kind::Float).backward();
}

fn iteration(c: &mut Criterion) {
    let obs = testing::observation(320, 160, 0);
    let mut g = c.benchmark_group("transporter_iteration");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(30));
    for (name, crop, corr) in [
        ("fast", CropStrategy::Window, CorrelationMethod::Fft),
        ("original", CropStrategy::FullImage, CorrelationMethod::Conv),
    ] {
        let m = model(crop, corr);
        let mut opt = train::adam(tptf_core::model::PickPlaceModel::var_store(&m), 1e-4).unwrap();
        g.bench_function(name, |b| {
            b.iter(|| train::train_step(&m, &mut opt, &obs, &testing::paper_labels()).unwrap())
        });
    }
    g.finish();
}

fn parts(c: &mut Criterion) {
    let obs = testing::observation(320, 160, 0);
    let m = model(CropStrategy::Window, CorrelationMethod::Fft);
    let t = m.transport();
    let mut g = c.benchmark_group("transporter_parts");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(15));
    g.bench_function("attention_fwd_bwd", |b| {
        b.iter(|| backward(&m.attention().forward_t(&obs, true)))
    });
    g.bench_function("key_fwd_bwd", |b| {
        b.iter(|| backward(&run_backbone(&t.key, &obs, Padding::uniform(32))))
    });
    let img = preprocess::normalize(&Padding::uniform(32).apply(&obs));
    let center = Pixel::new(150 + 32, 70 + 32);
    let angles = rotation_angles(36);
    for (name, strategy) in
        [("crops_window", CropStrategy::Window), ("crops_full_image", CropStrategy::FullImage)]
    {
        g.bench_function(name, |b| {
            b.iter(|| rotated_crops(&img, center, &angles, 64, Interp::Nearest, strategy).unwrap())
        });
    }
    let crops =
        rotated_crops(&img, center, &angles, 64, Interp::Nearest, CropStrategy::Window).unwrap();
    g.bench_function("query_fwd_bwd", |b| b.iter(|| backward(&t.query.forward_t(&crops, true))));
    tch::manual_seed(1);
    let key =
        Tensor::randn([1, 3, 384, 224], (Kind::Float, tch::Device::Cpu)).set_requires_grad(true);
    let ker =
        Tensor::randn([36, 3, 65, 65], (Kind::Float, tch::Device::Cpu)).set_requires_grad(true);
    for (name, method) in [
        ("correlation_fft_fwd_bwd", CorrelationMethod::Fft),
        ("correlation_conv_fwd_bwd", CorrelationMethod::Conv),
    ] {
        g.bench_function(name, |b| b.iter(|| backward(&correlate(&key, &ker, method).unwrap())));
    }
    let logits =
        Tensor::randn([36, 320, 160], (Kind::Float, tch::Device::Cpu)).set_requires_grad(true);
    let index = flat_index(7, Pixel::new(60, 110), 320, 160);
    g.bench_function("loss_fwd_bwd", |b| b.iter(|| cross_entropy(&logits, index).backward()));
    g.finish();
}

criterion_group!(benches, iteration, parts);
criterion_main!(benches);
