//! Tests of the shared transport machinery: one test binary, one module per subject.

mod agent;
mod augment;
mod checkpoint;
mod complexity;
mod correlate;
mod decode;
mod geometry;
mod layers;
mod loss;
mod rng;
mod sampler;
