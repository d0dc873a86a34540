//! The files a render of several frames writes: frame-numbered names and animated GIFs.
//!
//! A run of `#` in an output file name stands for the frame number, zero-padded to the run's
//! length, as in Blender: `out/frame_####.png` is `out/frame_0007.png` for frame 7, and a
//! number longer than the run is written whole (`frame_#.png`, frame 12: `frame_12.png`).
//! Only the last run in the file name counts; a `#` in a directory name is kept.
//!
//! An animated GIF holds every frame in one file, looping forever. GIF has at most 256 colors
//! per frame: each frame gets its own palette, exact when the frame has at most 256 colors
//! (the textbook figure) and otherwise chosen by NeuQuant (`color_quant`, sampling every
//! [`GIF_QUANTIZER_SPEED`]th pixel), with no dithering, so that a still part of the picture
//! keeps its colors from frame to frame. Frames stream to the file one at a time: memory does
//! not grow with the number of frames.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::pipeline::framebuffer::Framebuffer;

/// NeuQuant's sampling factor (1 = every pixel, best and slowest; 30 = fastest): 10, the
/// `gif` crate's recommendation, is 6-8 times faster than 1 for a mean error of a quarter of
/// a level (`docs/decisions.md`, D41).
pub const GIF_QUANTIZER_SPEED: i32 = 10;

/// The byte range of the last run of `#` in the file name of `path`, as an offset into the
/// file name.
fn pattern_run(name: &str) -> Option<(usize, usize)> {
    let end = name.rfind('#')? + 1;
    let start = name[..end].trim_end_matches('#').len();
    Some((start, end))
}

/// The file name of `path` has a run of `#` for the frame number.
#[must_use]
pub fn has_frame_pattern(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| pattern_run(n).is_some())
}

/// `path` with the last run of `#` in its file name replaced by `frame`, zero-padded to the
/// run's length; `path` itself without a run.
#[must_use]
pub fn frame_path(path: &Path, frame: u32) -> PathBuf {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return path.to_path_buf();
    };
    let Some((start, end)) = pattern_run(name) else {
        return path.to_path_buf();
    };
    let width = end - start;
    let named = format!("{}{frame:0width$}{}", &name[..start], &name[end..]);
    path.with_file_name(named)
}

/// The delay of one frame at `fps` frames per second, in the GIF's unit of 1/100 s: rounded,
/// and at least 2, because browsers show a delay of 0 or 1 as 1/10 s.
#[must_use]
pub fn gif_delay(fps: f32) -> u16 {
    let cs = (100.0 / f64::from(fps)).round();
    cs.clamp(2.0, f64::from(u16::MAX)) as u16
}

/// Why a GIF could not be written.
#[derive(Debug, thiserror::Error)]
pub enum GifError {
    /// The GIF is larger than 65535 x 65535 pixels, or a frame is not the GIF's size.
    #[error("a {width}x{height} frame does not fit the animation; expected {expected}")]
    Size {
        /// The frame's width.
        width: usize,
        /// The frame's height.
        height: usize,
        /// What fits.
        expected: String,
    },
    /// The encoder or the writer failed.
    #[error("{0}")]
    Encode(#[from] gif::EncodingError),
}

impl From<GifError> for std::io::Error {
    fn from(e: GifError) -> Self {
        match e {
            GifError::Encode(gif::EncodingError::Io(e)) => e,
            other => std::io::Error::other(other),
        }
    }
}

/// An animated GIF being written, one frame at a time; [`GifWriter::finish`] ends it.
pub struct GifWriter<W: Write> {
    encoder: gif::Encoder<W>,
    size: (usize, usize),
    delay: u16,
}

impl<W: Write> GifWriter<W> {
    /// A GIF of `width` x `height` pixels that loops forever, showing each frame for
    /// 1/`fps` s ([`gif_delay`]).
    ///
    /// # Errors
    /// [`GifError::Size`] beyond 65535 pixels a side, or the writer's error.
    pub fn new(out: W, width: usize, height: usize, fps: f32) -> Result<Self, GifError> {
        let (Ok(w), Ok(h)) = (u16::try_from(width), u16::try_from(height)) else {
            return Err(GifError::Size {
                width,
                height,
                expected: "at most 65535x65535 pixels".into(),
            });
        };
        let mut encoder = gif::Encoder::new(out, w, h, &[])?;
        encoder.set_repeat(gif::Repeat::Infinite)?;
        Ok(Self {
            encoder,
            size: (width, height),
            delay: gif_delay(fps),
        })
    }

    /// Adds `image` as the next frame.
    ///
    /// # Errors
    /// [`GifError::Size`] for a frame of another size than the GIF's, or the writer's error.
    pub fn push(&mut self, image: &Framebuffer) -> Result<(), GifError> {
        if (image.width(), image.height()) != self.size {
            return Err(GifError::Size {
                width: image.width(),
                height: image.height(),
                expected: format!("{}x{}, as the animation", self.size.0, self.size.1),
            });
        }
        // The size fits u16: checked in `new`.
        let (w, h) = (self.size.0 as u16, self.size.1 as u16);
        let mut frame = gif::Frame::from_rgb_speed(w, h, image.pixels(), GIF_QUANTIZER_SPEED);
        frame.delay = self.delay;
        self.encoder.write_frame(&frame)?;
        Ok(())
    }

    /// Writes the GIF's trailer and returns the writer.
    ///
    /// # Errors
    /// The writer's error.
    pub fn finish(self) -> Result<W, GifError> {
        Ok(self.encoder.into_inner()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_of_hashes_is_the_zero_padded_frame() {
        let p = |s: &str, f| frame_path(Path::new(s), f).display().to_string();
        assert_eq!(p("out/frame_####.png", 7), "out/frame_0007.png");
        assert_eq!(p("f#.png", 12), "f12.png");
        assert_eq!(p("a##b###.png", 5), "a##b005.png");
        assert_eq!(p("d#/x.png", 5), "d#/x.png");
        assert_eq!(p("plain.png", 5), "plain.png");
        assert!(has_frame_pattern(Path::new("x/##.png")));
        assert!(!has_frame_pattern(Path::new("x#/a.png")));
    }

    #[test]
    fn gif_delays_round_to_hundredths_and_never_below_two() {
        assert_eq!(gif_delay(25.0), 4);
        assert_eq!(gif_delay(30.0), 3);
        assert_eq!(gif_delay(24.0), 4);
        assert_eq!(gif_delay(100.0), 2);
        assert_eq!(gif_delay(0.5), 200);
    }

    #[test]
    fn frames_of_another_size_are_refused() {
        let mut gif = GifWriter::new(Vec::new(), 4, 3, 10.0).unwrap();
        gif.push(&Framebuffer::filled(4, 3, [1, 2, 3])).unwrap();
        let e = gif.push(&Framebuffer::filled(3, 4, [1, 2, 3])).unwrap_err();
        assert!(e.to_string().contains("4x3"), "{e}");
        assert!(GifWriter::new(Vec::new(), 70_000, 3, 10.0).is_err());
        let bytes = gif.finish().unwrap();
        assert!(
            bytes.starts_with(b"GIF89a") && bytes.ends_with(&[0x3b]),
            "a whole GIF"
        );
    }
}
