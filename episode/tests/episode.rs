//! The on-disk episode format: round trips, numpy compatibility, errors, atomic writes.

use std::path::{Path, PathBuf};
use std::process::Command;
use tptf_episode::dataset::episode_file_name;
use tptf_episode::episode::{RAW_CAMERAS, RAW_HEIGHT, RAW_WIDTH};
use tptf_episode::pose::yaw_quaternion;
use tptf_episode::{
    Dataset, Episode, EpisodeError, Heightmap, Info, ObjectState, PickPlace, Pose, RawImages,
    Split, Step,
};

/// A fresh, empty scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tptf-episode-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn action(k: usize) -> PickPlace {
    let k = k as f64;
    PickPlace {
        pose0: Pose { position: [0.3 + 0.01 * k, -0.2, 0.01], orientation: [0.0, 0.0, 0.0, 1.0] },
        pose1: Pose { position: [0.6, 0.1 + 0.02 * k, 0.02], orientation: yaw_quaternion(0.3 * k) },
    }
}

/// An episode of `t` actions on a `rows × cols` grid with distinctive values.
fn episode(seed: u64, t: usize, rows: usize, cols: usize) -> Episode {
    let steps = (0..=t)
        .map(|k| {
            let info = (k > 0).then(|| {
                let mut info = Info::new();
                info.insert(
                    4,
                    ObjectState {
                        position: [0.5, 0.0, 0.02 * k as f64],
                        orientation: yaw_quaternion(0.1),
                        dimensions: [0.04, 0.04, 0.04],
                    },
                );
                info.insert(11, ObjectState { position: [0.4, 0.1, 0.0], ..info[&4] });
                info
            });
            Step {
                map: Heightmap {
                    rows,
                    cols,
                    color: (0..rows * cols * 3).map(|i| ((i * 7 + k * 13) % 256) as u8).collect(),
                    height: (0..rows * cols)
                        .map(|i| ((i * 7 + k * 13) % 250) as f32 * 1e-3)
                        .collect(),
                },
                action: (k < t).then(|| action(k)),
                reward: if k == t && k > 0 { 1.0 } else { 0.0 },
                info,
                raw: None,
            }
        })
        .collect();
    Episode { task: "block-insertion".into(), split: Split::Train, seed, rows, cols, steps }
}

/// The project's Python (numpy): `TPTF_PYTHON`, else the venv `make setup` creates.
fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("TPTF_PYTHON") {
        return PathBuf::from(p);
    }
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python");
    assert!(p.exists(), "{} missing: run `make setup` or set TPTF_PYTHON", p.display());
    p
}

