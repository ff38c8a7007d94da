//! Resuming `svrf dataset` after a kill (ours): once every file of a car is
//! on disk, its folder gets a marker, `done.json`, written atomically, that
//! names the settings the car was rendered with. A rerun into the same
//! folder keeps each car whose marker names the same settings and renders
//! the rest, so a killed run loses at most the car it was rendering, and no
//! half-rendered car passes for a finished one.

use super::cars::{DatasetConfig, Role};
use super::DatasetError;
use crate::Mesh;
use geometry::error::FileError;
use sha2::{Digest, Sha256};
use std::path::Path;

/// The marker's file name, in the car's folder.
pub const MARKER: &str = "done.json";

/// A fingerprint of everything that decides car `index`'s files: this
/// build's version, the settings that reach the car's renders, its role,
/// and its mesh's name and size (an imported file that changed is rendered
/// again). Counts that only decide which cars exist (`--cars`, `--held-out`)
/// are not in it: they change a car's role, which is.
pub fn fingerprint(cfg: &DatasetConfig, index: usize, role: Role, mesh: &Mesh) -> String {
    let settings = format!(
        "svrf {} {:?}",
        env!("CARGO_PKG_VERSION"),
        (
            (cfg.views, cfg.seed, &cfg.rig, &cfg.scene, cfg.front, cfg.elevation_deg),
            (&cfg.input_poses, &cfg.sketch, role, index),
            (&mesh.name, mesh.positions.len(), mesh.triangles.len()),
        )
    );
    Sha256::digest(settings.as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
}

/// Whether `dir` holds a car finished with the settings `fingerprint`.
pub fn is_done(dir: &Path, fingerprint: &str) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join(MARKER)) else { return false };
    serde_json::from_str::<serde_json::Value>(&text).ok().is_some_and(|v| v["settings"].as_str() == Some(fingerprint))
}

/// Marks the car in `dir` finished with the settings `fingerprint`.
pub fn mark_done(dir: &Path, fingerprint: &str) -> Result<(), DatasetError> {
    let path = dir.join(MARKER);
    let json = serde_json::json!({ "settings": fingerprint }).to_string();
    autodiff::io::atomic_write(&path, json.as_bytes())
        .map_err(|e| DatasetError::from(FileError::format(path, e.to_string())))
}
