//! One simulator worker: a `python -m ravens_sim worker` child process driven over its standard
//! streams with the framed protocol of [`crate::protocol`].
//!
//! Replies are deserialised into the serde types below. The `hello` reply carries the worker's
//! task list, workspace and agent cameras; [`Worker::spawn`] refuses a worker whose constants
//! differ from this crate's ([`tptf_episode::tasks::TASKS`], [`AGENT`], [`agent_cameras`]), so
//! the two languages cannot drift apart silently.
//!
//! Every request has a deadline ([`WorkerConfig::timeout`]): a worker that neither answers nor
//! dies within it (a simulator stuck in a physics loop, a stopped process) is killed by the
//! worker's watchdog thread, and the request fails as a worker death, so a [`crate::Pool`]
//! restarts the worker and reruns the episode from the start.

use crate::camera::agent_cameras;
use crate::error::{BridgeError, Episode};
use crate::protocol::{self, Frame, ReadError};
use crate::types::{Observation, Observe, Step, IMAGE_COLS, IMAGE_ROWS, N_CAMERAS};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::{BufReader, BufWriter};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tptf_episode::{ObjectState, PickPlace, Pose, AGENT};

/// Protocol version this crate speaks (`ravens_sim.worker.PROTOCOL_VERSION`).
pub const PROTOCOL_VERSION: u64 = 4;

/// The digest of the `ravens_sim` source this crate was built from (`build.rs`, the same as
/// `ravens_sim.provenance.source_digest`); [`Worker::spawn`] refuses a worker with another.
pub const SIM_SOURCE_DIGEST: &str = env!("RAVENS_SIM_SOURCE_DIGEST");

/// The environment variable that keeps a worker's Python from writing bytecode into the
/// simulator's package: the build scripts watch that directory (`build/sim_source.rs`), so
/// bytecode there would rebuild the binary after the run. Compiling the package at each start
/// instead is cheap beside importing PyBullet.
pub const NO_BYTECODE: &str = "PYTHONDONTWRITEBYTECODE";

/// The `hello` reply: protocol, process, and the benchmark constants of the Python side.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct Hello {
    /// Protocol version.
    pub protocol: u64,
    /// The worker's process ID.
    pub pid: u32,
    /// The digest of the worker's `ravens_sim` source (`ravens_sim.provenance.source_digest`).
    pub source_digest: String,
    /// The directory the worker's `ravens_sim` runs from.
    pub package: String,
    /// The task names, sorted.
    pub tasks: Vec<String>,
    /// The agent's workspace.
    pub workspace: HelloWorkspace,
    /// The agent cameras, in observation order.
    pub cameras: Vec<HelloCamera>,
}

/// The workspace of a [`Hello`] reply.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct HelloWorkspace {
    /// `[[x0, x1], [y0, y1], [z0, z1]]` in metres.
    pub bounds: [[f64; 2]; 3],
    /// Heightmap pixel side in metres.
    pub pixel_size: f64,
    /// Heightmap `[rows, cols]`.
    pub heightmap_shape: [usize; 2],
}

/// One agent camera of a [`Hello`] reply.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct HelloCamera {
    /// Camera name.
    pub name: String,
    /// `[rows, cols]`.
    pub image_size: [usize; 2],
    /// `[fx, fy, cx, cy]` in pixels.
    pub intrinsics: [f64; 4],
    /// Position in metres.
    pub position: [f64; 3],
    /// Camera-to-world quaternion `(x, y, z, w)`.
    pub rotation: [f64; 4],
    /// Near and far clip distances in metres.
    pub zrange: [f64; 2],
}

