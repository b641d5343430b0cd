//! The agent's workspace and pixel grid (docs/benchmark.md §1 and §4.3), defined once.
//!
//! Heightmap pixels are addressed (row, col); rows run along world y, columns along world x.
//! Row 0 is y = −0.5 and column 0 is x = 0.25. Pixel size 3.125 mm gives 320 rows × 160 columns.

/// A heightmap pixel `(row, col)`; rows run along world y, columns along world x.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Pixel {
    /// Row index (world y).
    pub row: i64,
    /// Column index (world x).
    pub col: i64,
}

impl Pixel {
    /// Builds a pixel from `(row, col)`.
    pub fn new(row: i64, col: i64) -> Self {
        Self { row, col }
    }
}

/// Axis-aligned workspace bounds in metres, and the heightmap pixel size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// `[x0, x1]`.
    pub x: [f64; 2],
    /// `[y0, y1]`.
    pub y: [f64; 2],
    /// `[z0, z1]`: points at or above `z1` are dropped from the heightmap.
    pub z: [f64; 2],
    /// Side of one heightmap pixel in metres.
    pub pixel_size: f64,
}

/// Bounds used by the learning agents and the datasets (z-max 0.28 removes the robot).
pub const AGENT: Workspace =
    Workspace { x: [0.25, 0.75], y: [-0.5, 0.5], z: [0.0, 0.28], pixel_size: 0.003125 };

impl Workspace {
    /// Heightmap rows (along y).
    pub fn rows(&self) -> i64 {
        ((self.y[1] - self.y[0]) / self.pixel_size).round() as i64
    }

    /// Heightmap columns (along x).
    pub fn cols(&self) -> i64 {
        ((self.x[1] - self.x[0]) / self.pixel_size).round() as i64
    }

    /// World position of a pixel's corner (no half-pixel offset, docs/benchmark.md §4.3); `height` is the
    /// heightmap value at that pixel, added to `z0`.
    pub fn pix_to_xyz(&self, pixel: Pixel, height: f64) -> [f64; 3] {
        [
            self.x[0] + pixel.col as f64 * self.pixel_size,
            self.y[0] + pixel.row as f64 * self.pixel_size,
            self.z[0] + height,
        ]
    }

    /// Pixel of a world position, rounding to the nearest pixel (docs/benchmark.md §4.3; binning in the
    /// heightmap uses floor, so the two maps are deliberately asymmetric).
    pub fn xyz_to_pix(&self, xyz: [f64; 3]) -> Pixel {
        Pixel {
            row: ((xyz[1] - self.y[0]) / self.pixel_size).round() as i64,
            col: ((xyz[0] - self.x[0]) / self.pixel_size).round() as i64,
        }
    }
}
