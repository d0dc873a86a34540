//! Crop windows, for render farms: a rectangle of the full image rendered alone, the record
//! of it in the PNG, and windows assembled back into the full image ([`merge`]).
//!
//! Contract: a cropped render is the same rectangle of the full render, bit for bit. The
//! frame still runs the vertex stage and setup over the whole image (binning does not
//! depend on which tiles are drawn) and then rasterizes and shades only the tiles of the
//! full image's tile grid that the window meets, with the code that renders them in a full
//! frame; the window is then copied out of those tiles ([`CropWindow::cut`]). The cost is at
//! most one tile (`TILE_SIZE` pixels) of extra work at each side, and no pixel of the
//! rasterizer's fixed-point arithmetic changes. The window is recorded in the PNG as a tEXt
//! chunk [`CROP_KEY`] = `X0,Y0,X1,Y1 of WxH`, which [`merge`] reads back.

use std::io::{BufReader, Write};
use std::path::Path;

use crate::pipeline::framebuffer::{Framebuffer, TiledImage};

/// The key of the tEXt chunk that records a window in its PNG.
pub const CROP_KEY: &str = "specula:crop";

/// A window `[x0, x1) x [y0, y1)` of a `width x height` image.
///
/// # Guarantees
/// `x0 < x1 <= width` and `y0 < y1 <= height`: the window is not empty and lies inside the
/// image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CropWindow {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    width: usize,
    height: usize,
}

/// Why a window, or its record, is not valid.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CropError {
    /// Not four integers.
    #[error(
        "`{text}`: expected four non-negative integers X0,Y0,X1,Y1 (X1 and Y1 exclusive), like 0,0,128,96"
    )]
    Malformed {
        /// What was given.
        text: String,
    },
    /// `x1 <= x0` or `y1 <= y0`.
    #[error(
        "{} is an empty window: expected X0 < X1 and Y0 < Y1 (X1 and Y1 are exclusive)",
        show(corners)
    )]
    Empty {
        /// The corners `[x0, y0, x1, y1]`.
        corners: [usize; 4],
    },
    /// The window reaches past the image.
    #[error(
        "{} reaches outside the {width}x{height} image: expected X1 <= {width} and Y1 <= {height}",
        show(corners)
    )]
    Outside {
        /// The corners `[x0, y0, x1, y1]`.
        corners: [usize; 4],
        /// Image width.
        width: usize,
        /// Image height.
        height: usize,
    },
    /// A record that is not `X0,Y0,X1,Y1 of WxH`.
    #[error("crop record `{text}`: expected `X0,Y0,X1,Y1 of WxH`")]
    Record {
        /// The record's text.
        text: String,
    },
}

/// `X0,Y0,X1,Y1`.
fn show(c: &[usize; 4]) -> String {
    format!("{},{},{},{}", c[0], c[1], c[2], c[3])
}

/// Parses `X0,Y0,X1,Y1` (spaces around the numbers allowed).
///
/// # Errors
/// [`CropError::Malformed`] unless there are exactly four non-negative integers.
pub fn parse_corners(text: &str) -> Result<[usize; 4], CropError> {
    let malformed = || CropError::Malformed {
        text: text.to_string(),
    };
    let values: Vec<usize> = text
        .split(',')
        .map(|s| s.trim().parse().map_err(|_| malformed()))
        .collect::<Result<_, _>>()?;
    <[usize; 4]>::try_from(values).map_err(|_| malformed())
}

impl CropWindow {
    /// The window `[x0, x1) x [y0, y1)` of a `width x height` image.
    ///
    /// # Errors
    /// [`CropError::Empty`] or [`CropError::Outside`].
    pub fn new(corners: [usize; 4], width: usize, height: usize) -> Result<Self, CropError> {
        let [x0, y0, x1, y1] = corners;
        if x1 <= x0 || y1 <= y0 {
            return Err(CropError::Empty { corners });
        }
        if x1 > width || y1 > height {
            return Err(CropError::Outside {
                corners,
                width,
                height,
            });
        }
        Ok(Self {
            x0,
            y0,
            x1,
            y1,
            width,
            height,
        })
    }

