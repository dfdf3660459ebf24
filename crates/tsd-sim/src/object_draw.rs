//! A distribution of objects for the SLE's resets ([`crate::EnvConfig::object_draw`]): each
//! episode of an SLE drawn with one pushes an object drawn from it (its shape, size, mass and
//! friction), so one policy learns to push every object of the class. The observation must
//! describe the object (layout v2, [`crate::EnvConfig::object_descriptor`]): a run with a
//! distribution turns it on.
//!
//! The named distribution `mixed` ([`ObjectDraw::default`]) is the class of "any box" of the
//! issue that introduced it: square boxes 0.3–0.6 m, rectangles with both sides in 0.3–0.6 m
//! and at most 2:1, cylinders 0.3–0.5 m across; mass 0.25–2 kg (log-uniform: as many light
//! boxes as heavy ones), friction 0.3–0.9 (uniform); the shapes drawn 0.4 / 0.3 / 0.3.
//!
//! The object is drawn from its own stream of the reset's seed, so the layouts and the
//! placements of the other streams do not depend on whether a distribution is set (a reset
//! with no distribution draws nothing).

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tsd_decomp::{ObjectSpec, Shape};

use crate::{Result, SimError};

/// The names of the built-in distributions ([`ObjectDraw::named`]).
pub const OBJECT_DRAWS: &[&str] = &["mixed"];

/// Salt of the object's stream (xor-ed into the reset's seed).
const OBJECT_STREAM: u64 = 0x6f62_6a65_6374_2d64;

/// A distribution of objects: the weight of each shape and the ranges of its sizes, of the
/// mass and of the friction (each range `[lo, hi]`, `lo ≤ hi`; a range of one value is
/// allowed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectDraw {
    /// Weight of square boxes.
    pub square_weight: f32,
    /// Weight of rectangular boxes.
    pub rect_weight: f32,
    /// Weight of cylinders.
    pub cylinder_weight: f32,
    /// A square's side, m.
    pub square_side_m: [f32; 2],
    /// A rectangle's sides, m (both drawn in it, the longer is the length).
    pub rect_side_m: [f32; 2],
    /// A rectangle's largest length-to-width ratio (≥ 1).
    pub rect_max_aspect: f32,
    /// A cylinder's diameter, m.
    pub cylinder_diameter_m: [f32; 2],
    /// The mass, kg, drawn log-uniform.
    pub mass_kg: [f32; 2],
    /// The friction coefficient, drawn uniform.
    pub friction: [f32; 2],
}

impl Default for ObjectDraw {
    fn default() -> Self {
        ObjectDraw {
            square_weight: 0.4,
            rect_weight: 0.3,
            cylinder_weight: 0.3,
            square_side_m: [0.3, 0.6],
            rect_side_m: [0.3, 0.6],
            rect_max_aspect: 2.0,
            cylinder_diameter_m: [0.3, 0.5],
            mass_kg: [0.25, 2.0],
            friction: [0.3, 0.9],
        }
    }
}

fn bad(value: &str, problem: String) -> SimError {
    SimError::BadConfig {
        name: "object_draw".into(),
        value: value.to_string(),
        problem,
    }
}

fn uniform(rng: &mut ChaCha8Rng, r: [f32; 2]) -> f32 {
    if r[1] > r[0] {
        rng.random_range(r[0]..=r[1])
    } else {
        r[0]
    }
}

impl ObjectDraw {
    /// A built-in distribution by name ([`OBJECT_DRAWS`]).
    pub fn named(name: &str) -> Option<ObjectDraw> {
        match name {
            "mixed" => Some(ObjectDraw::default()),
            _ => None,
        }
    }

