//! Build script of `tptf-runner`: the link arguments of `libtorch.rs`, and the commit the
//! `tptf` binary is built from, as the compile-time variable `TPTF_BUILD_COMMIT`
//! (`runner/src/provenance.rs` records it in every result).
//!
//! The commit is `git rev-parse HEAD` of the workspace, with `-dirty` when a file the binary
//! is compiled from (the manifests, the lock file, a crate's `src/` and build script, this
//! directory, and the simulator's Python source, whose digest the binary checks its workers
//! against) differs from it, and `unknown` outside a git checkout. The script reruns when any
//! of those files or the checked-out commit changes, so the value is never that of an earlier
//! build; edits elsewhere (configs, results, tests) do not change the binary and do not make
//! it dirty.

use std::path::Path;
use std::process::Command;

#[path = "libtorch.rs"]
mod libtorch;
// Only the package's path is needed here; the digest's file list is the bridge's.
#[allow(dead_code)]
#[path = "sim_source.rs"]
mod sim_source;

/// What the binary is compiled from besides the crates' sources, relative to the workspace
/// root: the manifests and the build scripts.
const FIXED_INPUTS: [&str; 3] = ["Cargo.toml", "Cargo.lock", "build"];

/// The workspace member that the binary does not link (the integration tests).
const NOT_LINKED: &str = "tests";

/// What the binary is compiled from, relative to the workspace root: [`FIXED_INPUTS`], the
/// `src/` and any `build.rs` of every member of the root manifest's `[workspace] members` but
/// [`NOT_LINKED`], and the simulator's package directory ([`sim_source::PACKAGE`]). The members are read from the
/// manifest, so that a new crate is watched without an edit here.
fn inputs(root: &Path) -> Vec<String> {
    let manifest = root.join("Cargo.toml");
    let text = std::fs::read_to_string(&manifest)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", manifest.display()));
    let members = text
        .lines()
        .find_map(|line| line.trim().strip_prefix("members"))
        .and_then(|rest| rest.trim_start().strip_prefix('='))
        .and_then(|rest| rest.trim().strip_prefix('['))
        .and_then(|rest| rest.split_once(']'))
        .map(|(list, _)| list)
        .unwrap_or_else(|| {
            panic!("{}: no one-line `members = [...]` in [workspace]", manifest.display())
        });
    let mut inputs: Vec<String> = FIXED_INPUTS.iter().map(|s| s.to_string()).collect();
    inputs.extend(
        members
            .split(',')
            .map(|m| m.trim().trim_matches('"'))
            .filter(|m| !m.is_empty() && *m != NOT_LINKED)
            .flat_map(|m| {
                let script = format!("{m}/build.rs");
                // A path that does not exist would rerun the script on every build.
                let script = root.join(&script).exists().then_some(script);
                std::iter::once(format!("{m}/src")).chain(script)
            }),
    );
    inputs.push(sim_source::PACKAGE.to_string());
    inputs
}

fn git(root: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git").arg("-C").arg(root).args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    libtorch::link();
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let root = Path::new(&manifest).parent().expect("runner/ lies in the workspace root");
    let inputs = inputs(root);
    for input in &inputs {
        println!("cargo:rerun-if-changed={}", root.join(input).display());
    }
    let commit = match git(root, &["rev-parse", "HEAD"]) {
        Some(head) => {
            // The checked-out commit moves with HEAD (a branch switch) or with the branch's
            // ref (a commit on it); watch both.
            if let Some(git_dir) = git(root, &["rev-parse", "--absolute-git-dir"]) {
                let git_dir = Path::new(&git_dir);
                let mut watched = vec![git_dir.join("HEAD"), git_dir.join("packed-refs")];
                if let Some(branch) = git(root, &["symbolic-ref", "-q", "HEAD"]) {
                    watched.push(git_dir.join(branch));
                }
                // A path that does not exist would rerun the script on every build.
                for path in watched.iter().filter(|p| p.exists()) {
                    println!("cargo:rerun-if-changed={}", path.display());
                }
            }
            let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--"];
            status.extend(inputs.iter().map(String::as_str));
            let dirty = git(root, &status).is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{head}-dirty")
            } else {
                head
            }
        }
        None => "unknown".to_string(),
    };
    println!("cargo:rustc-env=TPTF_BUILD_COMMIT={commit}");
}
