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
    std::fs::remove_dir_all(&scratch).unwrap();
}
