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

/// A batch of three seeded `[6, h, w]` observations whose expert picks lie at two opposite
/// corners and the centre (the crops around them reach into the padding), with different
/// place pixels and rotation bins (of `n_rotations`).
pub fn border_batch(h: i64, w: i64, n_rotations: i64) -> Vec<(Tensor, Labels)> {
    let labels = [
        Labels { pick: Pixel::new(0, 0), place: Pixel::new(h - 1, w / 3), rotation: 0 },
        Labels {
            pick: Pixel::new(h - 1, w - 1),
            place: Pixel::new(1, w - 2),
            rotation: (n_rotations - 1).max(0),
        },
        Labels {
            pick: Pixel::new(h / 2, w / 2),
            place: Pixel::new(h / 3, 0),
            rotation: 1 % n_rotations,
        },
    ];
    labels.into_iter().zip(10..).map(|(l, seed)| (observation(h, w, seed), l)).collect()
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

/// The training step of a batch without a batched forward pass, kept as the reference the
/// batched [`train::train_batch_step`] is held to: each sample's forward and backward pass in
/// turn, `(pick + place) / B` accumulating into the gradients, then one Adam update. Returns
/// the mean losses. No non-finite checks.
pub fn accumulated_batch_step(
    model: &dyn PickPlaceModel,
    opt: &mut crate::optim::Adam,
    batch: &[(Tensor, &Labels)],
) -> Result<StepLosses, CoreError> {
    let n = batch.len() as f64;
    opt.zero_grad();
    let mut mean = StepLosses { pick: 0.0, place: 0.0 };
    for (obs, labels) in batch {
        let (pick, place) = train::losses(model, obs, labels, true)?;
        ((&pick + &place) / n).backward();
        mean.pick += pick.double_value(&[]) / n;
        mean.place += place.double_value(&[]) / n;
    }
    opt.update();
    Ok(mean)
}

/// Every trainable variable of a model, detached copies in name order.
pub fn weights(model: &dyn PickPlaceModel) -> Vec<(String, Tensor)> {
    let mut vars: Vec<(String, Tensor)> =
        model.var_store().variables().into_iter().map(|(n, t)| (n, t.detach().copy())).collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    vars
}

/// The largest absolute difference between two models' variables (as [`weights`] lists them).
pub fn max_weight_difference(a: &[(String, Tensor)], b: &[(String, Tensor)]) -> f64 {
    assert_eq!(a.len(), b.len(), "the models have different variables");
    a.iter()
        .zip(b)
        .map(|((n, x), (m, y))| {
            assert_eq!(n, m, "the models have different variables");
            (x - y).abs().max().double_value(&[])
        })
        .fold(0.0, f64::max)
}

/// Asserts that a batch of one through the batched path is the single-sample path bit for bit:
/// `forward_batch_t` on `obs.unsqueeze(0)` gives [`PickPlaceModel::forward_t`]'s logits (given
/// and argmax pick) exactly, and [`train::train_batch_step`] of one sample leaves exactly the
/// weights and losses of [`train::train_step`]. Models come from `make(seed)` (same seed, same
/// weights); `obs` is `[6, H, W]`. Panics naming `what`.
pub fn assert_batch_of_one_is_bit_identical<M: PickPlaceModel>(
    what: &str,
    make: impl Fn(i64) -> M,
    obs: &Tensor,
    labels: &Labels,
) {
    let model = make(0);
    let batch = obs.unsqueeze(0);
    for pick in [Some(labels.pick), None] {
        let single = model.forward_t(obs, pick, true).unwrap();
        let picks = pick.map(|p| vec![p]);
        let batched = model.forward_batch_t(&batch, picks.as_deref(), true).unwrap();
        assert_eq!(batched.pick.size()[0], 1, "{what}: one sample");
        assert_eq!(batched.pick_pixels, [single.pick_pixel], "{what}: pick pixel ({pick:?})");
        assert!(batched.pick.get(0).equal(&single.pick), "{what}: pick logits ({pick:?})");
        assert!(batched.place.get(0).equal(&single.place), "{what}: place logits ({pick:?})");
    }
    let (a, b) = (make(1), make(1));
    let mut opt_a = train::adam(a.var_store(), 1e-3).unwrap();
    let mut opt_b = train::adam(b.var_store(), 1e-3).unwrap();
    let la = train::train_step(&a, &mut opt_a, obs, labels).unwrap();
    let lb = train::train_batch_step(&b, &mut opt_b, &[(obs.shallow_clone(), labels)]).unwrap();
    assert_eq!(la, lb, "{what}: losses of a batch of one");
    let (wa, wb) = (weights(&a), weights(&b));
    assert!(max_weight_difference(&wa, &weights(&make(1))) > 0.0, "{what}: the step moved nothing");
    for ((n, x), (_, y)) in wa.iter().zip(&wb) {
        assert!(x.equal(y), "{what}: {n} differs after one step of a batch of one");
    }
}

/// Asserts that the batched training step on `batch` (one forward and one backward pass,
/// [`train::train_batch_step`]) lands within `tol` of [`accumulated_batch_step`]'s, the
/// per-sample procedure: the mean losses (relative to `1 +` the loss), every gradient
/// (relative to its variable's largest), and every parameter after the Adam update whose
/// gradient is above rounding level ([`step_difference`]). Also that the batched logits are
/// within `tol` (relative to the largest logit) of each sample's
/// [`PickPlaceModel::forward_t`], that acting picks each sample's argmax, and that the step is
/// not the step of the batch's first sample alone (so the comparison can fail). Models come
/// from `make(seed)`. Panics naming `what`.
pub fn assert_batched_step_matches_accumulated<M: PickPlaceModel>(
    what: &str,
    make: impl Fn(i64) -> M,
    batch: &[(Tensor, Labels)],
    tol: f64,
) {
    let batch: Vec<(Tensor, &Labels)> = batch.iter().map(|(o, l)| (o.shallow_clone(), l)).collect();
    let obs = Tensor::stack(&batch.iter().map(|(o, _)| o.shallow_clone()).collect::<Vec<_>>(), 0);
    let picks: Vec<Pixel> = batch.iter().map(|(_, l)| l.pick).collect();
    let model = make(2);
    let batched = model.forward_batch_t(&obs, Some(&picks), true).unwrap();
    let each = crate::model::forward_each(&model, &obs, Some(&picks), true).unwrap();
    assert_eq!(batched.pick_pixels, picks, "{what}: the given picks");
    for (part, x, y) in
        [("pick", &batched.pick, &each.pick), ("place", &batched.place, &each.place)]
    {
        assert_eq!(x.size(), y.size(), "{what}: {part} logits' shape");
        let scale = 1.0 + y.abs().max().double_value(&[]);
        let d = (x - y).abs().max().double_value(&[]) / scale;
        assert!(d < tol, "{what}: batched {part} logits {d} (relative) from each sample's");
    }
    let acting = model.forward_batch_t(&obs, None, false).unwrap();
    for (b, &p) in acting.pick_pixels.iter().enumerate() {
        let want = crate::decode::argmax(&acting.pick.get(b as i64)).pixel;
        assert_eq!(p, want, "{what}: acting picks sample {b}'s argmax");
    }
    let (a, b, c) = (make(3), make(3), make(3));
    let mut opt_a = train::adam(a.var_store(), 1e-3).unwrap();
    let mut opt_b = train::adam(b.var_store(), 1e-3).unwrap();
    let mut opt_c = train::adam(c.var_store(), 1e-3).unwrap();
    let la = train::train_batch_step(&a, &mut opt_a, &batch).unwrap();
    let lb = accumulated_batch_step(&b, &mut opt_b, &batch).unwrap();
    // Relative to 1 + the loss: an fp32 place loss in the tens is rounded by several 1e-6.
    let close = |x: f64, y: f64| (x - y).abs() < tol * (1.0 + y.abs());
    assert!(close(la.pick, lb.pick), "{what}: mean pick loss {la:?} against {lb:?}");
    assert!(close(la.place, lb.place), "{what}: mean place loss {la:?} against {lb:?}");
    let d = step_difference(&a, &b);
    assert!(
        d.gradient < tol && d.weight < tol,
        "{what}: the batched step is {d:?} from the accumulated per-sample step"
    );
    train::train_step(&c, &mut opt_c, &batch[0].0, batch[0].1).unwrap();
    let d = step_difference(&a, &c);
    assert!(
        d.gradient > 10.0 * tol && d.weight > 10.0 * tol,
        "{what}: a batch must not step like its first sample alone ({d:?})"
    );
}

/// The gradient below which an element's gradient is rounding noise for [`step_difference`]:
/// where the exact gradient is zero (the last bias of a pick head, as the softmax ignores a
/// constant shift of its logits), two roundings of the same sum leave ~1e-7, and Adam's first
/// step, `lr · g / (|g| + ε)` with ε = 1e-7, turns that noise into a move of up to `lr`. Above
/// it, a rounding difference δ in `g` moves the step by `lr · ε · δ / g²`, far below 1e-5.
pub const ROUNDING_GRADIENT: f64 = 1e-5;

/// How far apart two models are after one optimiser step each from the same weights
/// ([`step_difference`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepDifference {
    /// The largest difference of a gradient element (every variable), relative to
    /// `1 + ` the largest gradient of its variable in `b` (the correlation's gradients reach the
    /// tens, where fp32 rounds by more than 1e-6).
    pub gradient: f64,
    /// The largest absolute difference of a weight element whose gradient (in `b`) is at least
    /// [`ROUNDING_GRADIENT`].
    pub weight: f64,
    /// Weight elements left out of [`StepDifference::weight`]: gradients below the threshold.
    pub rounding_level: i64,
}

