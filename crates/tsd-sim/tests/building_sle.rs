//! The SLE's building regime: every reset places the box, the robot and the goal in the free
//! space of a valid layout, deterministically from the seed, with the paper's observation; the
//! empty regime is the paper's SLE, unchanged.

use tsd_sim::{EnvConfig, PushEnv, SleRegime};

fn env(size: f32, regime: SleRegime) -> PushEnv {
    PushEnv::sle(
        size,
        EnvConfig {
            sle_regime: regime,
            ..EnvConfig::default()
        },
    )
    .unwrap()
}

#[test]
fn building_resets_place_everything_in_the_free_space_of_varied_layouts() {
    for size in [6.0f32, 8.0, 12.0] {
        let mut e = env(size, SleRegime::Buildings);
        let mut layouts = std::collections::HashSet::new();
        for seed in 0..150u64 {
            e.reset(seed).unwrap();
            let info = e.info();
            let map = e.map();
            assert!(
                map.is_free(info.box_pos),
                "L {size} seed {seed}: box not free"
            );
            assert!(
                map.is_free(info.robot_pos),
                "L {size} seed {seed}: robot not free"
            );
            assert!(
                map.is_free(info.goal),
                "L {size} seed {seed}: goal not free"
            );
            assert!(
                map.distance_to_walls(info.robot_pos)
                    > e.config().physics.robot_footprint.circumradius(),
                "L {size} seed {seed}: the robot overlaps a wall"
            );
            assert!(
                e.obs().iter().all(|x| x.is_finite()),
                "a NaN in the observation"
            );
            assert_eq!(e.obs().len(), 32, "the observation is the paper's");
            layouts.insert((map.boundary.points().len(), map.obstacles.len()));
        }
        assert!(
            layouts.len() >= 4,
            "L {size}: only {} layouts seen",
            layouts.len()
        );
    }
}

#[test]
fn the_same_seed_gives_the_same_building_episode_and_the_empty_regime_is_the_paper_sle() {
    let mut a = env(8.0, SleRegime::Buildings);
    let mut b = env(8.0, SleRegime::Buildings);
    for seed in [3u64, 17, 99] {
        a.reset(seed).unwrap();
        b.reset(seed).unwrap();
        assert_eq!(
            a.obs(),
            b.obs(),
            "seed {seed}: different first observations"
        );
        for _ in 0..20 {
            if a.needs_reset() {
                break;
            }
            let ra = a.step(1).unwrap();
            let rb = b.step(1).unwrap();
            assert_eq!(ra.reward, rb.reward);
            assert_eq!(a.obs(), b.obs());
        }
    }
    let mut p = env(8.0, SleRegime::Empty);
    let mut q = PushEnv::sle(8.0, EnvConfig::default()).unwrap();
    for seed in 0..5u64 {
        p.reset(seed).unwrap();
        q.reset(seed).unwrap();
        assert_eq!(
            p.obs(),
            q.obs(),
            "the empty regime differs from the default SLE"
        );
        assert_eq!(p.map().boundary.points().len(), 4);
    }
}

/// Whether the robot has room behind the object to push it toward the goal, by the map's own
/// queries: one of 24 directions within 60° of the goal's, the robot's centre its half length
/// behind the object's narrowest half width, free and half the robot's width plus the
/// collision margin from the walls, with no wall between it and the object's centre.
fn pushable(e: &tsd_sim::PushEnv) -> bool {
    let info = e.info();
    let map = e.map();
    let phys = &e.config().physics;
    let (rx, ry) = phys.robot_footprint.half_extents();
    let back = phys.object.shape.half_width() + rx;
    let keep = ry + phys.collision_margin_m;
    let u = (info.goal - info.box_pos).normalize();
    (0..tsd_sim::env::PUSH_DIRECTIONS).any(|k| {
        let a = std::f32::consts::TAU * k as f32 / tsd_sim::env::PUSH_DIRECTIONS as f32;
        let d = tsd_sim::Vec2::new(a.cos(), a.sin());
        let p = info.box_pos - d * back;
        let line_free = (0..=20).all(|j| map.is_free(info.box_pos.lerp(p, j as f32 / 20.0)));
        d.dot(u) >= tsd_sim::env::PUSH_CONE_RAD.cos()
            && map.is_free(p)
            && map.distance_to_walls(p) >= keep
            && line_free
    })
}

#[test]
fn building_resets_leave_the_robot_room_to_push_the_object_toward_the_goal() {
    // The Waffle Pi (0.31 m wide) with the large box: the pair that the regime drew pressed
    // into corridors' dead ends with the goal behind the robot before the rule.
    for (object, robot) in [
        ("box:0.55", "tb3_waffle_pi"),
        ("rect:0.6x0.3", "tb3_waffle_pi"),
        ("box:0.4", "paper"),
    ] {
        let pair = tsd_sim::pair::Pair::resolve(Some(object), Some(robot), None).unwrap();
        let mut cfg = EnvConfig {
            sle_regime: SleRegime::Buildings,
            ..EnvConfig::default()
        };
        pair.apply_env(&mut cfg);
        let mut e = PushEnv::sle(12.0, cfg).unwrap();
        for seed in 0..300u64 {
            e.reset(2_000_000_000 + seed).unwrap();
            assert!(
                pushable(&e),
                "{object} with {robot}, seed {seed}: no room to push toward the goal: {:?}",
                e.info()
            );
        }
    }
}