    /// The corners `[x0, y0, x1, y1]` (`x1`, `y1` exclusive).
    #[must_use]
    pub fn corners(&self) -> [usize; 4] {
        [self.x0, self.y0, self.x1, self.y1]
    }

    /// The full image's size, `(width, height)`.
    #[must_use]
    pub fn full_size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The window's size, `(width, height)`.
    #[must_use]
    pub fn size(&self) -> (usize, usize) {
        (self.x1 - self.x0, self.y1 - self.y0)
    }

    /// Whether the window covers the whole image.
    #[must_use]
    pub fn is_full(&self) -> bool {
        self.size() == self.full_size()
    }

    /// Whether the window meets the pixel rectangle `(x0, y0, w, h)` (a tile's).
    #[must_use]
    pub fn meets(&self, (x0, y0, w, h): (usize, usize, usize, usize)) -> bool {
        x0 < self.x1 && self.x0 < x0 + w && y0 < self.y1 && self.y0 < y0 + h
    }

    /// The record's text: `X0,Y0,X1,Y1 of WxH`.
    #[must_use]
    pub fn record(&self) -> String {
        format!(
            "{} of {}x{}",
            show(&self.corners()),
            self.width,
            self.height
        )
    }

    /// The window a record's text describes.
    ///
    /// # Errors
    /// [`CropError::Record`] for text that is not `X0,Y0,X1,Y1 of WxH`; [`CropError::Empty`]
    /// or [`CropError::Outside`] for a window that is not valid.
    pub fn from_record(text: &str) -> Result<Self, CropError> {
        let bad = || CropError::Record {
            text: text.to_string(),
        };
        let (corners, size) = text.split_once(" of ").ok_or_else(bad)?;
        let corners = parse_corners(corners).map_err(|_| bad())?;
        let (w, h) = size.split_once('x').ok_or_else(bad)?;
        let (w, h) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
        Self::new(corners, w, h)
    }

    /// The window's pixels, cut out of a full render; `None` when `image` is not of the
    /// window's full size.
    #[must_use]
    pub fn cut_tiled(&self, image: &TiledImage) -> Option<Framebuffer> {
        let grid = image.grid();
        if (grid.width, grid.height) != self.full_size() {
            return None;
        }
        self.cut_with(|x, y| image.pixel(x, y))
    }

    /// The window's pixels, cut out of a full image; `None` when `image` is not of the
    /// window's full size.
    #[must_use]
    pub fn cut(&self, image: &Framebuffer) -> Option<Framebuffer> {
        if (image.width(), image.height()) != self.full_size() {
            return None;
        }
        self.cut_with(|x, y| image.pixel(x, y))
    }

    fn cut_with(&self, pixel: impl Fn(usize, usize) -> Option<[u8; 3]>) -> Option<Framebuffer> {
        let (w, h) = self.size();
        let mut out = Framebuffer::filled(w, h, [0; 3]);
        for (i, dst) in out.pixels_mut().chunks_exact_mut(3).enumerate() {
            dst.copy_from_slice(&pixel(self.x0 + i % w, self.y0 + i / w)?);
        }
        Some(out)
    }
}

/// Encodes `image` (the window's pixels) as PNG with the window's record (a tEXt chunk
/// [`CROP_KEY`]).
///
/// # Errors
/// The encoder's error, or the writer's as [`image::ImageError::IoError`].
pub fn encode_png_with_record(
    image: &Framebuffer,
    window: &CropWindow,
    out: impl Write,
) -> Result<(), image::ImageError> {
    image.encode_png_with_text(out, Some((CROP_KEY, &window.record())))
}

