//! Table 4.3's TpTf and TpTf-xs rows under the thesis convention, and the true per-step count.

use tptf::{TptfConfig, TptfXsConfig};
use tptf_core::testing;

#[test]
fn paper_tptf_is_within_3_percent_of_table_4_3() {
    testing::assert_table_4_3_row(
        &testing::seeded(0, || TptfConfig::paper().build(tch::Device::Cpu).unwrap()),
        0.03,
    );
}

#[test]
fn paper_tptf_xs_is_within_3_percent_of_table_4_3() {
    testing::assert_table_4_3_row(
        &testing::seeded(0, || TptfXsConfig::paper().build(tch::Device::Cpu).unwrap()),
        0.03,
    );
}
