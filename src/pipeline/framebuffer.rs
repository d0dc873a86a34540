//! The output image: 8-bit RGB rows, row 0 at the top, assembled from the tiles (quantized by
//! [`crate::model::color`]). Files are written atomically ([`write_atomically`]), so a failed
//! or killed write never leaves a truncated image and never replaces an existing one.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::model::color::unpack;
use crate::pipeline::tiles::{TILE_SIZE, TileGrid};

/// An 8-bit RGB image, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Framebuffer {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
}

/// Why a PNG could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The file could not be created, written or renamed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The output path.
        path: String,
        /// The reason.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("cannot encode {path} as PNG: {source}")]
    Encode {
        /// The output path.
        path: String,
        /// The encoder's reason.
        source: image::ImageError,
    },
}

impl WriteError {
    /// The error of writing `path` that `source` describes: an I/O error, or the encoder's.
    fn of(path: String, source: image::ImageError) -> Self {
        match source {
            image::ImageError::IoError(source) => Self::Io { path, source },
            source => Self::Encode { path, source },
        }
    }
}

impl Framebuffer {
    /// An image filled with one color.
    #[must_use]
    pub fn filled(width: usize, height: usize, rgb: [u8; 3]) -> Self {
        Self {
            width,
            height,
            pixels: rgb.repeat(width * height),
        }
    }

    /// Width in pixels.
    #[must_use]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    #[must_use]
    pub fn height(&self) -> usize {
        self.height
    }

    /// The RGB bytes, row-major.
    #[must_use]
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }

    /// Mutable RGB bytes, row-major.
    pub fn pixels_mut(&mut self) -> &mut [u8] {
        &mut self.pixels
    }

    /// Pixel `(x, y)`, or `None` outside the image.
    #[must_use]
    pub fn pixel(&self, x: usize, y: usize) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y * self.width + x);
        Some([self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]])
    }

    /// Encodes the image as PNG into `out` (a file, standard output, a buffer): the same
    /// bytes wherever they go ([`encode_png_rows`]).
    ///
    /// # Errors
    /// The encoder's error, or the writer's as [`image::ImageError::IoError`].
    pub fn encode_png(&self, out: impl Write) -> Result<(), image::ImageError> {
        self.encode_png_with_text(out, None)
    }

    /// [`Framebuffer::encode_png`] with a tEXt chunk `(key, value)`, if given.
    ///
    /// # Errors
    /// As [`Framebuffer::encode_png`].
    pub fn encode_png_with_text(
        &self,
        out: impl Write,
        text: Option<(&str, &str)>,
    ) -> Result<(), image::ImageError> {
        let row_bytes = 3 * self.width;
        encode_png_rows(out, (self.width, self.height), text, |y, row| {
            row.copy_from_slice(&self.pixels[y * row_bytes..(y + 1) * row_bytes]);
        })
    }

    /// Writes a PNG file via a temporary file renamed into place ([`write_atomically`]).
    ///
    /// # Errors
    /// [`WriteError`] naming the path.
    pub fn write_png(&self, path: &Path) -> Result<(), WriteError> {
        write_atomically(path, |w| self.encode_png(w))
    }
}

