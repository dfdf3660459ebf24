//! Physics substeps (`EnvConfig::substeps`, `tsd train --substeps`): how far one long rapier
//! step per control period is from a fine one when the robot pushes the object, and that more
//! substeps converge. docs/results.md, "part 4", has the table this checks.

use tsd_decomp::Map;
use tsd_sim::{EnvConfig, Pair, PhysicsConfig, Vec2, World};

/// The object's x after the robot, `gap` m behind it (its centre `reach` m behind the object's
/// centre), drives straight at it for `steps` control periods (0.2 s) at the pair's forward
/// speed and then stands for five, with `n` rapier steps per period away from walls, in an
/// empty 12 m square.
fn pushed_x(object: &str, robot: &str, reach: f32, n: usize, steps: usize) -> f32 {
    let pair = Pair::resolve(Some(object), Some(robot), None).expect("a valid pair");
    let mut cfg = EnvConfig::default();
    pair.apply_env(&mut cfg);
    let physics: PhysicsConfig = cfg.physics.clone();
    let mut w = World::new(&Map::square(12.0), &physics, cfg.control_period_s, n).unwrap();
    w.set_box_pose(Vec2::new(6.0, 6.0), 0.0);
    w.set_robot_pose(Vec2::new(6.0 - reach, 6.0), 0.0);
    let v = cfg.actions[0].0;
    for _ in 0..steps {
        w.step(v, 0.0);
    }
    for _ in 0..5 {
        w.step(0.0, 0.0);
    }
    w.box_pose().0.x
}

#[test]
fn one_long_step_pushes_slower_and_substeps_converge() {
    // The robot's centre 0.145 m of free space behind the object: its half-length along x
    // (0.2 m, 0.2 m, 0.3 m) plus the robot's half-length (disc 0.105 m, burger 0.069 m,
    // Waffle Pi 0.1405 m) plus the gap.
    for (object, robot, reach) in [
        ("box:0.4", "paper", 0.2 + 0.105 + 0.145),
        ("cylinder:0.4", "tb3_burger", 0.2 + 0.069 + 0.145),
        ("rect:0.6x0.3", "tb3_waffle_pi", 0.3 + 0.1405 + 0.145),
    ] {
        let travel = |n: usize| pushed_x(object, robot, reach, n, 20) - 6.0;
        let reference = travel(16);
        let (one, four, eight) = (travel(1), travel(4), travel(8));
        assert!(
            reference > 0.5,
            "{object} {robot}: pushed only {reference} m"
        );
        // One rapier step a period: the contact slows the robot for the whole period.
        assert!(
            one < 0.85 * reference,
            "{object} {robot}: 1 substep pushed {one} m, 16 pushed {reference} m"
        );
        // Converging: each doubling closer to the reference, 4 within 10 %.
        let err = |x: f32| (x - reference).abs();
        assert!(
            err(four) < err(one) && err(eight) < err(four),
            "{object} {robot}: {one} {four} {eight} vs {reference}"
        );
        assert!(
            err(four) < 0.10 * reference,
            "{object} {robot}: 4 substeps {four} m vs {reference} m"
        );
    }
}
