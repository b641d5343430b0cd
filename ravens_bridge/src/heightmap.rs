//! Orthographic heightmaps from the agent cameras' perspective depth images (docs/benchmark.md §4.1,
//! §4.2).
//!
//! * §4.1, one camera: every pixel is back-projected along its world-frame ray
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

/// One camera's world-frame rays, for the pixels whose rays can reach the bounds.
///
/// The direction of pixel (row, col) is `R · ((col − cx)/fx, (row − cy)/fy, 1)`, so that the
/// world point is `ray · depth + origin`; it is kept factored, one term per row and one per
/// column and axis ([`Rays::dir`]), so the binning streams only the depth image and a few
/// kilobytes that stay in the L1 cache. Per image row, only the columns from the first to the
/// last pixel whose ray line comes within [`SPAN_MARGIN`] of the bounds (a box) are binned
/// ([`Rays::spans`], a little over half of an agent camera's pixels); the other pixels'
/// points lie outside the bounds at every depth.
#[derive(Debug, Clone)]
struct Rays {
    /// Image pixels (H · W).
    pixels: usize,
    /// Image width W.
    width: usize,
    /// Per image row, the binned columns `[start, end)` (`start == end`: none).
    spans: Vec<(usize, usize)>,
    /// Per image row: `b = (row − cy)/fy`.
    row_terms: Vec<f64>,
    /// Per world axis j, per column: `a · R[j,0]` with `a = (col − cx)/fx`.
    col_terms: [Vec<f64>; 3],
    /// Per world axis j: `R[j,1]`.
    row_axis: [f64; 3],
    /// Per world axis j: `R[j,2]`.
    optical_axis: [f64; 3],
    /// Camera position.
    origin: [f64; 3],
}

impl Rays {
    fn new(camera: &Camera, bounds: &Workspace) -> Self {
        let (h, w) = camera.image_size;
        let r = camera.rotation_matrix();
        let p = camera.position;
        let mut rays = Self {
            pixels: h * w,
            width: w,
            spans: Vec::with_capacity(h),
            row_terms: (0..h).map(|row| (row as f64 - camera.cy) / camera.fy).collect(),
            col_terms: [0, 1, 2].map(|j| {
                (0..w).map(|col| (col as f64 - camera.cx) / camera.fx * r[(j, 0)]).collect()
            }),
            row_axis: [r[(0, 1)], r[(1, 1)], r[(2, 1)]],
            optical_axis: [r[(0, 2)], r[(1, 2)], r[(2, 2)]],
            origin: [p.x, p.y, p.z],
        };
        let lo = [bounds.x[0], bounds.y[0], bounds.z[0]].map(|v| v - SPAN_MARGIN);
        let hi = [bounds.x[1], bounds.y[1], bounds.z[1]].map(|v| v + SPAN_MARGIN);
        for &b in &rays.row_terms {
            let meets = |col: usize| {
                let dir = [0, 1, 2].map(|j| rays.dir(j, b, rays.col_terms[j][col]));
                line_meets_box(rays.origin, dir, lo, hi)
            };
            let span = match (0..w).find(|&col| meets(col)) {
                Some(start) => (start, (start..w).rfind(|&col| meets(col)).unwrap_or(start) + 1),
                None => (0, 0),
            };
            rays.spans.push(span);
        }
        rays
    }

    /// World axis `j` of the direction of the pixel in the row of term `b` whose column has the
    /// term `col_term` (`col_terms[j][col]`): `b·R[j,1] + a·R[j,0]` fused, then `+ R[j,2]`.
    /// This is the rounding of the numpy reference's `cam @ R.T`, whose OpenBLAS dgemm kernel
    /// accumulates over k with FMA; plain mul-then-add differs by 1 ulp on ~20 % of the rays,
    /// which moves the winner of a few cells (different colour, same f32 height).
    #[inline(always)]
    fn dir(&self, j: usize, b: f64, col_term: f64) -> f64 {
        b.mul_add(self.row_axis[j], col_term) + self.optical_axis[j]
    }
}

/// How far outside the bounds (m) a pixel's ray line may pass and still be binned. Far larger
/// than the rounding of `ray · depth + origin` (about 1e-15 m for a point inside the bounds),
/// so a skipped pixel's point is outside the bounds at every depth, NaN and ±∞ included.
const SPAN_MARGIN: f64 = 1e-3;

