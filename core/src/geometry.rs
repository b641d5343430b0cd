//! Image geometry: zero padding and rotated crops about a pivot (docs/benchmark.md §12.5–12.6).
//!
//! # Angle convention
//! Coordinates are `(x, y) = (column, row)` in pixels of the image being sampled. A rotated
//! window `W` at angle θ about pivot `p` is
//!
//! ```text
//! out(q) = I(p + R(θ)·(q − p)),   R(θ) = [[cos θ, −sin θ], [sin θ, cos θ]]
//! ```
//!
//! for every window pixel `q`, with zeros outside the image. The crop rotated by +θ therefore
//! shows the scene turned by −θ; with θ = 90° about the image centre it equals
//! `rot90(k = 1, dims = [H, W])`. Sampling is nearest-neighbour (ties round half to even) or
//! bilinear, chosen explicitly by [`Interp`].
//!
//! Only the pixels of the requested window are sampled, so a 64×64 crop costs 4096 lookups per
//! rotation instead of rotating the whole padded image.

use crate::CoreError;
use tch::Tensor;
use tptf_episode::Pixel;

/// Interpolation mode of a resampling operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Interp {
    /// Nearest neighbour, as the original agent (`NEAREST`).
    Nearest,
    /// Bilinear.
    Bilinear,
}

impl Interp {
    /// The `interpolation_mode` code of `grid_sampler_2d`.
    fn code(self) -> i64 {
        match self {
            Interp::Bilinear => 0,
            Interp::Nearest => 1,
        }
    }
}

/// Zero padding of the last two dimensions, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Padding {
    /// Rows added above.
    pub top: i64,
    /// Rows added below.
    pub bottom: i64,
    /// Columns added on the left.
    pub left: i64,
    /// Columns added on the right.
    pub right: i64,
}

impl Padding {
    /// The same padding on all four sides.
    pub fn uniform(p: i64) -> Self {
        Self { top: p, bottom: p, left: p, right: p }
    }

    /// Padding that makes an `h × w` image square by adding columns or rows equally on both
    /// sides (the attention module of docs/benchmark.md §12.5: 320×160 → 320×320).
    pub fn to_square(h: i64, w: i64) -> Self {
        let d = (h - w).abs();
        let (a, b) = (d / 2, d - d / 2);
        if h > w {
            Self { left: a, right: b, ..Self::default() }
        } else {
            Self { top: a, bottom: b, ..Self::default() }
        }
    }

    /// Applies the padding with zeros to a tensor `[.., H, W]`.
    pub fn apply(&self, x: &Tensor) -> Tensor {
        x.constant_pad_nd([self.left, self.right, self.top, self.bottom])
    }

    /// Removes the padding from a tensor `[.., H + top + bottom, W + left + right]`.
    pub fn remove(&self, x: &Tensor) -> Tensor {
        let h = x.size()[x.dim() - 2];
        let w = x.size()[x.dim() - 1];
        x.narrow(-2, self.top, h - self.top - self.bottom).narrow(
            -1,
            self.left,
            w - self.left - self.right,
        )
    }
}

/// A rectangular window of an image: top-left pixel and size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// Top row of the window.
    pub row0: i64,
    /// Left column of the window.
    pub col0: i64,
    /// Window height.
    pub height: i64,
    /// Window width.
    pub width: i64,
}

impl Window {
    /// The square window of side `size` whose pixel `(size/2, size/2)` is `center`.
    pub fn centered(center: Pixel, size: i64) -> Self {
        Self { row0: center.row - size / 2, col0: center.col - size / 2, height: size, width: size }
    }
}

/// The `n` equally spaced angles `2πi/n`, i = 0..n, of the rotation bins.
pub fn rotation_angles(n: i64) -> Vec<f64> {
    (0..n).map(|i| 2.0 * std::f64::consts::PI * i as f64 / n as f64).collect()
}

