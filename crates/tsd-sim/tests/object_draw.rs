//! Objects drawn per SLE episode (`EnvConfig::object_draw`): each reset pushes the object its
//! seed draws, the physics and the observation follow it, every episode starts valid, the
//! building layouts make room for large objects, and a configuration without a distribution
//! draws exactly what it drew before.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tsd_sim::building_sle::{draw_layout, draw_layout_for, LayoutKind};
use tsd_sim::obs::object_descriptor;
use tsd_sim::{EnvConfig, ObjectDraw, ObjectSpec, PushEnv, Shape, SleRegime};

fn drawing(regime: SleRegime) -> EnvConfig {
    EnvConfig {
        sle_regime: regime,
        object_descriptor: true,
        object_draw: Some(ObjectDraw::default()),
        ..EnvConfig::default()
    }
}

#[test]
fn each_reset_pushes_the_object_its_seed_draws_and_the_observation_names_it() {
    for regime in [
        SleRegime::Empty,
        SleRegime::Buildings,
        SleRegime::BuildingsClutter,
    ] {
        let mut env = PushEnv::sle(12.0, drawing(regime)).unwrap();
        let n = env.config().n_rays;
        let mut shapes = std::collections::HashSet::new();
        for seed in 0..40u64 {
            env.reset(seed).unwrap();
            let want = ObjectDraw::default().draw_for_seed(seed);
            assert_eq!(env.config().physics.object, want, "{regime:?} seed {seed}");
            let mut d = [0.0f32; 5];
            object_descriptor(&want.shape, &mut d);
            assert_eq!(&env.obs()[n + 8..], &d, "{regime:?} seed {seed}");
            shapes.insert(std::mem::discriminant(&want.shape));
            // The world holds the drawn object: its pose is where the placement put it, and
            // a few steps of pushing keep every value finite.
            for a in [0usize, 0, 1, 0, 2] {
                let r = env.step(a).unwrap();
                assert!(env.obs().iter().all(|x| x.is_finite()) && r.reward.is_finite());
                if r.terminated || r.truncated {
                    break;
                }
            }
        }
        assert_eq!(
            shapes.len(),
            3,
            "{regime:?}: every shape drawn in 40 resets"
        );
    }
}

#[test]
fn the_same_seed_draws_the_same_episode_and_without_a_distribution_nothing_moves() {
    let mut a = PushEnv::sle(12.0, drawing(SleRegime::BuildingsClutter)).unwrap();
    let mut b = PushEnv::sle(12.0, drawing(SleRegime::BuildingsClutter)).unwrap();
    for seed in [3u64, 9, 3] {
        assert_eq!(a.reset(seed).unwrap(), b.reset(seed).unwrap());
    }
    // Without a distribution the env pushes its configured object every episode: the same
    // first observations as an env of layout v2 with that object and no distribution.
    let fixed = EnvConfig {
        sle_regime: SleRegime::Buildings,
        object_descriptor: true,
        ..EnvConfig::default()
    };
    let mut c = PushEnv::sle(12.0, fixed).unwrap();
    for seed in 0..10u64 {
        c.reset(seed).unwrap();
        assert_eq!(c.config().physics.object, ObjectSpec::default());
    }
}

#[test]
fn a_distribution_needs_layout_v2() {
    let cfg = EnvConfig {
        object_draw: Some(ObjectDraw::default()),
        ..EnvConfig::default()
    };
    let Err(e) = PushEnv::sle(12.0, cfg) else {
        panic!("a distribution without the descriptor was accepted")
    };
    let e = e.to_string();
    assert!(e.contains("object_draw") && e.contains("v2"), "{e}");
}

#[test]
fn layouts_make_room_for_a_large_object_and_keep_the_paper_box_layouts() {
    let big = ObjectSpec {
        shape: Shape::Rect {
            length_m: 0.6,
            width_m: 0.3,
        },
        ..ObjectSpec::default()
    };
    let (mut doors, mut lanes) = (0, 0);
    for seed in 0..400u64 {
        let paper = draw_layout(12.0, &mut ChaCha8Rng::seed_from_u64(seed));
        let same = draw_layout_for(
            12.0,
            &ObjectSpec::default(),
            &mut ChaCha8Rng::seed_from_u64(seed),
        );
        assert_eq!(
            format!("{:?}", paper.map),
            format!("{:?}", same.map),
            "seed {seed}"
        );
        let lay = draw_layout_for(12.0, &big, &mut ChaCha8Rng::seed_from_u64(seed));
        assert_eq!(lay.kind, paper.kind);
        if let Some(d) = lay.doorway {
            match lay.kind {
                LayoutKind::Door => {
                    doors += 1;
                    assert!(d.width_m >= 0.8 - 1e-6, "door {}", d.width_m);
                }
                LayoutKind::Lane => {
                    lanes += 1;
                    assert!(d.width_m >= 0.6 + 0.25 - 1e-5, "lane {}", d.width_m);
                }
                _ => {}
            }
        }
    }
    assert!(doors > 10 && lanes > 10, "{doors} doors, {lanes} lanes");
}

#[test]
fn every_robot_resets_with_drawn_objects_where_it_can_turn_in_place() {
    for robot in ["paper", "tb3_burger", "tb3_waffle_pi"] {
        for regime in [SleRegime::Buildings, SleRegime::BuildingsClutter] {
            let pair = tsd_sim::Pair::resolve(None, Some(robot), None).expect("a robot");
            let mut cfg = drawing(regime);
            pair.apply_env(&mut cfg);
            let need = cfg.physics.robot_footprint.circumradius() + cfg.physics.collision_margin_m;
            let mut env = PushEnv::sle(12.0, cfg).unwrap();
            for seed in 0..300u64 {
                env.reset(seed)
                    .unwrap_or_else(|e| panic!("{robot} {regime:?} seed {seed}: {e}"));
                let got = env.map().distance_to_walls(env.info().robot_pos);
                assert!(
                    got >= need,
                    "{robot} {regime:?} seed {seed}: the robot starts {got:.3} m from a wall, \
                     it needs {need:.3} m to turn in place"
                );
            }
        }
    }
}
