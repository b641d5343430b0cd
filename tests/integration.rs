//! Workspace integration tests.

mod configs;
mod training;
