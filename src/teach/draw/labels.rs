//! Label placement: each label beyond its anchor, away from other labels and obstacles.

use glam::Vec2;

use super::geometry::Bounds;

/// A place a label may go: beside `anchor`, toward `direction`, at an extra `cost`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelSpot {
    /// The point the label belongs to (an arrow's tip, a point on an arc).
    pub anchor: Vec2,
    /// The preferred direction from the anchor to the label (normalized here; zero means up).
    pub direction: Vec2,
    /// Extra cost of this spot, in pushes (see [`place_labels`]); `0` for the first choice.
    pub cost: f32,
}

/// A label to place: its box size and where it may go.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelRequest {
    /// Where the label may go, the first spot the label's own anchor (an empty list means
    /// the middle of the area, upward).
    pub spots: Vec<LabelSpot>,
    /// The label box's width and height.
    pub size: Vec2,
    /// Distance kept between the anchor and the box, and half the distance kept between
    /// boxes and from obstacles.
    pub gap: f32,
    /// A region the box must stay inside besides the placement area, `None` for the area
    /// alone.
    pub within: Option<Bounds>,
}

impl LabelRequest {
    /// A request with one spot.
    #[must_use]
    pub fn new(anchor: Vec2, direction: Vec2, size: Vec2, gap: f32) -> Self {
        Self {
            spots: vec![LabelSpot {
                anchor,
                direction,
                cost: 0.0,
            }],
            size,
            gap,
            within: None,
        }
    }
}

/// A stroke labels keep clear of: the segment from `a` to `b`, `radius` thick on each side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// One end.
    pub a: Vec2,
    /// The other end.
    pub b: Vec2,
    /// Half the stroke's thickness, halo included.
    pub radius: f32,
}

/// What labels must not cover besides each other.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Obstacles {
    /// Boxes (text, icons, legends).
    pub boxes: Vec<Bounds>,
    /// Strokes (arrows, lines, arcs).
    pub segments: Vec<Segment>,
}

/// Rotations tried around the anchor, degrees, in order of preference.
pub(crate) const ROTATIONS_DEG: [f32; 20] = [
    0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0, 60.0, -60.0, 75.0, -75.0, 90.0, -90.0, 110.0,
    -110.0, 130.0, -130.0, 155.0, -155.0, 180.0,
];
/// How many times a label may be pushed outward (each push a third of its height).
pub(crate) const RINGS: usize = 64;

