//! One module per subcommand.

pub mod bench;
pub mod checkpoints;
pub mod complexity;
pub mod dataset;
pub mod demos;
pub mod diagnose;
pub mod eval;
pub mod grid;
pub mod machine;
pub mod paper;
pub mod probe;
pub mod run;
pub mod train;
pub mod viz;