/// Encodes an 8-bit RGB PNG of `(width, height)` into `out`, one row at a time: `row(y, buf)`
/// fills row `y` (`3 * width` bytes, row 0 at the top), and the row is filtered and compressed
/// before the next is asked for, so an image is encoded with one row of memory beside it. A
/// tEXt chunk `(key, value)` is written before the pixels if given. Every PNG specula writes
/// goes through here: the same settings (balanced compression, adaptive filters), the same
/// bytes for the same pixels.
///
/// # Errors
/// The encoder's error, or the writer's as [`image::ImageError::IoError`].
pub fn encode_png_rows(
    out: impl Write,
    (width, height): (usize, usize),
    text: Option<(&str, &str)>,
    mut row: impl FnMut(usize, &mut [u8]),
) -> Result<(), image::ImageError> {
    let err = |e: png::EncodingError| match e {
        png::EncodingError::IoError(e) => image::ImageError::IoError(e),
        other => image::ImageError::Encoding(image::error::EncodingError::new(
            image::ImageFormat::Png.into(),
            other,
        )),
    };
    let size = |n: usize| {
        u32::try_from(n).map_err(|_| {
            image::ImageError::Encoding(image::error::EncodingError::new(
                image::ImageFormat::Png.into(),
                format!("{n} pixels is past PNG's size limit"),
            ))
        })
    };
    let mut encoder = png::Encoder::new(out, size(width)?, size(height)?);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Balanced);
    encoder.set_filter(png::Filter::Adaptive);
    if let Some((key, value)) = text {
        encoder
            .add_text_chunk(key.to_string(), value.to_string())
            .map_err(err)?;
    }
    let mut writer = encoder.write_header().map_err(err)?;
    let mut stream = writer.stream_writer().map_err(err)?;
    let mut buf = vec![0u8; 3 * width];
    for y in 0..height {
        row(y, &mut buf);
        stream.write_all(&buf).map_err(image::ImageError::IoError)?;
    }
    stream.finish().map_err(err)?;
    writer.finish().map_err(err)
}

/// Writes `path` atomically: `body` writes the whole file first, and only then does it
/// appear under its name, replacing any existing file in one rename. A failed or killed
/// write leaves an existing file as it was.
///
/// Only a regular file is replaced. A path that names something else (`/dev/null`, a
/// terminal, a named pipe) is opened and written in place, as `cat > PATH` would: renaming
/// over it would put a regular file where the device or pipe was (as root, over the
/// system's `/dev/null`). A symbolic link stays a link: the file it points to is replaced
/// (or created).
///
/// On Linux the file is written unnamed (`O_TMPFILE` in the same directory), so a process
/// killed mid-write (SIGKILL, a farm's preemption) leaves nothing behind; it is linked under a
/// temporary name and renamed into place only once complete. Where the file system has no
/// `O_TMPFILE`, and on other systems, it is written as `.NAME.PID.tmp` and renamed; a failed
/// write removes that file, a killed one can leave it.
///
/// # Errors
/// [`WriteError`] naming the path: the file's creation, `body`'s error, or the rename.
pub fn write_atomically(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> Result<(), image::ImageError>,
) -> Result<(), WriteError> {
    let display = path.display().to_string();
    let io = |source| WriteError::Io {
        path: display.clone(),
        source,
    };
    let target;
    let path = match std::fs::metadata(path) {
        Ok(m) if !m.is_file() && !m.is_dir() => return write_in_place(path, body, &display),
        _ if path.is_symlink() => {
            target = link_target(path).map_err(io)?;
            target.as_path()
        }
        _ => path,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map_or("out".into(), |n| n.to_string_lossy().into_owned());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let (file, named) = match unnamed_file(dir) {
        Some(file) => (Ok(file), false),
        None => (File::create(&tmp), true),
    };
    let result = file.map_err(image::ImageError::IoError).and_then(|file| {
        let mut w = BufWriter::new(file);
        body(&mut w)?;
        let file = w
            .into_inner()
            .map_err(|e| image::ImageError::IoError(e.into_error()))?;
        file.sync_all().map_err(image::ImageError::IoError)?;
        if !named {
            link_unnamed(&file, &tmp).map_err(image::ImageError::IoError)?;
        }
        Ok(())
    });
    if let Err(source) = result {
        if named {
            let _ = std::fs::remove_file(&tmp);
        }
        return Err(WriteError::of(display, source));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })
}

