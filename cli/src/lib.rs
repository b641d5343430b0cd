//! Library half of the `tptf` command: the subcommands' arguments and their adapters over
//! [`tptf_runner`] and [`tptf_report`], so that integration tests can call them directly.

pub mod commands;
