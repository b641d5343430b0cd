//! The original agent's training sample of an episode (docs/benchmark.md §10.3: a step and its
//! labels) and SE(2) data augmentation (docs/benchmark.md §12.2), deterministic given an
//! [`Rng`]. Which episode each iteration uses is [`crate::sampler`]'s.
//!
//! Images are row-major: colour `(rows, cols, 3)` uint8 and height `(rows, cols)` in metres.
//! The transform works in `(x = column, y = row)` coordinates.

use crate::decode::Labels;
use crate::rng::Rng;
use crate::CoreError;
use std::f64::consts::PI;
use tptf_episode::{Episode, Heightmap, Pixel, Workspace};

/// Resamples of (θ, t) tried by [`augment`] before giving up.
pub const MAX_RESAMPLES: usize = 1000;

/// One training sample: the fused observation and its labels.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The fused colour and height map.
    pub map: Heightmap,
    /// Pick pixel, place pixel and rotation bin.
    pub labels: Labels,
}

impl Sample {
    fn check(&self) -> Result<(), CoreError> {
        self.map.check().map_err(|m| CoreError::Sampling { reason: format!("sample map: {m}") })
    }
}

/// One training sample of `episode` (docs/benchmark.md §10.3): a step drawn uniformly from `0..T` (the final
/// entry has no action), with labels from [`Labels::from_action`].
pub fn sample_step(
    episode: &Episode,
    ws: &Workspace,
    n_rotations: i64,
    rng: &mut Rng,
) -> Result<Sample, CoreError> {
    sample_step_indexed(episode, ws, n_rotations, rng).map(|(_, sample)| sample)
}

/// [`sample_step`] with the index of the step it drew.
pub fn sample_step_indexed(
    episode: &Episode,
    ws: &Workspace,
    n_rotations: i64,
    rng: &mut Rng,
) -> Result<(usize, Sample), CoreError> {
    let t = episode.n_actions();
    if t == 0 {
        return Err(CoreError::Sampling {
            reason: format!("episode of seed {} has no action", episode.seed),
        });
    }
    let k = rng.below(t as u64) as usize;
    let step = &episode.steps[k];
    let action = step.action.as_ref().ok_or_else(|| CoreError::Sampling {
        reason: format!("episode of seed {}: step {k} has no action", episode.seed),
    })?;
    let sample =
        Sample { map: step.map.clone(), labels: Labels::from_action(ws, action, n_rotations) };
    sample.check()?;
    Ok((k, sample))
}

/// A planar rigid transform `M = T(pivot) · [R(θ) | t] · T(−pivot)` in `(x = col, y = row)`
/// pixel coordinates, mapping source to destination (docs/benchmark.md §12.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se2 {
    /// Rotation angle θ in radians, `R(θ) = [[cos θ, −sin θ], [sin θ, cos θ]]`.
    pub theta: f64,
    /// Translation `(tx, ty)` in pixels.
    pub translation: [f64; 2],
    /// Pivot `(x, y)` of the rotation.
    pub pivot: [f64; 2],
}

impl Se2 {
    /// The identity about `pivot`.
    pub fn identity(pivot: [f64; 2]) -> Self {
        Self { theta: 0.0, translation: [0.0, 0.0], pivot }
    }

    /// Forward map of a point `(x, y)`: `R(θ)(p − c) + c + t`.
    pub fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, c) = self.theta.sin_cos();
        let (dx, dy) = (x - self.pivot[0], y - self.pivot[1]);
        (
            c * dx - s * dy + self.pivot[0] + self.translation[0],
            s * dx + c * dy + self.pivot[1] + self.translation[1],
        )
    }

    /// Inverse map of a point: `R(−θ)(p − c − t) + c`.
    pub fn apply_inverse(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, c) = self.theta.sin_cos();
        let dx = x - self.pivot[0] - self.translation[0];
        let dy = y - self.pivot[1] - self.translation[1];
        (c * dx + s * dy + self.pivot[0], -s * dx + c * dy + self.pivot[1])
    }

    /// The destination of a label pixel: the mapped point rounded (half to even, as numpy), or
    /// `None` if the exact or the rounded point falls outside a `rows × cols` image.
    pub fn map_pixel(&self, p: Pixel, rows: usize, cols: usize) -> Option<Pixel> {
        let (x, y) = self.apply(p.col as f64, p.row as f64);
        let inside = |x: f64, y: f64| x >= 0.0 && y >= 0.0 && x < cols as f64 && y < rows as f64;
        let (rx, ry) = (x.round_ties_even(), y.round_ties_even());
        (inside(x, y) && inside(rx, ry)).then(|| Pixel::new(ry as i64, rx as i64))
    }
}

