//! Numbers published in the thesis, kept apart from anything measured here and always printed
//! labelled as the thesis's.

use serde::Serialize;

/// One row of thesis Table 4.3 ("Efficiency comparison ... during Ravens training").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Table43Row {
    /// Model name as used by `tptf` (`transporter`, `tptf`, `tptf-xs`, `sptptf`).
    pub model: &'static str,
    /// Forward GFLOPs.
    pub forward_gflops: f64,
    /// Total (forward + backward) GFLOPs.
    pub total_gflops: f64,
    /// Forward GMACs.
    pub forward_gmacs: f64,
    /// Total GMACs.
    pub total_gmacs: f64,
    /// Parameters in millions.
    pub params_m: f64,
    /// "Memory (MB)": GPU memory during training.
    pub memory_mb: f64,
    /// "Size (MB)": fp32 weights in MiB.
    pub size_mb: f64,
}

/// Thesis Table 4.3, as printed.
pub const TABLE_4_3: &[Table43Row] = &[
    Table43Row {
        model: "tptf",
        forward_gflops: 46.88,
        total_gflops: 140.6,
        forward_gmacs: 23.33,
        total_gmacs: 70.00,
        params_m: 23.05,
        memory_mb: 1542.0,
        size_mb: 87.93,
    },
    Table43Row {
        model: "tptf-xs",
        forward_gflops: 21.14,
        total_gflops: 63.41,
        forward_gmacs: 10.50,
        total_gmacs: 31.50,
        params_m: 10.41,
        memory_mb: 1060.0,
        size_mb: 39.72,
    },
    Table43Row {
        model: "sptptf",
        forward_gflops: 14.39,
        total_gflops: 43.17,
        forward_gmacs: 7.12,
        total_gmacs: 21.37,
        params_m: 15.12,
        memory_mb: 1176.0,
        size_mb: 57.68,
    },
    Table43Row {
        model: "transporter",
        forward_gflops: 138.8,
        total_gflops: 416.4,
        forward_gmacs: 69.23,
        total_gmacs: 207.7,
        params_m: 29.50,
        memory_mb: 1874.0,
        size_mb: 112.5,
    },
];

/// The thesis's row for `model`, if the thesis has one.
pub fn table_4_3(model: &str) -> Option<&'static Table43Row> {
    TABLE_4_3.iter().find(|r| r.model == model)
}
