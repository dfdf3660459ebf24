//! The object the robot pushes and the footprint of the robot: shapes, sizes, masses, and the
//! widths and clearances they need.
//!
//! One home for the geometry of the pair, below the physics, so that the planner, the world, the
//! observation and the front ends read the same numbers:
//!
//! - a square of side s needs s across its path pushed squarely, s·√2 turning in place;
//! - a rectangle L × W needs W pushed along L, √(L² + W²) turning in place;
//! - a cylinder of diameter D needs D at any yaw.
//!
//! The text form, used on the command line and in Python, is `box:S`, `rect:LxW` or
//! `cylinder:D` (metres), each with an optional `,mass=KG,friction=MU`; the default object is
//! the paper's, `box:0.4,mass=0.5,friction=0.5`.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::{DecompError, Result};

/// The paper's box side, m.
pub const PAPER_BOX_SIDE_M: f32 = 0.4;
/// The paper's box mass, kg.
pub const PAPER_BOX_MASS_KG: f32 = 0.5;
/// The default friction coefficient of the object's collider.
pub const DEFAULT_OBJECT_FRICTION: f32 = 0.5;
/// The paper's robot radius, m (TurtleBot3 Burger's navigation footprint).
pub const PAPER_ROBOT_RADIUS_M: f32 = 0.105;

/// The margin the comfortable clearance keeps beyond the object's turning radius, m (the paper
/// box's half-diagonal plus this is [`crate::box_clearance::DEFAULT_CLEARANCE_M`]).
pub const COMFORT_MARGIN_M: f32 = 0.1;
/// The margin the least clearance keeps beyond the object's half-width, m (the paper box's
/// half-width plus this is [`crate::box_clearance::MIN_CLEARANCE_M`]).
pub const TIGHT_MARGIN_M: f32 = 0.05;

/// Smallest object or footprint extent accepted, m.
pub const MIN_EXTENT_M: f32 = 0.02;
/// Largest object or footprint extent accepted, m.
pub const MAX_EXTENT_M: f32 = 5.0;

/// The shape of the pushed object, in its own frame (x along the length).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// A square box of side `side_m` (90° symmetry).
    Square {
        /// Side, m.
        side_m: f32,
    },
    /// A rectangular box `length_m` × `width_m`, `length_m ≥ width_m` (180° symmetry).
    Rect {
        /// Length (along the object's x axis), m.
        length_m: f32,
        /// Width (along its y axis), m.
        width_m: f32,
    },
    /// A cylinder standing on the floor, of diameter `diameter_m` (no yaw seen).
    Cylinder {
        /// Diameter, m.
        diameter_m: f32,
    },
}

impl Shape {
    /// The shape's name in the text form: `box`, `rect` or `cylinder`.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Square { .. } => "box",
            Shape::Rect { .. } => "rect",
            Shape::Cylinder { .. } => "cylinder",
        }
    }

    /// Half extents of the shape's bounding box in its own frame, m.
    pub fn half_extents(&self) -> (f32, f32) {
        match *self {
            Shape::Square { side_m } => (side_m * 0.5, side_m * 0.5),
            Shape::Rect { length_m, width_m } => (length_m * 0.5, width_m * 0.5),
            Shape::Cylinder { diameter_m } => (diameter_m * 0.5, diameter_m * 0.5),
        }
    }

    /// The radius of the disc the shape sweeps turning in place about its centre, m (half its
    /// diagonal; the radius for a cylinder).
    pub fn turn_radius(&self) -> f32 {
        match *self {
            Shape::Cylinder { diameter_m } => diameter_m * 0.5,
            _ => {
                let (hx, hy) = self.half_extents();
                (hx * hx + hy * hy).sqrt()
            }
        }
    }

    /// Half the narrowest width the shape can be pushed through (squarely, along its length),
    /// m: half the side, half the width, the radius.
    pub fn half_width(&self) -> f32 {
        let (hx, hy) = self.half_extents();
        hx.min(hy)
    }

    /// The narrowest gap the shape passes pushed squarely, m (`2 · half_width`).
    pub fn min_width(&self) -> f32 {
        2.0 * self.half_width()
    }

    /// The order of the shape's rotational symmetry that the observation encodes: 4 for a
    /// square, 2 for a rectangle, 0 for a cylinder (its yaw cannot be seen).
    pub fn symmetry(&self) -> u32 {
        match self {
            Shape::Square { .. } => 4,
            Shape::Rect { .. } => 2,
            Shape::Cylinder { .. } => 0,
        }
    }

    /// Floor area, m².
    pub fn area(&self) -> f32 {
        match *self {
            Shape::Cylinder { diameter_m } => std::f32::consts::PI * diameter_m * diameter_m * 0.25,
            _ => {
                let (hx, hy) = self.half_extents();
                4.0 * hx * hy
            }
        }
    }

    /// Check every extent: finite, within [`MIN_EXTENT_M`]..=[`MAX_EXTENT_M`], and a
    /// rectangle's length at least its width.
    pub fn validate(&self, what: &str) -> Result<()> {
        let check = |name: &str, v: f32| -> Result<()> {
            if v.is_finite() && (MIN_EXTENT_M..=MAX_EXTENT_M).contains(&v) {
                Ok(())
            } else {
                Err(bad(
                    what,
                    &format!("{name} {v}"),
                    &format!("must be a finite size in {MIN_EXTENT_M}..={MAX_EXTENT_M} m"),
                ))
            }
        };
        match *self {
            Shape::Square { side_m } => check("side_m", side_m),
            Shape::Rect { length_m, width_m } => {
                check("length_m", length_m)?;
                check("width_m", width_m)?;
                if length_m < width_m {
                    return Err(bad(
                        what,
                        &format!("rect {length_m} x {width_m}"),
                        "a rectangle is written length x width with length >= width",
                    ));
                }
                Ok(())
            }
            Shape::Cylinder { diameter_m } => check("diameter_m", diameter_m),
        }
    }
}

