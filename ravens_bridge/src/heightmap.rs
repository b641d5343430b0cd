//! Orthographic heightmaps from the agent cameras' perspective depth images (docs/benchmark.md §4.1,
//! §4.2).
//!
//! * §4.1, one camera: every pixel is back-projected along its precomputed world-frame ray
//!   (`p = ray · d + t`, in `f64`), cropped to `x0 ≤ x < x1, y0 ≤ y < y1, z0 ≤ z < z1`,
//!   floor-binned onto the grid (clipped), and the highest point of each cell sets its height
//!   (`z − z0`, as `f32`) and colour. Ties go to the later point in row-major pixel order, as
//!   with the numpy reference's stable sort. Empty cells are height 0, colour (0, 0, 0).
//! * §4.2, fusion: height is the per-cell maximum over cameras; colour is the mean over the
//!   cameras whose colour there is not pure black, in `f64`, rounded half to even (numpy's
//!   `np.round`) and cast to `u8`; (0, 0, 0) where no camera is valid.
//!
//! The numpy reference is `ravens_sim.heightmap` (`ravens_bridge/python`); the integration tests
//! check this module against it on simulator scenes.

pub use tptf_episode::Heightmap;
use tptf_episode::{Workspace, AGENT};

use crate::camera::{agent_cameras, Camera};

/// A buffer handed to [`Fusion::reconstruct`] or [`Fusion::fuse`] has the wrong size, or the
/// camera index is out of range.
#[derive(Debug, thiserror::Error)]
pub enum FusionError {
    /// A buffer's length does not match the cameras' image sizes.
    #[error("`{buffer}` buffer has {got} elements, expected {expected}")]
    BufferLength {
        /// Which buffer: `color`, `depth` (one camera) or `colors`, `depths` (all cameras).
        buffer: &'static str,
        /// Expected number of elements.
        expected: usize,
        /// Number of elements received.
        got: usize,
    },
    /// [`Fusion::reconstruct`] was asked for a camera the fusion does not have.
    #[error("camera {camera} does not exist: the fusion has {count} cameras")]
    NoSuchCamera {
        /// The requested camera index.
        camera: usize,
        /// Number of cameras.
        count: usize,
    },
}

/// One camera's precomputed world-frame rays.
#[derive(Debug, Clone)]
struct Rays {
    /// Image pixels (H · W).
    pixels: usize,
    /// Per pixel, row-major: `R · ((c − cx)/fx, (r − cy)/fy, 1)`, so that the world point is
    /// `ray · depth + origin` (multiply, then add, unfused, as numpy does).
    dirs: Vec<[f64; 3]>,
    /// Camera position.
    origin: [f64; 3],
}

impl Rays {
    fn new(camera: &Camera) -> Self {
        let (h, w) = camera.image_size;
        let r = camera.rotation_matrix();
        let mut dirs = Vec::with_capacity(h * w);
        for row in 0..h {
            let b = (row as f64 - camera.cy) / camera.fy;
            for col in 0..w {
                let a = (col as f64 - camera.cx) / camera.fx;
                // `b·R[j,1] + a·R[j,0]` fused, then `+ R[j,2]`: the rounding of the numpy
                // reference's `cam @ R.T`, whose OpenBLAS dgemm kernel accumulates over k with
                // FMA. Plain mul-then-add differs by 1 ulp on ~20 % of the rays, which moves
                // the winner of a few cells (different colour, same f32 height).
                dirs.push([
                    b.mul_add(r[(0, 1)], a * r[(0, 0)]) + r[(0, 2)],
                    b.mul_add(r[(1, 1)], a * r[(1, 0)]) + r[(1, 2)],
                    b.mul_add(r[(2, 1)], a * r[(2, 0)]) + r[(2, 2)],
                ]);
            }
        }
        let p = camera.position;
        Self { pixels: h * w, dirs, origin: [p.x, p.y, p.z] }
    }
}

/// Sentinel for "no point in this cell" in the per-cell winner buffer.
const EMPTY: usize = usize::MAX;

/// Heightmap reconstruction and fusion for a fixed set of cameras and bounds (docs/benchmark.md §4.1, §4.2).
///
/// Build it once: it precomputes every camera's per-pixel world-frame ray directions (`f64`).
#[derive(Debug, Clone)]
pub struct Fusion {
    rays: Vec<Rays>,
    bounds: Workspace,
    rows: usize,
    cols: usize,
}

impl Fusion {
    /// Fusion of `cameras` (in observation order) onto the grid of `bounds`.
    pub fn new(cameras: &[Camera], bounds: &Workspace) -> Self {
        Self {
            rays: cameras.iter().map(Rays::new).collect(),
            bounds: *bounds,
            rows: bounds.rows().max(0) as usize,
            cols: bounds.cols().max(0) as usize,
        }
    }

    /// The agent's fusion: [`agent_cameras`] with the agent bounds [`AGENT`] (z-max 0.28).
    pub fn agent() -> Self {
        Self::new(&agent_cameras(), &AGENT)
    }

    /// Number of cameras.
    pub fn num_cameras(&self) -> usize {
        self.rays.len()
    }

