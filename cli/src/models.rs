//! Where the shipped priors are: a relative path such as the default
//! `models/prior.safetensors` is read from the working folder, and, when it
//! is not there, from the clone this binary was built in (so `cargo run` and
//! the tests work from any folder of the clone).

use std::path::{Path, PathBuf};

/// `path` itself when it exists or is absolute, else the build clone's copy when that exists.
pub fn resolve(path: &Path) -> PathBuf {
    if path.exists() || path.is_absolute() {
        return path.to_path_buf();
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path);
    if built.exists() {
        built
    } else {
        path.to_path_buf()
    }
}
