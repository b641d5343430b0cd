//! Embeds the digest of the simulator's Python source (`python/ravens_sim`) as
//! `RAVENS_SIM_SOURCE_DIGEST`, so that `Worker::spawn` can refuse a worker that imports other
//! source than the tree this crate was built from. The digest is the one of
//! `ravens_sim.provenance.source_digest`: SHA-256 over the lines `PATH` and the file's SHA-256
//! in hex, for every file of `sim_source::files`, in that (sorted) order. Cargo reruns this
//! script when anything below the package directory changes: a file edited, added or removed
//! (bytecode written there too, which workers and the Makefile do not write; see
//! `build/sim_source.rs`).

use sha2::{Digest, Sha256};
use std::path::PathBuf;

#[path = "../build/sim_source.rs"]
mod sim_source;

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let package = manifest.parent().expect("a workspace member").join(sim_source::PACKAGE);
    println!("cargo:rerun-if-changed={}", package.display());
    let mut digest = Sha256::new();
    for file in sim_source::files(&package) {
        let path = package.join(&file);
        let bytes =
            std::fs::read(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        digest.update(format!("{file}\n{:x}\n", Sha256::digest(&bytes)));
    }
    println!("cargo:rustc-env=RAVENS_SIM_SOURCE_DIGEST={:x}", digest.finalize());
}
