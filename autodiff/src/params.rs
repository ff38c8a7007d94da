//! The named parameter store. Parameters live outside the tape (they
//! survive `Tape::clear`) and enter it each step as leaves
//! ([`Tape::param`](crate::Tape::param)). Buffers (BatchNorm running
//! statistics) live here too, but optimizers skip them.

use crate::io::TensorFile;
use crate::{Error, Float};
use ndarray::ArrayD;
use std::collections::HashMap;
use std::path::Path;

/// A parameter: which [`ParamStore`] it lives in and its index there. The
/// store is part of the id, so one tape can hold parameters of several
/// stores (a generator's and a discriminator's) and each optimizer updates
/// only its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamId {
    pub(crate) store: u32,
    pub(crate) index: usize,
}

/// A process-unique key for each store.
fn next_store_key() -> u32 {
    static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

struct Entry<F> {
    name: String,
    value: ArrayD<F>,
    trainable: bool,
}

/// Named tensors: trainable parameters and non-trainable buffers.
pub struct ParamStore<F> {
    key: u32,
    entries: Vec<Entry<F>>,
}

impl<F: Float> Default for ParamStore<F> {
    fn default() -> Self {
        Self::new()
    }
}

impl<F: Float> ParamStore<F> {
    /// An empty store.
    pub fn new() -> Self {
        ParamStore { key: next_store_key(), entries: Vec::new() }
    }

    /// This store's key (part of each of its [`ParamId`]s).
    pub fn key(&self) -> u32 {
        self.key
    }

    /// True when `id` names an entry of this store.
    pub fn owns(&self, id: ParamId) -> bool {
        id.store == self.key && id.index < self.entries.len()
    }

    /// Adds a trainable parameter. Names are unique.
    #[track_caller]
    pub fn add(&mut self, name: impl Into<String>, value: ArrayD<F>) -> ParamId {
        self.insert(name.into(), value, true)
    }

    /// Adds a non-trainable buffer (saved, never optimised).
    #[track_caller]
    pub fn add_buffer(&mut self, name: impl Into<String>, value: ArrayD<F>) -> ParamId {
        self.insert(name.into(), value, false)
    }

    #[track_caller]
    fn insert(&mut self, name: String, value: ArrayD<F>, trainable: bool) -> ParamId {
        assert!(self.id(&name).is_none(), "ParamStore: duplicate name {name}");
        self.entries.push(Entry { name, value, trainable });
        ParamId { store: self.key, index: self.entries.len() - 1 }
    }

    /// The id of the entry called `name`.
    pub fn id(&self, name: &str) -> Option<ParamId> {
        self.entries.iter().position(|e| e.name == name).map(|index| ParamId { store: self.key, index })
    }
    /// Its value.
    pub fn value(&self, id: ParamId) -> &ArrayD<F> {
        &self.entries[self.index(id)].value
    }
    /// Its value, mutably (optimizers, buffer updates).
    pub fn value_mut(&mut self, id: ParamId) -> &mut ArrayD<F> {
        let i = self.index(id);
        &mut self.entries[i].value
    }
    /// Its name.
    pub fn name(&self, id: ParamId) -> &str {
        &self.entries[self.index(id)].name
    }
    /// Whether optimizers update it.
    pub fn is_trainable(&self, id: ParamId) -> bool {
        self.entries[self.index(id)].trainable
    }
    /// Number of entries.
    pub fn len(&self) -> usize {
        self.entries.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
    /// Every id, in insertion order.
    pub fn ids(&self) -> impl Iterator<Item = ParamId> {
        let store = self.key;
        (0..self.entries.len()).map(move |index| ParamId { store, index })
    }

    /// The entry index of `id`.
    ///
    /// # Panics
    /// If `id` belongs to another store.
    #[track_caller]
    fn index(&self, id: ParamId) -> usize {
        assert!(id.store == self.key, "ParamStore: parameter of another store");
        id.index
    }
    /// Number of trainable scalars.
    pub fn num_trainable(&self) -> usize {
        self.entries.iter().filter(|e| e.trainable).map(|e| e.value.len()).sum()
    }

    /// The store as named tensors (for a checkpoint), each name prefixed.
    pub fn to_tensors(&self, prefix: &str) -> Vec<(String, ArrayD<F>)> {
        self.entries.iter().map(|e| (format!("{prefix}{}", e.name), e.value.clone())).collect()
    }

    /// Overwrites every entry from named tensors (with `prefix`). Every
    /// entry must be present with its exact shape: a checkpoint of another
    /// model is an error naming the first mismatch, and nothing is changed.
    pub fn load_tensors(&mut self, file: &TensorFile<F>, prefix: &str, path: &Path) -> Result<(), Error> {
        let fail = |msg: String| Error::Format { path: path.to_path_buf(), msg };
        let mut found = Vec::with_capacity(self.entries.len());
        for e in &self.entries {
            let key = format!("{prefix}{}", e.name);
            let t = file
                .get(&key)
                .ok_or_else(|| fail(format!("missing tensor {key} (a checkpoint of a different model?)")))?;
            if t.shape() != e.value.shape() {
                return Err(fail(format!(
                    "tensor {key} has shape {:?}, the model expects {:?} (a checkpoint of a different preset?)",
                    t.shape(),
                    e.value.shape()
                )));
            }
            if !t.iter().all(|v| v.is_finite()) {
                return Err(fail(format!("tensor {key} holds non-finite values")));
            }
            found.push(t.clone());
        }
        for (e, t) in self.entries.iter_mut().zip(found) {
            e.value = t;
        }
        Ok(())
    }

    /// Saves every entry to a safetensors file (atomically).
    pub fn save(&self, path: &Path, metadata: HashMap<String, String>) -> Result<(), Error> {
        TensorFile { tensors: self.to_tensors(""), metadata }.save(path)
    }

    /// Loads every entry from a safetensors file written by [`Self::save`].
    pub fn load(&mut self, path: &Path) -> Result<HashMap<String, String>, Error> {
        let file = TensorFile::load(path)?;
        self.load_tensors(&file, "", path)?;
        Ok(file.metadata)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn save_load_round_trip_and_mismatch_errors() {
        let dir = std::env::temp_dir().join(format!("svrf-params-{}", std::process::id()));
        let p = dir.join("w.safetensors");
        let mut s = ParamStore::<f32>::new();
        s.add("layer.w", ndarray::arr2(&[[1.0, -2.0]]).into_dyn());
        s.add_buffer("bn.running_mean", ndarray::arr1(&[0.5]).into_dyn());
        s.save(&p, HashMap::from([("preset".into(), "tiny".into())])).unwrap();
        let mut t = ParamStore::<f32>::new();
        t.add("layer.w", ArrayD::zeros(vec![1, 2]));
        t.add_buffer("bn.running_mean", ArrayD::zeros(vec![1]));
        let meta = t.load(&p).unwrap();
        assert_eq!(meta["preset"], "tiny");
        let (s0, t0, t1) = (s.id("layer.w").unwrap(), t.id("layer.w").unwrap(), t.id("bn.running_mean").unwrap());
        assert_eq!(t.value(t0), s.value(s0));
        assert_eq!(t.value(t1)[[0]], 0.5);
        let mut wrong = ParamStore::<f32>::new();
        wrong.add("layer.w", ArrayD::zeros(vec![2, 2]));
        let err = wrong.load(&p).unwrap_err().to_string();
        assert!(err.contains("shape [1, 2]") && err.contains("[2, 2]"), "{err}");
        assert!(wrong.value(wrong.id("layer.w").unwrap()).iter().all(|&v| v == 0.0), "a failed load changes nothing");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