impl Hello {
    /// The first constant that differs from this crate's, if any.
    pub fn mismatch(&self) -> Option<String> {
        let tasks: Vec<&str> = self.tasks.iter().map(String::as_str).collect();
        if tasks != tptf_episode::tasks::TASKS {
            return Some(format!(
                "tasks {tasks:?}, this crate has {:?}",
                tptf_episode::tasks::TASKS
            ));
        }
        let ws = &self.workspace;
        if ws.bounds != [AGENT.x, AGENT.y, AGENT.z] || ws.pixel_size != AGENT.pixel_size {
            return Some(format!("workspace {ws:?}, this crate has {AGENT:?}"));
        }
        if ws.heightmap_shape != [AGENT.rows() as usize, AGENT.cols() as usize] {
            return Some(format!("heightmap shape {:?}", ws.heightmap_shape));
        }
        let ours = agent_cameras();
        if self.cameras.len() != ours.len() {
            return Some(format!("{} cameras, this crate has {}", self.cameras.len(), ours.len()));
        }
        for (theirs, ours) in self.cameras.iter().zip(&ours) {
            let q = ours.rotation.quaternion();
            let rotation = [q.i, q.j, q.k, q.w];
            let close = theirs.rotation.iter().zip(rotation).all(|(a, b)| (a - b).abs() <= 1e-12);
            if theirs.image_size != [ours.image_size.0, ours.image_size.1]
                || theirs.intrinsics != [ours.fx, ours.fy, ours.cx, ours.cy]
                || theirs.position != [ours.position.x, ours.position.y, ours.position.z]
                || !close
            {
                return Some(format!(
                    "camera {:?} is {theirs:?}, this crate has {ours:?}",
                    theirs.name
                ));
            }
        }
        None
    }
}

/// The header of a step result (docs/benchmark.md §2.6), besides its two arrays.
#[derive(Debug, Clone, Deserialize)]
struct StepReply {
    reward: f64,
    done: bool,
    timed_out: bool,
    info: BTreeMap<u32, ObjectState>,
    max_steps: usize,
}

/// A pose on the wire: `[[x, y, z], [qx, qy, qz, qw]]`.
#[derive(Debug, Clone, Copy, serde::Serialize, Deserialize)]
struct WirePose([f64; 3], [f64; 4]);

/// An action on the wire.
#[derive(Debug, Clone, Copy, serde::Serialize, Deserialize)]
struct WireAction {
    pose0: WirePose,
    pose1: WirePose,
}

impl From<&PickPlace> for WireAction {
    fn from(a: &PickPlace) -> Self {
        let pose = |p: &Pose| WirePose(p.position, p.orientation);
        Self { pose0: pose(&a.pose0), pose1: pose(&a.pose1) }
    }
}

impl From<WireAction> for PickPlace {
    fn from(a: WireAction) -> Self {
        let pose = |p: WirePose| Pose { position: p.0, orientation: p.1 };
        Self { pose0: pose(a.pose0), pose1: pose(a.pose1) }
    }
}

/// The oracle's reply: an action, or `null` when it gives up.
#[derive(Debug, Clone, Deserialize)]
struct OracleReply {
    action: Option<WireAction>,
}

/// A Python exception reported by the worker.
#[derive(Debug, Clone, Default, Deserialize)]
struct PythonError {
    #[serde(rename = "type", default)]
    kind: String,
    #[serde(default)]
    message: String,
    #[serde(default)]
    traceback: String,
}

/// The reply to a request that failed.
#[derive(Debug, Clone, Deserialize)]
struct ErrorReply {
    #[serde(default)]
    error: PythonError,
}

/// The simulator's renderer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Renderer {
    /// PyBullet's CPU TinyRenderer, as the published datasets (docs/benchmark.md §3.2).
    #[default]
    Tiny,
    /// PyBullet's EGL plugin. It renders the oracle camera too, which decides object placement
    /// and the oracle's grasps, so a seed's episode differs from its TinyRenderer episode; use
    /// one renderer for demos, training and evaluation (`ravens_sim/env.py`).
    Egl,
}

impl Renderer {
    fn as_str(self) -> &'static str {
        match self {
            Renderer::Tiny => "tiny",
            Renderer::Egl => "egl",
        }
    }
}

/// How to start a worker.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WorkerConfig {
    /// The Python interpreter that has `ravens_sim` installed.
    pub python: PathBuf,
    /// The renderer (agent and oracle cameras).
    pub renderer: Renderer,
    /// Asset cache directory (default: the package's).
    pub assets: Option<PathBuf>,
    /// How long one request may take before the worker counts as hung and is killed.
    pub timeout: Duration,
}

/// The default request timeout: more than ten times the slowest mean step time of the committed
/// oracle runs (`results/ravens/oracle/`, where palletizing-boxes' heaviest episodes are), so
/// only a worker that is really stuck reaches it.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(1800);

