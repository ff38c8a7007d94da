//! Files: atomic writes and named-tensor safetensors files.
//!
//! A safetensors file is what Python reads with
//! `safetensors.numpy.load_file`; we write f32 or f64 tensors by name plus
//! string metadata (the step, the preset, …).

use crate::{Error, Float};
use ndarray::{ArrayD, IxDyn};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: a temporary file in the same folder,
/// flushed to disk, then renamed over the target. A crash mid-write leaves
/// the old file intact.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    use std::io::Write;
    let io = |source| Error::Io { path: path.to_path_buf(), source };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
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
        let meta = (!self.metadata.is_empty()).then(|| self.metadata.clone());
        safetensors::serialize(views, meta).map_err(|e| Error::Shape(format!("safetensors: {e}")))
    }

    /// Writes the file atomically.
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        let bytes = self.to_bytes().map_err(|e| Error::Format { path: path.to_path_buf(), msg: e.to_string() })?;
        atomic_write(path, &bytes)
    }

    /// Reads a file written by [`TensorFile::save`] (or by Python), checking
    /// that every tensor has this float type.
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
        let metadata = meta.metadata().clone().unwrap_or_default();
        Ok(TensorFile { tensors, metadata })
    }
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
}
