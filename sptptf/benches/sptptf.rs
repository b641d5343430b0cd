//! One SpTpTf training iteration at the paper input (320×160, crop 64, 36 rotations), forward
//! + backward + Adam step.
//!
//! `cargo bench -p sptptf --bench sptptf` (release). Compare with the `transporter` and `tptf`
//! benches on the same quiet machine.

use criterion::{criterion_group, criterion_main, Criterion};
use sptptf::SptptfConfig;
use std::time::Duration;
use tch::{Kind, Tensor};
use tptf_core::decode::Labels;
use tptf_core::geometry::Pixel;
use tptf_core::model::PickPlaceModel;
use tptf_core::train;

fn observation() -> Tensor {
    tch::manual_seed(0);
    let opts = (Kind::Float, tch::Device::Cpu);
    let color = Tensor::rand([3, 320, 160], opts) * 255.0;
    let height = Tensor::rand([1, 320, 160], opts) * 0.05;
    Tensor::cat(&[color, height.repeat([3, 1, 1])], 0)
}

fn iteration(c: &mut Criterion) {
    let obs = observation();
    let labels = Labels { pick: Pixel::new(150, 70), place: Pixel::new(60, 110), rotation: 7 };
    tch::manual_seed(0);
    let m = SptptfConfig::paper().build(tch::Device::Cpu).unwrap();
    let mut opt = train::adam(m.var_store(), 1e-4).unwrap();
    let mut g = c.benchmark_group("sptptf_iteration");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(20));
    g.bench_function("sptptf", |b| {
        b.iter(|| train::train_step(&m, &mut opt, &obs, &labels).unwrap())
    });
    g.finish();
}

criterion_group!(benches, iteration);
criterion_main!(benches);
