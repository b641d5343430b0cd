//! Table 4.3's Transporter row under the thesis convention, and the true per-step count.

use tptf_baselines::{Transporter, TransporterConfig};
use tptf_core::complexity::{parameter_count, Convention};
use tptf_core::model::ForwardCounts;
use tptf_core::model::PickPlaceModel;

fn paper() -> Transporter {
    tptf_core::testing::seeded(0, || {
        Transporter::new(&TransporterConfig::paper(), tch::Device::Cpu).unwrap()
    })
}

#[test]
fn paper_transporter_has_29_50m_parameters() {
    let m = paper();
    let p = parameter_count(m.var_store()) as f64 / 1e6;
    assert!((p - 29.50).abs() / 29.50 < 0.005, "params {p} M");
}

#[test]
fn thesis_convention_reproduces_table_4_3_row() {
    let c = paper().forward_counts(Convention::Thesis, 320, 160);
    let (macs, flops) = (c.macs / 1e9, c.flops / 1e9);
    println!("thesis: {macs} GMACs {flops} GFLOPs");
    assert!((macs - 69.23).abs() / 69.23 < 0.01, "MACs {macs}");
    assert!((flops - 138.8).abs() / 138.8 < 0.01, "FLOPs {flops}");
}

#[test]
fn true_step_counts_padding_crops_and_correlation() {
    let m = paper();
    let t = m.forward_counts(Convention::TrueStep, 320, 160);
    let th = m.forward_counts(Convention::Thesis, 320, 160);
    println!("true: {} GMACs {} GFLOPs", t.macs / 1e9, t.flops / 1e9);
    // attention on 320x320 (46.136) + key on 384x224 (38.773) + query on 36 crops (66.468)
    // = 151.38 GMACs of convolutions, plus the FFT correlation's complex products.
    assert!(t.macs / 1e9 > 151.3 && t.macs / 1e9 < 152.5, "true MACs {}", t.macs / 1e9);
    assert!(t.macs > 2.0 * th.macs);
}