impl fmt::Display for Shape {
    /// `box 0.60 × 0.60 m`, `rect 0.60 × 0.30 m`, `cylinder ⌀ 0.40 m`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Shape::Square { side_m } => write!(f, "box {side_m:.2} × {side_m:.2} m"),
            Shape::Rect { length_m, width_m } => {
                write!(f, "rect {length_m:.2} × {width_m:.2} m")
            }
            Shape::Cylinder { diameter_m } => write!(f, "cylinder ⌀ {diameter_m:.2} m"),
        }
    }
}

/// The pushed object: its shape, mass and friction coefficient.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// The shape and its size.
    pub shape: Shape,
    /// Mass, kg.
    pub mass_kg: f32,
    /// Friction coefficient of its collider (pairs use the average of the two coefficients).
    pub friction: f32,
}

impl Default for ObjectSpec {
    /// The paper's box: 0.4 m square, 0.5 kg, friction 0.5.
    fn default() -> Self {
        ObjectSpec {
            shape: Shape::Square {
                side_m: PAPER_BOX_SIDE_M,
            },
            mass_kg: PAPER_BOX_MASS_KG,
            friction: DEFAULT_OBJECT_FRICTION,
        }
    }
}

fn bad(what: &str, value: &str, problem: &str) -> DecompError {
    DecompError::BadObject {
        what: what.to_string(),
        value: value.to_string(),
        problem: problem.to_string(),
    }
}

fn parse_size(what: &str, spec: &str, s: &str) -> Result<f32> {
    s.trim().parse::<f32>().map_err(|_| {
        bad(
            what,
            spec,
            &format!("`{s}` is not a size in metres (e.g. box:0.55, rect:0.6x0.3, cylinder:0.4)"),
        )
    })
}

impl ObjectSpec {
    /// The paper's box of side `side_m` (mass and friction the paper's).
    pub fn square(side_m: f32) -> ObjectSpec {
        ObjectSpec {
            shape: Shape::Square { side_m },
            ..ObjectSpec::default()
        }
    }

