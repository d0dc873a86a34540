//! The 2D textbook figure of the shading vectors at one surface point.
//!
//! The figure is a cut through the plane of incidence: the surface is a horizontal line with
//! hatching below it, the point `p` sits in its middle, and `n`, `l`, `v`, `r`, `h` and `t` are
//! arrows from `p`, with the angles `θ_l` (between `n` and `l`), `θ_t` (between `-n` and `t`)
//! and `α` (between `r` and `v`) drawn as labelled arcs.
//!
//! ## Where the numbers come from
//!
//! The vectors are computed by [`crate::model::vectors`], the same functions the renderer shades
//! with, on 3D unit vectors in the plane `z = 0`: `n = +Y`, and
//!
//! - `l = (-sin a_l, cos a_l, 0)`, `v = (-sin a_v, cos a_v, 0)` for the spec's
//!   `light_angle_deg = a_l` and `view_angle_deg = a_v`;
//! - `r = reflect(n, l)`, `h = halfway(l, v)`, `t = refract(n, l, eta_l, eta_t)` (none on
//!   total internal reflection);
//! - `θ_l = angle_between(n, l)`, `α = angle_between(r, v)`, `θ_t = angle_between(-n, t)`,
//!   the critical angle `critical_angle(eta_l, eta_t)`.
//!
//! **Angle convention**: both angles are measured from `n`, **positive toward the left** of
//! the figure (counter-clockwise as seen, the usual math orientation with `n` up) and negative
//! toward the right. The default light at 40 degrees and viewer at -30 degrees are on opposite
//! sides of `n`; a viewer at `-light_angle_deg` looks straight along the mirror direction
//! (`r = v`, `α = 0`).
//!
//! Math coordinates (x right, y up, `p` at the origin) become screen coordinates (y down) as
//! `p_screen + length * (x, -y)`, with `length = 0.35 * min(width, region height)`; see
//! [`DiagramLayout`].
//!
//! Every size (arrow length, stroke widths, font sizes, gaps) is proportional to the figure's
//! size, and everything is vector geometry, so a figure is crisp at any size.
//!
//! ```
//! use specula::diagram::{DiagramSpec, render_png, render_svg, vectors_2d};
//!
//! let spec = DiagramSpec::default(); // light 40° left, viewer 30° right, air over glass
//! let v = vectors_2d(&spec).unwrap();
//! assert!((v.alpha_deg - 10.0).abs() < 1e-3); // r is 40° right, v is 30° right
//! let png = render_png(&spec).unwrap();
//! assert_eq!((png.width(), png.height()), (800, 600));
//! assert!(render_svg(&spec).unwrap().starts_with("<svg"));
//!
//! let bad = DiagramSpec { light_angle_deg: 95.0, ..DiagramSpec::default() };
//! assert!(render_png(&bad).unwrap_err().to_string().starts_with("light_angle_deg = 95"));
//! ```

use glam::{Vec2, Vec3};
use tiny_skia::{Color, Pixmap};

use crate::model::vectors::VectorKind;
use crate::model::vectors::{angle_between, critical_angle, halfway, reflect, refract};
use crate::teach::draw::{
    Anchor, Bounds, Dash, DrawError, Figure, IconKind, Item, Label, guide, ink, legend,
    legend_size, text_metrics, tint, vector_color,
};
use crate::teach::font::FontStyle;

/// The smallest width or height of a figure, in pixels.
pub const MIN_SIZE: u32 = 16;
/// The largest width or height of a figure, in pixels.
pub const MAX_SIZE: u32 = 16384;

/// What to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct DiagramSpec {
    /// Angle of `l` from `n` in degrees, positive to the left; strictly inside (-90, 90).
    pub light_angle_deg: f32,
    /// Angle of `v` from `n` in degrees, positive to the left; strictly inside (-90, 90).
    pub view_angle_deg: f32,
    /// Refractive index of the medium above the surface (where `l` and `v` are); positive.
    pub eta_l: f32,
    /// Refractive index of the medium below the surface (where `t` goes); positive.
    pub eta_t: f32,
    /// Which vectors to draw (duplicates are ignored; the figure draws them in the order
    /// n, l, v, r, h, t). The angle arcs need their vectors: `θ_l` needs `l`, `α` needs `r`
    /// and `v`, `θ_t` needs `t`.
    pub vectors: Vec<VectorKind>,
    /// Width in pixels, 16..=16384.
    pub width: u32,
    /// Height in pixels, 16..=16384.
    pub height: u32,
    /// Whether to add the equations with the figure's numbers below the figure.
    pub equations: bool,
}

