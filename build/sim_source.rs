//! The simulator's Python source, which the bridge's build script digests
//! (`ravens_bridge/build.rs`) and the binary's build script counts among its inputs
//! (`build/commit.rs`): since a binary accepts only the simulator source it was built from, that
//! source is part of what it is built from.
//!
//! Both scripts watch the whole package directory, so that a module that is only added reruns
//! them too. Cargo scans a watched directory recursively, so bytecode written into the package
//! would rebuild the binary after every Python run that compiles a module: workers are spawned
//! without bytecode writing (`ravens_bridge::worker::NO_BYTECODE`) and the Makefile exports the
//! same; a Python run without it costs one needless rebuild.

use std::path::Path;

/// The `ravens_sim` package, relative to the workspace root.
pub const PACKAGE: &str = "ravens_bridge/python/ravens_sim";

/// The package's `*.py` files outside `__pycache__`, relative to `package` with "/"
/// separators, sorted: what the digest covers.
pub fn files(package: &Path) -> Vec<String> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
        let entries =
            std::fs::read_dir(dir).unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()));
        for entry in entries {
            let path =
                entry.unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display())).path();
            if path.is_dir() {
                if path.file_name().is_some_and(|n| n != "__pycache__") {
                    walk(root, &path, out);
                }
            } else if path.extension().is_some_and(|e| e == "py") {
                let relative = path.strip_prefix(root).expect("below the package");
                let parts: Vec<_> = relative.iter().map(|c| c.to_string_lossy()).collect();
                out.push(parts.join("/"));
            }
        }
    }
    let mut out = Vec::new();
    walk(package, package, &mut out);
    assert!(!out.is_empty(), "no Python source below {}", package.display());
    out.sort();
    out
}
