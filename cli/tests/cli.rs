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

#[test]
fn bench_times_every_precision_and_batch_and_the_paper_plan_reads_its_report() {
    let dir = std::env::temp_dir().join(format!("tptf-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let report = dir.join("gpu/iterations.json");
    let out = tptf()
        .args(["bench", "--scale", "smoke", "--models", "sptptf", "--precision", "fp32,bf16"])
        .args(["--batch", "1,2", "--iterations", "1", "--out"])
        .arg(&report)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let rows: Vec<(String, u64)> = v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["precision"].as_str().unwrap().to_string(), r["batch"].as_u64().unwrap()))
        .collect();
    // Without bf16 units a bf16 batch would only repeat batch 1's emulated passes: skipped.
    let native = v["cpu_bf16"].as_bool().unwrap();
    let mut want = vec![("fp32", 1), ("fp32", 2), ("bf16", 1)];
    if native {
        want.push(("bf16", 2));
    } else {
        let skipped = v["skipped"].as_array().unwrap();
        assert!(skipped.len() == 1 && skipped[0].as_str().unwrap().contains("bf16 batch 2"));
    }
    let want: Vec<(String, u64)> = want.into_iter().map(|(p, b)| (p.to_string(), b)).collect();
    assert_eq!(rows, want);
    for r in v["rows"].as_array().unwrap() {
        let (median, batch) = (r["median_s"].as_f64().unwrap(), r["batch"].as_f64().unwrap());
        assert!(
            median > 0.0 && (r["samples_per_s"].as_f64().unwrap() - batch / median).abs() < 1e-9
        );
    }
    assert!(v["provenance"]["cpu_flags"].as_array().is_some_and(|f| !f.is_empty()));

    // A scale whose cost names this report takes its fp32 batch-1 row as the step time.
    let configs = dir.join("configs");
    let repo_configs = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../configs"));
    for sub in ["grid", "tables", "tables/thesis", "models"] {
        std::fs::create_dir_all(configs.join(sub)).unwrap();
        for e in std::fs::read_dir(repo_configs.join(sub)).unwrap() {
            let path = e.unwrap().path();
            if path.is_file() {
                std::fs::copy(&path, configs.join(sub).join(path.file_name().unwrap())).unwrap();
            }
        }
    }
    let paper = configs.join("grid/paper.yaml");
    let text = std::fs::read_to_string(&paper).unwrap().replace(
        "step_iterations: results/bench/gpu/iterations.json",
        &format!("step_iterations: {}", report.display()),
    );
    std::fs::write(&paper, text).unwrap();
    let out = tptf()
        .args(["grid", "plan", "--scale", "paper", "--tables", "4.1", "--json", "--configs"])
        .arg(&configs)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let plan: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let basis: Vec<&str> =
        plan["cost_basis"].as_array().unwrap().iter().filter_map(|b| b.as_str()).collect();
    let from_report = format!("tptf bench in {}", report.display());
    assert!(
        basis.iter().any(|b| b.starts_with("sptptf:") && b.contains(&from_report)),
        "{basis:?}"
    );
    // The other models have no row in it: their step times fall back to the CPU criterion's.
    assert!(basis.iter().any(|b| b.starts_with("tptf:") && b.contains("criterion")), "{basis:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_machine_key_is_the_provenance_records_cpu_and_cores() {
    let key = tptf().args(["machine", "--key"]).output().unwrap();
    assert!(key.status.success(), "{}", String::from_utf8_lossy(&key.stderr));
    let key = String::from_utf8(key.stdout).unwrap().trim().to_string();
    let out = tptf().args(["machine", "--json"]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["machine"], key.as_str());
    assert!(key.ends_with(&format!("-{}c", v["cores"])), "{key}");
    assert!(v["cpu"].is_string() && v["cpu_flags"].is_array() && v["commit"].is_string());
}

/// Runs `git` in `dir` (with an identity, for commits), asserting success.
fn git(dir: &std::path::Path, args: &[&str]) -> String {
    let out = Command::new("git")
        .args(["-c", "user.name=t", "-c", "user.email=t@t", "-C"])
        .arg(dir)
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success(), "git {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

#[test]
fn a_snapshot_runs_its_binary_with_its_own_commits_simulator_source_and_refuses_other_states() {
    use std::os::unix::fs::PermissionsExt;
    let dir = std::env::temp_dir().join(format!("tptf-snapshot-{}", std::process::id()));
    let (tree, snapshots) = (dir.join("tree"), dir.join("snapshots"));
    let package = tree.join("ravens_bridge/python/ravens_sim");
    std::fs::create_dir_all(&package).unwrap();
    std::fs::write(package.join("__init__.py"), "VERSION = 1\n").unwrap();
    git(&tree, &["init", "-q"]);
    git(&tree, &["add", "-A"]);
    git(&tree, &["commit", "-q", "-m", "one"]);
    let commit = git(&tree, &["rev-parse", "HEAD"]);
    // A stand-in for a tptf binary built from `commit`: its provenance, else what it was run with.
    let binary = dir.join("tptf-built");
    std::fs::write(
        &binary,
        format!(
            "#!/bin/sh\nif [ \"$1 $2\" = \"machine --json\" ]; then\n  printf '{{\\n  \"build_commit\": \"{commit}\"\\n}}\\n'\n  exit 0\nfi\necho \"PYTHONPATH=$PYTHONPATH TPTF_PYTHON=$TPTF_PYTHON args=$*\"\n"
        ),
    )
    .unwrap();
    std::fs::set_permissions(&binary, std::fs::Permissions::from_mode(0o755)).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../scripts/snapshot.sh");
    let snapshot =
        || Command::new(script).arg(&snapshots).arg(&binary).current_dir(&tree).output().unwrap();

    // The checkout's interpreter (untracked, as `make setup` leaves it).
    let python = tree.join(".venv/bin/python");
    std::fs::create_dir_all(python.parent().unwrap()).unwrap();
    std::fs::write(&python, "#!/bin/sh\n").unwrap();
    std::fs::set_permissions(&python, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = snapshot();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let wrapper = snapshots.join(&commit).join("tptf");
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().last(), wrapper.to_str());
    let frozen = snapshots.join(&commit).join("ravens_bridge/python");
    // The tree moves on; the snapshot keeps the commit's source and runs its binary with it.
    std::fs::write(package.join("__init__.py"), "VERSION = 2\n").unwrap();
    let source = std::fs::read_to_string(frozen.join("ravens_sim/__init__.py")).unwrap();
    assert_eq!(source, "VERSION = 1\n");
    // Run from anywhere, it starts the simulator with the checkout's interpreter, unless told
    // another.
    let run = |python: Option<&str>| {
        let mut cmd = Command::new(&wrapper);
        cmd.args(["grid", "run"]).env("PYTHONPATH", "/elsewhere").current_dir("/");
        match python {
            Some(p) => cmd.env("TPTF_PYTHON", p),
            None => cmd.env_remove("TPTF_PYTHON"),
        };
        String::from_utf8_lossy(&cmd.output().unwrap().stdout).trim().to_string()
    };
    let venv = tree.join(".venv").canonicalize().unwrap();
    assert_eq!(
        run(None),
        format!(
            "PYTHONPATH={}:/elsewhere TPTF_PYTHON={}/bin/python args=grid run",
            frozen.display(),
            venv.display()
        )
    );
    assert!(run(Some("/opt/py")).contains(" TPTF_PYTHON=/opt/py "));

    // Uncommitted edits: the snapshot would not be one commit.
    let out = snapshot();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("uncommitted changes"));
    // Committed, but the binary is from the commit before.
    git(&tree, &["commit", "-q", "-am", "two"]);
    let out = snapshot();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(err.contains(&format!("was built from {commit}")) && err.contains("rebuild"), "{err}");
    assert_eq!(std::fs::read_dir(&snapshots).unwrap().count(), 1, "nothing else written");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_snapshot_of_an_earlier_commit_builds_it_in_a_removed_worktree_and_leaves_the_tree_alone() {
    use std::os::unix::fs::PermissionsExt;
    let dir = std::env::temp_dir().join(format!("tptf-snapshot-commit-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (tree, snapshots) = (dir.join("tree"), dir.join("snapshots"));
    let package = tree.join("ravens_bridge/python/ravens_sim");
    std::fs::create_dir_all(&package).unwrap();
    // A stand-in for the venv's python: it names the venv's torch as the real one would.
    let torch = tree.join(".venv/lib/torch");
    std::fs::create_dir_all(&torch).unwrap();
    std::fs::create_dir_all(tree.join(".venv/bin")).unwrap();
    let python = tree.join(".venv/bin/python");
    std::fs::write(&python, format!("#!/bin/sh\necho '{}'\n", torch.display())).unwrap();
    std::fs::set_permissions(&python, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::write(tree.join(".gitignore"), "/.venv\n/target\n").unwrap();
    std::fs::write(tree.join("requirements.lock"), "torch==1\n").unwrap();
    std::fs::write(package.join("__init__.py"), "VERSION = 1\n").unwrap();
    git(&tree, &["init", "-q"]);
    git(&tree, &["add", "-A"]);
    git(&tree, &["commit", "-q", "-m", "one"]);
    let one = git(&tree, &["rev-parse", "HEAD"]);
    std::fs::write(package.join("__init__.py"), "VERSION = 2\n").unwrap();
    git(&tree, &["commit", "-q", "-am", "two"]);
    let two = git(&tree, &["rev-parse", "HEAD"]);
    // A stand-in for cargo: the "binary" it builds reports the commit checked out where it was
    // built; it fails unless that checkout sees the tree's .venv, and, as a real build's
    // RUNPATH would, when the libtorch directory it was built against is gone.
    let cargo = dir.join("cargo");
    std::fs::write(
        &cargo,
        r#"#!/bin/sh
[ -d .venv ] || { echo 'no .venv' >&2; exit 1; }
libtorch=${LIBTORCH:-$PWD/.venv/lib/torch}
mkdir -p "$CARGO_TARGET_DIR/release"
commit=$(git rev-parse HEAD)
cat > "$CARGO_TARGET_DIR/release/tptf" <<EOF
#!/bin/sh
[ -d '$libtorch' ] || { echo 'libtorch_cpu.so: cannot open shared object file' >&2; exit 127; }
echo '"build_commit": "$commit"'
EOF
chmod +x "$CARGO_TARGET_DIR/release/tptf"
"#,
    )
    .unwrap();
    std::fs::set_permissions(&cargo, std::fs::Permissions::from_mode(0o755)).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../scripts/snapshot.sh");
    let snapshot = |rev: &str| {
        Command::new(script)
            .args(["--commit", rev])
            .arg(&snapshots)
            .env("CARGO", &cargo)
            // `cargo test` exports the checkout's LIBTORCH (.cargo/config.toml): the script
            // must find the tree's own.
            .env_remove("LIBTORCH")
            .current_dir(&tree)
            .output()
            .unwrap()
    };

    let out = snapshot(&one[..7]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let wrapper = snapshots.join(&one).join("tptf");
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().last(), wrapper.to_str());
    let frozen = snapshots.join(&one).join("ravens_bridge/python/ravens_sim/__init__.py");
    assert_eq!(std::fs::read_to_string(frozen).unwrap(), "VERSION = 1\n");
    let built = Command::new(&wrapper).args(["machine", "--json"]).output().unwrap();
    assert!(String::from_utf8_lossy(&built.stdout).contains(&one), "the commit's own build");
    // The tree is where it was: its commit, its source, one worktree; and the commit's binary
    // is not left in target/ to pass for HEAD's.
    assert_eq!(git(&tree, &["rev-parse", "HEAD"]), two);
    assert_eq!(std::fs::read_to_string(package.join("__init__.py")).unwrap(), "VERSION = 2\n");
    assert_eq!(git(&tree, &["worktree", "list"]).lines().count(), 1);
    assert!(!tree.join("target/release/tptf").exists());

    // The .venv holds other pinned packages than the commit's: refused before any build.
    std::fs::write(tree.join("requirements.lock"), "torch==2\n").unwrap();
    git(&tree, &["commit", "-q", "-am", "three"]);
    let out = snapshot(&two);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(err.contains("requirements.lock differs between"), "{err}");
    let out = snapshot("no-such-rev");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such-rev: no such commit"));
    let kept: Vec<_> = std::fs::read_dir(&snapshots).unwrap().collect();
    assert_eq!(kept.len(), 1, "nothing else written");
    assert_eq!(git(&tree, &["worktree", "list"]).lines().count(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}