impl Default for DiagramSpec {
    /// Light 40 degrees to the left, viewer 30 degrees to the right, air over glass
    /// (1.0 / 1.5), all six vectors, 800x600, no equations.
    fn default() -> Self {
        Self {
            light_angle_deg: 40.0,
            view_angle_deg: -30.0,
            eta_l: 1.0,
            eta_t: 1.5,
            vectors: VectorKind::ALL.to_vec(),
            width: 800,
            height: 600,
            equations: false,
        }
    }
}

/// Why a diagram cannot be drawn. Each message names the offending option.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiagramError {
    /// An angle outside (-90, 90) degrees, or not a number.
    #[error(
        "{option} = {value}: the angle from the normal must be strictly between -90 and 90 degrees"
    )]
    Angle {
        /// `light_angle_deg` or `view_angle_deg`.
        option: &'static str,
        /// The value given.
        value: f32,
    },
    /// A refractive index that is not a positive finite number.
    #[error("{option} = {value}: a refractive index must be a positive finite number")]
    Eta {
        /// `eta_l` or `eta_t`.
        option: &'static str,
        /// The value given.
        value: f32,
    },
    /// A width or height outside 16..=16384.
    #[error("{option} = {value}: the figure size must be between {MIN_SIZE} and {MAX_SIZE} pixels")]
    Size {
        /// `width` or `height`.
        option: &'static str,
        /// The value given.
        value: u32,
    },
    /// The figure could not be drawn (not expected once the spec is valid).
    #[error(transparent)]
    Draw(#[from] DrawError),
}

impl DiagramSpec {
    /// Checks every option, in field order.
    ///
    /// # Errors
    ///
    /// The first bad option: [`DiagramError::Angle`], [`DiagramError::Eta`] or
    /// [`DiagramError::Size`].
    pub fn validate(&self) -> Result<(), DiagramError> {
        for (option, value) in [
            ("light_angle_deg", self.light_angle_deg),
            ("view_angle_deg", self.view_angle_deg),
        ] {
            if !(value > -90.0 && value < 90.0) {
                return Err(DiagramError::Angle { option, value });
            }
        }
        for (option, value) in [("eta_l", self.eta_l), ("eta_t", self.eta_t)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(DiagramError::Eta { option, value });
            }
        }
        for (option, value) in [("width", self.width), ("height", self.height)] {
            if !(MIN_SIZE..=MAX_SIZE).contains(&value) {
                return Err(DiagramError::Size { option, value });
            }
        }
        Ok(())
    }

    /// Whether the spec asks for `kind`.
    #[must_use]
    pub fn wants(&self, kind: VectorKind) -> bool {
        self.vectors.contains(&kind)
    }
}

/// The figure's vectors as unit 2D vectors in math coordinates (x right, y up, `n = (0, 1)`),
/// and its angles in degrees, all computed by [`crate::model::vectors`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiagramVectors {
    /// The normal, `(0, 1)`.
    pub n: Vec2,
    /// Toward the light.
    pub l: Vec2,
    /// Toward the viewer.
    pub v: Vec2,
    /// The reflection of `l`.
    pub r: Vec2,
    /// The halfway vector.
    pub h: Vec2,
    /// The refracted direction, `None` on total internal reflection.
    pub t: Option<Vec2>,
    /// `θ_l`, between `n` and `l`.
    pub theta_l_deg: f32,
    /// `α`, between `r` and `v`.
    pub alpha_deg: f32,
    /// `θ_t`, between `-n` and `t` (`None` without `t`).
    pub theta_t_deg: Option<f32>,
    /// The critical angle, when `eta_l > eta_t`.
    pub critical_deg: Option<f32>,
}

