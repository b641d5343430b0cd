//! Adam whose whole state can be checkpointed (docs/benchmark.md §12.7: lr 1e-4, β = (0.9, 0.999),
//! ε = 1e-7, no weight decay).
//!
//! libtorch's optimisers do not expose their moment buffers through `tch`, so a run that is
//! killed and resumed could not continue with the same optimiser state. This implementation
//! keeps the first and second moments as ordinary tensors, saved beside the weights, and
//! follows PyTorch's `torch.optim.Adam` update:
//!
//! ```text
//! m ← β1·m + (1 − β1)·g          v ← β2·v + (1 − β2)·g²
//! p ← p − (lr / (1 − β1ᵗ)) · m / (√v / √(1 − β2ᵗ) + ε)
//! ```

use crate::CoreError;
use std::path::Path;
use tch::{nn, Kind, Tensor};

/// Adam over the trainable variables of a var store, in name order.
#[derive(Debug)]
pub struct Adam {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator ε.
    pub eps: f64,
    step: i64,
    names: Vec<String>,
    params: Vec<Tensor>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
}

impl Adam {
    /// Adam with the original agent's moments and ε over every trainable variable of `vs`.
    pub fn new(vs: &nn::VarStore, lr: f64) -> Self {
        let mut vars: Vec<(String, Tensor)> =
            vs.variables().into_iter().filter(|(_, t)| t.requires_grad()).collect();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        let m = vars.iter().map(|(_, t)| t.zeros_like()).collect();
        let v = vars.iter().map(|(_, t)| t.zeros_like()).collect();
        let (names, params) = vars.into_iter().unzip();
        Self { lr, beta1: 0.9, beta2: 0.999, eps: 1e-7, step: 0, names, params, m, v }
    }

    /// Number of updates made so far.
    pub fn steps(&self) -> i64 {
        self.step
    }

    /// Clears every parameter's gradient.
    pub fn zero_grad(&mut self) {
        for p in &mut self.params {
            p.zero_grad();
        }
    }

    /// Clears the gradients, back-propagates `loss` and makes one update.
    pub fn backward_step(&mut self, loss: &Tensor) {
        self.zero_grad();
        loss.backward();
        self.update();
    }

    /// One Adam update from the current gradients (parameters without a gradient are skipped).
    pub fn update(&mut self) {
        let _guard = tch::no_grad_guard();
        self.step += 1;
        let bc1 = 1.0 - self.beta1.powi(self.step as i32);
        let bc2 = 1.0 - self.beta2.powi(self.step as i32);
        let step_size = self.lr / bc1;
        for ((p, m), v) in self.params.iter_mut().zip(&mut self.m).zip(&mut self.v) {
            let g = p.grad();
            if !g.defined() {
                continue;
            }
            m.copy_(&(&*m * self.beta1 + &g * (1.0 - self.beta1)));
            v.copy_(&(&*v * self.beta2 + (&g * &g) * (1.0 - self.beta2)));
            let denom = v.sqrt() / bc2.sqrt() + self.eps;
            let _ = p.g_sub_(&(&*m / denom * step_size));
        }
    }

    /// Saves the moments and the step count as safetensors (`m.<var>`, `v.<var>`, `step`),
    /// atomically.
    pub fn save(&self, path: &Path) -> Result<(), CoreError> {
        let mut tensors: Vec<(String, Tensor)> = Vec::with_capacity(2 * self.names.len() + 1);
        tensors.push(("step".into(), Tensor::from_slice(&[self.step])));
        for (name, (m, v)) in self.names.iter().zip(self.m.iter().zip(&self.v)) {
            tensors.push((format!("m.{name}"), m.shallow_clone()));
            tensors.push((format!("v.{name}"), v.shallow_clone()));
        }
        tptf_episode::write_atomic_with(path, |tmp| {
            Tensor::write_safetensors(&tensors, tmp)
                .map_err(|source| CoreError::Checkpoint { path: path.into(), source })
        })
    }

    /// Restores the state written by [`Adam::save`]; every variable's moments must be present
    /// with the right shape.
    pub fn load(&mut self, path: &Path) -> Result<(), CoreError> {
        let bad = |message: String| CoreError::CheckpointContent { path: path.into(), message };
        let tensors: std::collections::HashMap<String, Tensor> = Tensor::read_safetensors(path)
            .map_err(|source| CoreError::Checkpoint { path: path.into(), source })?
            .into_iter()
            .collect();
        let step = tensors.get("step").ok_or_else(|| bad("no `step` entry".into()))?;
        let _guard = tch::no_grad_guard();
        for (i, name) in self.names.iter().enumerate() {
            for (prefix, dst) in [("m", &mut self.m[i]), ("v", &mut self.v[i])] {
                let key = format!("{prefix}.{name}");
                let src = tensors.get(&key).ok_or_else(|| bad(format!("no `{key}` entry")))?;
                if src.size() != dst.size() {
                    return Err(bad(format!(
                        "`{key}` has shape {:?}, the model's variable {:?}",
                        src.size(),
                        dst.size()
                    )));
                }
                dst.copy_(&src.to_kind(Kind::Float).to_device(dst.device()));
            }
        }
        self.step = step.int64_value(&[0]);
        Ok(())
    }
}