    /// Parse the text form: `box:S`, `rect:LxW`, `cylinder:D`, each with an optional
    /// `,mass=KG,friction=MU` (any order, each at most once). Unknown shapes or keys, a missing
    /// size, a repeated key and out-of-range values are errors naming the part at fault.
    pub fn parse(spec: &str) -> Result<ObjectSpec> {
        let what = "object";
        let mut parts = spec.split(',');
        let head = parts.next().unwrap_or("").trim();
        let (kind, size) = head.split_once(':').ok_or_else(|| {
            bad(
                what,
                spec,
                "expected SHAPE:SIZE, e.g. box:0.55, rect:0.6x0.3 or cylinder:0.4 (optionally ,mass=KG,friction=MU)",
            )
        })?;
        let shape = match kind.trim() {
            "box" | "square" => Shape::Square {
                side_m: parse_size(what, spec, size)?,
            },
            "rect" | "rectangle" => {
                let (l, w) = size.split_once(['x', 'X', '*']).ok_or_else(|| {
                    bad(
                        what,
                        spec,
                        "a rectangle is rect:LENGTHxWIDTH, e.g. rect:0.6x0.3",
                    )
                })?;
                Shape::Rect {
                    length_m: parse_size(what, spec, l)?,
                    width_m: parse_size(what, spec, w)?,
                }
            }
            "cylinder" | "cyl" => Shape::Cylinder {
                diameter_m: parse_size(what, spec, size)?,
            },
            other => {
                return Err(bad(
                    what,
                    spec,
                    &format!("unknown shape `{other}` (expected box, rect or cylinder)"),
                ))
            }
        };
        let mut obj = ObjectSpec {
            shape,
            ..ObjectSpec::default()
        };
        let (mut mass, mut friction) = (false, false);
        for part in parts {
            let (key, value) = part.split_once('=').ok_or_else(|| {
                bad(
                    what,
                    spec,
                    &format!("`{part}` is not KEY=VALUE (mass=KG or friction=MU)"),
                )
            })?;
            let key = key.trim();
            if !matches!(key, "mass" | "mass_kg" | "friction" | "mu") {
                return Err(bad(
                    what,
                    spec,
                    &format!("unknown key `{key}` (expected mass or friction)"),
                ));
            }
            let v: f32 = value.trim().parse().map_err(|_| {
                bad(
                    what,
                    spec,
                    &format!("`{value}` is not a number (in `{part}`)"),
                )
            })?;
            let seen = if key.starts_with('m') && key != "mu" {
                obj.mass_kg = v;
                std::mem::replace(&mut mass, true)
            } else {
                obj.friction = v;
                std::mem::replace(&mut friction, true)
            };
            if seen {
                return Err(bad(what, spec, &format!("`{key}` is given twice")));
            }
        }
        obj.validate()?;
        Ok(obj)
    }

    /// Check the shape, the mass (finite, in 0.01..=100 kg) and the friction (finite, in
    /// 0..=2).
    pub fn validate(&self) -> Result<()> {
        self.shape.validate("object")?;
        if !(self.mass_kg.is_finite() && (0.01..=100.0).contains(&self.mass_kg)) {
            return Err(bad(
                "object",
                &format!("mass {}", self.mass_kg),
                "the mass must be finite, in 0.01..=100 kg",
            ));
        }
        if !(self.friction.is_finite() && (0.0..=2.0).contains(&self.friction)) {
            return Err(bad(
                "object",
                &format!("friction {}", self.friction),
                "the friction coefficient must be finite, in 0..=2",
            ));
        }
        Ok(())
    }

    /// The canonical text form, which [`ObjectSpec::parse`] reads back: `box:0.4,mass=0.5,friction=0.5`.
    pub fn spec_string(&self) -> String {
        let size = match self.shape {
            Shape::Square { side_m } => format!("box:{side_m}"),
            Shape::Rect { length_m, width_m } => format!("rect:{length_m}x{width_m}"),
            Shape::Cylinder { diameter_m } => format!("cylinder:{diameter_m}"),
        };
        format!("{size},mass={},friction={}", self.mass_kg, self.friction)
    }

    /// The comfortable clearance a plan keeps from every wall: the turning radius plus
    /// [`COMFORT_MARGIN_M`] (0.383 m for the paper's box).
    pub fn comfort_clearance_m(&self) -> f32 {
        self.shape.turn_radius() + COMFORT_MARGIN_M
    }

    /// The least clearance a plan keeps where passages are narrow: the half-width plus
    /// [`TIGHT_MARGIN_M`] (0.25 m for the paper's box).
    pub fn min_clearance_m(&self) -> f32 {
        self.shape.half_width() + TIGHT_MARGIN_M
    }

    /// The narrowest gap a plan accepts for the object: twice [`ObjectSpec::min_clearance_m`]
    /// (0.70 m for a 0.60 m box).
    pub fn min_gap_m(&self) -> f32 {
        2.0 * self.min_clearance_m()
    }
}

impl fmt::Display for ObjectSpec {
    /// The shape, then the mass: `box 0.60 × 0.60 m, 0.5 kg`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}, {} kg", self.shape, self.mass_kg)
    }
}

/// The robot's footprint, in its own frame (x forward).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Footprint {
    /// A disc of radius `radius_m` centred on the robot's origin.
    Disc {
        /// Radius, m.
        radius_m: f32,
    },
    /// A rectangle `length_m` (forward) × `width_m`, centred on the robot's origin.
    Rect {
        /// Length along the heading, m.
        length_m: f32,
        /// Width across the heading, m.
        width_m: f32,
    },
}

impl Default for Footprint {
    /// The paper's disc, r = 0.105 m.
    fn default() -> Self {
        Footprint::Disc {
            radius_m: PAPER_ROBOT_RADIUS_M,
        }
    }
}

