//! A pool of simulator workers (separate processes) that runs jobs on every core.
//!
//! Jobs are taken from an iterator in order, one per idle worker. The workers a call started
//! stay with the pool for its next call (an evaluation's next checkpoint), so a process and
//! its loaded assets are paid once per pool rather than once per call; they exit when the
//! pool is dropped. A job whose worker dies (crash, kill, out of memory) gets a fresh worker
//! and is run again from the start, up to [`Pool::max_attempts`] times (a worker killed while
//! it starts counts as a death of the job it was started for); it is never dropped silently.
//! Python exceptions are not retried: the simulator is deterministic, so they would recur;
//! they are reported as the job's result.

use crate::error::{BridgeError, Episode};
use crate::worker::{Worker, WorkerConfig};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Mutex};

/// What the consumer of results wants next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keep taking jobs.
    Continue,
    /// Take no new jobs; jobs already running still finish and are reported.
    Stop,
}

/// Attempts per job by default: a job whose worker dies three times in a row is more likely
/// the cause than the victim (an episode that exhausts memory), and is reported.
pub const DEFAULT_ATTEMPTS: usize = 3;

/// W simulator workers.
#[derive(Debug)]
pub struct Pool {
    /// How the workers are started.
    pub config: WorkerConfig,
    /// Number of workers (processes).
    pub workers: usize,
    /// Attempts per job when its worker dies (including the first).
    pub max_attempts: usize,
    /// Workers started by an earlier [`Pool::run`], waiting for the next one. Every job
    /// resets its scene, so a worker's earlier episodes do not change its next one (as
    /// within one call, where a worker runs several jobs in turn).
    idle: Mutex<Vec<Worker>>,
}

impl Clone for Pool {
    /// The same configuration, without the workers: a clone starts its own.
    fn clone(&self) -> Self {
        Self {
            config: self.config.clone(),
            workers: self.workers,
            max_attempts: self.max_attempts,
            idle: Mutex::default(),
        }
    }
}

/// Something a pool job can say about itself in an error.
pub trait Job {
    /// The job's episode, for error messages.
    fn episode(&self) -> Episode;
}

impl Pool {
    /// A pool of `workers` processes started by `config`, [`DEFAULT_ATTEMPTS`] attempts per job.
    pub fn new(config: WorkerConfig, workers: usize) -> Self {
        Self {
            config,
            workers: workers.max(1),
            max_attempts: DEFAULT_ATTEMPTS,
            idle: Mutex::default(),
        }
    }

    /// How many started workers wait for the next [`Pool::run`].
    pub fn idle_workers(&self) -> usize {
        self.lock_idle().len()
    }

    fn lock_idle(&self) -> std::sync::MutexGuard<'_, Vec<Worker>> {
        self.idle.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A pool of `workers` processes started by [`WorkerConfig::from_env`], with
    /// `$TPTF_WORKER_ATTEMPTS` attempts per job (a positive integer), else
    /// [`DEFAULT_ATTEMPTS`].
    pub fn from_env(workers: usize) -> Self {
        let attempts = std::env::var("TPTF_WORKER_ATTEMPTS")
            .ok()
            .and_then(|a| a.parse::<usize>().ok())
            .filter(|a| *a > 0)
            .unwrap_or(DEFAULT_ATTEMPTS);
        let mut pool = Self::new(WorkerConfig::from_env(), workers);
        pool.max_attempts = attempts;
        pool
    }

    /// Runs `run(worker, job)` for the jobs of `jobs` on the workers, calling `sink(job, result)`
    /// on the calling thread as each finishes (in completion order). Stops taking jobs when
    /// `jobs` ends or `sink` returns [`Flow::Stop`], and returns once every started job has been
    /// reported. Each of its threads takes a worker the pool kept from an earlier call, else
    /// starts one when its first job comes, and gives it back to the pool at the end.
    ///
    /// A job whose worker dies is rerun on a restarted worker; after `max_attempts` deaths its
    /// result is [`BridgeError::RestartsExhausted`]. A worker that cannot be (re)started
    /// reports [`BridgeError::Spawn`] for the job it was to run.
    pub fn run<J, R, I, F, S>(&self, jobs: I, run: F, mut sink: S)
    where
        J: Job + Send,
        R: Send,
        I: Iterator<Item = J> + Send,
        F: Fn(&mut Worker, &J) -> Result<R, BridgeError> + Sync,
        S: FnMut(J, Result<R, BridgeError>) -> Flow,
    {
        let jobs = Mutex::new(jobs);
        let stop = AtomicBool::new(false);
        let (tx, rx) = mpsc::channel::<(J, Result<R, BridgeError>)>();
        std::thread::scope(|scope| {
            for _ in 0..self.workers {
                let tx = tx.clone();
                let (jobs, stop, run) = (&jobs, &stop, &run);
                scope.spawn(move || {
                    let mut worker: Option<Worker> = None;
                    loop {
                        if stop.load(Ordering::SeqCst) {
                            break;
                        }
                        let job = {
                            let mut guard = jobs.lock().unwrap_or_else(|p| p.into_inner());
                            match guard.next() {
                                Some(job) => job,
                                None => break,
                            }
                        };
                        if worker.is_none() {
                            worker = self.lock_idle().pop();
                        }
                        let result = self.attempt(&mut worker, &job, run);
                        if tx.send((job, result)).is_err() {
                            break;
                        }
                    }
                    if let Some(w) = worker {
                        self.lock_idle().push(w);
                    }
                });
            }
            drop(tx);
            for (job, result) in rx {
                if sink(job, result) == Flow::Stop {
                    stop.store(true, Ordering::SeqCst);
                }
            }
        });
    }

    fn attempt<J: Job, R>(
        &self,
        worker: &mut Option<Worker>,
        job: &J,
        run: &(impl Fn(&mut Worker, &J) -> Result<R, BridgeError> + Sync),
    ) -> Result<R, BridgeError> {
        let mut last = None;
        for _ in 0..self.max_attempts.max(1) {
            let w = match worker {
                Some(w) => w,
                None => match Worker::spawn(&self.config) {
                    Ok(w) => worker.insert(w),
                    // Killed while starting (before its `hello`): the job's attempt is spent.
                    Err(e) if e.is_worker_death() => {
                        last = Some(e);
                        continue;
                    }
                    Err(e) => return Err(e),
                },
            };
            match run(w, job) {
                Err(e) if e.is_worker_death() => {
                    if let Some(mut dead) = worker.take() {
                        dead.kill();
                    }
                    last = Some(e);
                }
                // A worker that broke the protocol may be out of step with its stream: not
                // given another job.
                Err(e @ BridgeError::Protocol { .. }) => {
                    if let Some(mut broken) = worker.take() {
                        broken.kill();
                    }
                    return Err(e);
                }
                other => return other,
            }
        }
        Err(BridgeError::RestartsExhausted {
            episode: job.episode(),
            attempts: self.max_attempts.max(1),
            last: Box::new(last.unwrap_or_else(|| BridgeError::Job("no attempt made".into()))),
        })
    }
}

impl Drop for Pool {
    /// Asks the kept workers to exit and waits for them.
    fn drop(&mut self) {
        for w in self.lock_idle().drain(..) {
            let _ = w.close();
        }
    }
}