    /// Heightmap rows (along world y).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Heightmap columns (along world x).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// One camera's map (docs/benchmark.md §4.1). `color`: `H*W*3` RGB bytes (480 × 640 for the agent),
    /// `depth`: `H*W` metric depths along the optical axis, both row-major.
    pub fn reconstruct(
        &self,
        camera: usize,
        color: &[u8],
        depth: &[f32],
    ) -> Result<Heightmap, FusionError> {
        let rays = self
            .rays
            .get(camera)
            .ok_or(FusionError::NoSuchCamera { camera, count: self.rays.len() })?;
        check_len("color", rays.pixels * 3, color.len())?;
        check_len("depth", rays.pixels, depth.len())?;
        let cells = self.rows * self.cols;
        let mut best_z = vec![f64::NEG_INFINITY; cells];
        let mut best_px = vec![EMPTY; cells];
        self.bin(rays, depth, &mut best_z, &mut best_px);
        let mut map = Heightmap {
            rows: self.rows,
            cols: self.cols,
            color: vec![0; cells * 3],
            height: vec![0.0; cells],
        };
        for (cell, (&z, &px)) in best_z.iter().zip(&best_px).enumerate() {
            if px != EMPTY {
                map.height[cell] = (z - self.bounds.z[0]) as f32;
                map.color[3 * cell..3 * cell + 3].copy_from_slice(&color[3 * px..3 * px + 3]);
            }
        }
        Ok(map)
    }

    /// All cameras fused (docs/benchmark.md §4.2). `colors`: every camera's `H*W*3` RGB image, contiguous
    /// and camera-major (as numpy's `(3, 480, 640, 3)`); `depths`: every camera's `H*W` depths
    /// (as `(3, 480, 640)`).
    pub fn fuse(&self, colors: &[u8], depths: &[f32]) -> Result<Heightmap, FusionError> {
        let total: usize = self.rays.iter().map(|r| r.pixels).sum();
        check_len("colors", total * 3, colors.len())?;
        check_len("depths", total, depths.len())?;
        let cells = self.rows * self.cols;
        let z0 = self.bounds.z[0];
        let mut best_z = vec![f64::NEG_INFINITY; cells];
        let mut best_px = vec![EMPTY; cells];
        let mut height = vec![0.0f32; cells];
        let mut sums = vec![0u32; cells * 3];
        let mut counts = vec![0u32; cells];
        let mut offset = 0;
        for rays in &self.rays {
            let color = &colors[3 * offset..3 * (offset + rays.pixels)];
            let depth = &depths[offset..offset + rays.pixels];
            offset += rays.pixels;
            best_z.fill(f64::NEG_INFINITY);
            best_px.fill(EMPTY);
            self.bin(rays, depth, &mut best_z, &mut best_px);
            for (cell, (&z, &px)) in best_z.iter().zip(&best_px).enumerate() {
                if px == EMPTY {
                    // Height 0 (never above the running maximum) and black, i.e. missing.
                    continue;
                }
                let h = (z - z0) as f32;
                if h > height[cell] {
                    height[cell] = h;
                }
                let rgb = &color[3 * px..3 * px + 3];
                if rgb != [0, 0, 0] {
                    for (sum, &c) in sums[3 * cell..3 * cell + 3].iter_mut().zip(rgb) {
                        *sum += u32::from(c);
                    }
                    counts[cell] += 1;
                }
            }
        }
        let mut color = vec![0u8; cells * 3];
        for (cell, &count) in counts.iter().enumerate() {
            if count > 0 {
                let n = f64::from(count);
                for k in 0..3 {
                    let mean = f64::from(sums[3 * cell + k]) / n;
                    color[3 * cell + k] = mean.round_ties_even() as u8;
                }
            }
        }
        Ok(Heightmap { rows: self.rows, cols: self.cols, color, height })
    }

    /// docs/benchmark.md §4.1 steps 1–5 for one camera: for each cell, the highest kept point's z and pixel
    /// index (the later pixel wins ties). `best_z` must hold −∞ and `best_px` [`EMPTY`].
    fn bin(&self, rays: &Rays, depth: &[f32], best_z: &mut [f64], best_px: &mut [usize]) {
        if self.rows == 0 || self.cols == 0 {
            return;
        }
        let Workspace { x: [x0, x1], y: [y0, y1], z: [z0, z1], pixel_size: s } = self.bounds;
        let [ox, oy, oz] = rays.origin;
        let (max_u, max_v) = (self.rows as i64 - 1, self.cols as i64 - 1);
        for (px, (dir, &d)) in rays.dirs.iter().zip(depth).enumerate() {
            let d = f64::from(d);
            let x = dir[0] * d + ox;
            let y = dir[1] * d + oy;
            let z = dir[2] * d + oz;
            // Written so that NaN coordinates are dropped, as numpy's comparisons drop them.
            let keep = x >= x0 && x < x1 && y >= y0 && y < y1 && z >= z0 && z < z1;
            if !keep {
                continue;
            }
            let v = (((x - x0) / s).floor() as i64).clamp(0, max_v) as usize;
            let u = (((y - y0) / s).floor() as i64).clamp(0, max_u) as usize;
            let cell = u * self.cols + v;
            if z >= best_z[cell] {
                best_z[cell] = z;
                best_px[cell] = px;
            }
        }
    }
}

fn check_len(buffer: &'static str, expected: usize, got: usize) -> Result<(), FusionError> {
    if expected == got {
        Ok(())
    } else {
        Err(FusionError::BufferLength { buffer, expected, got })
    }
}
