//! Table 4.3's TpTf and TpTf-xs rows under the thesis convention, and the true per-step count.

use tptf::{Tptf, TptfConfig};
use tptf_core::complexity::{parameter_count, Convention};
use tptf_core::model::PickPlaceModel;

fn within(ours: f64, thesis: f64, tol: f64) -> bool {
    (ours / thesis - 1.0).abs() < tol
}

fn check(name: &str, cfg: &TptfConfig, params_m: f64, gmacs: f64) {
    let m =
        tptf_core::testing::seeded(0, || Tptf::from_config(name, cfg, tch::Device::Cpu).unwrap());
    let p = parameter_count(m.var_store()) as f64 / 1e6;
    let th = m.forward_counts(Convention::Thesis, 320, 160);
    let tr = m.forward_counts(Convention::TrueStep, 320, 160);
    println!(
        "{name}: {p:.3} M params, thesis {:.3} GMACs / {:.3} GFLOPs, true {:.3} GMACs / {:.3} GFLOPs",
        th.macs / 1e9,
        th.flops / 1e9,
        tr.macs / 1e9,
        tr.flops / 1e9
    );
    assert!(within(p, params_m, 0.03), "{name} params {p} M vs {params_m}");
    assert!(within(th.macs / 1e9, gmacs, 0.03), "{name} MACs {} vs {gmacs}", th.macs / 1e9);
    assert!(tr.macs > th.macs, "the true step sees padding and attention products");
}

#[test]
fn paper_tptf_is_within_3_percent_of_table_4_3() {
    check("tptf", &TptfConfig::paper(), 23.05, 23.33);
}

#[test]
fn paper_tptf_xs_is_within_3_percent_of_table_4_3() {
    check("tptf-xs", &TptfConfig::paper_xs(), 10.41, 10.50);
}