/// Samples `window` of `image` rotated by each of `angles` about `pivot` (see the module docs
/// for the convention).
///
/// # Shapes
/// `image`: `[C, H, W]`; returns `[angles.len(), C, window.height, window.width]`.
/// `pivot` is `(x, y) = (col, row)` in image pixels.
pub fn rotated_windows(
    image: &Tensor,
    pivot: (f64, f64),
    angles: &[f64],
    window: Window,
    interp: Interp,
) -> Result<Tensor, CoreError> {
    // A bf16 image is sampled in fp32: the grid takes the image's kind, and bf16 coordinates
    // would be off by up to a pixel.
    let image = &crate::precision::full(image);
    let size = image.size();
    let [c, h, w] = size[..] else {
        return Err(CoreError::Shape { what: "image", expected: "[C, H, W]".into(), got: size });
    };
    let n = angles.len() as i64;
    let mut grid = Vec::with_capacity((n * window.height * window.width * 2) as usize);
    push_grid(&mut grid, pivot, angles, window, (h, w));
    // [N*Hw*Ww*2] -> [N, Hw, Ww, 2]
    let grid = Tensor::from_slice(&grid)
        .view([n, window.height, window.width, 2])
        .to_device(image.device())
        .to_kind(image.kind());
    // [C, H, W] -> [N, C, H, W] (a broadcast view, no copy)
    let input = image.unsqueeze(0).expand([n, c, h, w], false);
    Ok(input.grid_sampler_2d(&grid, interp.code(), 0, true))
}

/// Appends the `grid_sampler_2d` coordinates of `window` rotated by each of `angles` about
/// `pivot` in an `h × w` image (`[angles.len(), window.height, window.width, 2]`, row-major).
fn push_grid(
    grid: &mut Vec<f32>,
    pivot: (f64, f64),
    angles: &[f64],
    window: Window,
    (h, w): (i64, i64),
) {
    for &theta in angles {
        let (s, co) = theta.sin_cos();
        for i in 0..window.height {
            let dy = (window.row0 + i) as f64 - pivot.1;
            for j in 0..window.width {
                let dx = (window.col0 + j) as f64 - pivot.0;
                let sx = pivot.0 + co * dx - s * dy;
                let sy = pivot.1 + s * dx + co * dy;
                // Normalised coordinates with align_corners = true: -1 ↔ pixel 0, +1 ↔ last pixel.
                grid.push((2.0 * sx / (w - 1).max(1) as f64 - 1.0) as f32);
                grid.push((2.0 * sy / (h - 1).max(1) as f64 - 1.0) as f32);
            }
        }
    }
}

/// Rotates whole images about `pivot`: [`rotated_windows`] over the full image.
///
/// # Shapes
/// `image`: `[C, H, W]`; returns `[angles.len(), C, H, W]`.
pub fn rotate(
    image: &Tensor,
    pivot: (f64, f64),
    angles: &[f64],
    interp: Interp,
) -> Result<Tensor, CoreError> {
    let size = image.size();
    if size.len() != 3 {
        return Err(CoreError::Shape { what: "image", expected: "[C, H, W]".into(), got: size });
    }
    let window = Window { row0: 0, col0: 0, height: size[1], width: size[2] };
    rotated_windows(image, pivot, angles, window, interp)
}

/// Crops square windows of side `size` centred on `center`, rotated by each angle about
/// `center` itself: the rotated crops of the transport module (docs/benchmark.md §12.6).
///
/// With `strategy = FullImage` it rotates the entire image first and slices the crop out, as
/// the original agent does; `Window` samples only the crop. Both give identical values.
///
/// # Shapes
/// `image`: `[C, H, W]`; returns `[angles.len(), C, size, size]`.
pub fn rotated_crops(
    image: &Tensor,
    center: Pixel,
    angles: &[f64],
    size: i64,
    interp: Interp,
    strategy: CropStrategy,
) -> Result<Tensor, CoreError> {
    let dims = image.size();
    if dims.len() != 3 {
        return Err(CoreError::Shape { what: "image", expected: "[C, H, W]".into(), got: dims });
    }
    let (h, w) = (dims[1], dims[2]);
    let win = crop_window(center, size, h, w)?;
    let pivot = (center.col as f64, center.row as f64);
    match strategy {
        CropStrategy::Window => rotated_windows(image, pivot, angles, win, interp),
        CropStrategy::FullImage => Ok(rotate(image, pivot, angles, interp)?
            .narrow(2, win.row0, size)
            .narrow(3, win.col0, size)),
    }
}

