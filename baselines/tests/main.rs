//! Tests of the Transporter baseline: one test binary, one module per subject.

mod complexity;
mod transporter;
