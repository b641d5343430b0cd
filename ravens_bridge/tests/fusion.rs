//! Heightmap reconstruction and fusion (docs/benchmark.md §4.1, §4.2): properties on synthetic input,
//! and agreement with the numpy reference `ravens_sim.heightmap` on simulator scenes.
//!
//! The scene tests run `tests/fixture.py` with the project's Python (`TPTF_PYTHON`, else
//! `<workspace>/.venv/bin/python`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{SystemTime, UNIX_EPOCH};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use ravens_bridge::camera::{agent_cameras, Camera};
use ravens_bridge::heightmap::{Fusion, FusionError, Heightmap};
use tptf_episode::AGENT;

// ---------------------------------------------------------------------------------------------
// Synthetic scenes: a camera looking straight down.

/// A `rows × cols` camera 1 m above the centre of cell (160, 80), looking straight down
/// (camera x = world +y, camera y = world +x, forward = world −z: the oracle camera's
/// orientation, docs/benchmark.md §3.3).
fn down_camera(rows: usize, cols: usize, f: f64) -> Camera {
    let half = AGENT.pixel_size / 2.0;
    let h = std::f64::consts::FRAC_1_SQRT_2;
    Camera {
        image_size: (rows, cols),
        fx: f,
        fy: f,
        cx: cols as f64 / 2.0,
        cy: rows as f64 / 2.0,
        position: Vector3::new(0.5 + half, half, 1.0),
        rotation: UnitQuaternion::from_quaternion(Quaternion::new(0.0, h, h, 0.0)),
    }
}

fn covered(map: &Heightmap) -> Vec<usize> {
    (0..map.rows * map.cols).filter(|&c| map.color[3 * c..3 * c + 3] != [0, 0, 0]).collect()
}

#[test]
fn flat_depth_from_above_gives_constant_height() {
    // 2.25 mm per pixel at 0.9 m: finer than the 3.125 mm grid, so the covered cells are dense.
    let (rows, cols) = (40, 40);
    let fusion = Fusion::new(&[down_camera(rows, cols, 400.0)], &AGENT);
    let depth = vec![0.9f32; rows * cols];
    let color = vec![100u8; rows * cols * 3];
    let map = fusion.reconstruct(0, &color, &depth).unwrap();
    assert_eq!((map.rows, map.cols), (320, 160));
    let cells = covered(&map);
    // 9 cm × 9 cm seen: about 28 × 28 cells.
    assert!((700..=900).contains(&cells.len()), "{} cells covered", cells.len());
    let h0 = map.height[cells[0]];
    assert!((h0 - 0.1).abs() < 1e-6, "height {h0}");
    for &c in &cells {
        assert_eq!(map.height[c], h0);
    }
    let empty = map.height.iter().filter(|&&h| h == 0.0).count();
    assert_eq!(empty, 320 * 160 - cells.len());
    // Centred on the camera's footprint at (x, y) = (0.5, 0): row 160, column 80.
    assert!(cells.contains(&(160 * 160 + 80)));
}

#[test]
fn highest_point_wins_and_later_pixel_wins_ties() {
    // A huge focal length puts both pixels of a 1 × 2 image in the same cell.
    let fusion = Fusion::new(&[down_camera(1, 2, 1e6)], &AGENT);
    let color = [10, 11, 12, 20, 21, 22];
    let cell = |map: &Heightmap| covered(map)[0];

    let map = fusion.reconstruct(0, &color, &[0.8, 0.9]).unwrap();
    assert_eq!(covered(&map).len(), 1);
    assert_eq!(&map.color[3 * cell(&map)..][..3], &[10, 11, 12]);
    assert!((map.height[cell(&map)] - 0.2).abs() < 1e-6);

    let map = fusion.reconstruct(0, &color, &[0.9, 0.8]).unwrap();
    assert_eq!(&map.color[3 * cell(&map)..][..3], &[20, 21, 22]);
    assert!((map.height[cell(&map)] - 0.2).abs() < 1e-6);

    // Equal heights: the later pixel in row-major order wins, like numpy's stable lexsort.
    let map = fusion.reconstruct(0, &color, &[0.9, 0.9]).unwrap();
    assert_eq!(&map.color[3 * cell(&map)..][..3], &[20, 21, 22]);

    // Points at or above z1 = 0.28, or below z0, are dropped (0.7f32 is just below 0.7, so z is
    // just above 0.3; 1.01 gives z < 0).
    let map = fusion.reconstruct(0, &color, &[0.7, 1.01]).unwrap();
    assert!(covered(&map).is_empty());
    // Just below z1 is kept: 0.72f32 = 0.72000003, z = 0.27999997.
    let map = fusion.reconstruct(0, &color, &[0.72, 1.01]).unwrap();
    assert_eq!(covered(&map).len(), 1);
    // NaN depth is dropped, like numpy's comparisons drop it.
    let map = fusion.reconstruct(0, &color, &[f32::NAN, f32::NAN]).unwrap();
    assert!(covered(&map).is_empty());
    assert!(map.height.iter().all(|&h| h == 0.0));
}

