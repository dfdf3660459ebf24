//! The transport controller (`tsd_sim::Controller`, the ROS nodes' core) is the evaluation's
//! runner: driven by the poses of a separately stepped simulator, it makes the same decisions
//! as `tsd eval`'s loop, trial for trial.

use std::path::{Path, PathBuf};

use tsd_decomp::{decompose, DecompConfig, Map};
use tsd_sim::{run_transport_with, Controller, Observed, PushEnv, RunnerConfig, Vec2};

fn floor(name: &str) -> Map {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../maps/buildings")
        .join(name);
    Map::resolve(path.to_str().unwrap()).unwrap()
}

#[test]
fn the_controller_on_observed_poses_is_the_evaluations_runner() {
    let (model, model_cfg) = tsd_dqn::resolve::load_with_env(Path::new("buildings12")).unwrap();
    let map = floor("door_turn.yaml");
    let task = map.task.expect("door_turn has a task");
    let decomp = DecompConfig::default();
    let plan = decompose(&map, task.box_start, task.goal, &decomp).unwrap();
    let runner = RunnerConfig::buildings();
    let subgoals = plan.subgoal_points();
    let replanner = tsd_sim::cell::replanner_for(&map, &decomp, task.goal, &runner, true).unwrap();
    let dmax = Some(decomp.max_subgoal_distance_m);
    let mut agree = 0;
    for seed in 0..4u64 {
        // The evaluation's trial: one env, simulated and decided in one loop.
        let mut env = PushEnv::on_map(map.clone(), model_cfg.clone()).unwrap();
        env.place_for_transport(task.box_start, subgoals[0], seed)
            .unwrap();
        let mut policy = model.policy();
        let eval = run_transport_with(
            &mut env,
            &subgoals,
            &plan.subgoal_roles,
            replanner.clone(),
            &mut policy,
            &runner,
        )
        .unwrap();

        // The same trial with the decisions on observed poses: a separate simulator executes
        // the commanded velocities, the controller only sees its poses.
        let mut sim = PushEnv::on_map(map.clone(), model_cfg.clone()).unwrap();
        sim.place_for_transport(task.box_start, subgoals[0], seed)
            .unwrap();
        sim.set_step_limit(None);
        let mut ctl = Controller::new(
            &map,
            &plan,
            &decomp,
            dmax,
            &runner,
            &model_cfg,
            model.policy(),
        )
        .unwrap();
        let mut steps = 0u64;
        let outcome = loop {
            let info = sim.info();
            let seen = Observed {
                robot: (info.robot_pos, info.robot_heading_rad),
                object: (info.box_pos, info.box_yaw_rad),
                lidar: None,
            };
            let cmd = ctl.act(&seen).unwrap();
            if let Some(o) = cmd.outcome {
                break o;
            }
            sim.step_command(cmd.v, cmd.omega).unwrap();
            steps += 1;
            assert!(steps < 20_000, "seed {seed}: the controller never ended");
        };
        assert_eq!(outcome == "success", eval.success, "seed {seed}: {outcome}");
        assert_eq!(steps, eval.steps, "seed {seed}: steps");
        let end = sim.info().box_pos;
        let want: Vec2 = env.info().box_pos;
        assert!(
            (end - want).length() < 1e-4,
            "seed {seed}: box at {end:?}, eval {want:?}"
        );
        agree += 1;
    }
    assert_eq!(agree, 4);
}