impl WorkerConfig {
    /// `$TPTF_PYTHON`, else `.venv/bin/python` below the current directory or any parent, else
    /// `python3` from `PATH`; TinyRenderer; default asset cache; the request timeout from
    /// `$TPTF_WORKER_TIMEOUT` (seconds), else [`DEFAULT_TIMEOUT`].
    pub fn from_env() -> Self {
        let python = std::env::var_os("TPTF_PYTHON").map(PathBuf::from).unwrap_or_else(|| {
            std::env::current_dir()
                .ok()
                .and_then(|dir| {
                    dir.ancestors().map(|d| d.join(".venv/bin/python")).find(|p| p.exists())
                })
                .unwrap_or_else(|| PathBuf::from("python3"))
        });
        let timeout = std::env::var("TPTF_WORKER_TIMEOUT")
            .ok()
            .and_then(|t| t.parse::<f64>().ok())
            .filter(|t| t.is_finite() && *t > 0.0)
            .map_or(DEFAULT_TIMEOUT, Duration::from_secs_f64);
        Self { python, renderer: Renderer::Tiny, assets: None, timeout }
    }
}

/// The deadline of the request in flight, watched by a thread that kills the worker when it
/// passes.
#[derive(Debug)]
struct Watchdog {
    deadline: Mutex<Option<Instant>>,
    fired: AtomicBool,
    done: AtomicBool,
}

impl Watchdog {
    /// Starts the watching thread for `child`.
    fn start(child: Arc<Mutex<Child>>) -> Arc<Self> {
        let dog = Arc::new(Self {
            deadline: Mutex::new(None),
            fired: AtomicBool::new(false),
            done: AtomicBool::new(false),
        });
        let watch = Arc::clone(&dog);
        std::thread::spawn(move || {
            while !watch.done.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(50));
                let due = watch.deadline.lock().unwrap_or_else(|p| p.into_inner());
                if due.is_some_and(|d| Instant::now() >= d) {
                    drop(due);
                    watch.fired.store(true, Ordering::SeqCst);
                    let _ = child.lock().unwrap_or_else(|p| p.into_inner()).kill();
                    break;
                }
            }
        });
        dog
    }

    fn arm(&self, timeout: Duration) {
        *self.deadline.lock().unwrap_or_else(|p| p.into_inner()) = Some(Instant::now() + timeout);
    }

    fn disarm(&self) {
        *self.deadline.lock().unwrap_or_else(|p| p.into_inner()) = None;
    }
}

/// A running simulator process.
#[derive(Debug)]
pub struct Worker {
    child: Arc<Mutex<Child>>,
    watchdog: Arc<Watchdog>,
    timeout: Duration,
    input: BufWriter<ChildStdin>,
    output: BufReader<ChildStdout>,
    pid: u32,
    episode: Episode,
    hello: Hello,
}