/// Why windows could not be merged. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The reason.
        source: std::io::Error,
    },
    /// Not an 8-bit RGB PNG.
    #[error("{path}: {reason}; expected an 8-bit RGB PNG written by `specula render --crop`")]
    Decode {
        /// The file.
        path: String,
        /// What the decoder said.
        reason: String,
    },
    /// No crop record.
    #[error(
        "{path} has no crop record (a `{CROP_KEY}` text chunk); expected a window written by `specula render --crop`"
    )]
    NoRecord {
        /// The file.
        path: String,
    },
    /// A record that is not valid.
    #[error("{path}: {source}")]
    Record {
        /// The file.
        path: String,
        /// What is wrong with it.
        source: CropError,
    },
    /// The record's window and the image's size differ.
    #[error(
        "{path}: the crop record says a {expected_w}x{expected_h} window, the image is {w}x{h}"
    )]
    WindowSize {
        /// The file.
        path: String,
        /// The record's window width.
        expected_w: usize,
        /// The record's window height.
        expected_h: usize,
        /// The image's width.
        w: usize,
        /// The image's height.
        h: usize,
    },
    /// Windows of images of different sizes.
    #[error(
        "{path} is a window of a {w}x{h} image, {first} of a {first_w}x{first_h} image; expected windows of one image"
    )]
    FullSize {
        /// The file.
        path: String,
        /// Its full image's width.
        w: usize,
        /// Its full image's height.
        h: usize,
        /// The first file.
        first: String,
        /// The first file's full width.
        first_w: usize,
        /// The first file's full height.
        first_h: usize,
    },
    /// Two windows share pixels.
    #[error("{a} and {b} overlap: both hold pixel {x},{y}; expected windows that do not overlap")]
    Overlap {
        /// One file.
        a: String,
        /// The other.
        b: String,
        /// A shared pixel's column.
        x: usize,
        /// Its row.
        y: usize,
    },
    /// Pixels that no window covers.
    #[error(
        "the windows leave pixel {x},{y} of the {width}x{height} image uncovered; expected windows that cover the image"
    )]
    Gap {
        /// An uncovered pixel's column.
        x: usize,
        /// Its row.
        y: usize,
        /// The full width.
        width: usize,
        /// The full height.
        height: usize,
    },
    /// No files.
    #[error("no windows to merge")]
    Nothing,
}

/// The most pixel bytes one window's PNG may hold: 1 GiB, an 18,000 x 18,000 window (a header
/// that claims more is refused before anything is allocated).
pub const MAX_TILE_BYTES: usize = 1 << 30;

/// One window read from its PNG.
#[derive(Clone, Debug)]
pub struct Tile {
    /// Where it came from (for messages).
    pub name: String,
    /// Its window.
    pub window: CropWindow,
    /// Its pixels.
    pub image: Framebuffer,
}

/// Reads a window written by a cropped render: its pixels and its record.
///
/// # Errors
/// [`MergeError`] naming the file: unreadable, not an 8-bit RGB PNG, no or a bad record, or
/// an image whose size is not the record's window's.
pub fn read_tile(path: &Path) -> Result<Tile, MergeError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| MergeError::Read {
        path: name.clone(),
        source,
    })?;
    let decode = |e: &dyn std::fmt::Display| MergeError::Decode {
        path: name.clone(),
        reason: e.to_string(),
    };
    let limits = png::Limits {
        bytes: MAX_TILE_BYTES,
    };
    let mut reader = png::Decoder::new_with_limits(BufReader::new(file), limits)
        .read_info()
        .map_err(|e| decode(&e))?;
    let info = reader.info();
    let (w, h) = (info.width as usize, info.height as usize);
    if (info.color_type, info.bit_depth) != (png::ColorType::Rgb, png::BitDepth::Eight) {
        let what = format!("{:?} {:?}", info.color_type, info.bit_depth);
        return Err(decode(&format!("pixels are {what}")));
    }
    let record = info
        .uncompressed_latin1_text
        .iter()
        .find(|t| t.keyword == CROP_KEY)
        .map(|t| t.text.clone());
    if w as u128 * h as u128 * 3 > MAX_TILE_BYTES as u128 {
        return Err(decode(&format!(
            "{w}x{h} pixels are more than one window may hold ({MAX_TILE_BYTES} bytes)"
        )));
    }
    let mut image = Framebuffer::filled(w, h, [0; 3]);
    reader
        .next_frame(image.pixels_mut())
        .map_err(|e| decode(&e))?;
    let record = record.ok_or_else(|| MergeError::NoRecord { path: name.clone() })?;
    let window = CropWindow::from_record(&record).map_err(|source| MergeError::Record {
        path: name.clone(),
        source,
    })?;
    let (expected_w, expected_h) = window.size();
    if (w, h) != (expected_w, expected_h) {
        return Err(MergeError::WindowSize {
            path: name,
            expected_w,
            expected_h,
            w,
            h,
        });
    }
    Ok(Tile {
        name,
        window,
        image,
    })
}

