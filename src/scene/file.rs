//! Reading an input file (a scene or a mesh) safely: only a regular file, and only up to a
//! size limit, so that a path to a device (`/dev/zero`), a FIFO or a socket is an error
//! instead of a read that never ends or exhausts memory.

use std::io::Read as _;
use std::path::Path;

/// The largest scene file read: far above any hand-written scene.
pub const MAX_SCENE_BYTES: u64 = 64 << 20;

/// The largest mesh file read: an OBJ of the scene's triangle limit fits well within it.
pub const MAX_MESH_BYTES: u64 = 4 << 30;

/// The bytes of the regular file at `path`, at most `limit` of them.
///
/// # Errors
/// The operating system's error, or an [`std::io::ErrorKind::InvalidInput`] error saying
/// that the path is not a regular file or is larger than `limit` bytes.
pub fn read_regular(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    let invalid = |message: String| std::io::Error::new(std::io::ErrorKind::InvalidInput, message);
    let not_regular =
        || invalid("not a regular file (a device, FIFO or socket); expected a file".into());
    let too_large = || {
        invalid(format!(
            "larger than {limit} bytes; expected a smaller file"
        ))
    };
    // Looked at before it is opened (opening a FIFO blocks until a writer comes), and again
    // once open, in case the path changed in between.
    if !std::fs::metadata(path)?.is_file() {
        return Err(not_regular());
    }
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(not_regular());
    }
    if meta.len() > limit {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    // The file may grow while it is read: never more than the limit.
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large());
    }
    Ok(bytes)
}