/// docs/benchmark.md §4.1 for one camera, pixel by pixel over the whole image, with the ray
/// rounding of `Fusion` (see `Rays::new`): the reference for the binning's skipped pixels.
fn reconstruct_every_pixel(camera: &Camera, color: &[u8], depth: &[f32]) -> Heightmap {
    let b = AGENT;
    let (rows, cols) = (b.rows() as usize, b.cols() as usize);
    let (h, w) = camera.image_size;
    let r = camera.rotation_matrix();
    let o = [camera.position.x, camera.position.y, camera.position.z];
    let mut best = vec![(f64::NEG_INFINITY, usize::MAX); rows * cols];
    for (px, &depth) in depth.iter().enumerate().take(h * w) {
        let (row, col) = ((px / w) as f64, (px % w) as f64);
        let (a, bb) = ((col - camera.cx) / camera.fx, (row - camera.cy) / camera.fy);
        let d = f64::from(depth);
        let p: Vec<f64> =
            (0..3).map(|j| (bb.mul_add(r[(j, 1)], a * r[(j, 0)]) + r[(j, 2)]) * d + o[j]).collect();
        let inside = (p[0] >= b.x[0] && p[0] < b.x[1])
            && (p[1] >= b.y[0] && p[1] < b.y[1])
            && (p[2] >= b.z[0] && p[2] < b.z[1]);
        if inside {
            let v = (((p[0] - b.x[0]) / b.pixel_size).floor() as usize).min(cols - 1);
            let u = (((p[1] - b.y[0]) / b.pixel_size).floor() as usize).min(rows - 1);
            if p[2] >= best[u * cols + v].0 {
                best[u * cols + v] = (p[2], px);
            }
        }
    }
    let mut map =
        Heightmap { rows, cols, color: vec![0; rows * cols * 3], height: vec![0.0; rows * cols] };
    for (cell, &(z, px)) in best.iter().enumerate() {
        if px != usize::MAX {
            map.height[cell] = (z - b.z[0]) as f32;
            map.color[3 * cell..3 * cell + 3].copy_from_slice(&color[3 * px..3 * px + 3]);
        }
    }
    map
}

#[test]
fn pixels_whose_rays_miss_the_bounds_are_skipped_without_changing_the_map() {
    // Random depths (0-3 m, and NaN, ±∞, negative, huge) through the agent cameras: the binning,
    // which reads only each row's span of pixels whose rays can reach the bounds, must give the
    // map of a pass over every pixel. A fixed-seed LCG keeps the test deterministic.
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state =
            state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) as u32
    };
    let fusion = Fusion::agent();
    let portable = Fusion::agent().portable();
    for (index, camera) in agent_cameras().iter().enumerate() {
        let pixels = camera.image_size.0 * camera.image_size.1;
        let depth: Vec<f32> = (0..pixels)
            .map(|_| match next() % 1000 {
                0 => f32::NAN,
                1 => f32::INFINITY,
                2 => f32::NEG_INFINITY,
                3 => -0.5,
                4 => 1e30,
                k => (k as f32) * 0.003,
            })
            .collect();
        let color: Vec<u8> = (0..3 * pixels).map(|_| (next() % 256) as u8).collect();
        let map = fusion.reconstruct(index, &color, &depth).unwrap();
        assert!(covered(&map).len() > 1000, "camera {index}: few cells covered");
        assert_eq!(map, reconstruct_every_pixel(camera, &color, &depth), "camera {index}");
        // The portable build of the binning gives the same map as the one for this CPU.
        assert_eq!(portable.reconstruct(index, &color, &depth).unwrap(), map, "camera {index}");
    }
}

