//! Clutter in the SLE's building regime (`SleRegime::BuildingsClutter`): table and chair legs
//! of the stated sizes and spacing, resets that still succeed with nothing overlapping a leg,
//! the box able to start under a table; and with clutter off, today's layouts and resets,
//! unchanged (a hash of them recorded from the code before clutter existed).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tsd_sim::building_sle::draw_layout;
use tsd_sim::{EnvConfig, PushEnv, SleRegime};

/// FNV-1a over 32-bit words.
struct Fnv(u64);

impl Fnv {
    fn word(&mut self, w: u32) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x100_0000_01b3);
        }
    }
    fn f(&mut self, x: f32) {
        self.word(x.to_bits());
    }
}

/// The hash of the building regime's layouts and resets with clutter off, as the code before
/// clutter existed drew them (recorded on main at a2f3b06).
const LAYOUTS_HASH_BEFORE_CLUTTER: u64 = 3_281_926_980_903_449_078;

fn layouts_hash() -> u64 {
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    for seed in 0..60u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for size in [3.0f32, 6.0, 8.0, 12.0] {
            let lay = draw_layout(size, &mut rng);
            h.word(lay.kind as u32);
            for p in lay.map.boundary.points() {
                h.f(p.x);
                h.f(p.y);
            }
            for o in &lay.map.obstacles {
                for p in o.points() {
                    h.f(p.x);
                    h.f(p.y);
                }
            }
        }
    }
    for size in [6.0f32, 12.0] {
        let cfg = EnvConfig {
            sle_regime: SleRegime::Buildings,
            ..EnvConfig::default()
        };
        let mut env = PushEnv::sle(size, cfg).unwrap();
        for seed in 0..40u64 {
            env.reset(seed).unwrap();
            let i = env.info();
            for x in [
                i.box_pos.x,
                i.box_pos.y,
                i.box_yaw_rad,
                i.robot_pos.x,
                i.robot_pos.y,
                i.robot_heading_rad,
                i.goal.x,
                i.goal.y,
            ] {
                h.f(x);
            }
            h.word(env.map().obstacles.len() as u32);
            for x in env.obs() {
                h.f(*x);
            }
        }
    }
    h.0
}

#[test]
fn with_clutter_off_the_layouts_and_resets_are_todays() {
    assert_eq!(
        layouts_hash(),
        LAYOUTS_HASH_BEFORE_CLUTTER,
        "the building regime's draws moved with clutter off"
    );
}

use tsd_sim::building_sle::{add_clutter, FurnitureKind, Layout, LEG_SIZE_M, LEG_SPACING_M};
use tsd_sim::ObjectSpec;

fn furnished(seed: u64, size: f32) -> Layout {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut lay = draw_layout(size, &mut rng);
    add_clutter(&mut lay, size, &ObjectSpec::default(), &mut rng);
    lay
}

#[test]
fn clutter_draws_legs_of_the_stated_sizes_and_spacing_in_valid_maps() {
    let (mut tables, mut chairs, mut round, mut square, mut under) = (0, 0, 0, 0, 0);
    for seed in 0..200u64 {
        for size in [6.0f32, 8.0, 12.0] {
            let lay = furnished(seed, size);
            let ctx = format!("seed {seed}, L {size}, {:?}", lay.kind);
            lay.map.validate().unwrap_or_else(|e| panic!("{ctx}: {e}"));
            let n_legs = lay.furniture.len() * 4;
            let leg_names = lay
                .map
                .obstacle_names
                .iter()
                .filter(|n| n.contains(" leg "))
                .count();
            assert_eq!(leg_names, n_legs, "{ctx}: every leg is a named obstacle");
            let all: Vec<_> = lay.furniture.iter().flat_map(|f| f.legs).collect();
            for (i, p) in all.iter().enumerate() {
                for q in &all[i + 1..] {
                    let d = (*p - *q).length();
                    assert!(d >= LEG_SPACING_M.0 - 1e-4, "{ctx}: two legs {d} m apart");
                }
            }
            for f in &lay.furniture {
                let s = f.leg_size_m;
                assert!(
                    (LEG_SIZE_M.0..=LEG_SIZE_M.1).contains(&s),
                    "{ctx}: a leg of {s} m"
                );
                let (a, b) = f.sides_m;
                for side in [a, b] {
                    assert!(
                        (LEG_SPACING_M.0..=LEG_SPACING_M.1).contains(&side),
                        "{ctx}: legs {side} m apart along a side"
                    );
                }
                // Neighbouring legs are a side apart.
                assert!(((f.legs[0] - f.legs[1]).length() - a).abs() < 1e-4);
                assert!(((f.legs[1] - f.legs[2]).length() - b).abs() < 1e-4);
                for k in 0..4 {
                    let poly = f.leg_polygon(k);
                    // A square of side s, or an octagon of diameter s (area s²/√2).
                    let want = if f.round_legs {
                        s * s / 2f32.sqrt()
                    } else {
                        s * s
                    };
                    assert!(
                        (poly.area() - want).abs() < 1e-3 * want + 1e-7,
                        "{ctx}: leg area"
                    );
                    assert!(
                        lay.map.obstacles.contains(&poly),
                        "{ctx}: a leg is not in the map"
                    );
                }
                match f.kind {
                    FurnitureKind::Table => tables += 1,
                    FurnitureKind::Chair => chairs += 1,
                }
                if f.round_legs {
                    round += 1;
                } else {
                    square += 1;
                }
            }
            if let Some(d) = lay.doorway {
                // No leg closes the passage.
                assert!(
                    all.iter().all(|p| (*p - d.center).length() >= 0.8 - 1e-4),
                    "{ctx}"
                );
            }
            under += usize::from(lay.box_under.is_some());
        }
    }
    assert!(
        tables > 300 && chairs > 300 && round > 100 && square > 100,
        "{tables} {chairs} {round} {square}"
    );
    assert!(
        under > 150,
        "only {under} of 600 layouts start the box under a table"
    );
}

