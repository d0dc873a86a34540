//! A [`Figure`]: a size and its items, drawn to a pixmap or written as SVG.

use std::borrow::Cow;
use std::fmt::Write as _;

use glam::Vec2;
use tiny_skia::{Color, Pixmap};

use super::geometry::{Bounds, arc_polyline};
use super::items::{Item, Label, halo_thickness};
use super::labels::{LabelRequest, LabelSpot, Obstacles, Segment, arc_spots, place_labels};
use super::shapes::{PASSES, Shape, item_shapes, paint_shape};
use super::svg::{fill_attrs, group_open, write_shape};

/// Why a figure could not become a pixmap.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DrawError {
    /// tiny-skia cannot make a pixmap of this size: a side is zero, or the width exceeds
    /// `i32::MAX / 4`.
    #[error(
        "figure size {width}x{height} cannot be drawn: both sides must be at least 1 and the \
         width at most {}",
        i32::MAX / 4
    )]
    Size {
        /// Figure width.
        width: u32,
        /// Figure height.
        height: u32,
    },
}

/// A figure: a size in pixels and the items to draw, in order (see the module docs for the
/// four drawing passes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Figure {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// What to draw.
    pub items: Vec<Item>,
    /// Extra boxes labels must stay out of (legends, crowded regions).
    pub keep_out: Vec<Bounds>,
}