/// Compares two models of the same variables after one step each: their gradients (still held
/// after the update) and their weights, the latter where the gradient is above rounding level
/// (see [`ROUNDING_GRADIENT`]). A variable without a gradient counts as a zero gradient.
pub fn step_difference(a: &dyn PickPlaceModel, b: &dyn PickPlaceModel) -> StepDifference {
    let (va, vb) = (a.var_store().variables(), b.var_store().variables());
    assert_eq!(va.len(), vb.len(), "the models have different variables");
    let grad = |t: &Tensor| {
        let g = t.grad();
        if g.defined() {
            g
        } else {
            t.zeros_like()
        }
    };
    let mut d = StepDifference { gradient: 0.0, weight: 0.0, rounding_level: 0 };
    for (name, x) in &va {
        let y = vb.get(name).unwrap_or_else(|| panic!("{name}: only in one model"));
        let (gx, gy) = (grad(x), grad(y));
        let scale = 1.0 + gy.abs().max().double_value(&[]);
        d.gradient = d.gradient.max((&gx - &gy).abs().max().double_value(&[]) / scale);
        let above = gy.abs().ge(ROUNDING_GRADIENT);
        let moved = (x.detach() - y.detach()).abs() * above.to_kind(Kind::Float);
        d.weight = d.weight.max(moved.max().double_value(&[]));
        d.rounding_level += gy.numel() as i64 - above.sum(Kind::Int64).int64_value(&[]);
    }
    d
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