/// The file the symbolic link `path` points to, followed to the end; for a link to a file not
/// yet there (as `ln -s frame.png latest.png` before the first render), where it would be.
fn link_target(path: &Path) -> std::io::Result<std::path::PathBuf> {
    match std::fs::canonicalize(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let dir = path.parent().unwrap_or(Path::new(""));
            Ok(dir.join(std::fs::read_link(path)?))
        }
        resolved => resolved,
    }
}

/// [`write_atomically`] into an existing `path` that is not a regular file (a device, a
/// pipe): opened for writing without truncating or replacing it, then written.
fn write_in_place(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> Result<(), image::ImageError>,
    display: &str,
) -> Result<(), WriteError> {
    let error = |source| WriteError::of(display.to_owned(), source);
    let file = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| error(e.into()))?;
    let mut w = BufWriter::new(file);
    body(&mut w).map_err(error)?;
    w.flush().map_err(|e| error(e.into()))
}

/// An unnamed file in `dir` (`O_TMPFILE`), or `None` where the system or the file system
/// has none.
#[cfg(target_os = "linux")]
fn unnamed_file(dir: &Path) -> Option<File> {
    use rustix::fs::{CWD, Mode, OFlags, openat};
    let flags = OFlags::TMPFILE | OFlags::WRONLY | OFlags::CLOEXEC;
    openat(CWD, dir, flags, Mode::from_raw_mode(0o644))
        .ok()
        .map(File::from)
}

#[cfg(not(target_os = "linux"))]
fn unnamed_file(_: &Path) -> Option<File> {
    None
}

/// Gives the unnamed `file` the name `tmp` (through `/proc/self/fd`, as `open(2)` describes
/// for `O_TMPFILE`).
#[cfg(target_os = "linux")]
fn link_unnamed(file: &File, tmp: &Path) -> std::io::Result<()> {
    use rustix::fs::{AtFlags, CWD, linkat};
    use std::os::fd::AsRawFd as _;
    let proc = format!("/proc/self/fd/{}", file.as_raw_fd());
    linkat(CWD, proc.as_str(), CWD, tmp, AtFlags::SYMLINK_FOLLOW).map_err(std::io::Error::from)
}

#[cfg(not(target_os = "linux"))]
fn link_unnamed(_: &File, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::other("no unnamed files off Linux"))
}

/// The frame as the tiles render it: tile after tile, each a `TILE_SIZE x TILE_SIZE` block
/// of RGB pixels (partial tiles at the right and bottom edges are padded). Tiles own disjoint
/// slices, so they are written in parallel without locks; [`TiledImage::to_framebuffer`]
/// reorders the pixels into rows (the read-back, outside the frame's time).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TiledImage {
    grid: TileGrid,
    data: Vec<u32>,
}

impl TiledImage {
    /// A tiled image of `grid`'s size.
    #[must_use]
    pub fn new(grid: TileGrid) -> Self {
        Self {
            grid,
            data: vec![0; grid.len() * TILE_SIZE * TILE_SIZE],
        }
    }

    /// The tile grid.
    #[must_use]
    pub fn grid(&self) -> &TileGrid {
        &self.grid
    }

    /// All pixels, tile after tile (`TILE_SIZE * TILE_SIZE` each, row-major inside a tile),
    /// for the tiles to write in parallel (`par_chunks_exact_mut`).
    pub fn data_mut(&mut self) -> &mut [u32] {
        &mut self.data
    }

    /// Pixel `(x, y)` of the image.
    #[must_use]
    pub fn pixel(&self, x: usize, y: usize) -> Option<[u8; 3]> {
        if x >= self.grid.width || y >= self.grid.height {
            return None;
        }
        let t = (y / TILE_SIZE) * self.grid.tiles_x + x / TILE_SIZE;
        self.data
            .get(t * TILE_SIZE * TILE_SIZE + (y % TILE_SIZE) * TILE_SIZE + x % TILE_SIZE)
            .map(|&p| unpack(p))
    }