impl DiagramVectors {
    /// The vector of a kind (`None` only for `t` on total internal reflection).
    #[must_use]
    pub fn get(&self, kind: VectorKind) -> Option<Vec2> {
        match kind {
            VectorKind::N => Some(self.n),
            VectorKind::L => Some(self.l),
            VectorKind::V => Some(self.v),
            VectorKind::R => Some(self.r),
            VectorKind::H => Some(self.h),
            VectorKind::T => self.t,
        }
    }
}

/// The unit vector at `deg` degrees from `+Y`, positive toward `-X` (the figure's left), in
/// the plane `z = 0`.
fn from_normal(deg: f32) -> Vec3 {
    let a = deg.to_radians();
    Vec3::new(-a.sin(), a.cos(), 0.0)
}

fn xy(v: Vec3) -> Vec2 {
    Vec2::new(v.x, v.y)
}

/// Computes the figure's vectors and angles with [`crate::model::vectors`] (see the module docs).
///
/// # Errors
///
/// The spec's validation error, if any.
pub fn vectors_2d(spec: &DiagramSpec) -> Result<DiagramVectors, DiagramError> {
    spec.validate()?;
    let n = Vec3::Y;
    let l = from_normal(spec.light_angle_deg);
    let v = from_normal(spec.view_angle_deg);
    let r = reflect(n, l);
    let h = halfway(l, v);
    let t = refract(n, l, spec.eta_l, spec.eta_t);
    Ok(DiagramVectors {
        n: xy(n),
        l: xy(l),
        v: xy(v),
        r: xy(r),
        h: xy(h),
        t: t.map(xy),
        theta_l_deg: angle_between(n, l).to_degrees(),
        alpha_deg: angle_between(r, v).to_degrees(),
        theta_t_deg: t.map(|t| angle_between(-n, t).to_degrees()),
        critical_deg: critical_angle(spec.eta_l, spec.eta_t).map(f32::to_degrees),
    })
}

/// Where the figure's parts go, all proportional to the figure's size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiagramLayout {
    /// The point `p` on screen (the middle of the surface line).
    pub p: Vec2,
    /// Arrow length: `0.35 * min(width, region_height)`.
    pub length: f32,
    /// Height of the figure above the equations (the whole height without equations).
    pub region_height: f32,
    /// Base font size: `0.03 * min(width, height)`.
    pub font_size: f32,
    /// Scale of strokes and gaps: `min(width, height) / 600` (1 at 800x600).
    pub unit: f32,
}

impl DiagramLayout {
    /// The screen point at `p + length * v` for a math-coordinate vector `v` (y flipped).
    #[must_use]
    pub fn tip(&self, v: Vec2) -> Vec2 {
        self.p + self.length * Vec2::new(v.x, -v.y)
    }
}

/// `v` with a true minus sign and three decimals, never `-0.000`.
fn num3(v: f32) -> String {
    let s = format!("{:.3}", v);
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        return s.trim_start_matches('-').to_string();
    }
    s.replace('-', "−")
}

/// Degrees rounded to the tenth the figure prints (the arcs are drawn at this value too, so
/// an arc printed as `0.0°` has zero size).
fn shown_deg(deg: f32) -> f32 {
    let r = (deg * 10.0).round() / 10.0;
    if r == 0.0 { 0.0 } else { r }
}

fn vec2_text(v: Vec2) -> String {
    format!("({}, {})", num3(v.x), num3(v.y))
}

/// The equation lines for the spec's vectors, with the figure's numbers.
fn equation_lines(spec: &DiagramSpec, vecs: &DiagramVectors) -> Vec<String> {
    let mut lines = Vec::new();
    if spec.wants(VectorKind::R) {
        lines.push(format!("r = 2(n·l)n − l = {}", vec2_text(vecs.r)));
    }
    if spec.wants(VectorKind::H) {
        lines.push(format!("h = (l+v)/|l+v| = {}", vec2_text(vecs.h)));
    }
    if spec.wants(VectorKind::T) {
        let sin_l = vecs.theta_l_deg.to_radians().sin();
        let (el, et) = (spec.eta_l, spec.eta_t);
        match vecs.theta_t_deg {
            Some(theta_t) => lines.push(format!(
                "η_l sin θ_l = η_t sin θ_t:  {el:.2} × {} = {et:.2} × {}",
                num3(sin_l),
                num3(theta_t.to_radians().sin())
            )),
            None => lines.push(format!(
                "η_l sin θ_l = {el:.2} × {} = {} > η_t = {et:.2}: no θ_t (total internal reflection)",
                num3(sin_l),
                num3(el * sin_l)
            )),
        }
    }
    lines
}