/// Assembles windows into the full image they were cut from.
///
/// # Errors
/// [`MergeError::FullSize`] for windows of images of different sizes,
/// [`MergeError::Overlap`] for two windows that share a pixel, [`MergeError::Gap`] for a
/// pixel that no window covers, [`MergeError::Nothing`] without windows.
pub fn merge(tiles: &[Tile]) -> Result<Framebuffer, MergeError> {
    let first = tiles.first().ok_or(MergeError::Nothing)?;
    let (width, height) = first.window.full_size();
    for t in tiles {
        let (w, h) = t.window.full_size();
        if (w, h) != (width, height) {
            return Err(MergeError::FullSize {
                path: t.name.clone(),
                w,
                h,
                first: first.name.clone(),
                first_w: width,
                first_h: height,
            });
        }
    }
    for (i, a) in tiles.iter().enumerate() {
        for b in &tiles[i + 1..] {
            let [ax0, ay0, ax1, ay1] = a.window.corners();
            let [bx0, by0, bx1, by1] = b.window.corners();
            let (x, y) = (ax0.max(bx0), ay0.max(by0));
            if x < ax1.min(bx1) && y < ay1.min(by1) {
                return Err(MergeError::Overlap {
                    a: a.name.clone(),
                    b: b.name.clone(),
                    x,
                    y,
                });
            }
        }
    }
    // Disjoint windows inside the image cover it exactly when their areas add up to its
    // (in u128: a record's sizes are only checked against the window's pixels).
    let area = |(w, h): (usize, usize)| w as u128 * h as u128;
    let covered: u128 = tiles.iter().map(|t| area(t.window.size())).sum();
    if covered != area((width, height)) {
        let (x, y) = uncovered(tiles, width, height).unwrap_or((0, 0));
        return Err(MergeError::Gap {
            x,
            y,
            width,
            height,
        });
    }
    let mut out = Framebuffer::filled(width, height, [0; 3]);
    for t in tiles {
        let [x0, y0, x1, _] = t.window.corners();
        let row = 3 * (x1 - x0);
        for (k, src) in t.image.pixels().chunks_exact(row).enumerate() {
            let start = 3 * ((y0 + k) * width + x0);
            out.pixels_mut()[start..start + row].copy_from_slice(src);
        }
    }
    Ok(out)
}