impl Worker {
    /// Starts a worker and checks that it speaks [`PROTOCOL_VERSION`], runs the source this
    /// crate was built from ([`SIM_SOURCE_DIGEST`]) and has the benchmark constants it has.
    pub fn spawn(config: &WorkerConfig) -> Result<Self, BridgeError> {
        let mut cmd = Command::new(&config.python);
        cmd.args(["-m", "ravens_sim", "worker", "--renderer", config.renderer.as_str()]);
        if let Some(assets) = &config.assets {
            cmd.arg("--assets").arg(assets);
        }
        // One simulator per process: keep numpy from spawning a thread per core in each.
        cmd.env("OMP_NUM_THREADS", "1").env("OPENBLAS_NUM_THREADS", "1");
        cmd.env(NO_BYTECODE, "1");
        cmd.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::inherit());
        let spawn_err = |source| BridgeError::Spawn { python: config.python.clone(), source };
        let mut child = cmd.spawn().map_err(spawn_err)?;
        let pid = child.id();
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            return Err(spawn_err(std::io::Error::other("child streams missing")));
        };
        let child = Arc::new(Mutex::new(child));
        let mut worker = Self {
            watchdog: Watchdog::start(Arc::clone(&child)),
            timeout: config.timeout,
            child,
            input: BufWriter::new(stdin),
            output: BufReader::with_capacity(1 << 20, stdout),
            pid,
            episode: Episode::default(),
            hello: Hello::default(), // replaced by the worker's reply below
        };
        let frame = worker.request(&json!({"op": "hello"}))?;
        let version = frame.header.get("protocol").and_then(Value::as_u64);
        if version != Some(PROTOCOL_VERSION) {
            return Err(worker.protocol(format!(
                "worker speaks protocol {version:?}, this bridge speaks {PROTOCOL_VERSION}"
            )));
        }
        let hello: Hello = worker.header(frame, "hello")?;
        if hello.source_digest != SIM_SOURCE_DIGEST {
            return Err(BridgeError::SourceMismatch {
                package: hello.package,
                theirs: hello.source_digest,
                ours: SIM_SOURCE_DIGEST.into(),
            });
        }
        if let Some(mismatch) = hello.mismatch() {
            return Err(worker.protocol(format!(
                "the worker's benchmark constants differ from the bridge's: {mismatch}"
            )));
        }
        worker.hello = hello;
        Ok(worker)
    }

    /// The worker's process ID.
    pub fn pid(&self) -> u32 {
        self.pid
    }

    /// The worker's `hello` reply (its constants, checked against this crate's at spawn).
    pub fn hello(&self) -> &Hello {
        &self.hello
    }

    /// Starts an episode of `task` from `seed` (train seeds even, test odd; docs/benchmark.md §14).
    pub fn reset(&mut self, task: &str, seed: u64) -> Result<Step, BridgeError> {
        self.episode = Episode { task: Some(task.to_string()), seed: Some(seed) };
        let frame = self.request(&json!({"op": "reset", "task": task, "seed": seed}))?;
        self.step_result(frame, Observe::Always)
    }

    /// Runs one primitive (`None`: a no-op step); the reply carries the images after it.
    pub fn step(&mut self, action: Option<&PickPlace>) -> Result<Step, BridgeError> {
        self.step_observing(action, Observe::Always)
    }

    /// Runs one primitive, with images after it as `observe` says (a policy needs none of the
    /// state its episode ends in: one render of three cameras fewer per episode).
    pub fn step_observing(
        &mut self,
        action: Option<&PickPlace>,
        observe: Observe,
    ) -> Result<Step, BridgeError> {
        let action = action.map(WireAction::from);
        let request = json!({"op": "step", "action": action, "observe": observe.wire()});
        let frame = self.request(&request)?;
        self.step_result(frame, observe)
    }

    /// The scripted oracle's next action (docs/benchmark.md §7.6); `None` when it gives up.
    pub fn oracle(&mut self) -> Result<Option<PickPlace>, BridgeError> {
        let frame = self.request(&json!({"op": "oracle"}))?;
        if !frame.header.contains_key("action") {
            return Err(self.protocol("oracle reply without \"action\"".into()));
        }
        let reply: OracleReply = self.header(frame, "oracle")?;
        Ok(reply.action.map(PickPlace::from))
    }

    /// Asks the worker to exit and waits for it.
    pub fn close(mut self) -> Result<(), BridgeError> {
        self.request(&json!({"op": "close"}))?;
        let _ = self.lock_child().wait();
        Ok(())
    }

    /// Kills the process (SIGKILL) without asking.
    pub fn kill(&mut self) {
        let mut child = self.lock_child();
        let _ = child.kill();
        let _ = child.wait();
    }

    fn lock_child(&self) -> std::sync::MutexGuard<'_, Child> {
        self.child.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn protocol(&self, message: String) -> BridgeError {
        BridgeError::Protocol { pid: self.pid, episode: self.episode.clone(), message }
    }

    fn died(&mut self, what: &std::io::Error) -> BridgeError {
        let status = match self.lock_child().try_wait() {
            Ok(Some(status)) => format!("; {status}"),
            _ => String::new(),
        };
        let message = if self.watchdog.fired.load(Ordering::SeqCst) {
            format!("no reply within {:?}: killed as hung ({what}{status})", self.timeout)
        } else {
            format!("{what}{status}")
        };
        BridgeError::Died { pid: self.pid, episode: self.episode.clone(), message }
    }

    fn request(&mut self, header: &Value) -> Result<Frame, BridgeError> {
        self.watchdog.arm(self.timeout);
        let frame = self.exchange(header);
        self.watchdog.disarm();
        frame
    }

    fn exchange(&mut self, header: &Value) -> Result<Frame, BridgeError> {
        if let Err(e) = protocol::write_request(&mut self.input, header) {
            return Err(self.died(&e));
        }
        let frame = match protocol::read_frame(&mut self.output) {
            Ok(frame) => frame,
            Err(ReadError::Io(e)) => return Err(self.died(&e)),
            Err(ReadError::Malformed(m)) => return Err(self.protocol(m)),
        };
        if frame.header.get("ok").and_then(Value::as_bool) == Some(true) {
            return Ok(frame);
        }
        let error = self.header::<ErrorReply>(frame, "error")?.error;
        Err(BridgeError::Python {
            episode: self.episode.clone(),
            kind: error.kind,
            message: error.message,
            traceback: error.traceback,
        })
    }

    /// A reply header as the serde type `T`; `what` names the reply in the error.
    fn header<T: DeserializeOwned>(&self, frame: Frame, what: &str) -> Result<T, BridgeError> {
        serde_json::from_value(Value::Object(frame.header))
            .map_err(|e| self.protocol(format!("malformed {what} reply: {e}")))
    }

    /// A step reply, whose images must be there exactly when `observe` asked for them.
    fn step_result(&self, mut frame: Frame, observe: Observe) -> Result<Step, BridgeError> {
        let pixels = N_CAMERAS * IMAGE_ROWS * IMAGE_COLS;
        let (color, depth) = (frame.take_array("color"), frame.take_array("depth"));
        let reply: StepReply = self.header(frame, "step")?;
        let obs = if observe.expects_images(reply.done) {
            let color = color
                .filter(|a| a.bytes.len() == pixels * 3)
                .ok_or_else(|| self.protocol("missing or mis-sized \"color\" array".into()))?;
            let depth = depth
                .and_then(|a| a.to_f32())
                .filter(|d| d.len() == pixels)
                .ok_or_else(|| self.protocol("missing or mis-sized \"depth\" array".into()))?;
            Some(Observation { color: color.bytes, depth })
        } else if color.is_some() || depth.is_some() {
            let message = format!("images in a step reply not to be observed ({observe:?})");
            return Err(self.protocol(message));
        } else {
            None
        };
        Ok(Step {
            obs,
            reward: reply.reward,
            done: reply.done,
            timed_out: reply.timed_out,
            info: reply.info,
            max_steps: reply.max_steps,
        })
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.watchdog.done.store(true, Ordering::SeqCst);
        let alive = matches!(self.lock_child().try_wait(), Ok(None));
        if alive {
            let _ = protocol::write_request(&mut self.input, &json!({"op": "close"}));
        }
        let mut child = self.lock_child();
        if alive {
            let _ = child.kill();
        }
        let _ = child.wait();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hello reply a worker with exactly this crate's constants sends.
    fn ours() -> Hello {
        let cameras = agent_cameras()
            .iter()
            .zip(["front", "left", "right"])
            .map(|(c, name)| {
                let q = c.rotation.quaternion();
                HelloCamera {
                    name: name.into(),
                    image_size: [c.image_size.0, c.image_size.1],
                    intrinsics: [c.fx, c.fy, c.cx, c.cy],
                    position: [c.position.x, c.position.y, c.position.z],
                    rotation: [q.i, q.j, q.k, q.w],
                    zrange: [0.01, 10.0],
                }
            })
            .collect();
        Hello {
            protocol: PROTOCOL_VERSION,
            pid: 1,
            source_digest: SIM_SOURCE_DIGEST.into(),
            package: "ravens_sim".into(),
            tasks: tptf_episode::tasks::TASKS.iter().map(|t| t.to_string()).collect(),
            workspace: HelloWorkspace {
                bounds: [AGENT.x, AGENT.y, AGENT.z],
                pixel_size: AGENT.pixel_size,
                heightmap_shape: [AGENT.rows() as usize, AGENT.cols() as usize],
            },
            cameras,
        }
    }

    #[test]
    fn a_worker_whose_constants_differ_in_any_one_place_is_refused() {
        assert_eq!(ours().mismatch(), None);
        let mut h = ours();
        h.tasks.pop();
        assert!(h.mismatch().unwrap().contains("tasks"));
        let mut h = ours();
        h.workspace.bounds[2][1] = 0.30; // the task-side z bound instead of the agent's
        assert!(h.mismatch().unwrap().contains("workspace"));
        let mut h = ours();
        h.workspace.heightmap_shape = [160, 320];
        assert!(h.mismatch().unwrap().contains("heightmap shape"));
        let mut h = ours();
        h.cameras[1].rotation[0] += 1e-9;
        assert!(h.mismatch().unwrap().contains("\"left\""));
        let mut h = ours();
        h.cameras[2].intrinsics[0] = 451.0;
        assert!(h.mismatch().unwrap().contains("\"right\""));
        let mut h = ours();
        h.cameras.pop();
        assert!(h.mismatch().unwrap().contains("2 cameras"));
    }
}