/// The window of side `size` centred on `center`, or [`CoreError::PixelOutOfRange`] where it
/// does not fit in an `h × w` image.
fn crop_window(center: Pixel, size: i64, h: i64, w: i64) -> Result<Window, CoreError> {
    let win = Window::centered(center, size);
    if win.row0 < 0 || win.col0 < 0 || win.row0 + size > h || win.col0 + size > w {
        return Err(CoreError::PixelOutOfRange {
            row: center.row,
            col: center.col,
            height: h,
            width: w,
        });
    }
    Ok(win)
}

/// [`rotated_crops`] of a batch: sample `b`'s crops centred on `centers[b]`, in one tensor.
///
/// The sampling grids of every sample are built at once and sent to the device in one
/// transfer; each sample's image is sampled through a broadcast view (no copy of the image
/// per rotation), then the crops are concatenated. A batch of one computes exactly what
/// [`rotated_crops`] does.
///
/// # Shapes
/// `images`: `[B, C, H, W]` with `centers.len() = B`; returns `[B·R, C, size, size]`,
/// sample-major (sample `b`'s `R = angles.len()` crops at rows `b·R .. (b + 1)·R`).
pub fn rotated_crops_batch(
    images: &Tensor,
    centers: &[Pixel],
    angles: &[f64],
    size: i64,
    interp: Interp,
    strategy: CropStrategy,
) -> Result<Tensor, CoreError> {
    let dims = images.size();
    let &[b, c, h, w] = &dims[..] else {
        return Err(CoreError::Shape {
            what: "images",
            expected: "[B, C, H, W]".into(),
            got: dims,
        });
    };
    if b < 1 || centers.len() as i64 != b {
        return Err(CoreError::Shape {
            what: "rotated_crops_batch(images, centers)",
            expected: format!("B >= 1 images and one centre each ({} centres)", centers.len()),
            got: dims,
        });
    }
    let mut crops = match strategy {
        // The original's way, kept as the reference: each sample's full image rotated in turn.
        CropStrategy::FullImage => centers
            .iter()
            .enumerate()
            .map(|(i, &center)| {
                rotated_crops(&images.get(i as i64), center, angles, size, interp, strategy)
            })
            .collect::<Result<Vec<_>, _>>()?,
        CropStrategy::Window => {
            let images = crate::precision::full(images);
            let n = angles.len() as i64;
            let mut grid = Vec::with_capacity((b * n * size * size * 2) as usize);
            for &center in centers {
                let win = crop_window(center, size, h, w)?;
                let pivot = (center.col as f64, center.row as f64);
                push_grid(&mut grid, pivot, angles, win, (h, w));
            }
            // [B*N*size*size*2] -> [B*N, size, size, 2]
            let grid = Tensor::from_slice(&grid)
                .view([b * n, size, size, 2])
                .to_device(images.device())
                .to_kind(images.kind());
            (0..b)
                .map(|i| {
                    // [C, H, W] -> [N, C, H, W] (a broadcast view, no copy)
                    let input = images.get(i).unsqueeze(0).expand([n, c, h, w], false);
                    input.grid_sampler_2d(&grid.narrow(0, i * n, n), interp.code(), 0, true)
                })
                .collect()
        }
    };
    // A batch of one is its sample's crops as they are (no copy).
    Ok(if crops.len() == 1 { crops.swap_remove(0) } else { Tensor::cat(&crops, 0) })
}

/// How [`rotated_crops`] computes its crops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CropStrategy {
    /// Sample only the crop window (fast).
    #[default]
    Window,
    /// Rotate the whole image, then slice the crop (the original agent's way).
    FullImage,
}
