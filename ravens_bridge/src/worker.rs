//! One simulator worker: a `python -m ravens_sim worker` child process driven over its standard
//! streams with the framed protocol of [`crate::protocol`].

use crate::error::{BridgeError, Episode};
use crate::protocol::{self, Frame, ReadError};
use crate::types::{Observation, Step, IMAGE_COLS, IMAGE_ROWS, N_CAMERAS};
use serde_json::{json, Value};
use std::io::{BufReader, BufWriter};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use tptf_core::dataset::{Info, ObjectState};
use tptf_core::decode::{PickPlace, Pose};

/// Protocol version this crate speaks (`ravens_sim.worker.PROTOCOL_VERSION`).
pub const PROTOCOL_VERSION: u64 = 1;

/// The renderer of the agent cameras.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Renderer {
    /// PyBullet's CPU TinyRenderer, as the published datasets (spec §3.2).
    #[default]
    Tiny,
    /// PyBullet's EGL plugin.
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
    /// Agent-camera renderer.
    pub renderer: Renderer,
    /// Asset cache directory (default: the package's).
    pub assets: Option<PathBuf>,
}

impl WorkerConfig {
    /// `$TPTF_PYTHON`, else `.venv/bin/python` below the current directory or any parent, else
    /// `python3` from `PATH`; TinyRenderer; default asset cache.
    pub fn from_env() -> Self {
        let python = std::env::var_os("TPTF_PYTHON").map(PathBuf::from).unwrap_or_else(|| {
            std::env::current_dir()
                .ok()
                .and_then(|dir| {
                    dir.ancestors().map(|d| d.join(".venv/bin/python")).find(|p| p.exists())
                })
                .unwrap_or_else(|| PathBuf::from("python3"))
        });
        Self { python, renderer: Renderer::Tiny, assets: None }
    }
}

/// A running simulator process.
#[derive(Debug)]
pub struct Worker {
    child: Child,
    input: BufWriter<ChildStdin>,
    output: BufReader<ChildStdout>,
    pid: u32,
    episode: Episode,
}

