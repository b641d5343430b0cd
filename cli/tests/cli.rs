//! The `tptf` binary as a user runs it.

use std::process::Command;

fn tptf() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tptf"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    c
}

#[test]
fn complexity_json_reports_the_transporter_row_beside_the_thesis() {
    let out = tptf()
        .args(["complexity", "--model", "transporter", "--json", "--no-memory"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = &v["models"][0];
    assert_eq!(m["model"], "transporter");
    // 9,833,203 (attention, 1 output) + 2 x 9,833,433 (key, query, 3 outputs).
    assert_eq!(m["params"], 29_500_069);
    let ratio = m["ratio_to_thesis"]["forward_gmacs"].as_f64().unwrap();
    assert!((ratio - 1.0).abs() < 0.01, "{ratio}");
    assert!(m["true_step"]["forward_gmacs"].as_f64().unwrap() > 150.0);
    assert_eq!(m["thesis_table_4_3"]["forward_gmacs"], 69.23);
    assert!(v["provenance"]["commit"].is_string());
}

#[test]
fn unknown_models_are_an_error_listing_the_known_ones() {
    let out = tptf().args(["complexity", "--model", "resnet", "--no-memory"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown model `resnet`") && err.contains("transporter"), "{err}");
}

#[test]
fn complexity_out_writes_the_report_atomically() {
    let dir = std::env::temp_dir().join(format!("tptf-cli-{}", std::process::id()));
    let path = dir.join("sub/report.json");
    let out = tptf().args(["complexity", "--no-memory", "--out"]).arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert!(!v["models"].as_array().unwrap().is_empty());
    let leftovers: Vec<_> = std::fs::read_dir(path.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn complexity_json_lists_all_four_models_within_3_percent_of_table_4_3() {
    let out = tptf().args(["complexity", "--json", "--no-memory"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let models = v["models"].as_array().unwrap();
    let names: Vec<_> = models.iter().map(|m| m["model"].as_str().unwrap()).collect();
    assert_eq!(names, ["tptf", "tptf-xs", "sptptf", "transporter"]);
    for m in models {
        for column in ["params_m", "forward_gmacs"] {
            let r = m["ratio_to_thesis"][column].as_f64().unwrap();
            assert!((r - 1.0).abs() < 0.03, "{} {column}: ratio {r}", m["model"]);
        }
        let (thesis, true_step) = (&m["thesis_convention"], &m["true_step"]);
        assert!(true_step["forward_gmacs"].as_f64() > thesis["forward_gmacs"].as_f64());
    }
}