/// The first pixel, in row order, that no window covers. The first uncovered pixel lies at
/// `x = 0` or right of a window (`x = x1` of one) and at `y = 0` or below one (`y = y1`), so
/// only those columns and rows are tried.
fn uncovered(tiles: &[Tile], width: usize, height: usize) -> Option<(usize, usize)> {
    let edges = |pick: fn(&CropWindow) -> usize, limit: usize| {
        let mut v: Vec<usize> = std::iter::once(0)
            .chain(tiles.iter().map(|t| pick(&t.window)))
            .filter(|&c| c < limit)
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    let xs = edges(|w| w.x1, width);
    let ys = edges(|w| w.y1, height);
    ys.iter().find_map(|&y| {
        xs.iter()
            .find(|&&x| !tiles.iter().any(|t| t.window.meets((x, y, 1, 1))))
            .map(|&x| (x, y))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_are_checked_against_the_image() {
        assert!(CropWindow::new([0, 0, 1, 1], 1, 1).is_ok());
        assert!(matches!(
            CropWindow::new([3, 0, 3, 5], 10, 10),
            Err(CropError::Empty { .. })
        ));
        assert!(matches!(
            CropWindow::new([0, 0, 11, 5], 10, 10),
            Err(CropError::Outside { .. })
        ));
        assert!(matches!(
            parse_corners("1,2,3"),
            Err(CropError::Malformed { .. })
        ));
        assert!(matches!(
            parse_corners("1,-2,3,4"),
            Err(CropError::Malformed { .. })
        ));
        assert_eq!(parse_corners(" 1, 2,3 ,4"), Ok([1, 2, 3, 4]));
    }

    #[test]
    fn records_round_trip() {
        let w = CropWindow::new([5, 7, 130, 9], 300, 200).unwrap();
        assert_eq!(w.record(), "5,7,130,9 of 300x200");
        assert_eq!(CropWindow::from_record(&w.record()), Ok(w));
        for bad in [
            "5,7,130,9",
            "5,7,130,9 of 300",
            "a of 3x3",
            "0,0,1,1 of 3xx",
        ] {
            assert!(CropWindow::from_record(bad).is_err(), "{bad}");
        }
        assert!(matches!(
            CropWindow::from_record("0,0,4,4 of 3x3"),
            Err(CropError::Outside { .. })
        ));
    }

    #[test]
    fn meets_is_rectangle_intersection() {
        let w = CropWindow::new([10, 10, 20, 20], 100, 100).unwrap();
        assert!(w.meets((0, 0, 11, 11)));
        assert!(!w.meets((0, 0, 10, 100)));
        assert!(!w.meets((20, 0, 10, 100)));
        assert!(w.meets((19, 19, 1, 1)));
        assert!(!w.meets((0, 20, 100, 5)));
    }

    fn tile(name: &str, corners: [usize; 4], size: (usize, usize)) -> Tile {
        let window = CropWindow::new(corners, size.0, size.1).unwrap();
        let (w, h) = window.size();
        let mut image = Framebuffer::filled(w, h, [0; 3]);
        for (i, px) in image.pixels_mut().chunks_exact_mut(3).enumerate() {
            let (x, y) = (corners[0] + i % w, corners[1] + i / w);
            px.copy_from_slice(&[x as u8, y as u8, name.len() as u8]);
        }
        Tile {
            name: name.to_string(),
            window,
            image,
        }
    }

    #[test]
    fn merge_places_windows_and_names_the_first_uncovered_pixel() {
        let tiles = [
            tile("a", [0, 0, 3, 2], (5, 4)),
            tile("bb", [3, 0, 5, 4], (5, 4)),
            tile("c", [0, 2, 3, 4], (5, 4)),
        ];
        let full = merge(&tiles).unwrap();
        assert_eq!(full.pixel(4, 3), Some([4, 3, 2]));
        assert_eq!(full.pixel(2, 2), Some([2, 2, 1]));
        assert_eq!(full.pixel(0, 0), Some([0, 0, 1]));
        match merge(&tiles[..2]) {
            Err(MergeError::Gap { x: 0, y: 2, .. }) => {}
            other => panic!("{other:?}"),
        }
        match merge(&[tiles[1].clone(), tiles[2].clone()]) {
            Err(MergeError::Gap { x: 0, y: 0, .. }) => {}
            other => panic!("{other:?}"),
        }
    }
}