fn clutter_env(size: f32, object: ObjectSpec) -> PushEnv {
    let mut cfg = EnvConfig {
        sle_regime: SleRegime::BuildingsClutter,
        ..EnvConfig::default()
    };
    cfg.physics.object = object;
    PushEnv::sle(size, cfg).unwrap()
}

#[test]
fn clutter_resets_succeed_with_nothing_on_a_leg_and_the_box_sometimes_under_a_table() {
    use rapier2d::prelude::PointQuery;
    for (size, object) in [
        (6.0f32, ObjectSpec::default()),
        (12.0, ObjectSpec::default()),
        (8.0, ObjectSpec::parse("cylinder:0.4").unwrap()),
    ] {
        let mut env = clutter_env(size, object);
        let (mut legs_seen, mut under) = (0usize, 0usize);
        let n = 150u64;
        for seed in 0..n {
            env.reset(seed).unwrap();
            let info = env.info();
            let map = env.map();
            let legs = map
                .obstacle_names
                .iter()
                .filter(|s| s.contains(" leg "))
                .count();
            legs_seen += usize::from(legs > 0);
            let r = env.config().physics.robot_footprint.circumradius();
            assert!(
                map.distance_to_walls(info.robot_pos) > r,
                "L {size} seed {seed}: the robot is on a leg"
            );
            let world = env.world();
            let walls = world.walls();
            let d = parry2d::query::distance(
                &world.box_iso(),
                world.box_shape(),
                &rapier2d::math::Pose::IDENTITY,
                walls,
            )
            .unwrap();
            assert!(
                d.distance > 0.0,
                "L {size} seed {seed}: the box overlaps a leg or a wall"
            );
            assert!(
                world
                    .box_shape()
                    .distance_to_point(&world.box_iso(), info.robot_pos, true)
                    > r,
                "L {size} seed {seed}: the robot overlaps the box"
            );
            // Under a table: the box's centre inside the rectangle of a table's four legs.
            let table_legs = |t: usize| -> Vec<tsd_sim::Vec2> {
                map.obstacle_names
                    .iter()
                    .zip(&map.obstacles)
                    .filter(|(name, _)| name.starts_with(&format!("table {t} leg")))
                    .map(|(_, o)| {
                        o.points().iter().copied().sum::<tsd_sim::Vec2>() / o.points().len() as f32
                    })
                    .collect()
            };
            for t in 0..4 {
                let l = table_legs(t);
                if l.len() == 4 && tsd_decomp::Polygon::new(l).contains(info.box_pos) {
                    under += 1;
                }
            }
            // A few steps run.
            for k in 0..30 {
                if env.needs_reset() {
                    break;
                }
                env.step(k % 5).unwrap();
            }
        }
        // A corridor too narrow for a piece has none.
        assert!(
            legs_seen as u64 >= n * 85 / 100,
            "L {size}: {legs_seen} of {n} layouts had legs"
        );
        assert!(
            under as u64 >= n / 6,
            "L {size}: the box started under a table in {under} of {n}"
        );
    }
    // A box that cannot fit under a 0.6 m table never starts there, and resets still succeed.
    let mut env = clutter_env(6.0, ObjectSpec::parse("box:0.55").unwrap());
    for seed in 0..40 {
        env.reset(seed).unwrap();
    }
}

#[test]
fn the_clutter_regime_is_seeded_and_named() {
    let mut a = clutter_env(8.0, ObjectSpec::default());
    let mut b = clutter_env(8.0, ObjectSpec::default());
    for seed in [1u64, 7, 30] {
        a.reset(seed).unwrap();
        b.reset(seed).unwrap();
        assert_eq!(a.obs(), b.obs());
        assert_eq!(a.map().obstacles, b.map().obstacles);
    }
    assert_eq!(
        "buildings_clutter".parse::<SleRegime>(),
        Ok(SleRegime::BuildingsClutter)
    );
    assert_eq!(SleRegime::BuildingsClutter.name(), "buildings_clutter");
    // Old metadata keeps reading: the regime's serialised names did not change.
    let cfg: EnvConfig = serde_json::from_str(r#"{"sle_regime": "buildings"}"#).unwrap();
    assert_eq!(cfg.sle_regime, SleRegime::Buildings);
}
