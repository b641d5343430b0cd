//! Raster figures of heightmaps (PNG): the fused colour and height maps (docs/benchmark.md §4),
//! probability maps blended over them, and an action's pick and place drawn as crosses (the
//! place with its yaw as a short line). Used by `tptf dataset inspect` (expert actions),
//! `tptf viz` (a checkpoint's heatmaps) and `tptf scenes` (the ten tasks' scenes).

use tptf_episode::{Heightmap, Pixel};
use tptf_runner::error::{Result, RunError};

/// Pick marks are green, place marks red, the place yaw yellow.
pub const PICK: [u8; 3] = [0, 255, 0];
/// See [`PICK`].
pub const PLACE: [u8; 3] = [255, 0, 0];
/// See [`PICK`].
pub const YAW: [u8; 3] = [255, 255, 0];

/// Decades of probability below a map's largest that [`Panels::heat`] shows.
pub const HEAT_DECADES: f32 = 4.0;

/// An RGB image of panels side by side, each a heightmap's size.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Panels {
    rows: usize,
    cols: usize,
    gap: usize,
    width: usize,
    rgb: Vec<u8>,
}

impl Panels {
    /// A white image of `n` panels of `rows × cols` pixels, `gap` white columns apart.
    pub fn new(n: usize, rows: usize, cols: usize, gap: usize) -> Self {
        let width = n * cols + n.saturating_sub(1) * gap;
        Self { rows, cols, gap, width, rgb: vec![255; rows * width * 3] }
    }

    fn put(&mut self, panel: usize, r: i64, c: i64, rgb: [u8; 3]) {
        if (0..self.rows as i64).contains(&r) && (0..self.cols as i64).contains(&c) {
            let x = panel * (self.cols + self.gap) + c as usize;
            let i = (r as usize * self.width + x) * 3;
            self.rgb[i..i + 3].copy_from_slice(&rgb);
        }
    }

    /// The map's colour in panel `panel`.
    pub fn colour(&mut self, panel: usize, map: &Heightmap) {
        for r in 0..map.rows.min(self.rows) {
            for c in 0..map.cols.min(self.cols) {
                let i = (r * map.cols + c) * 3;
                let rgb = [map.color[i], map.color[i + 1], map.color[i + 2]];
                self.put(panel, r as i64, c as i64, rgb);
            }
        }
    }

    /// The map's height in panel `panel`, grey from 0 (black) to `top` metres (white).
    pub fn height(&mut self, panel: usize, map: &Heightmap, top: f32) {
        for r in 0..map.rows.min(self.rows) {
            for c in 0..map.cols.min(self.cols) {
                let g = ((map.height[r * map.cols + c] / top).clamp(0.0, 1.0) * 255.0).round();
                self.put(panel, r as i64, c as i64, [g as u8; 3]);
            }
        }
    }

    /// A probability map (row-major, the map's size) in panel `panel`, over the map's colour
    /// dimmed to grey: each pixel blends toward a heat colour (red → yellow) by its probability
    /// relative to the map's largest on a log scale over [`HEAT_DECADES`] decades, so the
    /// shape shows at any sharpness.
    pub fn heat(&mut self, panel: usize, map: &Heightmap, probs: &[f32]) {
        let top = probs.iter().fold(0f32, |a, &p| a.max(p)).max(f32::MIN_POSITIVE);
        for r in 0..map.rows.min(self.rows) {
            for c in 0..map.cols.min(self.cols) {
                let i = r * map.cols + c;
                let grey = (f32::from(map.color[3 * i]) * 0.3
                    + f32::from(map.color[3 * i + 1]) * 0.59
                    + f32::from(map.color[3 * i + 2]) * 0.11)
                    * 0.5;
                let rel = (probs.get(i).copied().unwrap_or(0.0) / top).max(f32::MIN_POSITIVE);
                let t = (1.0 + rel.log10() / HEAT_DECADES).clamp(0.0, 1.0);
                let heat = [255.0, 255.0 * t, 40.0 * t];
                let px = heat.map(|h| (grey * (1.0 - t) + h * t).round() as u8);
                self.put(panel, r as i64, c as i64, px);
            }
        }
    }