    /// Writes row `y` of the image into `out` (`3 * width` bytes of RGB).
    fn row_into(&self, y: usize, out: &mut [u8]) {
        let (ty, ry) = (y / TILE_SIZE, y % TILE_SIZE);
        let w = self.grid.width;
        for (tx, dst) in out.chunks_mut(3 * TILE_SIZE).enumerate() {
            let base = (ty * self.grid.tiles_x + tx) * TILE_SIZE * TILE_SIZE + ry * TILE_SIZE;
            let tw = TILE_SIZE.min(w - tx * TILE_SIZE);
            for (px, rgb) in self.data[base..base + tw]
                .iter()
                .zip(dst.chunks_exact_mut(3))
            {
                rgb.copy_from_slice(&unpack(*px));
            }
        }
    }

    /// The row-major image.
    #[must_use]
    pub fn to_framebuffer(&self) -> Framebuffer {
        let (w, h) = (self.grid.width, self.grid.height);
        let mut pixels = vec![0; 3 * w * h];
        if w > 0 {
            for (y, row) in pixels.chunks_exact_mut(3 * w).enumerate() {
                self.row_into(y, row);
            }
        }
        Framebuffer {
            width: w,
            height: h,
            pixels,
        }
    }

    /// Encodes the image as PNG into `out`, streaming its rows out of the tiles: no row-major
    /// copy of the image is made. The bytes are those of `self.to_framebuffer().encode_png()`.
    ///
    /// # Errors
    /// As [`Framebuffer::encode_png`].
    pub fn encode_png(&self, out: impl Write) -> Result<(), image::ImageError> {
        encode_png_rows(out, (self.grid.width, self.grid.height), None, |y, row| {
            self.row_into(y, row);
        })
    }

    /// Writes a PNG file via a temporary file renamed into place ([`write_atomically`]).
    ///
    /// # Errors
    /// [`WriteError`] naming the path.
    pub fn write_png(&self, path: &Path) -> Result<(), WriteError> {
        write_atomically(path, |w| self.encode_png(w))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::color::pack;

    #[test]
    fn tiled_image_reorders_into_rows() {
        let grid = TileGrid::new(TILE_SIZE + 3, 2);
        let mut t = TiledImage::new(grid);
        for (k, tile) in t
            .data_mut()
            .chunks_exact_mut(TILE_SIZE * TILE_SIZE)
            .enumerate()
        {
            for (i, px) in tile.iter_mut().enumerate() {
                *px = pack([k as u8, (i % TILE_SIZE) as u8, (i / TILE_SIZE) as u8]);
            }
        }
        let fb = t.to_framebuffer();
        assert_eq!((fb.width(), fb.height()), (TILE_SIZE + 3, 2));
        assert_eq!(fb.pixel(TILE_SIZE + 2, 1), Some([1, 2, 1]));
        assert_eq!(fb.pixel(5, 0), Some([0, 5, 0]));
        assert_eq!(t.pixel(TILE_SIZE + 2, 1), Some([1, 2, 1]));
        assert_eq!(t.pixel(TILE_SIZE + 3, 0), None);
        let (mut streamed, mut copied) = (Vec::new(), Vec::new());
        t.encode_png(&mut streamed).unwrap();
        fb.encode_png(&mut copied).unwrap();
        assert_eq!(
            streamed, copied,
            "streamed rows encode as the row-major copy does"
        );
        let decoded = image::load_from_memory(&streamed).unwrap().to_rgb8();
        assert_eq!(decoded.as_raw().as_slice(), fb.pixels());
    }

    #[test]
    fn png_round_trip_keeps_row_zero_at_the_top() {
        let mut fb = Framebuffer::filled(3, 2, [10, 20, 30]);
        fb.pixels_mut()[0] = 255;
        let dir = std::env::temp_dir().join(format!("specula-fb-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.png");
        fb.write_png(&path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.get_pixel(0, 0).0, [255, 20, 30]);
        assert_eq!(img.get_pixel(2, 1).0, [10, 20, 30]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
