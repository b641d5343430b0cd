//! Workspace integration tests.

mod configs;