#[test]
fn fused_height_is_max_and_black_counts_as_missing() {
    // Three 1-pixel cameras seeing the same cell at different heights.
    let camera = down_camera(1, 1, 1e6);
    let fusion = Fusion::new(&[camera.clone(), camera.clone(), camera], &AGENT);
    let cell = 160 * 160 + 80;
    let depths = [0.9f32, 0.85, 0.95];
    let map = fusion.fuse(&[0, 0, 0, 1, 2, 3, 2, 3, 4], &depths).unwrap();
    // Height: the maximum (camera 1, z = 0.15).
    assert!((map.height[cell] - 0.15).abs() < 1e-6, "height {}", map.height[cell]);
    assert_eq!(map.height.iter().filter(|&&h| h != 0.0).count(), 1);
    // Colour: mean of (1,2,3) and (2,3,4) = (1.5, 2.5, 3.5), black camera 0 ignored, rounded
    // half to even like np.round.
    assert_eq!(&map.color[3 * cell..3 * cell + 3], &[2, 2, 4]);
    assert_eq!(covered(&map), vec![cell]);

    // One valid camera: its colour as is.
    let map = fusion.fuse(&[0, 0, 0, 0, 0, 0, 7, 0, 0], &depths).unwrap();
    assert_eq!(&map.color[3 * cell..3 * cell + 3], &[7, 0, 0]);

    // No valid camera: black, but the height is still fused.
    let map = fusion.fuse(&[0; 9], &depths).unwrap();
    assert!(map.color.iter().all(|&c| c == 0));
    assert!((map.height[cell] - 0.15).abs() < 1e-6);

    // A camera that sees nothing in the bounds contributes neither height nor colour.
    let map = fusion.fuse(&[9, 9, 9, 1, 2, 3, 2, 3, 4], &[2.0, 0.85, 0.95]).unwrap();
    assert!((map.height[cell] - 0.15).abs() < 1e-6);
    assert_eq!(&map.color[3 * cell..3 * cell + 3], &[2, 2, 4]);
}

#[test]
fn wrong_buffer_lengths_name_the_buffer() {
    let fusion = Fusion::new(&agent_cameras(), &AGENT);
    let pixels = 480 * 640;
    let colors = vec![0u8; 3 * pixels * 3];
    let depths = vec![0f32; 3 * pixels];

    let err = fusion.fuse(&colors[1..], &depths).unwrap_err();
    assert!(
        matches!(err, FusionError::BufferLength { buffer: "colors", expected, got }
            if expected == 9 * pixels && got == 9 * pixels - 1),
        "{err:?}"
    );
    assert!(err.to_string().contains("colors"), "{err}");
    let err = fusion.fuse(&colors, &depths[..pixels]).unwrap_err();
    assert!(matches!(err, FusionError::BufferLength { buffer: "depths", .. }), "{err:?}");

    let err = fusion.reconstruct(0, &colors[..pixels], &depths[..pixels]).unwrap_err();
    assert!(matches!(err, FusionError::BufferLength { buffer: "color", .. }), "{err:?}");
    let err = fusion.reconstruct(1, &colors[..3 * pixels], &depths).unwrap_err();
    assert!(matches!(err, FusionError::BufferLength { buffer: "depth", .. }), "{err:?}");
    assert!(err.to_string().contains("depth"), "{err}");
    let err = fusion.reconstruct(3, &colors[..3 * pixels], &depths[..pixels]).unwrap_err();
    assert!(matches!(err, FusionError::NoSuchCamera { camera: 3, count: 3 }), "{err:?}");
}

// ---------------------------------------------------------------------------------------------
// Simulator scenes against numpy.

/// Output of `tests/fixture.py` for one scene, in a temporary directory removed on drop.
struct Fixture {
    dir: PathBuf,
}