impl Footprint {
    /// Half extents of the footprint's bounding box, m.
    pub fn half_extents(&self) -> (f32, f32) {
        match *self {
            Footprint::Disc { radius_m } => (radius_m, radius_m),
            Footprint::Rect { length_m, width_m } => (length_m * 0.5, width_m * 0.5),
        }
    }

    /// The footprint's width across the heading, m (a disc's diameter).
    pub fn width_m(&self) -> f32 {
        2.0 * self.half_extents().1
    }

    /// The radius of the smallest disc about the origin holding the footprint, m.
    pub fn circumradius(&self) -> f32 {
        match *self {
            Footprint::Disc { radius_m } => radius_m,
            Footprint::Rect { .. } => {
                let (hx, hy) = self.half_extents();
                (hx * hx + hy * hy).sqrt()
            }
        }
    }

    /// The radius of the largest disc about the origin inside the footprint, m.
    pub fn inradius(&self) -> f32 {
        let (hx, hy) = self.half_extents();
        hx.min(hy)
    }

    /// Check every extent (finite, within [`MIN_EXTENT_M`]..=[`MAX_EXTENT_M`]).
    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: f32| -> Result<()> {
            if v.is_finite() && (MIN_EXTENT_M..=MAX_EXTENT_M).contains(&v) {
                Ok(())
            } else {
                Err(bad(
                    "robot footprint",
                    &format!("{name} {v}"),
                    &format!("must be a finite size in {MIN_EXTENT_M}..={MAX_EXTENT_M} m"),
                ))
            }
        };
        match *self {
            Footprint::Disc { radius_m } => check("radius_m", radius_m),
            Footprint::Rect { length_m, width_m } => {
                check("length_m", length_m)?;
                check("width_m", width_m)
            }
        }
    }
}

impl fmt::Display for Footprint {
    /// `disc r 0.105 m`, `rect 0.281 × 0.306 m`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Footprint::Disc { radius_m } => write!(f, "disc r {radius_m:.3} m"),
            Footprint::Rect { length_m, width_m } => {
                write!(f, "rect {length_m:.3} × {width_m:.3} m")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::box_clearance::DEFAULT_CLEARANCE_M;
    use crate::box_clearance::MIN_CLEARANCE_M;

    #[test]
    fn the_paper_box_gives_todays_clearances() {
        let b = ObjectSpec::default();
        assert!((b.comfort_clearance_m() - DEFAULT_CLEARANCE_M).abs() < 1e-6);
        assert!((b.min_clearance_m() - MIN_CLEARANCE_M).abs() < 1e-6);
    }

    #[test]
    fn widths_follow_the_shapes() {
        let b = ObjectSpec::parse("box:0.6").unwrap();
        assert!((b.min_gap_m() - 0.70).abs() < 1e-6);
        let r = ObjectSpec::parse("rect:0.6x0.3").unwrap();
        assert!((r.shape.min_width() - 0.3).abs() < 1e-6);
        assert!((r.shape.turn_radius() - (0.36f32 + 0.09).sqrt() / 2.0).abs() < 1e-6);
        let c = ObjectSpec::parse("cylinder:0.4").unwrap();
        assert!((c.shape.min_width() - 0.4).abs() < 1e-6);
        assert!((c.shape.turn_radius() - 0.2).abs() < 1e-6);
    }

    #[test]
    fn text_forms_round_trip_and_keys_apply() {
        let o = ObjectSpec::parse("box:0.5,mass=2.0").unwrap();
        assert_eq!(o.mass_kg, 2.0);
        assert_eq!(o.friction, DEFAULT_OBJECT_FRICTION);
        for s in [
            "box:0.3",
            "rect:0.6x0.3,friction=0.6",
            "cylinder:0.4,mass=1.5,friction=0.3",
        ] {
            let o = ObjectSpec::parse(s).unwrap();
            assert_eq!(ObjectSpec::parse(&o.spec_string()).unwrap(), o, "{s}");
        }
    }

    #[test]
    fn bad_text_forms_name_the_fault() {
        for (s, needle) in [
            ("box", "SHAPE:SIZE"),
            ("ball:0.4", "unknown shape `ball`"),
            ("box:abc", "`abc` is not a size"),
            ("box:0.4,mass=2,mass=3", "given twice"),
            ("box:0.4,colour=red", "unknown key `colour`"),
            ("box:-0.4", "finite size"),
            ("box:nan", "finite size"),
            ("rect:0.3x0.6", "length >= width"),
            ("rect:0.6", "rect:LENGTHxWIDTH"),
            ("box:0.4,mass=0", "mass"),
            ("box:0.4,friction=inf", "friction"),
        ] {
            let e = ObjectSpec::parse(s).unwrap_err().to_string();
            assert!(e.contains(needle), "{s}: {e}");
        }
    }
}
