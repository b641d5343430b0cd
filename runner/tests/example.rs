//! The library's example (`examples/train_smoke.rs`) builds and runs on the smoke config.

#[allow(dead_code)]
#[path = "../examples/train_smoke.rs"]
mod train_smoke;

use std::path::Path;
use tptf_runner::eval::RunSummary;

#[test]
fn the_example_trains_and_scores_the_smoke_config_from_the_library() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let scratch = std::env::temp_dir().join(format!("tptf-runner-example-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    let config = root.join("configs/smoke/block-insertion.yaml");
    let (trained, summary) =
        train_smoke::run(&config, &scratch.join("runs"), &scratch.join("data")).unwrap();
    assert_eq!((trained.resumed_from, trained.iterations), (0, 4));
    let RunSummary::SingleTask(s) = summary else { panic!("a single-task config") };
    // The smoke schedule checkpoints every 2 iterations, each scored on one test episode.
    assert_eq!(s.checkpoints.iter().map(|(it, _)| *it).collect::<Vec<_>>(), [2, 4]);
    assert!(s.checkpoints.iter().all(|(_, score)| score.episodes == 1));
    assert!(scratch.join("runs/smoke-block-insertion/eval/summary.json").exists());
    // Called again, it finds everything done: nothing is trained twice.
    let (again, _) =
        train_smoke::run(&config, &scratch.join("runs"), &scratch.join("data")).unwrap();
    assert_eq!((again.resumed_from, again.iterations), (4, 0));
    // The trained run replays on its own demonstration's scene and on a test seed, from a
    // checkpoint loaded for acting only (no optimiser).
    let out = scratch.join("replay.json");
    let run = scratch.join("runs/smoke-block-insertion");
    tptf_runner::diagnose::replay(&run, None, Some(1), Some(1), &out).unwrap();
    let replay: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(replay["iteration"], 4);
    let sets = replay["sets"].as_array().unwrap();
    assert_eq!(
        (sets[0]["split"].as_str(), sets[1]["split"].as_str()),
        (Some("train"), Some("test"))
    );
    assert!(sets.iter().all(|s| s["episodes"].as_array().unwrap().len() == 1), "{replay}");
    std::fs::remove_dir_all(&scratch).unwrap();
}
