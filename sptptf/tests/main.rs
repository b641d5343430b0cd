//! Tests of SpTpTf: one test binary, one module per subject.

mod mixer;
mod model;
