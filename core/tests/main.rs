//! Tests of the shared transport machinery: one test binary, one module per subject.

mod complexity;
mod correlate;
mod decode;
mod geometry;
mod layers;
mod loss;