impl Worker {
    /// Starts a worker and checks that it speaks [`PROTOCOL_VERSION`].
    pub fn spawn(config: &WorkerConfig) -> Result<Self, BridgeError> {
        let mut cmd = Command::new(&config.python);
        cmd.args(["-m", "ravens_sim", "worker", "--renderer", config.renderer.as_str()]);
        if let Some(assets) = &config.assets {
            cmd.arg("--assets").arg(assets);
        }
        // One simulator per process: keep numpy from spawning a thread per core in each.
        cmd.env("OMP_NUM_THREADS", "1").env("OPENBLAS_NUM_THREADS", "1");
        cmd.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::inherit());
        let spawn_err = |source| BridgeError::Spawn { python: config.python.clone(), source };
        let mut child = cmd.spawn().map_err(spawn_err)?;
        let pid = child.id();
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            return Err(spawn_err(std::io::Error::other("child streams missing")));
        };
        let mut worker = Self {
            child,
            input: BufWriter::new(stdin),
            output: BufReader::with_capacity(1 << 20, stdout),
            pid,
            episode: Episode::default(),
        };
        let hello = worker.request(&json!({"op": "hello"}))?;
        let version = hello.header.get("protocol").and_then(Value::as_u64);
        if version != Some(PROTOCOL_VERSION) {
            return Err(worker.protocol(format!(
                "worker speaks protocol {version:?}, this bridge speaks {PROTOCOL_VERSION}"
            )));
        }
        Ok(worker)
    }

    /// The worker's process ID.
    pub fn pid(&self) -> u32 {
        self.pid
    }

    /// Starts an episode of `task` from `seed` (train seeds even, test odd; spec §14).
    pub fn reset(&mut self, task: &str, seed: u64) -> Result<Step, BridgeError> {
        self.episode = Episode { task: Some(task.to_string()), seed: Some(seed) };
        let frame = self.request(&json!({"op": "reset", "task": task, "seed": seed}))?;
        self.step_result(frame)
    }

    /// Runs one primitive (`None`: a no-op step).
    pub fn step(&mut self, action: Option<&PickPlace>) -> Result<Step, BridgeError> {
        let action = action.map(action_json);
        let frame = self.request(&json!({"op": "step", "action": action}))?;
        self.step_result(frame)
    }

    /// The scripted oracle's next action (spec §7.6); `None` when it gives up.
    pub fn oracle(&mut self) -> Result<Option<PickPlace>, BridgeError> {
        let frame = self.request(&json!({"op": "oracle"}))?;
        match frame.header.get("action") {
            None => Err(self.protocol("oracle reply without \"action\"".into())),
            Some(Value::Null) => Ok(None),
            Some(v) => {
                parse_action(v).map(Some).ok_or_else(|| self.protocol(format!("bad action {v}")))
            }
        }
    }

    /// Asks the worker to exit and waits for it.
    pub fn close(mut self) -> Result<(), BridgeError> {
        self.request(&json!({"op": "close"}))?;
        let _ = self.child.wait();
        Ok(())
    }

    /// Kills the process (SIGKILL) without asking.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    fn protocol(&self, message: String) -> BridgeError {
        BridgeError::Protocol { pid: self.pid, episode: self.episode.clone(), message }
    }

    fn died(&mut self, what: &std::io::Error) -> BridgeError {
        let status = match self.child.try_wait() {
            Ok(Some(status)) => format!("; {status}"),
            _ => String::new(),
        };
        BridgeError::Died {
            pid: self.pid,
            episode: self.episode.clone(),
            message: format!("{what}{status}"),
        }
    }

    fn request(&mut self, header: &Value) -> Result<Frame, BridgeError> {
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
        let error = frame.header.get("error");
        let field = |k: &str| {
            error.and_then(|e| e.get(k)).and_then(Value::as_str).unwrap_or_default().to_string()
        };
        Err(BridgeError::Python {
            episode: self.episode.clone(),
            kind: field("type"),
            message: field("message"),
            traceback: field("traceback"),
        })
    }

    fn step_result(&self, mut frame: Frame) -> Result<Step, BridgeError> {
        let pixels = N_CAMERAS * IMAGE_ROWS * IMAGE_COLS;
        let color = frame
            .take_array("color")
            .filter(|a| a.bytes.len() == pixels * 3)
            .ok_or_else(|| self.protocol("missing or mis-sized \"color\" array".into()))?;
        let depth = frame
            .take_array("depth")
            .and_then(|a| a.to_f32())
            .filter(|d| d.len() == pixels)
            .ok_or_else(|| self.protocol("missing or mis-sized \"depth\" array".into()))?;
        let h = &frame.header;
        let num = |k: &str| h.get(k).and_then(Value::as_f64);
        let flag = |k: &str| h.get(k).and_then(Value::as_bool);
        let (Some(reward), Some(done), Some(timed_out), Some(max_steps)) =
            (num("reward"), flag("done"), flag("timed_out"), num("max_steps"))
        else {
            return Err(self.protocol(format!("incomplete step reply {h:?}")));
        };
        let info = h
            .get("info")
            .and_then(parse_info)
            .ok_or_else(|| self.protocol("missing or malformed \"info\"".into()))?;
        Ok(Step {
            obs: Observation { color: color.bytes, depth },
            reward,
            done,
            timed_out,
            info,
            max_steps: max_steps as usize,
        })
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = protocol::write_request(&mut self.input, &json!({"op": "close"}));
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

fn action_json(action: &PickPlace) -> Value {
    let pose = |p: &Pose| json!([p.position, p.orientation]);
    json!({"pose0": pose(&action.pose0), "pose1": pose(&action.pose1)})
}

fn floats<const N: usize>(v: &Value) -> Option<[f64; N]> {
    let items = v.as_array().filter(|a| a.len() == N)?;
    let mut out = [0.0; N];
    for (o, item) in out.iter_mut().zip(items) {
        *o = item.as_f64()?;
    }
    Some(out)
}

fn parse_action(v: &Value) -> Option<PickPlace> {
    let pose = |key: &str| {
        let pair = v.get(key)?.as_array().filter(|a| a.len() == 2)?;
        Some(Pose { position: floats(&pair[0])?, orientation: floats(&pair[1])? })
    };
    Some(PickPlace { pose0: pose("pose0")?, pose1: pose("pose1")? })
}

fn parse_info(v: &Value) -> Option<Info> {
    v.as_object()?
        .iter()
        .map(|(id, state)| {
            let state = ObjectState {
                position: floats(state.get("position")?)?,
                orientation: floats(state.get("orientation")?)?,
                dimensions: floats(state.get("dimensions")?)?,
            };
            Some((id.parse().ok()?, state))
        })
        .collect()
}