/// Warps a colour and a height map by `m` with nearest-neighbour sampling: every destination
/// pixel takes the source pixel nearest to its inverse image; pixels with no source are 0.
pub fn warp(
    color: &[u8],
    height: &[f32],
    rows: usize,
    cols: usize,
    m: &Se2,
) -> (Vec<u8>, Vec<f32>) {
    let mut out_color = vec![0u8; rows * cols * 3];
    let mut out_height = vec![0f32; rows * cols];
    let (sin, cos) = m.theta.sin_cos();
    let ([px, py], [tx, ty]) = (m.pivot, m.translation);
    for r in 0..rows {
        for c in 0..cols {
            // the inverse map of `Se2::apply_inverse`, with the sine and cosine hoisted
            let (dx, dy) = (c as f64 - px - tx, r as f64 - py - ty);
            let (x, y) = (cos * dx + sin * dy + px, -sin * dx + cos * dy + py);
            // nearest neighbour as OpenCV's INTER_NEAREST on exact halves: floor(v + 0.5)
            let (sx, sy) = ((x + 0.5).floor(), (y + 0.5).floor());
            if sx < 0.0 || sy < 0.0 || sx >= cols as f64 || sy >= rows as f64 {
                continue;
            }
            let (src, dst) = (sy as usize * cols + sx as usize, r * cols + c);
            out_color[dst * 3..dst * 3 + 3].copy_from_slice(&color[src * 3..src * 3 + 3]);
            out_height[dst] = height[src];
        }
    }
    (out_color, out_height)
}

/// Applies a given transform to a sample: warps both maps and maps both label pixels; fails if
/// a label leaves the image. The rotation label is unchanged (docs/benchmark.md §12.2).
pub fn apply_transform(sample: &Sample, m: &Se2) -> Result<Sample, CoreError> {
    sample.check()?;
    let (rows, cols) = (sample.map.rows, sample.map.cols);
    let map_label = |p: Pixel| {
        m.map_pixel(p, rows, cols).ok_or_else(|| CoreError::Sampling {
            reason: format!("label (row {}, col {}) leaves the {rows}x{cols} image", p.row, p.col),
        })
    };
    let labels = Labels {
        pick: map_label(sample.labels.pick)?,
        place: map_label(sample.labels.place)?,
        rotation: sample.labels.rotation,
    };
    let (color, height) = warp(&sample.map.color, &sample.map.height, rows, cols, m);
    Ok(Sample { map: Heightmap { rows, cols, color, height }, labels })
}

/// Draws a random SE(2) transform (docs/benchmark.md §12.2): θ ~ N(0, (π/3)²), always drawn and then set to
/// 0 unless `rotate`; t ~ N(0, (min(rows, cols)/6)²) per axis (x first); pivot at the centre
/// `(cols/2, rows/2)`.
pub fn random_transform(rows: usize, cols: usize, rotate: bool, rng: &mut Rng) -> Se2 {
    let theta = rng.normal() * PI / 3.0;
    let sigma = rows.min(cols) as f64 / 6.0;
    let translation = [rng.normal() * sigma, rng.normal() * sigma];
    Se2 {
        theta: if rotate { theta } else { 0.0 },
        translation,
        pivot: [cols as f64 / 2.0, rows as f64 / 2.0],
    }
}

/// Random SE(2) augmentation of a sample (docs/benchmark.md §12.2): draws transforms by
/// [`random_transform`] until both label pixels stay inside the image (exact and rounded
/// coordinates), then applies it by [`apply_transform`]. Fails after [`MAX_RESAMPLES`] draws.
pub fn augment(sample: &Sample, rotate: bool, rng: &mut Rng) -> Result<Sample, CoreError> {
    sample.check()?;
    let (rows, cols) = (sample.map.rows, sample.map.cols);
    for _ in 0..MAX_RESAMPLES {
        let m = random_transform(rows, cols, rotate, rng);
        let inside = |p: Pixel| m.map_pixel(p, rows, cols).is_some();
        if inside(sample.labels.pick) && inside(sample.labels.place) {
            return apply_transform(sample, &m);
        }
    }
    Err(CoreError::Sampling {
        reason: format!(
            "no transform keeping labels {:?} and {:?} inside the {rows}x{cols} image in \
             {MAX_RESAMPLES} draws",
            sample.labels.pick, sample.labels.place
        ),
    })
}
