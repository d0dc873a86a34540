//! Teaching: the pictures and words that explain a render.
//!
//! In reading order: the embedded font, the figure primitives drawn with it (PNG and SVG from
//! one list of items), then `explain` (every term at a pixel), the overlays on a render, and
//! the textbook diagram.

pub mod font;
pub mod draw;
pub mod explain;
pub mod overlay;
pub mod diagram;
