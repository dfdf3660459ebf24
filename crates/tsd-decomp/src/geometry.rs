//! Plane geometry shared by the maps, the sweep, the square clipping and the ROS import:
//! orientation, segment intersection, point in polygon, polygon area, bounds, the distance
//! from a point to a segment.
//!
//! The functions take points of either precision through [`Point`]: map coordinates
//! ([`Vec2`], `f32`) and the ROS import's lattice coordinates (`[f64; 2]`). Each keeps the
//! arithmetic its callers had:
//! - [`orient`] (and so [`segments_intersect`]) and [`twice_signed_area`] work in `f64`:
//!   every `f32` converts exactly, so the sign of an orientation of `f32` points is exact;
//! - [`contains_point`] and [`bounds`] work in the points' own precision, [`bounds`] with the
//!   comparisons of glam's `Vec2::min` / `max`.
//!
//! Rings are vertex lists without a repeated closing point; the edge from the last vertex back
//! to the first closes them.

use std::ops::{Add, Div, Mul, Sub};

use crate::Vec2;

/// A coordinate type: `f32` or `f64`.
pub trait Coord:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
{
    /// Positive infinity.
    const INFINITY: Self;
    /// Negative infinity.
    const NEG_INFINITY: Self;
}

impl Coord for f32 {
    const INFINITY: f32 = f32::INFINITY;
    const NEG_INFINITY: f32 = f32::NEG_INFINITY;
}

impl Coord for f64 {
    const INFINITY: f64 = f64::INFINITY;
    const NEG_INFINITY: f64 = f64::NEG_INFINITY;
}

/// A point of the plane: [`Vec2`] (`f32`) or `[f64; 2]`.
pub trait Point: Copy {
    /// The coordinate type.
    type C: Coord;
    /// A point from its coordinates.
    fn new(x: Self::C, y: Self::C) -> Self;
    /// The x coordinate.
    fn x(self) -> Self::C;
    /// The y coordinate.
    fn y(self) -> Self::C;
    /// The coordinates in `f64` (exact for both types).
    fn to_f64(self) -> [f64; 2];
}

impl Point for Vec2 {
    type C = f32;
    fn new(x: f32, y: f32) -> Vec2 {
        Vec2::new(x, y)
    }
    fn x(self) -> f32 {
        self.x
    }
    fn y(self) -> f32 {
        self.y
    }
    fn to_f64(self) -> [f64; 2] {
        [f64::from(self.x), f64::from(self.y)]
    }
}

impl Point for [f64; 2] {
    type C = f64;
    fn new(x: f64, y: f64) -> [f64; 2] {
        [x, y]
    }
    fn x(self) -> f64 {
        self[0]
    }
    fn y(self) -> f64 {
        self[1]
    }
    fn to_f64(self) -> [f64; 2] {
        self
    }
}

