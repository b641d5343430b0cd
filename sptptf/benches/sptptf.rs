//! One SpTpTf training iteration at the paper input (320×160, crop 64, 36 rotations), forward
//! + backward + Adam step.
//!
//! `cargo bench -p sptptf --bench sptptf` (release). Compare with the `transporter` and `tptf`
//! benches on the same quiet machine.

use criterion::{criterion_group, criterion_main, Criterion};
use sptptf::SptptfConfig;
use std::time::Duration;
use tptf_core::model::PickPlaceModel;
use tptf_core::{testing, train};

fn iteration(c: &mut Criterion) {
    let obs = testing::observation(320, 160, 0);
    let labels = testing::paper_labels();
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
