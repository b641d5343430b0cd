//! Table 4.3's TpTf and TpTf-xs rows under the thesis convention, and the true per-step count.

use tptf::{Tptf, TptfConfig, TptfXsConfig};
use tptf_core::testing;

/// TpTf or, named `tptf-xs`, TpTf-xs of `cfg`'s schema.
fn build(name: &str, cfg: &TptfConfig) -> Result<Tptf, tptf_core::CoreError> {
    match name {
        "tptf-xs" => TptfXsConfig(*cfg).build(tch::Device::Cpu),
        _ => cfg.build(tch::Device::Cpu),
    }
}

fn paper(name: &str, cfg: &TptfConfig) -> Tptf {
    testing::seeded(0, || build(name, cfg).unwrap())
}

#[test]
fn paper_tptf_is_within_3_percent_of_table_4_3() {
    testing::assert_table_4_3_row(&paper("tptf", &TptfConfig::paper()), 0.03);
}

#[test]
fn paper_tptf_xs_is_within_3_percent_of_table_4_3() {
    testing::assert_table_4_3_row(&paper("tptf-xs", &TptfConfig::paper_xs()), 0.03);
}
