//! Tests of TpTf and TpTf-xs: one test binary, one module per subject.

mod attention;
mod complexity;
mod model;
