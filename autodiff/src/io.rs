//! Files: atomic writes and named-tensor safetensors files.
//!
//! A safetensors file is what Python reads with
//! `safetensors.numpy.load_file`; we write f32 or f64 tensors by name plus
//! string metadata (the step, the preset, …).
//!
//! Our files know they are whole (ours; safetensors has no checksum): the
//! metadata carries the format version ([`FORMAT_KEY`]) and a SHA-256 of the
//! content ([`HASH_KEY`]), and a file whose content no longer matches its
//! hash is refused on load, by name. Files written before the hash (the
//! shipped priors, older checkpoints) carry neither and still load.

use crate::{Error, Float};
use ndarray::{ArrayD, IxDyn};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: a temporary file in the same folder,
/// flushed to disk, then renamed over the target. A crash mid-write leaves
/// the old file intact, and the temporary file it leaves is removed by the
/// next write of the same file.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    use std::io::Write;
    let io = |source| Error::Io { path: path.to_path_buf(), source };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    remove_stale_temps(dir, &name);
    let tmp: PathBuf = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// The metadata key of the file format's version.
pub const FORMAT_KEY: &str = "svrf_format";
/// The format this build writes, and the newest it reads: safetensors with
/// a content hash.
pub const FORMAT_VERSION: u32 = 1;
/// The metadata key of the content hash: hex SHA-256 over every tensor (name,
/// dtype, shape, little-endian bytes; in name order) and every other metadata
/// entry (key and value, in key order), each field length-prefixed.
pub const HASH_KEY: &str = "svrf_sha256";

/// One tensor as the hash reads it: name, dtype, shape, stored bytes.
type HashedTensor<'a> = (&'a str, &'a str, &'a [usize], &'a [u8]);