    /// `NAME` (a built-in distribution) or `FILE` (TOML of the fields; missing fields keep
    /// `mixed`'s): a value with a path separator or ending in `.toml` is a file. Validated.
    pub fn resolve(spec: &str) -> Result<ObjectDraw> {
        let looks_like_file = spec.contains(['/', '\\']) || spec.ends_with(".toml");
        let draw = if looks_like_file {
            let path = Path::new(spec);
            let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
                path: path.to_path_buf(),
                source,
            })?;
            toml::from_str::<ObjectDraw>(&text).map_err(|e| bad(spec, e.message().to_string()))?
        } else {
            ObjectDraw::named(spec).ok_or_else(|| {
                bad(
                    spec,
                    format!(
                        "no built-in object distribution of this name (built in: {}; or give a TOML file)",
                        OBJECT_DRAWS.join(", ")
                    ),
                )
            })?
        };
        draw.validate()?;
        Ok(draw)
    }

    /// Check the weights (finite, ≥ 0, not all 0), the ranges (finite, `lo ≤ hi`, every
    /// object they give valid) and the aspect (finite, ≥ 1, and a rectangle of the sides'
    /// range within it exists).
    pub fn validate(&self) -> Result<()> {
        let w = [self.square_weight, self.rect_weight, self.cylinder_weight];
        if w.iter().any(|x| !x.is_finite() || *x < 0.0) || w.iter().sum::<f32>() <= 0.0 {
            return Err(bad(
                &format!("weights {w:?}"),
                "the shape weights must be finite, ≥ 0 and not all 0".into(),
            ));
        }
        let ranges = [
            ("square_side_m", self.square_side_m),
            ("rect_side_m", self.rect_side_m),
            ("cylinder_diameter_m", self.cylinder_diameter_m),
            ("mass_kg", self.mass_kg),
            ("friction", self.friction),
        ];
        for (name, r) in ranges {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                return Err(bad(
                    &format!("{name} = {r:?}"),
                    "a range is [lo, hi], finite, lo ≤ hi".into(),
                ));
            }
        }
        if !(self.rect_max_aspect.is_finite() && self.rect_max_aspect >= 1.0) {
            return Err(bad(
                &format!("rect_max_aspect = {}", self.rect_max_aspect),
                "the aspect must be finite and at least 1".into(),
            ));
        }
        if self.mass_kg[0] <= 0.0 {
            return Err(bad(
                &format!("mass_kg = {:?}", self.mass_kg),
                "masses must be positive (drawn log-uniform)".into(),
            ));
        }
        // The corners of every range give valid objects (validation is monotone in each).
        for corner in 0..2 {
            for shape in [
                Shape::Square {
                    side_m: self.square_side_m[corner],
                },
                Shape::Rect {
                    length_m: self.rect_side_m[corner],
                    width_m: self.rect_side_m[corner],
                },
                Shape::Cylinder {
                    diameter_m: self.cylinder_diameter_m[corner],
                },
            ] {
                let o = ObjectSpec {
                    shape,
                    mass_kg: self.mass_kg[corner],
                    friction: self.friction[corner],
                };
                o.validate().map_err(|e| {
                    bad(
                        &format!("{shape}"),
                        format!("an object at the end of a range is invalid: {e}"),
                    )
                })?;
            }
        }
        Ok(())
    }

    /// The object of the episode of reset seed `seed` (its own stream of the seed).
    pub fn draw_for_seed(&self, seed: u64) -> ObjectSpec {
        self.draw(&mut ChaCha8Rng::seed_from_u64(seed ^ OBJECT_STREAM))
    }

    /// One object from `rng`.
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> ObjectSpec {
        let total = self.square_weight + self.rect_weight + self.cylinder_weight;
        let u = rng.random_range(0.0..total);
        let shape = if u < self.square_weight {
            Shape::Square {
                side_m: uniform(rng, self.square_side_m),
            }
        } else if u < self.square_weight + self.rect_weight {
            self.draw_rect(rng)
        } else {
            Shape::Cylinder {
                diameter_m: uniform(rng, self.cylinder_diameter_m),
            }
        };
        let (lo, hi) = (self.mass_kg[0].ln(), self.mass_kg[1].ln());
        let mass_kg = uniform(rng, [lo, hi])
            .exp()
            .clamp(self.mass_kg[0], self.mass_kg[1]);
        ObjectSpec {
            shape,
            mass_kg,
            friction: uniform(rng, self.friction),
        }
    }

    /// A rectangle: the length in the sides' range, the width in the range and within the
    /// aspect (`length / aspect ≤ width ≤ length`).
    fn draw_rect(&self, rng: &mut ChaCha8Rng) -> Shape {
        let [lo, hi] = self.rect_side_m;
        let length_m = uniform(rng, [lo, hi]);
        let w_lo = (length_m / self.rect_max_aspect).max(lo).min(length_m);
        let width_m = uniform(rng, [w_lo, length_m]);
        Shape::Rect { length_m, width_m }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixed_draws_every_shape_within_its_ranges() {
        let d = ObjectDraw::default();
        let mut counts = [0usize; 3];
        let (mut light, mut heavy) = (0, 0);
        // The median of a log-uniform mass on [0.25, 2] kg: the geometric mean.
        let median = (0.25f32 * 2.0).sqrt();
        for seed in 0..3000u64 {
            let o = d.draw_for_seed(seed);
            o.validate().unwrap();
            assert!((0.25..=2.0).contains(&o.mass_kg), "{o:?}");
            assert!((0.3..=0.9).contains(&o.friction), "{o:?}");
            light += usize::from(o.mass_kg < median);
            heavy += usize::from(o.mass_kg >= median);
            match o.shape {
                Shape::Square { side_m } => {
                    counts[0] += 1;
                    assert!((0.3..=0.6).contains(&side_m));
                }
                Shape::Rect { length_m, width_m } => {
                    counts[1] += 1;
                    assert!((0.3..=0.6).contains(&length_m) && (0.3..=0.6).contains(&width_m));
                    assert!(width_m <= length_m && length_m <= 2.0 * width_m + 1e-6);
                }
                Shape::Cylinder { diameter_m } => {
                    counts[2] += 1;
                    assert!((0.3..=0.5).contains(&diameter_m));
                }
            }
        }
        // 0.4 / 0.3 / 0.3 of 3000, well within ±5 %.
        assert!((1050..1350).contains(&counts[0]), "{counts:?}");
        assert!((750..1050).contains(&counts[1]), "{counts:?}");
        assert!((750..1050).contains(&counts[2]), "{counts:?}");
        // Log-uniform: the geometric mean (0.707 kg) splits the draws in half.
        assert!(
            (1350..1650).contains(&light),
            "{light} light, {heavy} heavy"
        );
    }

    #[test]
    fn a_seed_draws_one_object_and_seeds_differ() {
        let d = ObjectDraw::default();
        assert_eq!(d.draw_for_seed(7), d.draw_for_seed(7));
        assert_ne!(d.draw_for_seed(7), d.draw_for_seed(8));
    }

    #[test]
    fn bad_distributions_are_refused_by_name() {
        let e = ObjectDraw::resolve("boxes").unwrap_err().to_string();
        assert!(e.contains("mixed"), "{e}");
        let d = ObjectDraw {
            square_side_m: [0.6, 0.3],
            ..ObjectDraw::default()
        };
        assert!(d
            .validate()
            .unwrap_err()
            .to_string()
            .contains("square_side_m"));
        let d = ObjectDraw {
            square_weight: 0.0,
            rect_weight: 0.0,
            cylinder_weight: 0.0,
            ..ObjectDraw::default()
        };
        assert!(d.validate().is_err());
        let d = ObjectDraw {
            rect_max_aspect: 0.5,
            ..ObjectDraw::default()
        };
        assert!(d.validate().unwrap_err().to_string().contains("aspect"));
        let d = ObjectDraw {
            cylinder_diameter_m: [0.3, 50.0],
            ..ObjectDraw::default()
        };
        assert!(d.validate().is_err());
        let d = ObjectDraw {
            friction: [f32::NAN, 0.5],
            ..ObjectDraw::default()
        };
        assert!(d.validate().is_err());
    }

    #[test]
    fn a_file_keeps_mixed_for_the_fields_it_leaves_out() {
        let dir = std::env::temp_dir().join(format!("tsd-object-draw-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("boxes.toml");
        std::fs::write(&p, "rect_weight = 0.0\ncylinder_weight = 0.0\n").unwrap();
        let d = ObjectDraw::resolve(p.to_str().unwrap()).unwrap();
        assert_eq!(d.square_side_m, [0.3, 0.6]);
        assert!((0..50).all(|s| matches!(d.draw_for_seed(s).shape, Shape::Square { .. })));
        std::fs::write(&p, "colour = 1\n").unwrap();
        assert!(ObjectDraw::resolve(p.to_str().unwrap()).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
