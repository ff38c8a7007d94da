//! The held-out test sets, each reported on its own, and each split into a
//! validation part (settings, the shipped default and every threshold are
//! chosen on it) and a test part (used once per shipped prior, at the end):
//!
//! * **procedural** — held-out cars of the priors' own fleet. Validation:
//!   cars 317–326, the ten the comparison has always used (settings were
//!   tuned while looking at them). Test: cars from 2000 on, never looked at.
//! * **kinds** — cars of one kind ([`CarKind`]) that the priors in use never
//!   trained on (refused otherwise), from the same two index ranges.
//! * **meshes** — real third-party meshes from `eval/real-meshes.toml`,
//!   held out by model family; `ood` holds vehicles that are not cars.
//!
//! All ranges and the split of the meshes are ours.

use crate::error::{ExperimentError, Result};
use scene::import::{load_mesh, Front};
use scene::procedural::{self, CarKind};
use scene::Mesh;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Which cars.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum SetKind {
    Procedural,
    Kinds,
    Meshes,
}

/// Which part of a set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum SetSplit {
    Validation,
    Test,
    /// Meshes only: vehicles that are not cars.
    Ood,
}

impl SetKind {
    pub fn name(self) -> &'static str {
        match self {
            SetKind::Procedural => "procedural",
            SetKind::Kinds => "kinds",
            SetKind::Meshes => "meshes",
        }
    }
}

impl SetSplit {
    pub fn name(self) -> &'static str {
        match self {
            SetSplit::Validation => "validation",
            SetSplit::Test => "test",
            SetSplit::Ood => "ood",
        }
    }

    /// The first fleet index of a procedural split (ours).
    fn first_index(self) -> usize {
        match self {
            SetSplit::Validation | SetSplit::Ood => 317,
            SetSplit::Test => 2000,
        }
    }

    /// How many procedural cars a split holds unless asked (ours).
    pub fn default_cars(self) -> usize {
        match self {
            SetSplit::Validation | SetSplit::Ood => 10,
            SetSplit::Test => 20,
        }
    }
}

/// One car of a set: its name, its group (kind or model family) and mesh.
pub struct SetCar {
    pub name: String,
    pub group: String,
    pub mesh: Mesh,
}

/// What a set is drawn from.
#[derive(Clone, Debug)]
pub struct SetConfig {
    pub kind: SetKind,
    pub split: SetSplit,
    /// Procedural cars to take (None: the split's default); meshes: all.
    pub cars: Option<usize>,
    /// The fleet's seed (the priors' dataset seed).
    pub seed: u64,
    /// The kind of the `kinds` set.
    pub held_out_kind: CarKind,
    /// The committed mesh list and the folder its paths are relative to.
    pub mesh_list: PathBuf,
    pub real_data: PathBuf,
}

/// One entry of `eval/real-meshes.toml`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshEntry {
    pub path: PathBuf,
    pub family: String,
    pub split: String,
    pub front: String,
}

#[derive(Deserialize)]
struct MeshList {
    mesh: Vec<MeshEntry>,
}

/// The entries of the mesh list at `path`.
pub fn read_mesh_list(path: &Path) -> Result<Vec<MeshEntry>> {
    let text = std::fs::read_to_string(path).map_err(|e| ExperimentError::File {
        path: path.into(),
        msg: format!("{e} (the committed list of real meshes)"),
    })?;
    let list: MeshList =
        toml::from_str(&text).map_err(|e| ExperimentError::File { path: path.into(), msg: e.to_string() })?;
    for m in &list.mesh {
        if !["validation", "test", "ood"].contains(&m.split.as_str()) {
            return Err(ExperimentError::File {
                path: path.into(),
                msg: format!("{}: split {:?} is not validation, test or ood", m.path.display(), m.split),
            });
        }
    }
    Ok(list.mesh)
}

/// The cars of the set `c` asks for, in a fixed order.
pub fn set_cars(c: &SetConfig) -> Result<Vec<SetCar>> {
    match c.kind {
        SetKind::Procedural | SetKind::Kinds => {
            if c.split == SetSplit::Ood {
                return Err(ExperimentError::Config("--split ood is for --set meshes".into()));
            }
            let n = c.cars.unwrap_or(c.split.default_cars());
            let wanted = |k: usize| c.kind == SetKind::Procedural || procedural::kind_of(k) == c.held_out_kind;
            Ok((c.split.first_index()..)
                .filter(|&k| wanted(k))
                .take(n)
                .map(|k| {
                    let mesh = procedural::car(c.seed, k).1;
                    SetCar { name: mesh.name.clone(), group: procedural::kind_of(k).name().into(), mesh }
                })
                .collect())
        }
        SetKind::Meshes => {
            let list = read_mesh_list(&c.mesh_list)?;
            let mut cars = Vec::new();
            for m in list.iter().filter(|m| m.split == c.split.name()) {
                let path = c.real_data.join(&m.path);
                let front: Front = m.front.parse().map_err(|e: String| ExperimentError::File {
                    path: c.mesh_list.clone(),
                    msg: format!("{}: {e}", m.path.display()),
                })?;
                let imported = load_mesh(&path, front).map_err(|e| {
                    ExperimentError::from(e).context(format!(
                        "reading a real mesh of {} (is --real-data {} the shared data folder?)",
                        c.mesh_list.display(),
                        c.real_data.display()
                    ))
                })?;
                let stem = m.path.file_stem().map_or_else(|| "mesh".into(), |s| s.to_string_lossy().into_owned());
                cars.push(SetCar { name: stem, group: m.family.clone(), mesh: imported.mesh });
            }
            if cars.is_empty() {
                return Err(ExperimentError::Config(format!(
                    "{}: no mesh in split {}",
                    c.mesh_list.display(),
                    c.split.name()
                )));
            }
            Ok(cars)
        }
    }
}