    /// A cross of half-width `arm` at `p` in panel `panel`.
    pub fn cross(&mut self, panel: usize, p: Pixel, rgb: [u8; 3], arm: i64) {
        for d in -arm..=arm {
            self.put(panel, p.row + d, p.col, rgb);
            self.put(panel, p.row, p.col + d, rgb);
        }
    }

    /// A line of `len` pixels from `p` along `yaw` (radians; +x = +column, +y = +row).
    pub fn yaw(&mut self, panel: usize, p: Pixel, yaw: f64, len: usize, rgb: [u8; 3]) {
        for t in 0..len {
            let (dr, dc) = (t as f64 * yaw.sin(), t as f64 * yaw.cos());
            self.put(panel, p.row + dr.round() as i64, p.col + dc.round() as i64, rgb);
        }
    }

    /// Width and height in pixels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.rows)
    }

    /// The image as PNG bytes.
    pub fn png(&self) -> Result<Vec<u8>> {
        encode_png(self.width, self.rows, &self.rgb)
    }
}

/// Tiles of one size as PNG bytes: `per_row` tiles a row, left to right then top to bottom,
/// `gap` white pixels apart, each under a strip of `gap / 2` pixels, green where `marked` is
/// true and red where it is false (a filmed episode's steps with and without reward).
pub fn contact_sheet(
    tiles: &[Panels],
    marked: &[bool],
    per_row: usize,
    gap: usize,
) -> Result<Vec<u8>> {
    let Some(first) = tiles.first() else { tptf_runner::bail!("a contact sheet needs a tile") };
    let (w, h) = first.size();
    if tiles.iter().any(|t| t.size() != (w, h)) {
        tptf_runner::bail!("the tiles of a contact sheet must have one size");
    }
    let per_row = per_row.clamp(1, tiles.len());
    let rows = tiles.len().div_ceil(per_row);
    let strip = gap / 2;
    let (cell_w, cell_h) = (w + gap, h + strip + gap);
    let (width, height) = (per_row * cell_w + gap, rows * cell_h + gap);
    let mut rgb = vec![255u8; width * height * 3];
    for (k, tile) in tiles.iter().enumerate() {
        let (x0, y0) = (gap + (k % per_row) * cell_w, gap + (k / per_row) * cell_h);
        let mark = if marked.get(k).copied().unwrap_or(false) { PICK } else { PLACE };
        for y in 0..strip {
            for x in 0..w {
                let i = ((y0 + y) * width + x0 + x) * 3;
                rgb[i..i + 3].copy_from_slice(&mark);
            }
        }
        for y in 0..h {
            let from = y * w * 3;
            let i = ((y0 + strip + y) * width + x0) * 3;
            rgb[i..i + w * 3].copy_from_slice(&tile.rgb[from..from + w * 3]);
        }
    }
    encode_png(width, height, &rgb)
}

/// Encodes `width × height` 8-bit RGB pixels (row-major) as PNG bytes.
pub fn encode_png(width: usize, height: usize, rgb: &[u8]) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, width as u32, height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer =
            enc.write_header().map_err(|e| RunError::invalid(format!("encoding PNG: {e}")))?;
        writer
            .write_image_data(rgb)
            .map_err(|e| RunError::invalid(format!("encoding PNG: {e}")))?;
    }
    Ok(bytes)
}

/// Standard base64 (RFC 4648, with padding), for PNGs embedded in SVG figures.
pub fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ABC[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_4648_test_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (plain, encoded) in cases {
            assert_eq!(base64(plain.as_bytes()), encoded, "{plain:?}");
        }
    }

    #[test]
    fn marks_land_in_their_panel_and_stay_inside_it() {
        let mut img = Panels::new(2, 5, 4, 1);
        assert_eq!(img.size(), (9, 5));
        img.cross(1, Pixel::new(2, 0), PICK, 1);
        let at = |img: &Panels, r: usize, x: usize| {
            let i = (r * 9 + x) * 3;
            [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]
        };
        assert_eq!(at(&img, 2, 5), PICK, "the centre, panel 1 starts at column 5");
        assert_eq!(
            at(&img, 2, 4),
            [255; 3],
            "the arm left of column 0 is clipped, not drawn in the gap"
        );
        assert_eq!(at(&img, 1, 5), PICK);
    }
}
