//! Linking against libtorch, shared by the build scripts of every crate that produces
//! executables (binaries, tests, benches): `rpath.rs` for most crates, `commit.rs` for the
//! runner (which also records the commit the `tptf` binary is built from).
//!
//! * Embeds an rpath to torch's `lib` directory, so executables run without
//!   `LD_LIBRARY_PATH` (cargo's `[env]` does not reach `cargo test`).
//! * When `libtorch_cuda.so` is present, links it with `--no-as-needed`: nothing references
//!   its symbols directly, so the linker would otherwise drop it and CUDA would report itself
//!   unavailable at run time. Set `TPTF_LINK_CUDA=0` to skip this (CPU-only builds start faster).

use std::path::Path;

/// Prints the link arguments for libtorch (see the module doc).
pub fn link() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    println!("cargo:rerun-if-env-changed=TPTF_LINK_CUDA");
    let Ok(lib) = std::env::var("DEP_TCH_LIBTORCH_LIB") else {
        println!(
            "cargo:warning=DEP_TCH_LIBTORCH_LIB is unset: torch-sys must be a direct dependency"
        );
        return;
    };
    println!("cargo:rustc-link-arg=-Wl,-rpath,{lib}");
    let cuda = Path::new(&lib).join("libtorch_cuda.so");
    let wanted = std::env::var("TPTF_LINK_CUDA").map(|v| v != "0").unwrap_or(true);
    if wanted && cuda.exists() {
        println!("cargo:rustc-link-arg=-Wl,--no-as-needed,{},--as-needed", cuda.display());
    }
}