/// Line height of the equations, in font sizes.
const EQ_LINE: f32 = 1.55;

/// The layout, the equations and their font size.
fn plan(spec: &DiagramSpec, vecs: &DiagramVectors) -> (DiagramLayout, Vec<String>, f32) {
    let (w, h) = (spec.width as f32, spec.height as f32);
    let m = w.min(h);
    let unit = m / 600.0;
    let font_size = 0.03 * m;
    let margin = 14.0 * unit;
    let lines = if spec.equations {
        equation_lines(spec, vecs)
    } else {
        Vec::new()
    };
    let mut eq_size = 0.95 * font_size;
    let mut eq_height = 0.0;
    if !lines.is_empty() {
        let widest = lines
            .iter()
            .map(|l| text_metrics(l, eq_size, FontStyle::Regular).width)
            .fold(0.0, f32::max);
        if widest > 0.0 {
            eq_size *= ((w - 2.0 * margin) / widest).min(1.0);
        }
        // The equations never take more than 40% of the height.
        let rows = lines.len() as f32 * EQ_LINE + 0.6;
        eq_size = eq_size.min(0.4 * h / rows);
        eq_height = rows * eq_size + 0.5 * margin;
    }
    let region_height = h - eq_height;
    let layout = DiagramLayout {
        p: Vec2::new(w * 0.5, region_height * 0.5),
        length: 0.35 * w.min(region_height),
        region_height,
        font_size,
        unit,
    };
    (layout, lines, eq_size)
}

/// The layout of a spec's figure (where `p` is, how long the arrows are).
///
/// # Errors
///
/// The spec's validation error, if any.
pub fn layout(spec: &DiagramSpec) -> Result<DiagramLayout, DiagramError> {
    let vecs = vectors_2d(spec)?;
    Ok(plan(spec, &vecs).0)
}

/// The text printed where `t` would be on total internal reflection.
pub const TIR_TEXT: &str = "total internal reflection: no t";

/// A screen direction from a math one (y flipped).
fn screen(v: Vec2) -> Vec2 {
    Vec2::new(v.x, -v.y)
}

/// An arc around `p` from screen direction `a` to `b`, sweeping `deg` degrees (the printed
/// value) the short way round.
fn arc_item(p: Vec2, radius: f32, a: Vec2, b: Vec2, deg: f32, unit: f32, label: Label) -> Item {
    let start = a.y.atan2(a.x);
    let sign = if a.perp_dot(b) < 0.0 { -1.0 } else { 1.0 };
    Item::Arc {
        center: p,
        radius,
        start_angle: start,
        end_angle: start + sign * deg.to_radians(),
        color: guide(),
        width: 1.5 * unit,
        halo: Some(Color::WHITE),
        label: Some(label),
    }
}

/// The tint of a medium of index `eta`: white for 1 (or less), a pale blue that deepens with
/// the index, capped at `eta = 2`.
fn medium_tint(eta: f32) -> Option<Color> {
    let k = ((eta - 1.0) / 2.0).clamp(0.0, 0.5);
    (k > 0.0).then(|| tint(Color::from_rgba8(0x8c, 0xb4, 0xe6, 255), 1.0 - k))
}

fn rect_points(b: Bounds) -> Vec<Vec2> {
    vec![
        b.min,
        Vec2::new(b.max.x, b.min.y),
        b.max,
        Vec2::new(b.min.x, b.max.y),
    ]
}

