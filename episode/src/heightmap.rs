//! The fused colour + height map (docs/benchmark.md §4): what the simulator bridge produces,
//! a dataset entry stores and a training sample or a policy consumes, as one type.

/// An orthographic colour and height map: row-major, `rows × cols` (320 × 160 for the agent).
///
/// Rows run along world y (row 0 at `y0`), columns along world x (column 0 at `x0`).
#[derive(Debug, Clone, PartialEq)]
pub struct Heightmap {
    /// Number of rows (along world y).
    pub rows: usize,
    /// Number of columns (along world x).
    pub cols: usize,
    /// RGB colour per cell, `rows * cols * 3` bytes, row-major.
    pub color: Vec<u8>,
    /// Height per cell in metres above `z0`, `rows * cols` values, row-major; 0 where empty.
    pub height: Vec<f32>,
}

impl Heightmap {
    /// An all-zero (empty) map.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self { rows, cols, color: vec![0; rows * cols * 3], height: vec![0.0; rows * cols] }
    }

    /// Cells `rows · cols`.
    pub fn pixels(&self) -> usize {
        self.rows * self.cols
    }

    /// Checks that the buffers hold `rows · cols` cells; the error names the buffer.
    pub fn check(&self) -> Result<(), String> {
        let pixels = self.pixels();
        if self.color.len() != pixels * 3 {
            return Err(format!(
                "color: {} values, expected {}x{}x3 = {}",
                self.color.len(),
                self.rows,
                self.cols,
                pixels * 3
            ));
        }
        if self.height.len() != pixels {
            return Err(format!(
                "height: {} values, expected {}x{} = {pixels}",
                self.height.len(),
                self.rows,
                self.cols
            ));
        }
        Ok(())
    }
}