impl Figure {
    /// An empty figure.
    #[must_use]
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            items: Vec::new(),
            keep_out: Vec::new(),
        }
    }

    /// Appends an item.
    pub fn push(&mut self, item: Item) {
        self.items.push(item);
    }

    /// The figure's area, `(0, 0)` to `(width, height)`.
    #[must_use]
    pub fn area(&self) -> Bounds {
        Bounds::new(Vec2::ZERO, Vec2::new(self.width as f32, self.height as f32))
    }

    /// The strokes and boxes labels keep clear of: every line, arrow and arc (as segments,
    /// halos included), the boxes of text, dots and icons, and [`Figure::keep_out`].
    #[must_use]
    pub fn obstacles(&self) -> Obstacles {
        let mut o = Obstacles {
            boxes: self.keep_out.clone(),
            segments: Vec::new(),
        };
        for item in &self.items {
            match item {
                Item::Line {
                    from,
                    to,
                    width,
                    halo,
                    ..
                }
                | Item::Arrow {
                    from,
                    to,
                    width,
                    halo,
                    ..
                } => {
                    let head = if matches!(item, Item::Arrow { .. }) {
                        2.5 * width
                    } else {
                        0.0
                    };
                    let radius =
                        (width * 0.5).max(head) + halo.map_or(0.0, |_| halo_thickness(*width));
                    o.segments.push(Segment {
                        a: *from,
                        b: *to,
                        radius,
                    });
                }
                Item::Arc {
                    center,
                    radius,
                    start_angle,
                    end_angle,
                    width,
                    halo,
                    ..
                } => {
                    let r = width * 0.5 + halo.map_or(0.0, |_| halo_thickness(*width));
                    if let Some(pts) = arc_polyline(*center, *radius, *start_angle, *end_angle) {
                        for w in pts.windows(2) {
                            o.segments.push(Segment {
                                a: w[0],
                                b: w[1],
                                radius: r,
                            });
                        }
                    }
                }
                Item::Text { .. } | Item::Dot { .. } | Item::Icon { .. } => {
                    o.boxes.extend(item.bounds());
                }
                Item::Polygon { .. } => {}
            }
        }
        o
    }

    /// The placement request of each label, with the index of its item.
    pub(crate) fn label_requests(&self) -> Vec<(usize, LabelRequest)> {
        let mut out = Vec::new();
        for (i, item) in self.items.iter().enumerate() {
            let Some(label) = item.label() else { continue };
            let spots = match item {
                Item::Line { from, to, .. } | Item::Arrow { from, to, .. } => vec![LabelSpot {
                    anchor: *to,
                    direction: *to - *from,
                    cost: 0.0,
                }],
                Item::Arc {
                    center,
                    radius,
                    start_angle,
                    end_angle,
                    ..
                } => arc_spots(*center, *radius, *start_angle, *end_angle),
                _ => continue,
            };
            out.push((
                i,
                LabelRequest {
                    spots,
                    size: label.box_size(),
                    gap: 0.3 * label.size,
                    within: label.within,
                },
            ));
        }
        out
    }

    /// Places every label (placed or not) with [`place_labels`], in item order, inside the
    /// figure less a 1-pixel margin, clear of [`Figure::obstacles`].
    pub fn place_labels(&mut self) {
        let requests = self.label_requests();
        let only: Vec<LabelRequest> = requests.iter().map(|(_, r)| r.clone()).collect();
        let boxes = place_labels(&only, &self.obstacles(), self.area().expand(-1.0));
        for ((i, req), b) in requests.iter().zip(boxes) {
            // The point of the item nearest the box: an arrow's or line's end, or the
            // nearest point of an arc.
            let anchor = req.spots.first().map_or(b.center(), |s| s.anchor);
            let nearest = match &self.items[*i] {
                Item::Arc {
                    center,
                    radius,
                    start_angle,
                    end_angle,
                    ..
                } => arc_polyline(*center, *radius, *start_angle, *end_angle)
                    .unwrap_or_default()
                    .into_iter()
                    .min_by(|p, q| b.distance_to(*p).total_cmp(&b.distance_to(*q)))
                    .unwrap_or(anchor),
                _ => anchor,
            };
            let far = b.distance_to(nearest) > req.gap + 1.5 * req.size.y;
            if let Some(label) = self.items[*i].label_mut() {
                label.placed = Some(b);
                label.leader = far.then(|| {
                    let end = b.expand(0.5 * req.gap).closest_point(nearest);
                    [nearest, end]
                });
            }
        }
    }

    /// This figure with every label placed: itself when they all are, else a copy after
    /// [`Figure::place_labels`].
    pub(crate) fn with_labels_placed(&self) -> Cow<'_, Figure> {
        if self
            .items
            .iter()
            .filter_map(Item::label)
            .all(|l| l.placed.is_some())
        {
            Cow::Borrowed(self)
        } else {
            let mut f = self.clone();
            f.place_labels();
            Cow::Owned(f)
        }
    }

    /// Every label with its box, in item order (placing them first if any is not placed).
    #[must_use]
    pub fn labels(&self) -> Vec<(Label, Bounds)> {
        let f = self.with_labels_placed();
        f.items
            .iter()
            .filter_map(Item::label)
            .filter_map(|l| l.placed.map(|b| (l.clone(), b)))
            .collect()
    }

    /// The shapes of every item, in item order.
    pub(crate) fn shapes(&self) -> Vec<Vec<Shape>> {
        let f = self.with_labels_placed();
        f.items.iter().map(item_shapes).collect()
    }

    /// Draws the figure over what is already in `pixmap` (a blank canvas or a rendered image),
    /// in the four passes of the module docs. Parts outside the pixmap are clipped.
    pub fn render(&self, pixmap: &mut Pixmap) {
        let shapes = self.shapes();
        for pass in PASSES {
            for shape in shapes.iter().flatten().filter(|s| s.pass == pass) {
                paint_shape(pixmap, shape);
            }
        }
    }

    /// A new pixmap of the figure's size filled with `background`, with the figure drawn on
    /// it.
    ///
    /// # Errors
    ///
    /// [`DrawError::Size`] when tiny-skia cannot make a pixmap of this size (a zero side, or
    /// a width over `i32::MAX / 4`).
    pub fn to_png_pixmap(&self, background: Color) -> Result<Pixmap, DrawError> {
        let mut pixmap = Pixmap::new(self.width, self.height).ok_or(DrawError::Size {
            width: self.width,
            height: self.height,
        })?;
        pixmap.fill(background);
        self.render(&mut pixmap);
        Ok(pixmap)
    }

    /// The figure as a standalone SVG document with a transparent background; see
    /// [`Figure::to_svg_with_background`].
    #[must_use]
    pub fn to_svg(&self) -> String {
        self.to_svg_with_background(None)
    }

    /// The figure as a standalone SVG document: the same paths as [`Figure::render`] draws,
    /// text as glyph outlines (no font needed), optionally over a background rectangle.
    ///
    /// Structure: one `<g class="back|halo|body|text">` per pass; inside, one group per item
    /// with shapes in that pass: `class="arrow"` (with `data-vector="n"` etc. for a vector),
    /// `"line"`, `"arc"`, `"dot"`, `"icon"`, `"polygon"`, `"halo"` (the halo pass), `"text"`,
    /// and `"label"` for a label (with a `<title>` holding its text).
    #[must_use]
    pub fn to_svg_with_background(&self, background: Option<Color>) -> String {
        let f = self.with_labels_placed();
        let shapes: Vec<Vec<Shape>> = f.items.iter().map(item_shapes).collect();
        let mut svg = String::new();
        let (w, h) = (self.width, self.height);
        let _ = writeln!(
            svg,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#
        );
        if let Some(bg) = background {
            let _ = writeln!(svg, r#"<rect width="{w}" height="{h}"{}/>"#, fill_attrs(bg));
        }
        for pass in PASSES {
            let _ = writeln!(svg, r#"<g class="{}">"#, pass.name());
            for (item, item_shapes) in f.items.iter().zip(&shapes) {
                for part in [false, true] {
                    let group: Vec<&Shape> = item_shapes
                        .iter()
                        .filter(|s| s.pass == pass && s.label == part)
                        .collect();
                    if group.is_empty() {
                        continue;
                    }
                    svg.push_str(&group_open(item, pass, part));
                    for s in group {
                        write_shape(&mut svg, s);
                    }
                    svg.push_str("</g>\n");
                }
            }
            svg.push_str("</g>\n");
        }
        svg.push_str("</svg>\n");
        svg
    }
}