/// The content hash ([`HASH_KEY`]) of `tensors` and `metadata` (which must
/// not hold the hash itself).
fn content_hash(mut tensors: Vec<HashedTensor>, metadata: &HashMap<String, String>) -> String {
    let mut h = Sha256::new();
    let mut field = |bytes: &[u8]| {
        h.update((bytes.len() as u64).to_le_bytes());
        h.update(bytes);
    };
    tensors.sort_by(|a, b| a.0.cmp(b.0));
    for (name, dtype, shape, bytes) in tensors {
        field(name.as_bytes());
        field(dtype.as_bytes());
        field(&shape.iter().flat_map(|&d| (d as u64).to_le_bytes()).collect::<Vec<u8>>());
        field(bytes);
    }
    let mut entries: Vec<_> = metadata.iter().collect();
    entries.sort();
    for (k, v) in entries {
        field(k.as_bytes());
        field(v.as_bytes());
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Removes `.{name}.{pid}.tmp` files in `dir` whose writer is gone: what a
/// `kill -9` mid-write leaves. (Linux tells a live pid by `/proc/{pid}`;
/// elsewhere every writer counts as alive and nothing is removed.)
fn remove_stale_temps(dir: &Path, name: &str) {
    let prefix = format!(".{name}.");
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let file = e.file_name();
        let pid = file.to_str().and_then(|f| f.strip_prefix(&prefix)?.strip_suffix(".tmp")?.parse::<u32>().ok());
        let gone = |pid: u32| cfg!(target_os = "linux") && !Path::new(&format!("/proc/{pid}")).exists();
        if pid.is_some_and(|pid| pid != std::process::id() && gone(pid)) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Named tensors and metadata, as stored in one safetensors file.
#[derive(Clone, Debug, Default)]
pub struct TensorFile<F> {
    pub tensors: Vec<(String, ArrayD<F>)>,
    pub metadata: HashMap<String, String>,
}

impl<F: Float> TensorFile<F> {
    /// The tensor called `name`.
    pub fn get(&self, name: &str) -> Option<&ArrayD<F>> {
        self.tensors.iter().find(|(n, _)| n == name).map(|(_, t)| t)
    }

    /// Serialises to safetensors bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, Error> {
        let buffers: Vec<(String, Vec<usize>, Vec<u8>)> = self
            .tensors
            .iter()
            .map(|(name, t)| {
                let mut bytes = Vec::with_capacity(t.len() * std::mem::size_of::<F>());
                for &v in t.as_standard_layout().iter() {
                    v.write_le(&mut bytes);
                }
                (name.clone(), t.shape().to_vec(), bytes)
            })
            .collect();
        let views = buffers
            .iter()
            .map(|(n, s, b)| {
                safetensors::tensor::TensorView::new(F::DTYPE, s.clone(), b)
                    .map(|v| (n.clone(), v))
                    .map_err(|e| Error::Shape(format!("safetensors: tensor {n}: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut meta = self.metadata.clone();
        meta.remove(HASH_KEY);
        meta.insert(FORMAT_KEY.into(), FORMAT_VERSION.to_string());
        let hashed = buffers.iter().map(|(n, s, b)| (n.as_str(), F::NAME, s.as_slice(), b.as_slice())).collect();
        let hash = content_hash(hashed, &meta);
        meta.insert(HASH_KEY.into(), hash);
        safetensors::serialize(views, Some(meta)).map_err(|e| Error::Shape(format!("safetensors: {e}")))
    }

    /// Writes the file atomically.
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        let bytes = self.to_bytes().map_err(|e| Error::Format { path: path.to_path_buf(), msg: e.to_string() })?;
        atomic_write(path, &bytes)
    }

    /// Reads a file written by [`TensorFile::save`] (or by Python), checking
    /// that every tensor has this float type and, when the file carries a
    /// content hash, that the content still matches it. The format and hash
    /// entries are not part of the returned metadata.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
        Self::from_bytes(&bytes).map_err(|msg| Error::Format { path: path.to_path_buf(), msg })
    }

    fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        let (_, meta) =
            safetensors::SafeTensors::read_metadata(bytes).map_err(|e| format!("not a safetensors file ({e})"))?;
        let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| format!("not a safetensors file ({e})"))?;
        let mut names: Vec<String> = st.names().into_iter().map(|s| s.to_string()).collect();
        names.sort();
        let size = std::mem::size_of::<F>();
        let mut tensors = Vec::with_capacity(names.len());
        for name in names {
            let view = st.tensor(&name).map_err(|e| format!("tensor {name}: {e}"))?;
            if view.dtype() != F::DTYPE {
                return Err(format!("tensor {name} has dtype {:?}, expected {}", view.dtype(), F::NAME));
            }
            let data: Vec<F> = view.data().chunks_exact(size).map(F::from_le_bytes).collect();
            let arr = ArrayD::from_shape_vec(IxDyn(view.shape()), data).map_err(|e| format!("tensor {name}: {e}"))?;
            tensors.push((name, arr));
        }
        let mut metadata = meta.metadata().clone().unwrap_or_default();
        check_whole(&st, &mut metadata, F::NAME)?;
        metadata.remove(FORMAT_KEY);
        Ok(TensorFile { tensors, metadata })
    }
}

/// Checks a file's format version and content hash, and takes the hash out
/// of `metadata`. A file with neither is one written before them.
fn check_whole(
    st: &safetensors::SafeTensors,
    metadata: &mut HashMap<String, String>,
    dtype: &str,
) -> Result<(), String> {
    let stored = metadata.remove(HASH_KEY);
    let version = match metadata.get(FORMAT_KEY) {
        None => None,
        Some(v) => Some(v.parse::<u32>().map_err(|_| format!("format version {v:?} is not a number"))?),
    };
    if let Some(v) = version.filter(|&v| v > FORMAT_VERSION) {
        return Err(format!("written in format {v}; this build of svrf reads formats up to {FORMAT_VERSION}"));
    }
    let Some(stored) = stored else {
        return match version {
            Some(v) => Err(format!("format {v} files carry a content hash; this one has none")),
            None => Ok(()),
        };
    };
    let names = st.names();
    let mut views = Vec::with_capacity(names.len());
    for name in &names {
        views.push((*name, st.tensor(name).map_err(|e| format!("tensor {name}: {e}"))?));
    }
    let hashed = views.iter().map(|(n, v)| (*n, dtype, v.shape(), v.data())).collect();
    let computed = content_hash(hashed, metadata);
    if computed != stored {
        return Err(format!(
            "damaged: its content no longer matches its hash (stored {}…, computed {}…)",
            &stored[..stored.len().min(12)],
            &computed[..12]
        ));
    }
    Ok(())
}

/// Reads a float32 `.npy` file (numpy's own format, as the peers' fixtures).
pub fn read_npy_f32(path: &Path) -> Result<ArrayD<f32>, Error> {
    let f = std::fs::File::open(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    <ArrayD<f32> as ndarray_npy::ReadNpyExt>::read_npy(f)
        .map_err(|e| Error::Format { path: path.to_path_buf(), msg: format!("not a float32 .npy file ({e})") })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_bad_files() {
        let dir = std::env::temp_dir().join(format!("svrf-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.safetensors");
        let mut tf = TensorFile::<f32>::default();
        tf.tensors.push(("a".into(), ndarray::arr2(&[[1.0, 2.0], [3.0, 4.5]]).into_dyn()));
        tf.metadata.insert("step".into(), "7".into());
        tf.save(&p).unwrap();
        let back = TensorFile::<f32>::load(&p).unwrap();
        assert_eq!(back.get("a").unwrap(), tf.get("a").unwrap());
        assert_eq!(back.metadata["step"], "7");
        // Wrong dtype is an error naming the file.
        let err = TensorFile::<f64>::load(&p).unwrap_err().to_string();
        assert!(err.contains("t.safetensors") && err.contains("dtype"), "{err}");
        // Truncated and missing files are errors, not panics.
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        assert!(TensorFile::<f32>::load(&p).unwrap_err().to_string().contains("not a safetensors file"));
        assert!(TensorFile::<f32>::load(&dir.join("missing")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// What a writer killed mid-write leaves, `.name.<pid>.tmp`, is removed
    /// by the next write of the file once its process is gone; a live
    /// writer's is left alone.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_killed_writers_temporary_file_is_removed_by_the_next_write() {
        let dir = std::env::temp_dir().join(format!("svrf-io-stale-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // 99999999 is above Linux's largest pid (2^22); pid 1 is always alive.
        let (dead, live) = (dir.join(".out.glb.99999999.tmp"), dir.join(".out.glb.1.tmp"));
        std::fs::write(&dead, b"half a mesh").unwrap();
        std::fs::write(&live, b"another writer's").unwrap();
        atomic_write(&dir.join("out.glb"), b"a whole mesh").unwrap();
        assert!(!dead.exists(), "the dead writer's temporary file is still there");
        assert!(live.exists(), "a live writer's temporary file was removed");
        assert_eq!(std::fs::read(dir.join("out.glb")).unwrap(), b"a whole mesh");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A file that is still a valid safetensors file but no longer what was
    /// written (one flipped bit in a weight, an edited metadata value) is
    /// refused by name; a file from before the hash loads; a newer format is
    /// refused, naming its version.
    #[test]
    fn a_damaged_file_is_refused_and_an_old_one_still_loads() {
        let dir = std::env::temp_dir().join(format!("svrf-io-hash-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("w.safetensors");
        let mut tf = TensorFile::<f32>::default();
        tf.tensors.push(("w".into(), ndarray::Array::from_iter((0..64).map(|k| k as f32 * 0.25)).into_dyn()));
        tf.metadata.insert("step".into(), "12".into());
        tf.save(&p).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
        let raw = meta.metadata().clone().unwrap();
        assert_eq!(raw[FORMAT_KEY], FORMAT_VERSION.to_string());
        assert_eq!(raw[HASH_KEY].len(), 64, "a hex SHA-256");
        let back = TensorFile::<f32>::load(&p).unwrap();
        assert_eq!(back.metadata.len(), 1, "the format and hash are not the caller's metadata");
        // Saving what was loaded gives the same content, so the same hash.
        back.save(&p).unwrap();
        let again = std::fs::read(&p).unwrap();
        let (_, meta2) = safetensors::SafeTensors::read_metadata(&again).unwrap();
        assert_eq!(meta2.metadata().as_ref().unwrap()[HASH_KEY], raw[HASH_KEY]);

        // One bit of the last weight (the data sits at the end of the file).
        let mut flipped = bytes.clone();
        *flipped.last_mut().unwrap() ^= 0x01;
        std::fs::write(&p, &flipped).unwrap();
        let err = TensorFile::<f32>::load(&p).unwrap_err().to_string();
        assert!(err.contains("w.safetensors") && err.contains("damaged"), "{err}");

        // The metadata is part of the content: an edited step is damage too.
        let with = |m: &[(&str, &str)]| m.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        let data: Vec<u8> = tf.tensors[0].1.iter().flat_map(|v| v.to_le_bytes()).collect();
        let write_raw = |meta: HashMap<String, String>| {
            let v = safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![64], &data).unwrap();
            std::fs::write(&p, safetensors::serialize([("w", v)], Some(meta)).unwrap()).unwrap();
        };
        write_raw(with(&[("step", "13"), (FORMAT_KEY, "1"), (HASH_KEY, &raw[HASH_KEY])]));
        let err = TensorFile::<f32>::load(&p).unwrap_err().to_string();
        assert!(err.contains("damaged"), "{err}");

        // Before the hash: no format, no hash, and it loads as it is.
        write_raw(with(&[("step", "12")]));
        let old = TensorFile::<f32>::load(&p).unwrap();
        assert_eq!(old.get("w"), tf.get("w"));
        assert_eq!(old.metadata["step"], "12");

        // A newer format, or a format that needs a hash without one.
        write_raw(with(&[("step", "12"), (FORMAT_KEY, "2"), (HASH_KEY, &raw[HASH_KEY])]));
        let err = TensorFile::<f32>::load(&p).unwrap_err().to_string();
        assert!(err.contains("format 2"), "{err}");
        write_raw(with(&[("step", "12"), (FORMAT_KEY, "1")]));
        let err = TensorFile::<f32>::load(&p).unwrap_err().to_string();
        assert!(err.contains("has none"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