/// Builds the figure of a spec (see the module docs): every item, labels placed.
///
/// # Errors
///
/// The spec's validation error, if any.
pub fn build(spec: &DiagramSpec) -> Result<Figure, DiagramError> {
    let vecs = vectors_2d(spec)?;
    let (lay, lines, eq_size) = plan(spec, &vecs);
    let (w, h) = (spec.width as f32, spec.height as f32);
    let (p, len, u, fs) = (lay.p, lay.length, lay.unit, lay.font_size);
    let margin = 14.0 * u;
    let hatch = 10.0 * u;
    let mut fig = Figure::new(spec.width, spec.height);

    // The two media, tinted by their index, and their indices.
    for (top, bottom, eta) in [(0.0, p.y, spec.eta_l), (p.y, lay.region_height, spec.eta_t)] {
        if let Some(color) = medium_tint(eta) {
            fig.push(Item::Polygon {
                points: rect_points(Bounds::new(Vec2::new(0.0, top), Vec2::new(w, bottom))),
                fill: Some(color),
                stroke: None,
            });
        }
    }
    // Hatching under the surface line: short 45-degree ticks.
    // Ticks every 12 units, never closer than 3 px (finer hatching would only be gray).
    let step = (12.0 * u).max(3.0);
    let mut x = 0.0;
    while x < w + hatch {
        fig.push(Item::Polygon {
            points: vec![Vec2::new(x, p.y), Vec2::new(x - hatch, p.y + hatch)],
            fill: None,
            stroke: Some((Color::from_rgba8(0x8a, 0x8a, 0x8a, 255), u)),
        });
        x += step;
    }
    fig.keep_out
        .push(Bounds::new(Vec2::new(0.0, p.y), Vec2::new(w, p.y + hatch)));
    fig.push(Item::Line {
        from: Vec2::new(0.0, p.y),
        to: Vec2::new(w, p.y),
        color: ink(),
        width: 2.0 * u,
        dash: None,
        halo: None,
        label: None,
    });
    for (text, y) in [
        (format!("η = {:.2}", spec.eta_l), p.y - 0.5 * fs),
        (format!("η = {:.2}", spec.eta_t), p.y + hatch + 1.3 * fs),
    ] {
        fig.push(Item::Text {
            text,
            position: Vec2::new(margin, y),
            size: fs,
            color: ink(),
            style: FontStyle::Regular,
            anchor: Anchor::BaselineStart,
            halo: Some(Color::WHITE),
        });
    }

    // -n, dashed, below the surface: the reference of θ_t.
    let minus_n = tint(vector_color(VectorKind::N), 0.4);
    fig.push(Item::Line {
        from: p,
        to: lay.tip(-vecs.n),
        color: minus_n,
        width: 1.5 * u,
        dash: Some(Dash::Dashed),
        halo: None,
        label: Some(Label::new("−n", 1.1 * fs, tint(vector_color(VectorKind::N), 0.25)).oblique()),
    });

    // The critical angle, on the side of l, when light could be totally reflected.
    let side = if spec.light_angle_deg < 0.0 {
        -1.0
    } else {
        1.0
    };
    if let Some(crit) = vecs.critical_deg {
        let dir = xy(from_normal(side * crit));
        fig.push(Item::Line {
            from: p,
            to: p + 0.9 * len * screen(dir),
            color: guide(),
            width: 1.5 * u,
            dash: Some(Dash::Dotted),
            halo: None,
            label: Some(Label::new(
                format!("θ_c = {:.1}°", shown_deg(crit)),
                0.9 * fs,
                guide(),
            )),
        });
    }

    // The vectors.
    let drawn: Vec<VectorKind> = VectorKind::ALL
        .into_iter()
        .filter(|k| spec.wants(*k) && vecs.get(*k).is_some())
        .collect();
    for &kind in &drawn {
        if let Some(v) = vecs.get(kind) {
            fig.push(Item::vector_arrow(kind, p, lay.tip(v), 3.0 * u, 1.3 * fs));
        }
    }

    // The angles, drawn at their printed values.
    let small = 0.26 * len;
    if spec.wants(VectorKind::L) {
        let deg = shown_deg(vecs.theta_l_deg);
        fig.push(arc_item(
            p,
            small,
            screen(vecs.n),
            screen(vecs.l),
            deg,
            u,
            Label::new(format!("θ_l = {deg:.1}°"), fs, ink()),
        ));
    }
    if spec.wants(VectorKind::R) && spec.wants(VectorKind::V) {
        let deg = shown_deg(vecs.alpha_deg);
        fig.push(arc_item(
            p,
            0.45 * len,
            screen(vecs.r),
            screen(vecs.v),
            deg,
            u,
            Label::new(format!("α = {deg:.1}°"), fs, ink()),
        ));
    }
    if spec.wants(VectorKind::T)
        && let (Some(t), Some(theta_t)) = (vecs.t, vecs.theta_t_deg)
    {
        let deg = shown_deg(theta_t);
        fig.push(arc_item(
            p,
            small,
            screen(-vecs.n),
            screen(t),
            deg,
            u,
            Label::new(format!("θ_t = {deg:.1}°"), fs, ink()),
        ));
    }

    // Total internal reflection: words where t would be, on the far side of -n from l.
    if spec.wants(VectorKind::T) && vecs.t.is_none() {
        let avail = (0.5 * w - 2.0 * margin).max(1.0);
        let natural = text_metrics(TIR_TEXT, fs, FontStyle::Regular).width;
        let size = if natural > avail {
            fs * avail / natural
        } else {
            fs
        };
        let width = natural * size / fs;
        let x = p.x + side * (margin + 0.5 * width);
        fig.push(Item::Text {
            text: TIR_TEXT.to_string(),
            position: Vec2::new(x, p.y + 0.45 * len),
            size,
            color: ink(),
            style: FontStyle::Regular,
            anchor: Anchor::Center,
            halo: Some(Color::WHITE),
        });
    }

    // Icons beyond the ends of l and v: where the light and the eye are.
    let icon = 2.0 * fs;
    for (kind, icon_kind) in [
        (VectorKind::L, IconKind::Light),
        (VectorKind::V, IconKind::Eye),
    ] {
        if spec.wants(kind)
            && let Some(v) = vecs.get(kind)
        {
            fig.push(Item::Icon {
                kind: icon_kind,
                at: lay.tip(v) + screen(v) * (0.7 * icon),
                size: icon,
                halo: Some(Color::WHITE),
            });
        }
    }

    fig.push(Item::Dot {
        center: p,
        radius: 3.5 * u,
        color: ink(),
        halo: Some(Color::WHITE),
    });

    // The equations, below the figure.
    for (i, line) in lines.iter().enumerate() {
        fig.push(Item::Text {
            text: line.clone(),
            position: Vec2::new(
                margin,
                lay.region_height + 0.25 * margin + eq_size * (1.0 + EQ_LINE * i as f32),
            ),
            size: eq_size,
            color: ink(),
            style: FontStyle::Regular,
            anchor: Anchor::BaselineStart,
            halo: None,
        });
    }

    // The legend, in the first corner where it touches nothing.
    let legend_text = 0.8 * fs;
    let dims = legend_size(&drawn, legend_text);
    if dims.x > 0.0 {
        let obstacles = fig.obstacles();
        let (x0, x1) = (margin, w - margin - dims.x);
        let (y0, y1) = (margin, lay.region_height - margin - dims.y);
        let fits = |corner: Vec2| {
            let b = Bounds::new(corner, corner + dims);
            let padded = b.expand(0.5 * margin);
            Bounds::new(Vec2::ZERO, Vec2::new(w, h)).contains(&b)
                && !obstacles.boxes.iter().any(|o| padded.overlaps(o))
                && !obstacles
                    .segments
                    .iter()
                    .any(|s| padded.expand(s.radius).intersects_segment(s.a, s.b))
        };
        let corners = [
            Vec2::new(x1, y0),
            Vec2::new(x0, y0),
            Vec2::new(x1, y1),
            Vec2::new(x0, y1),
        ];
        if let Some(corner) = corners.into_iter().find(|c| fits(*c)) {
            legend(&mut fig, &drawn, corner, legend_text);
        }
    }

    // Labels stay on their side of the surface: the transmitted side for t, θ_t and -n.
    let above = Bounds::new(Vec2::ZERO, Vec2::new(w, p.y - u));
    let below = Bounds::new(Vec2::new(0.0, p.y + hatch), Vec2::new(w, lay.region_height));
    for item in &mut fig.items {
        let lower = match &*item {
            Item::Arrow { kind, .. } => *kind == Some(VectorKind::T),
            // -n ends below p.
            Item::Line { to, .. } => to.y > p.y,
            // θ_t's arc is the one whose middle is below p (screen angles: sin > 0 is down).
            Item::Arc {
                start_angle,
                end_angle,
                ..
            } => (0.5 * (start_angle + end_angle)).sin() > 0.0,
            _ => false,
        };
        if let Some(label) = item.label_mut() {
            label.within = Some(if lower { below } else { above });
        }
    }
    fig.place_labels();
    Ok(fig)
}