impl Fixture {
    fn new(task: &str, seed: u64) -> Self {
        let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
        let python = std::env::var_os("TPTF_PYTHON")
            .map(PathBuf::from)
            .unwrap_or_else(|| manifest.join("../.venv/bin/python"));
        assert!(
            python.exists(),
            "Python interpreter {} not found: create the project venv (.venv) or set TPTF_PYTHON",
            python.display()
        );
        let nanos = SystemTime::now().duration_since(UNIX_EPOCH).unwrap().as_nanos();
        let dir = std::env::temp_dir()
            .join(format!("tptf-fusion-{task}-{seed}-{}-{nanos}", std::process::id()));
        let out = Command::new(&python)
            .arg(manifest.join("tests/fixture.py"))
            .arg(&dir)
            .arg(task)
            .arg(seed.to_string())
            .output()
            .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
        let fixture = Self { dir };
        assert!(
            out.status.success(),
            "fixture.py {task} {seed} failed ({}):\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        fixture
    }

    fn u8s(&self, name: &str) -> Vec<u8> {
        std::fs::read(self.dir.join(name)).unwrap()
    }

    fn f32s(&self, name: &str) -> Vec<f32> {
        let bytes = self.u8s(name);
        bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn compare(what: &str, map: &Heightmap, color: &[u8], height: &[f32]) {
    assert_eq!((map.rows, map.cols), (320, 160));
    assert_eq!(map.height.len(), height.len(), "{what}: height length");
    assert_eq!(map.color.len(), color.len(), "{what}: color length");
    let diffs: Vec<f32> =
        map.height.iter().zip(height).map(|(a, b)| (a - b).abs()).filter(|&d| d > 0.0).collect();
    let max_diff = diffs.iter().copied().fold(0.0f32, f32::max);
    let color_diffs = map.color.chunks(3).zip(color.chunks(3)).filter(|(a, b)| a != b).count();
    let covered = height.iter().filter(|&&h| h > 0.0).count();
    eprintln!(
        "{what}: max |Δheight| = {max_diff:e}, {} height pixels differ, {color_diffs} colour \
         pixels differ ({covered} of {} cells covered)",
        diffs.len(),
        height.len()
    );
    // Bit-exact, because `Fusion` rounds its rays like numpy's OpenBLAS `cam @ R.T` (FMA over k,
    // see `Rays::new`). With a BLAS kernel that rounds differently, 1-ulp ray differences flip
    // the winner of 1-2 cells per scene (colour differs, f32 height does not).
    assert_eq!(color_diffs, 0, "{what}: colour maps differ");
    assert!(max_diff <= 1e-6, "{what}: max height difference {max_diff}");
    assert!(covered > height.len() / 2, "{what}: only {covered} cells covered");
}

fn check_scene(task: &str, seed: u64) {
    let fixture = Fixture::new(task, seed);
    let colors = fixture.u8s("color.u8");
    let depths = fixture.f32s("depth.f32");
    let pixels = 480 * 640;
    assert_eq!(colors.len(), 3 * pixels * 3);
    assert_eq!(depths.len(), 3 * pixels);
    let fusion = Fusion::agent();

    let cam0 = fusion.reconstruct(0, &colors[..3 * pixels], &depths[..pixels]).unwrap();
    compare(
        &format!("{task} {seed} camera 0"),
        &cam0,
        &fixture.u8s("cam0_color.u8"),
        &fixture.f32s("cam0_height.f32"),
    );

    let fused = fusion.fuse(&colors, &depths).unwrap();
    compare(
        &format!("{task} {seed} fused"),
        &fused,
        &fixture.u8s("fused_color.u8"),
        &fixture.f32s("fused_height.f32"),
    );
    let portable = Fusion::agent().portable().fuse(&colors, &depths).unwrap();
    assert_eq!(portable, fused, "{task} {seed}: the portable binning differs");
}

#[test]
fn matches_numpy_block_insertion_seed_1() {
    check_scene("block-insertion", 1);
}

#[test]
fn matches_numpy_place_red_in_green_seed_3() {
    check_scene("place-red-in-green", 3);
}
