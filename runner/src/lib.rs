//! The run loops of tptf as a library: what the `tptf` command does, callable without it.
//!
//! * [`experiment`]: the experiment config (`configs/**/*.yaml`), validated, with the model
//!   configs of [`config`];
//! * [`demos`]: oracle demonstrations collected into datasets, resumably;
//! * [`train`]: training and resuming a run (schedule, checkpoints, the multi-task sampler's
//!   state), writing the [`loss_log`];
//! * [`checkpoints`]: which checkpoint, its weights loaded and checked against their digests;
//! * [`eval`]: scoring a run's checkpoints on test seeds over a pool of simulator workers;
//! * [`diagnose`]: checks that tell a bug from a schedule (sampler, oracle, replay);
//! * [`probe`]: a checkpoint's pick and place errors on held-out train-split episodes;
//! * [`pipeline`]: demonstrations, training, evaluation and export of one experiment;
//! * [`export`]: a run's small outputs copied into a results directory;
//! * [`grid`] and [`slurm`]: the grids of the thesis's tables and their executors;
//! * [`bench`](mod@bench): the training-speed report of `tptf bench`;
//! * [`complexity`]: the columns of thesis Table 4.3, counted and measured;
//! * [`provenance`]: the commit, binary, machine and command recorded beside every result.
//!
//! Errors are [`error::RunError`]s that say what was being done.
//!
//! # Example
//!
//! Training and scoring a config from a program (`examples/train_smoke.rs` does this on the
//! smoke config; a test runs it):
//!
//! ```no_run
//! use tptf_runner::{eval, experiment::ExperimentConfig, train};
//!
//! let cfg = ExperimentConfig::from_yaml_file("configs/smoke/block-insertion.yaml".as_ref())?;
//! let trained = train::train(&cfg, None, true)?;
//! let scored = eval::evaluate(&cfg, cfg.workers, cfg.eval.episodes, true)?;
//! println!("{} iterations; {:?}", trained.iterations, scored.summary);
//! # Ok::<(), tptf_runner::error::RunError>(())
//! ```

pub mod bench;
pub mod checkpoints;
pub mod complexity;
pub mod config;
pub mod demos;
pub mod diagnose;
pub mod error;
pub mod eval;
pub mod experiment;
pub mod export;
pub mod grid;
pub mod loss_log;
pub mod pipeline;
pub mod probe;
pub mod provenance;
pub mod scores;
pub mod slurm;
pub mod train;
pub mod viz;
