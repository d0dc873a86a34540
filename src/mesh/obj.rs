#![allow(missing_docs)]
use super::{Mesh, NormalsMode};
use std::path::{Path, PathBuf};
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("cannot read mesh file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}
pub fn load_obj(path: &Path, _mode: NormalsMode) -> Result<Mesh, MeshError> {
    Err(MeshError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other("stub"),
    })
}