/// Twice the signed area of the triangle `a, b, c`, in `f64`: positive when `c` is left of
/// `a → b` (counter-clockwise), negative right of it, zero when the three are collinear.
pub fn orient<P: Point>(a: P, b: P, c: P) -> f64 {
    let ([ax, ay], [bx, by], [cx, cy]) = (a.to_f64(), b.to_f64(), c.to_f64());
    (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
}

/// Whether the closed segments `[a, b]` and `[c, d]` intersect: a proper crossing, or a touch
/// (an end on the other segment, a shared end, a collinear overlap).
pub fn segments_intersect<P: Point>(a: P, b: P, c: P, d: P) -> bool {
    let o1 = orient(a, b, c);
    let o2 = orient(a, b, d);
    let o3 = orient(c, d, a);
    let o4 = orient(c, d, b);
    let opposite = |s: f64, t: f64| (s > 0.0 && t < 0.0) || (s < 0.0 && t > 0.0);
    if opposite(o1, o2) && opposite(o3, o4) {
        return true;
    }
    // `r` on the segment `[p, q]`, given that the three are collinear (`o == 0`).
    let on = |p: P, q: P, r: P, o: f64| {
        let ([px, py], [qx, qy], [rx, ry]) = (p.to_f64(), q.to_f64(), r.to_f64());
        o == 0.0 && rx >= px.min(qx) && rx <= px.max(qx) && ry >= py.min(qy) && ry <= py.max(qy)
    };
    on(a, b, c, o1) || on(a, b, d, o2) || on(c, d, a, o3) || on(c, d, b, o4)
}

/// Whether the edge `a — b` crosses the ray from `p` toward `+x`: the step of the even-odd
/// test of [`contains_point`] (in the points' own precision). An edge is half-open in `y`
/// (a vertex at `p.y` counts for the edge above it only), so a ray through a vertex crosses once.
pub fn crosses_ray<P: Point>(a: P, b: P, p: P) -> bool {
    (a.y() > p.y()) != (b.y() > p.y())
        && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()
}

/// Whether `p` is inside the ring (even-odd rule; a point on an edge counts as either side).
/// A ring of fewer than 3 points contains nothing.
pub fn contains_point<P: Point>(ring: &[P], p: P) -> bool {
    let n = ring.len();
    if n < 3 {
        return false;
    }
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        if crosses_ray(ring[i], ring[j], p) {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Twice the signed area of a ring (positive counter-clockwise), summed in `f64` (the
/// shoelace formula, vertex by vertex from the first).
pub fn twice_signed_area<P: Point>(ring: &[P]) -> f64 {
    let n = ring.len();
    let mut a = 0.0f64;
    for i in 0..n {
        let ([px, py], [qx, qy]) = (ring[i].to_f64(), ring[(i + 1) % n].to_f64());
        a += px * qy - qx * py;
    }
    a
}

/// The signed area of a ring of map points (positive counter-clockwise), m²: summed in `f64`,
/// rounded once to `f32`.
pub fn signed_area(ring: &[Vec2]) -> f32 {
    (twice_signed_area(ring) * 0.5) as f32
}

/// The axis-aligned bounds `(min, max)` of some points; `(+∞, −∞)` for none. Each bound is
/// kept unless a point is strictly beyond it, as glam's `Vec2::min` / `max` decide.
pub fn bounds<P: Point>(points: &[P]) -> (P, P) {
    let below = |a: P::C, b: P::C| if a < b { a } else { b };
    let above = |a: P::C, b: P::C| if a > b { a } else { b };
    let (mut lo_x, mut lo_y) = (P::C::INFINITY, P::C::INFINITY);
    let (mut hi_x, mut hi_y) = (P::C::NEG_INFINITY, P::C::NEG_INFINITY);
    for p in points {
        lo_x = below(lo_x, p.x());
        lo_y = below(lo_y, p.y());
        hi_x = above(hi_x, p.x());
        hi_y = above(hi_y, p.y());
    }
    (P::new(lo_x, lo_y), P::new(hi_x, hi_y))
}

/// Distance from `p` to the segment `[a, b]`, m.
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).length()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f32, y: f32) -> Vec2 {
        Vec2::new(x, y)
    }

    #[test]
    fn orientation_sign_follows_the_turn() {
        assert!(
            orient(v(0.0, 0.0), v(1.0, 0.0), v(0.0, 1.0)) > 0.0,
            "left turn"
        );
        assert!(
            orient(v(0.0, 0.0), v(1.0, 0.0), v(0.0, -1.0)) < 0.0,
            "right turn"
        );
        assert_eq!(orient(v(0.0, 0.0), v(1.0, 1.0), v(3.0, 3.0)), 0.0);
        assert_eq!(orient([0.0, 0.0], [2.0, 0.0], [1.0, 3.0]), 6.0);
    }

    #[test]
    fn orientation_of_f32_points_is_exact() {
        // (1 + e)(1 - e) - 1 = -e²: in f32 the product rounds to 1 and the turn is lost; in
        // f64 it is exact, so the three points are seen turning right.
        let e = f32::EPSILON;
        let o = orient(v(0.0, 0.0), v(1.0 + e, 1.0), v(1.0, 1.0 - e));
        assert_eq!(o, -(f64::from(e) * f64::from(e)));
        assert_eq!((1.0 + e) * (1.0 - e) - 1.0, 0.0, "f32 loses it");
    }

    #[test]
    fn crossing_touching_and_disjoint_segments() {
        let (a, b) = (v(0.0, 0.0), v(2.0, 2.0));
        assert!(
            segments_intersect(a, b, v(0.0, 2.0), v(2.0, 0.0)),
            "crossing"
        );
        assert!(
            segments_intersect(a, b, v(1.0, 1.0), v(3.0, 0.0)),
            "end on the other"
        );
        assert!(
            segments_intersect(a, b, v(2.0, 2.0), v(3.0, 5.0)),
            "shared end"
        );
        assert!(
            segments_intersect(a, b, v(1.0, 1.0), v(3.0, 3.0)),
            "collinear overlap"
        );
        assert!(
            !segments_intersect(a, b, v(3.0, 3.0), v(4.0, 4.0)),
            "collinear apart"
        );
        assert!(
            !segments_intersect(a, b, v(0.0, 1.0), v(0.9, 1.9)),
            "parallel"
        );
        assert!(
            !segments_intersect(a, b, v(1.0, 0.0), v(3.0, -1.0)),
            "apart"
        );
        // The same in f64 lattice points.
        assert!(segments_intersect(
            [0.0, 0.0],
            [4.0, 0.0],
            [2.0, 0.0],
            [2.0, 3.0]
        ));
        assert!(!segments_intersect(
            [0.0, 0.0],
            [4.0, 0.0],
            [2.0, 0.5],
            [2.0, 3.0]
        ));
    }

    #[test]
    fn intersection_is_symmetric() {
        let pts = [
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 1.0),
            v(0.5, 0.5),
            v(0.0, 1.0),
            v(2.0, 0.0),
        ];
        for &a in &pts {
            for &b in &pts {
                for &c in &pts {
                    for &d in &pts {
                        let r = segments_intersect(a, b, c, d);
                        assert_eq!(r, segments_intersect(c, d, a, b));
                        assert_eq!(r, segments_intersect(b, a, d, c));
                    }
                }
            }
        }
    }

    #[test]
    fn point_in_polygon_even_odd() {
        // An L: the unit square at the top right is cut away from the 2 x 2 square.
        let l = [
            v(0.0, 0.0),
            v(2.0, 0.0),
            v(2.0, 1.0),
            v(1.0, 1.0),
            v(1.0, 2.0),
            v(0.0, 2.0),
        ];
        assert!(contains_point(&l, v(0.5, 0.5)));
        assert!(contains_point(&l, v(1.5, 0.5)));
        assert!(contains_point(&l, v(0.5, 1.5)));
        assert!(!contains_point(&l, v(1.5, 1.5)), "the cut-away corner");
        assert!(!contains_point(&l, v(-0.5, 0.5)));
        assert!(!contains_point(&l, v(0.5, 2.5)));
        // A ray through a vertex (y = 1) counts it once.
        assert!(contains_point(&l, v(0.5, 1.0)));
        // Either winding.
        let mut cw = l.to_vec();
        cw.reverse();
        assert!(contains_point(&cw, v(0.5, 0.5)));
        assert!(!contains_point(&cw, v(1.5, 1.5)));
        // f64 rings and degenerate ones.
        let sq = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
        assert!(contains_point(&sq, [1.0, 3.0]));
        assert!(!contains_point(&sq, [5.0, 3.0]));
        assert!(!contains_point(&[v(0.0, 0.0), v(1.0, 1.0)], v(0.5, 0.5)));
        assert!(!contains_point::<Vec2>(&[], v(0.0, 0.0)));
    }

    #[test]
    fn areas_are_signed_by_winding() {
        let sq = [v(0.0, 0.0), v(3.0, 0.0), v(3.0, 2.0), v(0.0, 2.0)];
        assert_eq!(signed_area(&sq), 6.0);
        assert_eq!(twice_signed_area(&sq), 12.0);
        let mut cw = sq.to_vec();
        cw.reverse();
        assert_eq!(signed_area(&cw), -6.0);
        let tri = [[0.0, 0.0], [4.0, 0.0], [0.0, 1.0]];
        assert_eq!(twice_signed_area(&tri), 4.0);
        assert_eq!(twice_signed_area::<Vec2>(&[]), 0.0);
        // Far from the origin the f64 sum keeps the area of a small square exact.
        let far = [
            v(100_000.0, 100_000.0),
            v(100_001.0, 100_000.0),
            v(100_001.0, 100_001.0),
            v(100_000.0, 100_001.0),
        ];
        assert_eq!(signed_area(&far), 1.0);
    }

    #[test]
    fn bounds_of_points() {
        let (lo, hi) = bounds(&[v(1.0, -2.0), v(-3.0, 4.0), v(0.5, 0.5)]);
        assert_eq!((lo, hi), (v(-3.0, -2.0), v(1.0, 4.0)));
        let (lo, hi) = bounds(&[[2.0, 1.0], [0.0, 3.0]]);
        assert_eq!((lo, hi), ([0.0, 1.0], [2.0, 3.0]));
        let (lo, hi) = bounds::<Vec2>(&[]);
        assert_eq!(lo, Vec2::splat(f32::INFINITY));
        assert_eq!(hi, Vec2::splat(f32::NEG_INFINITY));
    }

    #[test]
    fn distance_to_a_segment() {
        let (a, b) = (v(0.0, 0.0), v(4.0, 0.0));
        assert_eq!(point_segment_distance(v(2.0, 3.0), a, b), 3.0);
        assert_eq!(
            point_segment_distance(v(7.0, 4.0), a, b),
            5.0,
            "past the end"
        );
        assert_eq!(
            point_segment_distance(v(-3.0, 4.0), a, b),
            5.0,
            "before the start"
        );
        assert_eq!(
            point_segment_distance(v(3.0, 4.0), a, a),
            5.0,
            "a point segment"
        );
    }
}
