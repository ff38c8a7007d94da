//! The one file error every domain crate shares: a file that could not be
//! read or written, or whose content is wrong, always naming the file.
//! (`autodiff` keeps its own: it stands alone, below every domain crate.)

use std::path::{Path, PathBuf};

/// A file problem, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file was read, but its content is wrong.
    #[error("{path}: {msg}")]
    Format { path: PathBuf, msg: String },
}

impl FileError {
    /// `path` could not be read or written.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        FileError::Io { path: path.as_ref().into(), source }
    }

    /// `path`'s content is wrong: `msg` says how.
    pub fn format(path: impl AsRef<Path>, msg: impl Into<String>) -> Self {
        FileError::Format { path: path.as_ref().into(), msg: msg.into() }
    }
}
