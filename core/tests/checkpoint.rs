//! Checkpoint schedule and which checkpoints count as complete.

use tptf_core::checkpoint::{complete, schedule, CheckpointPaths};

#[test]
fn the_schedule_is_every_interval_and_ends_at_the_last_iteration() {
    assert_eq!(schedule(1000, 300), vec![300, 600, 900, 1000]);
    assert_eq!(schedule(1200, 300), vec![300, 600, 900, 1200]);
    assert_eq!(schedule(4, 4), vec![4]);
}

#[test]
fn only_checkpoints_with_their_json_marker_are_complete() {
    let run = std::env::temp_dir().join(format!("tptf-ckpt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&run);
    assert_eq!(complete(&run).unwrap(), Vec::<u64>::new(), "no directory yet: none");
    for (it, marker) in [(5, true), (10, true), (15, false)] {
        let p = CheckpointPaths::new(&run, it);
        std::fs::create_dir_all(p.weights.parent().unwrap()).unwrap();
        std::fs::write(&p.weights, b"w").unwrap();
        std::fs::write(&p.adam, b"a").unwrap();
        if marker {
            std::fs::write(&p.state, b"{}").unwrap();
        }
    }
    std::fs::write(run.join("checkpoints/.iter-000020.json.tmp.json"), b"{}").unwrap();
    assert_eq!(complete(&run).unwrap(), vec![5, 10]);
    std::fs::remove_dir_all(&run).unwrap();
}
