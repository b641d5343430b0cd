//! Deterministic fixtures and checks shared by the tests and benchmarks of every model crate,
//! so that each model is held to exactly the same standard.

use crate::decode::Labels;
use crate::model::PickPlaceModel;
use crate::train::{self, StepLosses};
use crate::CoreError;
use std::path::Path;
use std::sync::Mutex;
use tch::{Kind, Tensor};
use tptf_episode::Pixel;

/// Serialises every use of libtorch's global random generator by [`seeded`].
static RNG_LOCK: Mutex<()> = Mutex::new(());

/// Runs `f` with libtorch's global generator seeded by `seed`, holding a process-wide lock.
///
/// Tests of one binary run in parallel threads and share that generator: without the lock a
/// model built in one test could draw numbers in the middle of another test's initialisation,
/// making results depend on thread timing. Every test that draws random numbers goes through
/// here.
pub fn seeded<T>(seed: i64, f: impl FnOnce() -> T) -> T {
    let _guard = RNG_LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    tch::manual_seed(seed);
    f()
}

/// A seeded random `[6, h, w]` observation: colour uniform in 0–255, height uniform in
/// 0–5 cm repeated three times (the layout of docs/benchmark.md §12.1).
pub fn observation(h: i64, w: i64, seed: i64) -> Tensor {
    seeded(seed, || {
        let opts = (Kind::Float, tch::Device::Cpu);
        let color = Tensor::rand([3, h, w], opts) * 255.0;
        let height = Tensor::rand([1, h, w], opts) * 0.05;
        Tensor::cat(&[color, height.repeat([3, 1, 1])], 0)
    })
}

/// The labels used by the paper-input benchmarks (320×160 observation, 36 rotations).
pub fn paper_labels() -> Labels {
    Labels { pick: Pixel::new(150, 70), place: Pixel::new(60, 110), rotation: 7 }
}

/// Runs `steps + 1` Adam steps at `lr` on one sample; returns the first and last losses.
pub fn overfit(
    model: &dyn PickPlaceModel,
    obs: &Tensor,
    labels: &Labels,
    steps: usize,
    lr: f64,
) -> Result<(StepLosses, StepLosses), CoreError> {
    let mut opt = train::adam(model.var_store(), lr)?;
    let first = train::train_step(model, &mut opt, obs, labels)?;
    let mut last = first;
    for _ in 0..steps {
        last = train::train_step(model, &mut opt, obs, labels)?;
    }
    Ok((first, last))
}

/// Outcome of [`checkpoint_round_trip`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RoundTrip {
    /// `b` gave different place logits from `a` before loading (the check is not vacuous).
    pub differed_before: bool,
    /// After loading `a`'s checkpoint, `b`'s pick and place logits equal `a`'s bit for bit.
    pub identical_after: bool,
}

/// Saves `a` as safetensors under `dir`, loads it into `b` (same config, other weights) and
/// compares their logits on `obs` with the place map conditioned on `pick`.
pub fn checkpoint_round_trip(
    a: &dyn PickPlaceModel,
    b: &mut dyn PickPlaceModel,
    obs: &Tensor,
    pick: Pixel,
    dir: &Path,
) -> Result<RoundTrip, CoreError> {
    std::fs::create_dir_all(dir).map_err(|source| CoreError::Io { path: dir.into(), source })?;
    let path = dir.join("model.safetensors");
    crate::checkpoint::save_weights(a.var_store(), &path)?;
    let x = a.forward_t(obs, Some(pick), false)?;
    let before = b.forward_t(obs, Some(pick), false)?;
    crate::checkpoint::load_weights(b.var_store_mut(), &path)?;
    let y = b.forward_t(obs, Some(pick), false)?;
    Ok(RoundTrip {
        differed_before: !before.place.equal(&x.place),
        identical_after: x.pick.equal(&y.pick) && x.place.equal(&y.place),
    })
}

/// Asserts the safetensors round trip of a model family: a model built by `make(6)` is saved and
/// loaded into one built by `make(7)`, which must first differ and then match bit for bit on an
/// `h × w` observation (pick at the centre). Panics naming `what`.
pub fn assert_checkpoint_round_trip<M: PickPlaceModel>(
    what: &str,
    make: impl Fn(i64) -> M,
    h: i64,
    w: i64,
) {
    let dir = std::env::temp_dir().join(format!("tptf-{what}-ckpt-{}", std::process::id()));
    let mut b = make(7);
    let obs = observation(h, w, 8);
    let rt = checkpoint_round_trip(&make(6), &mut b, &obs, Pixel::new(h / 2, w / 2), &dir)
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    std::fs::remove_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    assert!(rt.differed_before, "{what}: differently seeded models must differ");
    assert!(rt.identical_after, "{what}: logits changed across the checkpoint round trip");
}

/// Asserts that `model` (at the 320×160 paper input) lands within `tol` (relative) of its row
/// of thesis Table 4.3 in parameters and forward MACs under the thesis convention, and that the
/// true per-step count exceeds the thesis convention's. Panics naming the model.
pub fn assert_table_4_3_row(model: &dyn PickPlaceModel, tol: f64) {
    use crate::complexity::{parameter_count, Convention};
    let name = model.name();
    let row = crate::thesis::table_4_3(name)
        .unwrap_or_else(|| panic!("{name}: no row in thesis Table 4.3"));
    let params_m = parameter_count(model.var_store()) as f64 / 1e6;
    let thesis = model.forward_counts(Convention::Thesis, 320, 160);
    let truth = model.forward_counts(Convention::TrueStep, 320, 160);
    let gmacs = thesis.macs / 1e9;
    assert!((params_m / row.params_m - 1.0).abs() < tol, "{name}: {params_m} M params");
    assert!((gmacs / row.forward_gmacs - 1.0).abs() < tol, "{name}: {gmacs} forward GMACs");
    assert!(
        truth.flops > thesis.flops && truth.macs > thesis.macs,
        "{name}: the true step must count more than the thesis convention (padding, attention, FFTs)"
    );
}
