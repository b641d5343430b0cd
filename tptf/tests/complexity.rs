//! Table 4.3's TpTf and TpTf-xs rows under the thesis convention, and the true per-step count.

use tptf::{Tptf, TptfConfig};
use tptf_core::testing;

fn paper(name: &str, cfg: &TptfConfig) -> Tptf {
    testing::seeded(0, || Tptf::from_config(name, cfg, tch::Device::Cpu).unwrap())
}

#[test]
fn paper_tptf_is_within_3_percent_of_table_4_3() {
    testing::assert_table_4_3_row(&paper("tptf", &TptfConfig::paper()), 0.03);
}

#[test]
fn paper_tptf_xs_is_within_3_percent_of_table_4_3() {
    testing::assert_table_4_3_row(&paper("tptf-xs", &TptfConfig::paper_xs()), 0.03);
}