/// Places labels, in order, so that no two boxes overlap.
///
/// Each label first tries the box just beyond its anchor along its direction: the box whose
/// nearest point along that direction is `gap` from the anchor. If that box overlaps an
/// already placed label (kept `gap` apart), an obstacle box or stroke (kept `gap / 2` away),
/// or is not entirely inside `area` (and the request's `within`), it tries boxes rotated around the anchor (up to 180
/// degrees either way) and pushed outward (in steps of a third of its height, up to 64 steps),
/// the candidates ordered by cost `pushes + |rotation| / 15 degrees + spot cost` (for
/// requests with several [`LabelSpot`]s), and takes the first that fits.
///
/// When nothing fits, the obstacles are ignored (labels still never overlap each other and
/// stay in `area`); when even that fails (more labels than room), the candidate with the least
/// overlap is taken. So the boxes are disjoint whenever the area has room for them.
#[must_use]
pub fn place_labels(requests: &[LabelRequest], obstacles: &Obstacles, area: Bounds) -> Vec<Bounds> {
    let mut placed: Vec<Bounds> = Vec::with_capacity(requests.len());
    for req in requests {
        let size = req.size.max(Vec2::ZERO);
        let size = if size.is_finite() { size } else { Vec2::ZERO };
        let gap = if req.gap.is_finite() {
            req.gap.max(0.0)
        } else {
            0.0
        };
        let area = match req.within {
            Some(w) => area.intersection(&w).unwrap_or(area),
            None => area,
        };
        let step = (size.y / 3.0).max(1.0);
        let mut options: Vec<(Vec2, Vec2, f32)> = req
            .spots
            .iter()
            .map(|spot| {
                let anchor = if spot.anchor.is_finite() {
                    spot.anchor
                } else {
                    area.center()
                };
                let cost = if spot.cost.is_finite() {
                    spot.cost.max(0.0)
                } else {
                    0.0
                };
                let dir = spot.direction.try_normalize().unwrap_or(Vec2::NEG_Y);
                (anchor, dir, cost)
            })
            .collect();
        if options.is_empty() {
            options.push((area.center(), Vec2::NEG_Y, 0.0));
        }
        // A stroke that ends at the anchor (the label's own arrow) is kept clear of only up
        // to `radius + gap` from the anchor: the label box is `gap` from the anchor anyway.
        let segments: Vec<Vec<Segment>> = options
            .iter()
            .map(|(anchor, _, _)| {
                obstacles
                    .segments
                    .iter()
                    .filter_map(|s| trim_at(*s, *anchor, s.radius + gap))
                    .collect()
            })
            .collect();
        let mut candidates: Vec<(f32, Bounds, usize)> =
            Vec::with_capacity(options.len() * RINGS * ROTATIONS_DEG.len());
        for (k, (anchor, dir, spot_cost)) in options.iter().enumerate() {
            for ring in 0..RINGS {
                for rot in ROTATIONS_DEG {
                    let u = Vec2::from_angle(rot.to_radians()).rotate(*dir);
                    let extent = u.x.abs() * size.x * 0.5 + u.y.abs() * size.y * 0.5;
                    let center = *anchor + u * (gap + ring as f32 * step + extent);
                    let cost = ring as f32 + rot.abs() / 15.0 + spot_cost;
                    candidates.push((cost, Bounds::from_center(center, size), k));
                }
            }
        }
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        let clear_of_labels =
            |b: &Bounds| area.contains(b) && !placed.iter().any(|p| b.expand(gap).overlaps(p));
        let clear_of_obstacles = |b: &Bounds, k: usize| {
            let padded = b.expand(gap * 0.5);
            !obstacles.boxes.iter().any(|o| padded.overlaps(o))
                && !segments[k]
                    .iter()
                    .any(|s| padded.expand(s.radius).intersects_segment(s.a, s.b))
        };
        let chosen = candidates
            .iter()
            .find(|(_, b, k)| clear_of_labels(b) && clear_of_obstacles(b, *k))
            .or_else(|| candidates.iter().find(|(_, b, _)| clear_of_labels(b)))
            .map(|(_, b, _)| *b)
            .unwrap_or_else(|| {
                let overlap = |b: &Bounds| -> f32 {
                    placed.iter().map(|p| b.overlap_area(p)).sum::<f32>()
                        + (b.size().x * b.size().y - area.overlap_area(b))
                };
                candidates
                    .iter()
                    .map(|(_, b, _)| *b)
                    .min_by(|a, b| overlap(a).total_cmp(&overlap(b)))
                    .unwrap_or_else(|| Bounds::from_center(options[0].0, size))
            });
        placed.push(chosen);
    }
    placed
}

/// Where an arc's label may go: outside the middle of the arc; outside points at 30%, 70%,
/// 15% and 85% of the sweep (spot cost 1.5 and 3); beside either end, outside the wedge
/// (cost 4).
pub(crate) fn arc_spots(center: Vec2, radius: f32, start: f32, end: f32) -> Vec<LabelSpot> {
    let radial = |f: f32, cost: f32| {
        let u = Vec2::from_angle(start + (end - start) * f);
        LabelSpot {
            anchor: center + u * radius,
            direction: u,
            cost,
        }
    };
    let sweep = if end >= start { 1.0 } else { -1.0 };
    let beside = |a: f32, away: f32| {
        let u = Vec2::from_angle(a);
        LabelSpot {
            anchor: center + u * radius,
            direction: u + u.perp() * (away * sweep),
            cost: 4.0,
        }
    };
    vec![
        radial(0.5, 0.0),
        radial(0.3, 1.5),
        radial(0.7, 1.5),
        radial(0.15, 3.0),
        radial(0.85, 3.0),
        beside(end, 1.0),
        beside(start, -1.0),
    ]
}

/// The segment with the end that touches `anchor` (within 0.01 px) shortened by `by`; `None`
/// when nothing is left.
pub(crate) fn trim_at(s: Segment, anchor: Vec2, by: f32) -> Option<Segment> {
    let touches = |p: Vec2| p.distance(anchor) < 0.01;
    let (a, b) = match (touches(s.a), touches(s.b)) {
        (false, false) => return Some(s),
        (true, true) => return None,
        (true, false) => (s.b, s.a),
        (false, true) => (s.a, s.b),
    };
    // Now `b` touches the anchor.
    let len = a.distance(b);
    (len > by).then(|| Segment {
        a,
        b: b + (a - b) * (by / len),
        radius: s.radius,
    })
}