/// The figure drawn on a white background.
///
/// # Errors
///
/// The spec's validation error, if any.
pub fn render_png(spec: &DiagramSpec) -> Result<Pixmap, DiagramError> {
    Ok(build(spec)?.to_png_pixmap(Color::WHITE)?)
}

/// The figure as a standalone SVG document on a white background.
///
/// # Errors
///
/// The spec's validation error, if any.
pub fn render_svg(spec: &DiagramSpec) -> Result<String, DiagramError> {
    Ok(build(spec)?.to_svg_with_background(Some(Color::WHITE)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec2, b: Vec2) -> bool {
        (a - b).length() < 1e-5
    }

    fn deg(d: f32) -> (f32, f32) {
        let r = d.to_radians();
        (r.sin(), r.cos())
    }

    #[test]
    fn default_is_the_textbook_setup() {
        let s = DiagramSpec::default();
        assert_eq!((s.light_angle_deg, s.view_angle_deg), (40.0, -30.0));
        assert_eq!((s.eta_l, s.eta_t), (1.0, 1.5));
        assert_eq!(s.vectors, VectorKind::ALL.to_vec());
        assert_eq!((s.width, s.height, s.equations), (800, 600, false));
        assert!(s.validate().is_ok());
    }

    #[test]
    fn vectors_match_the_formulas_by_hand() {
        let v = vectors_2d(&DiagramSpec::default()).unwrap();
        let (s40, c40) = deg(40.0);
        let (s30, c30) = deg(30.0);
        assert!(close(v.n, Vec2::Y));
        // Positive angles lean left (-x), negative right.
        assert!(close(v.l, Vec2::new(-s40, c40)));
        assert!(close(v.v, Vec2::new(s30, c30)));
        // The mirror image of l about n.
        assert!(close(v.r, Vec2::new(s40, c40)));
        assert!(close(v.h, Vec2::new(s30 - s40, c40 + c30).normalize()));
        // Snell: sin(theta_t) = sin(40) / 1.5, t leaves on the other side of -n from l.
        let st = s40 / 1.5;
        let t = v.t.unwrap();
        assert!(close(t, Vec2::new(st, -(1.0 - st * st).sqrt())), "{t}");
        assert!((v.theta_l_deg - 40.0).abs() < 1e-3);
        assert!((v.alpha_deg - 10.0).abs() < 1e-3);
        assert!((v.theta_t_deg.unwrap() - st.asin().to_degrees()).abs() < 1e-3);
        assert_eq!(v.critical_deg, None);
    }

    #[test]
    fn snell_holds_for_the_drawn_numbers() {
        for (el, et) in [(1.0, 1.5), (1.5, 1.0), (1.33, 2.4), (2.0, 2.0)] {
            for a in [-80.0, -45.0, -10.0, 0.0, 20.0, 41.0, 70.0, 89.0] {
                let spec = DiagramSpec {
                    light_angle_deg: a,
                    eta_l: el,
                    eta_t: et,
                    ..DiagramSpec::default()
                };
                let v = vectors_2d(&spec).unwrap();
                let sl = v.theta_l_deg.to_radians().sin();
                match v.theta_t_deg {
                    Some(tt) => assert!((el * sl - et * tt.to_radians().sin()).abs() < 1e-4),
                    None => assert!(el * sl > et, "{el} {et} {a}"),
                }
            }
        }
    }

    #[test]
    fn total_internal_reflection_has_no_t() {
        let spec = DiagramSpec {
            eta_l: 1.5,
            eta_t: 1.0,
            light_angle_deg: 60.0,
            ..DiagramSpec::default()
        };
        let v = vectors_2d(&spec).unwrap();
        assert_eq!(v.t, None);
        assert_eq!(v.theta_t_deg, None);
        let c = v.critical_deg.unwrap();
        assert!((c - (1.0f32 / 1.5).asin().to_degrees()).abs() < 1e-3);
        assert_eq!(v.get(VectorKind::T), None);
        assert_eq!(v.get(VectorKind::N), Some(Vec2::Y));
    }

    #[test]
    fn bad_options_are_named() {
        let bad = |f: fn(&mut DiagramSpec), name: &str| {
            let mut s = DiagramSpec::default();
            f(&mut s);
            let e = s.validate().unwrap_err();
            assert!(e.to_string().starts_with(name), "{e}");
            assert_eq!(build(&s).unwrap_err().to_string(), e.to_string());
        };
        bad(|s| s.light_angle_deg = 95.0, "light_angle_deg = 95");
        bad(|s| s.light_angle_deg = 90.0, "light_angle_deg = 90");
        bad(|s| s.view_angle_deg = -90.0, "view_angle_deg = -90");
        bad(|s| s.view_angle_deg = f32::NAN, "view_angle_deg = NaN");
        bad(|s| s.eta_l = 0.0, "eta_l = 0");
        bad(|s| s.eta_t = -1.5, "eta_t = -1.5");
        bad(|s| s.eta_t = f32::INFINITY, "eta_t = inf");
        bad(|s| s.width = 0, "width = 0");
        bad(|s| s.width = 15, "width = 15");
        bad(|s| s.height = 16385, "height = 16385");
        let ok = DiagramSpec {
            light_angle_deg: 89.99,
            view_angle_deg: -89.99,
            width: 16,
            height: 16384,
            ..DiagramSpec::default()
        };
        assert!(ok.validate().is_ok());
    }

    #[test]
    fn numbers_print_without_negative_zero() {
        assert_eq!(num3(-0.0001), "0.000");
        assert_eq!(num3(-0.25), "−0.250");
        assert_eq!(num3(0.6428), "0.643");
        assert_eq!(shown_deg(0.0198), 0.0);
        assert_eq!(shown_deg(-0.01).to_string(), "0");
        assert_eq!(shown_deg(25.37), 25.4);
    }

    #[test]
    fn equations_carry_the_figures_numbers() {
        let spec = DiagramSpec {
            equations: true,
            ..DiagramSpec::default()
        };
        let lines = equation_lines(&spec, &vectors_2d(&spec).unwrap());
        assert_eq!(
            lines,
            [
                "r = 2(n·l)n − l = (0.643, 0.766)",
                "h = (l+v)/|l+v| = (−0.087, 0.996)",
                "η_l sin θ_l = η_t sin θ_t:  1.00 × 0.643 = 1.50 × 0.429",
            ]
        );
        let tir = DiagramSpec {
            eta_l: 1.5,
            eta_t: 1.0,
            light_angle_deg: 60.0,
            vectors: vec![VectorKind::T],
            ..spec
        };
        let lines = equation_lines(&tir, &vectors_2d(&tir).unwrap());
        assert_eq!(
            lines,
            ["η_l sin θ_l = 1.50 × 0.866 = 1.299 > η_t = 1.00: no θ_t (total internal reflection)"]
        );
    }

    #[test]
    fn layout_scales_with_the_figure() {
        let a = layout(&DiagramSpec::default()).unwrap();
        assert_eq!(a.p, Vec2::new(400.0, 300.0));
        assert!((a.length - 210.0).abs() < 1e-3);
        let b = layout(&DiagramSpec {
            width: 1600,
            height: 1200,
            ..DiagramSpec::default()
        })
        .unwrap();
        assert_eq!(b.p, a.p * 2.0);
        assert!((b.length - 2.0 * a.length).abs() < 1e-3);
        assert!((b.font_size - 2.0 * a.font_size).abs() < 1e-3);
        // Equations take room at the bottom; p moves up.
        let e = layout(&DiagramSpec {
            equations: true,
            ..DiagramSpec::default()
        })
        .unwrap();
        assert!(e.region_height < 600.0 && e.p.y < a.p.y);
    }

    #[test]
    fn duplicates_and_order_of_vectors_do_not_matter() {
        let a = build(&DiagramSpec {
            vectors: vec![VectorKind::T, VectorKind::N, VectorKind::T],
            ..DiagramSpec::default()
        })
        .unwrap();
        let kinds: Vec<VectorKind> = a
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Arrow { kind, .. } => *kind,
                _ => None,
            })
            .collect();
        assert_eq!(kinds, [VectorKind::N, VectorKind::T]);
    }
}
