//! Build script of the library crates that produce executables linked against libtorch
//! (tests, benches): the link arguments of `libtorch.rs`.

#[path = "libtorch.rs"]
mod libtorch;

fn main() {
    libtorch::link();
}