#[test]
fn episodes_round_trip_through_npz() {
    let dir = scratch("round-trip");
    let ep = episode(4, 3, 8, 4);
    let path = dir.join(episode_file_name(4));
    ep.write_npz(&path).unwrap();
    let back = Episode::read_npz(&path).unwrap();
    assert_eq!(back, ep);
    assert_eq!(back.n_actions(), 3);
    assert_eq!(back.total_reward(), 1.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn raw_camera_images_round_trip() {
    let dir = scratch("raw");
    let mut ep = episode(2, 0, 4, 2);
    let n = RAW_CAMERAS * RAW_HEIGHT * RAW_WIDTH;
    ep.steps[0].raw = Some(RawImages {
        color: (0..n * 3).map(|i| (i % 251) as u8).collect(),
        depth: (0..n).map(|i| (i % 97) as f32 * 0.01).collect(),
    });
    let path = dir.join("000002.npz");
    ep.write_npz(&path).unwrap();
    assert_eq!(Episode::read_npz(&path).unwrap(), ep);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn numpy_reads_the_episode_and_we_read_numpys_npz() {
    let python = python();
    let dir = scratch("numpy");
    let ep = episode(6, 2, 6, 3);
    let path = dir.join("000006.npz");
    let resaved = dir.join("resaved.npz");
    ep.write_npz(&path).unwrap();
    let script = r#"
import json, sys, zipfile
import numpy as np
src, dst = sys.argv[1], sys.argv[2]
assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in zipfile.ZipFile(src).infolist())
d = np.load(src)
assert sorted(d.files) == ['action', 'color', 'height', 'info', 'meta', 'reward'], d.files
c, h, a, r = d['color'], d['height'], d['action'], d['reward']
assert c.dtype == np.uint8 and c.shape == (3, 6, 3, 3), (c.dtype, c.shape)
assert h.dtype == np.float32 and h.shape == (3, 6, 3), (h.dtype, h.shape)
assert a.dtype == np.float64 and a.shape == (3, 14), (a.dtype, a.shape)
assert r.dtype == np.float64 and r.shape == (3,), (r.dtype, r.shape)
assert c[1, 0, 0, 0] == 13 and c[0, 0, 1, 2] == (5 * 7) % 256
assert abs(h[2, 5, 2] - 145e-3) < 1e-6
assert np.isnan(a[2]).all() and not np.isnan(a[:2]).any()
assert abs(a[1, 0] - 0.31) < 1e-12 and a[0, 6] == 1.0
assert list(r) == [0.0, 0.0, 1.0]
meta = json.loads(d['meta'].tobytes().decode())
assert meta['format'] == 'tptf-episode' and meta['version'] == 1
assert meta['task'] == 'block-insertion' and meta['split'] == 'train' and meta['seed'] == 6
assert meta['bounds'] == [[0.25, 0.75], [-0.5, 0.5], [0.0, 0.28]] and meta['pixel_size'] == 0.003125
assert meta['total_reward'] == 1.0
info = json.loads(d['info'].tobytes().decode())
assert len(info) == 3 and info[0] is None and sorted(info[1]) == ['11', '4']
assert info[2]['4']['dimensions'] == [0.04, 0.04, 0.04]
np.savez_compressed(dst, **{k: d[k] for k in d.files})
print('ok')
"#;
    let out = Command::new(&python).arg("-c").arg(script).arg(&path).arg(&resaved).output();
    let out = out.unwrap_or_else(|e| panic!("running {}: {e}", python.display()));
    assert!(
        out.status.success() && String::from_utf8_lossy(&out.stdout).trim() == "ok",
        "python failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(Episode::read_npz(&resaved).unwrap(), ep);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn corrupt_and_truncated_files_give_errors_naming_the_file() {
    let dir = scratch("corrupt");
    let path = dir.join("000000.npz");
    episode(0, 2, 8, 4).write_npz(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("truncated", bytes[..bytes.len() / 2].to_vec()),
        ("garbage", b"definitely not a zip file".to_vec()),
        ("empty", Vec::new()),
        ("flipped", {
            let mut b = bytes.clone();
            for x in &mut b[40..200] {
                *x ^= 0x5a;
            }
            b
        }),
    ];
    for (name, content) in cases {
        let bad = dir.join(format!("{name}.npz"));
        std::fs::write(&bad, content).unwrap();
        let err = Episode::read_npz(&bad).unwrap_err();
        assert!(err.to_string().contains(&format!("{name}.npz")), "{name}: {err}");
    }
    let missing = Episode::read_npz(&dir.join("absent.npz")).unwrap_err();
    assert!(
        matches!(missing, EpisodeError::Io { .. }) && missing.to_string().contains("absent.npz")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_malformed_or_out_of_range_member_is_named() {
    let python = python();
    let dir = scratch("member");
    let path = dir.join("000000.npz");
    episode(0, 1, 4, 2).write_npz(&path).unwrap();
    let script = r#"
import sys
import numpy as np
d = dict(np.load(sys.argv[1]))
a = {k: v for k, v in d.items() if k != 'reward'}
np.savez_compressed(sys.argv[2] + '/no_reward.npz', **a)
b = dict(d); b['height'] = d['height'].astype(np.float64)
np.savez_compressed(sys.argv[2] + '/f8_height.npz', **b)
c = dict(d); c['action'] = d['action'][:1]
np.savez_compressed(sys.argv[2] + '/short_action.npz', **c)
e = dict(d); e['height'] = d['height'].copy(); e['height'][1, 2, 1] = np.nan
np.savez_compressed(sys.argv[2] + '/nan_height.npz', **e)
f = dict(d); f['action'] = d['action'].copy(); f['action'][0, 0] = 5.0
np.savez_compressed(sys.argv[2] + '/far_pick.npz', **f)
"#;
    let status = Command::new(&python).arg("-c").arg(script).arg(&path).arg(&dir).status().unwrap();
    assert!(status.success());
    for (file, member) in
        [("no_reward", "reward.npy"), ("f8_height", "height.npy"), ("short_action", "action.npy")]
    {
        let err = Episode::read_npz(&dir.join(format!("{file}.npz"))).unwrap_err().to_string();
        assert!(err.contains(&format!("{file}.npz")) && err.contains(member), "{err}");
    }
    // values are checked where they are read, naming the file, the step and the field
    for (file, field) in [
        ("nan_height", "steps[1].map.height: NaN at pixel (row 2, col 1)"),
        ("far_pick", "steps[0].action.pose0.position: x = 5 m is outside the workspace"),
    ] {
        let err = Episode::read_npz(&dir.join(format!("{file}.npz"))).unwrap_err().to_string();
        assert!(err.contains(&format!("{file}.npz")) && err.contains(field), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn writes_are_atomic_and_invalid_episodes_write_nothing() {
    let dir = scratch("atomic");
    let path = dir.join("000008.npz");
    episode(8, 2, 8, 4).write_npz(&path).unwrap();
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, ["000008.npz"]);

    let target = dir.join("000010.npz");
    let check = |ep: Episode, field: &str| {
        let err = ep.write_npz(&target).unwrap_err().to_string();
        assert!(err.contains(field), "{err}");
        assert!(!target.exists());
        let hidden: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(hidden.is_empty(), "temporary files left behind: {hidden:?}");
    };
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[1].action = None;
    check(ep, "steps[1].action");
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[2].map.height.pop();
    check(ep, "steps[2].map.height");
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[0].map.color.push(0);
    check(ep, "steps[0].map.color");
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[2].action = Some(action(2));
    check(ep, "steps[2].action");
    let mut ep = episode(10, 1, 8, 4);
    ep.steps[1].raw = Some(RawImages { color: vec![], depth: vec![] });
    check(ep, "steps[1].raw");
    check(Episode { steps: vec![], ..episode(10, 0, 8, 4) }, "steps");
    // values (docs/benchmark.md §10.1): the field and, in a map, the pixel
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[1].map.height[9] = f32::NAN;
    check(ep, "steps[1].map.height: NaN at pixel (row 2, col 1)");
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[0].map.height[0] = 0.5;
    check(ep, "steps[0].map.height: 0.5 at pixel (row 0, col 0)");
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[1].action.as_mut().unwrap().pose0.position[0] = 5.0;
    check(ep, "steps[1].action.pose0.position: x = 5 m is outside the workspace [0.25, 0.75]");
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[0].action.as_mut().unwrap().pose1.position[2] = f64::INFINITY;
    check(ep, "steps[0].action.pose1.position: z = inf m");
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[1].action.as_mut().unwrap().pose1.orientation = [0.0, 0.0, 0.0, 2.0];
    check(ep, "steps[1].action.pose1.orientation: [0.0, 0.0, 0.0, 2.0] has norm 2");
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[2].reward = 1.5;
    check(ep, "steps[2].reward: 1.5");
    let mut ep = episode(10, 2, 8, 4);
    ep.steps[0].reward = 0.25;
    check(ep, "steps[0]: the first entry has no previous action");

    // an I/O failure (the parent "directory" is a file) leaves nothing behind either
    std::fs::write(dir.join("a-file"), b"not a directory").unwrap();
    let nowhere = dir.join("a-file").join("000012.npz");
    assert!(episode(12, 1, 8, 4).write_npz(&nowhere).is_err());
    assert!(!nowhere.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_replaced_directory_keeps_no_file_of_the_old_one_and_a_failed_fill_changes_nothing() {
    let root = scratch("replace-dir");
    let dir = root.join("run");
    std::fs::create_dir_all(dir.join("eval")).unwrap();
    std::fs::write(dir.join("eval/iter-500.json"), b"old").unwrap();
    std::fs::write(dir.join("run.json"), b"old").unwrap();
    let listing = |d: &std::path::Path| {
        let mut n: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    };

    let failed = tptf_episode::replace_dir_with(&dir, |d: &std::path::Path| {
        std::fs::write(d.join("run.json"), b"new").unwrap();
        Err(tptf_episode::EpisodeError::Io {
            path: d.to_path_buf(),
            source: std::io::Error::other("fill failed"),
        })
    });
    assert!(failed.is_err());
    assert_eq!(std::fs::read(dir.join("run.json")).unwrap(), b"old");
    assert_eq!(listing(&root), ["run"], "the staging directory is removed");

    tptf_episode::replace_dir_with(&dir, |d: &std::path::Path| {
        std::fs::create_dir_all(d.join("eval")).unwrap();
        std::fs::write(d.join("eval/iter-250.json"), b"new").unwrap();
        std::fs::write(d.join("run.json"), b"new").unwrap();
        Ok::<(), tptf_episode::EpisodeError>(())
    })
    .unwrap();
    assert_eq!(std::fs::read(dir.join("run.json")).unwrap(), b"new");
    assert_eq!(listing(&dir.join("eval")), ["iter-250.json"], "the old export's file is gone");
    assert_eq!(listing(&root), ["run"], "neither the staging nor the old directory is left");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn datasets_list_episode_files_in_seed_order() {
    let dir = scratch("listing");
    for seed in [10, 0, 4] {
        episode(seed, 1, 4, 2).write_npz(&dir.join(episode_file_name(seed))).unwrap();
    }
    for other in [".000006.npz.tmp", "notes.txt", "12.npz", "00001x.npz", "000002.pkl"] {
        std::fs::write(dir.join(other), b"x").unwrap();
    }
    let ds = Dataset::open(&dir).unwrap();
    assert_eq!(ds.seeds, [0, 4, 10]);
    assert_eq!(ds.path(4), dir.join("000004.npz"));
    assert_eq!(ds.load(10).unwrap(), episode(10, 1, 4, 2));
    assert!(ds.load(2).unwrap_err().to_string().contains("000002.npz"));
    // a file whose recorded seed disagrees with its name
    std::fs::copy(dir.join("000004.npz"), dir.join("000008.npz")).unwrap();
    assert!(Dataset::open(&dir).unwrap().load(8).unwrap_err().to_string().contains("seed 4"));
    assert!(Dataset::open(&dir.join("nope")).is_err());
    assert_eq!(episode_file_name(1234567), "1234567.npz");
    assert_eq!("test".parse::<Split>().unwrap(), Split::Test);
    assert_eq!(Split::Train.to_string(), "train");
    assert!("val".parse::<Split>().is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
