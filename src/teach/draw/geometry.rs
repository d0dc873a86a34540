//! The plane geometry of figures: boxes ([`Bounds`]) and arcs as polylines.

use glam::Vec2;

/// An axis-aligned box in pixels, `min` the top-left corner and `max` the bottom-right.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Top-left corner.
    pub min: Vec2,
    /// Bottom-right corner.
    pub max: Vec2,
}

impl Bounds {
    /// The box spanned by two corners, in either order.
    #[must_use]
    pub fn new(a: Vec2, b: Vec2) -> Self {
        Self {
            min: a.min(b),
            max: a.max(b),
        }
    }

    /// The box of `size` centered at `center`.
    #[must_use]
    pub fn from_center(center: Vec2, size: Vec2) -> Self {
        let half = size.abs() * 0.5;
        Self {
            min: center - half,
            max: center + half,
        }
    }

    /// The smallest box holding every point, `None` for no points or a non-finite one.
    #[must_use]
    pub fn from_points(points: impl IntoIterator<Item = Vec2>) -> Option<Self> {
        let mut it = points.into_iter();
        let first = it.next()?;
        let mut b = Self::new(first, first);
        for p in it {
            b.min = b.min.min(p);
            b.max = b.max.max(p);
        }
        (b.min.is_finite() && b.max.is_finite()).then_some(b)
    }

    /// Width and height.
    #[must_use]
    pub fn size(&self) -> Vec2 {
        self.max - self.min
    }

    /// The center point.
    #[must_use]
    pub fn center(&self) -> Vec2 {
        (self.min + self.max) * 0.5
    }

    /// The box grown by `d` on every side (shrunk for negative `d`, never below zero size).
    #[must_use]
    pub fn expand(&self, d: f32) -> Self {
        let c = self.center();
        let half = (self.size() * 0.5 + Vec2::splat(d)).max(Vec2::ZERO);
        Self {
            min: c - half,
            max: c + half,
        }
    }

    /// The box both share, `None` when they are disjoint (touching edges give a box of zero
    /// width or height).
    #[must_use]
    pub fn intersection(&self, other: &Self) -> Option<Self> {
        let b = Self {
            min: self.min.max(other.min),
            max: self.max.min(other.max),
        };
        b.min.cmple(b.max).all().then_some(b)
    }

    /// The smallest box holding both.
    #[must_use]
    pub fn union(&self, other: &Self) -> Self {
        Self {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Whether the two boxes share interior area (touching edges do not count).
    #[must_use]
    pub fn overlaps(&self, other: &Self) -> bool {
        self.min.x < other.max.x
            && other.min.x < self.max.x
            && self.min.y < other.max.y
            && other.min.y < self.max.y
    }

    /// The area the two boxes share (`0` when they do not overlap).
    #[must_use]
    pub fn overlap_area(&self, other: &Self) -> f32 {
        let size = (self.max.min(other.max) - self.min.max(other.min)).max(Vec2::ZERO);
        size.x * size.y
    }

    /// Whether `other` lies entirely inside this box (edges included).
    #[must_use]
    pub fn contains(&self, other: &Self) -> bool {
        other.min.cmpge(self.min).all() && other.max.cmple(self.max).all()
    }

    /// The point of the box nearest to `p` (`p` itself when inside).
    #[must_use]
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        p.clamp(self.min, self.max.max(self.min))
    }

    /// The distance from `p` to the box (`0` inside).
    #[must_use]
    pub fn distance_to(&self, p: Vec2) -> f32 {
        self.closest_point(p).distance(p)
    }

    /// Whether the point lies inside the box (edges included).
    #[must_use]
    pub fn contains_point(&self, p: Vec2) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Whether the segment from `a` to `b` meets the box (Liang-Barsky clipping).
    #[must_use]
    pub fn intersects_segment(&self, a: Vec2, b: Vec2) -> bool {
        let d = b - a;
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for (p, dp, lo, hi) in [
            (a.x, d.x, self.min.x, self.max.x),
            (a.y, d.y, self.min.y, self.max.y),
        ] {
            if dp.abs() < 1e-9 {
                if p < lo || p > hi {
                    return false;
                }
            } else {
                let (ta, tb) = ((lo - p) / dp, (hi - p) / dp);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
                if t0 > t1 {
                    return false;
                }
            }
        }
        true
    }
}

/// The sweep of an arc, clamped to one turn; `None` when not finite.
pub(crate) fn arc_sweep(start: f32, end: f32) -> Option<f32> {
    let sweep = end - start;
    sweep
        .is_finite()
        .then(|| sweep.clamp(-std::f32::consts::TAU, std::f32::consts::TAU))
}

/// Points along an arc every 10 degrees at most (the end points included); a zero sweep is
/// the one point at the start angle.
pub(crate) fn arc_polyline(center: Vec2, radius: f32, start: f32, end: f32) -> Option<Vec<Vec2>> {
    let sweep = arc_sweep(start, end)?;
    if !(center.is_finite() && radius.is_finite() && start.is_finite()) {
        return None;
    }
    let n = (sweep.abs() / 10f32.to_radians()).ceil().max(1.0) as usize;
    Some(
        (0..=n)
            .map(|i| center + Vec2::from_angle(start + sweep * i as f32 / n as f32) * radius)
            .collect(),
    )
}
