//! One TpTf and one TpTf-xs training iteration at the paper input (320×160, crop 64, 36
//! rotations), forward + backward + Adam step, and the parts of the TpTf forward pass.
//!
//! `cargo bench -p tptf --bench tptf` (release). Compare with
//! `cargo bench -p tptf-baselines --bench transporter` on the same quiet machine.

use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Duration;
use tch::Kind;
use tptf::{Tptf, TptfConfig, TptfXsConfig};
use tptf_core::heads::place_from_maps;
use tptf_core::model::PickPlaceModel;
use tptf_core::{testing, train};

/// A model built with libtorch's generator seeded by 0.
fn seeded(build: impl FnOnce() -> Result<Tptf, tptf_core::CoreError>) -> Tptf {
    tch::manual_seed(0);
    build().unwrap()
}

fn iteration(c: &mut Criterion) {
    let obs = testing::observation(320, 160, 0);
    let mut g = c.benchmark_group("tptf_iteration");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(20));
    let cpu = tch::Device::Cpu;
    let models = [
        ("tptf", seeded(|| TptfConfig::paper().build(cpu))),
        ("tptf-xs", seeded(|| TptfXsConfig::paper().build(cpu))),
    ];
    for (name, m) in models {
        let mut opt = train::adam(m.var_store(), 1e-4).unwrap();
        g.bench_function(name, |b| {
            b.iter(|| train::train_step(&m, &mut opt, &obs, &testing::paper_labels()).unwrap())
        });
    }
    g.finish();
}

fn parts(c: &mut Criterion) {
    let obs = testing::observation(320, 160, 0);
    let m = seeded(|| TptfConfig::paper().build(tch::Device::Cpu));
    let mut g = c.benchmark_group("tptf_parts");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    g.bench_function("maps_fwd_bwd", |b| {
        b.iter(|| {
            let maps = m.maps(&obs).unwrap();
            (maps.pick.sum(Kind::Float) + maps.key.sum(Kind::Float) + maps.query.sum(Kind::Float))
                .backward()
        })
    });
    let maps = m.maps(&obs).unwrap();
    let (key, query) =
        (maps.key.detach().requires_grad_(true), maps.query.detach().requires_grad_(true));
    g.bench_function("place_from_maps_fwd_bwd", |b| {
        b.iter(|| {
            place_from_maps(&key, &query, testing::paper_labels().pick, m.transport())
                .unwrap()
                .sum(Kind::Float)
                .backward()
        })
    });
    g.finish();
}

criterion_group!(benches, iteration, parts);
criterion_main!(benches);