/// Whether the line `origin + t · dir` (t any real number) meets the box `[lo, hi]` (slab
/// test).
fn line_meets_box(origin: [f64; 3], dir: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> bool {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for j in 0..3 {
        if dir[j] == 0.0 {
            if origin[j] < lo[j] || origin[j] > hi[j] {
                return false;
            }
        } else {
            let (a, b) = ((lo[j] - origin[j]) / dir[j], (hi[j] - origin[j]) / dir[j]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    t0 <= t1
}

/// Sentinel for "no point in this cell" in the per-cell winner buffer.
const EMPTY: usize = usize::MAX;

/// Heightmap reconstruction and fusion for a fixed set of cameras and bounds (docs/benchmark.md §4.1, §4.2).
///
/// Build it once: it precomputes every camera's ray terms (`f64`) and, per image row, the span
/// of pixels whose rays can reach the bounds.
#[derive(Debug, Clone)]
pub struct Fusion {
    rays: Vec<Rays>,
    bounds: Workspace,
    rows: usize,
    cols: usize,
    /// Whether [`Fusion::bin`] may use its build for the CPU's features (x86-64 only: elsewhere
    /// there is one build).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    cpu_dispatch: bool,
}

impl Fusion {
    /// Fusion of `cameras` (in observation order) onto the grid of `bounds`.
    pub fn new(cameras: &[Camera], bounds: &Workspace) -> Self {
        Self {
            rays: cameras.iter().map(|c| Rays::new(c, bounds)).collect(),
            bounds: *bounds,
            rows: bounds.rows().max(0) as usize,
            cols: bounds.cols().max(0) as usize,
            cpu_dispatch: true,
        }
    }

    /// The same fusion that never uses the binning's build for the CPU's features (FMA and
    /// AVX2 on x86-64), only the portable one: the maps are the same, so this is for tests and
    /// timings that compare the two.
    pub fn portable(self) -> Self {
        Self { cpu_dispatch: false, ..self }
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
    ///
    /// [`Fusion::bin_spans`], compiled for the CPU's fused multiply-add where it has one: the
    /// rays' `mul_add` is then one instruction instead of a call into the C library (same
    /// value: an FMA rounds once either way), and the loop may use AVX2.
    fn bin(&self, rays: &Rays, depth: &[f32], best_z: &mut [f64], best_px: &mut [usize]) {
        #[cfg(target_arch = "x86_64")]
        if self.cpu_dispatch
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("avx2")
        {
            // SAFETY: `bin_spans_fma` is only compiled for FMA and AVX2, which the running
            // CPU has (checked on the line above); it does nothing else unsafe.
            #[allow(unsafe_code)]
            unsafe {
                self.bin_spans_fma(rays, depth, best_z, best_px);
            }
            return;
        }
        self.bin_spans(rays, depth, best_z, best_px);
    }

    /// [`Fusion::bin_spans`] compiled for FMA and AVX2.
    ///
    /// # Safety
    ///
    /// The CPU must support FMA and AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "fma,avx2")]
    #[allow(unsafe_code)]
    unsafe fn bin_spans_fma(
        &self,
        rays: &Rays,
        depth: &[f32],
        best_z: &mut [f64],
        best_px: &mut [usize],
    ) {
        self.bin_spans(rays, depth, best_z, best_px);
    }

    /// [`Fusion::bin`]'s work: each row's span of pixels that can reach the bounds ([`Rays`]) in
    /// blocks of at most [`BLOCK`] pixels, in two passes: the first computes every pixel's cell
    /// (or [`DROPPED`]) and z without a branch on the data and without `floor` (a library call
    /// on x86-64 without SSE4.1); the second scatters them into the cells in pixel order.
    /// Against one pass that branches on every point and floors, the fusion takes about three
    /// quarters of the time (`cargo bench -p ravens-bridge --bench fusion`, interleaved runs).
    #[inline(always)]
    fn bin_spans(&self, rays: &Rays, depth: &[f32], best_z: &mut [f64], best_px: &mut [usize]) {
        if self.rows == 0 || self.cols == 0 {
            return;
        }
        let Workspace { x: [x0, x1], y: [y0, y1], z: [z0, z1], pixel_size: s } = self.bounds;
        let [ox, oy, oz] = rays.origin;
        let (max_u, max_v) = ((self.rows - 1) as f64, (self.cols - 1) as f64);
        let mut cells = [DROPPED; BLOCK];
        let mut zs = [0.0f64; BLOCK];
        let [cx, cy, cz] = &rays.col_terms;
        for (row, (&(span_start, span_end), &b)) in
            rays.spans.iter().zip(&rays.row_terms).enumerate()
        {
            for start in (span_start..span_end).step_by(BLOCK) {
                let end = (start + BLOCK).min(span_end);
                let n = end - start;
                let (cx, cy, cz) = (&cx[start..end], &cy[start..end], &cz[start..end]);
                // Index of the block's first pixel in the image.
                let pixel = row * rays.width + start;
                let depth = &depth[pixel..pixel + n];
                for i in 0..n {
                    let d = f64::from(depth[i]);
                    let x = rays.dir(0, b, cx[i]) * d + ox;
                    let y = rays.dir(1, b, cy[i]) * d + oy;
                    let z = rays.dir(2, b, cz[i]) * d + oz;
                    zs[i] = z;
                    // Non-short-circuit `&` and a select; written so that NaN coordinates are
                    // dropped, as numpy's comparisons drop them.
                    let keep = (x >= x0) & (x < x1) & (y >= y0) & (y < y1) & (z >= z0) & (z < z1);
                    // For a kept point the quotients are ≥ 0, so truncation is numpy's floor,
                    // and clamping before the cast equals clamping the floored index. A dropped
                    // point's quotients may be anything (NaN included): `max` and `min` keep its
                    // indices in range, and its cell is discarded. The cast goes through `u32`:
                    // a saturating cast to `u64` costs several instructions without AVX-512
                    // (the fusion took a third longer with it).
                    let v = ((x - x0) / s).max(0.0).min(max_v) as u32 as usize;
                    let u = ((y - y0) / s).max(0.0).min(max_u) as u32 as usize;
                    cells[i] = if keep { u * self.cols + v } else { DROPPED };
                }
                for (i, (&cell, &z)) in cells[..n].iter().zip(&zs[..n]).enumerate() {
                    if cell != DROPPED && z >= best_z[cell] {
                        best_z[cell] = z;
                        best_px[cell] = pixel + i;
                    }
                }
            }
        }
    }
}

/// Pixels per block of [`Fusion::bin`]'s two passes: a block's cells and heights (16 KiB) stay in
/// the L1 cache between them.
const BLOCK: usize = 1024;

/// "Dropped" in [`Fusion::bin`]'s per-pixel cell buffer.
const DROPPED: usize = usize::MAX;

fn check_len(buffer: &'static str, expected: usize, got: usize) -> Result<(), FusionError> {
    if expected == got {
        Ok(())
    } else {
        Err(FusionError::BufferLength { buffer, expected, got })
    }
}
