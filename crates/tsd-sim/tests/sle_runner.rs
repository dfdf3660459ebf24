//! The SLE's episodes driven through a runner's step rules (`evaluate_sle_runner`, `tsd eval
//! --sle-size L --runner R`): the paper's runner takes the plain episode's steps, the
//! buildings runner's safety mask keeps a policy that drives into walls off them, and an
//! episode replayed for its GIF is the evaluated one.

use tsd_sim::{
    evaluate_sle_runner, EndReason, EnvConfig, FailureCause, GreedyPusher, Policy, PushEnv,
    RunnerConfig, SleRegime,
};

/// Always the same action.
struct Constant(usize);

impl Policy for Constant {
    fn act(&mut self, _obs: &[f32]) -> usize {
        self.0
    }
}

fn cfg() -> EnvConfig {
    EnvConfig {
        sle_regime: SleRegime::Buildings,
        max_steps: 300,
        ..EnvConfig::default()
    }
}

const SEED: u64 = 2_000_000_000;

/// A plain episode: reset, act until the env ends it.
fn plain(env: &mut PushEnv, policy: &mut dyn Policy, seed: u64) -> (bool, bool, u64) {
    env.reset(seed).unwrap();
    let mut steps = 0u64;
    loop {
        let a = policy.act(env.obs());
        let r = env.step(a).unwrap();
        steps += 1;
        if r.terminated || r.truncated {
            let reason = r.info.end;
            return (
                reason == EndReason::Success,
                reason == EndReason::Collision,
                steps,
            );
        }
    }
}

#[test]
fn the_paper_runner_in_the_sle_takes_the_plain_episodes_steps() {
    let cfg = cfg();
    let n = 24;
    let report = evaluate_sle_runner(
        8.0,
        &cfg,
        || GreedyPusher::for_config(&cfg).unwrap(),
        n,
        SEED,
        &RunnerConfig::paper(),
    )
    .unwrap();
    assert_eq!(report.episodes, n);
    let mut env = PushEnv::sle(8.0, cfg.clone()).unwrap();
    let mut pusher = GreedyPusher::for_config(&cfg).unwrap();
    let mut successes = 0;
    for (i, t) in report.trial_results.iter().enumerate() {
        let seed = SEED + i as u64;
        assert_eq!(t.seed, seed, "episodes in seed order");
        let (success, collided, steps) = plain(&mut env, &mut pusher, seed);
        successes += usize::from(success);
        assert_eq!(t.success, success, "episode {seed}: the same outcome");
        assert_eq!(t.steps, steps, "episode {seed}: the same steps");
        if collided {
            assert_eq!(t.failure, Some(FailureCause::Collision), "episode {seed}");
        }
    }
    assert_eq!(report.successes, successes);
    assert!(
        successes > 0 && successes < n,
        "a case that tells outcomes apart: {successes}/{n}"
    );
    assert_eq!(
        report.masked_episodes, 0,
        "the paper's runner masks nothing"
    );
    assert_eq!(report.bursts, 0, "the paper's runner takes no bursts");
}

#[test]
fn the_buildings_runner_in_the_sle_keeps_a_wall_driver_off_the_walls() {
    let cfg = cfg();
    let n = 16;
    let run = |runner: &RunnerConfig| {
        evaluate_sle_runner(8.0, &cfg, || Constant(0), n, SEED, runner).unwrap()
    };
    let paper = run(&RunnerConfig::paper());
    let buildings = run(&RunnerConfig::buildings());
    let collisions = |r: &tsd_sim::SleRunReport| r.failures["collision"];
    assert!(
        collisions(&paper) >= n / 2,
        "driving straight on hits a wall in most layouts: {paper:?}"
    );
    assert!(
        collisions(&buildings) < collisions(&paper),
        "the safety mask turns the robot away from the walls: {} against {}",
        collisions(&buildings),
        collisions(&paper)
    );
    assert!(buildings.masked_episodes > 0, "the mask masked something");
    assert_eq!(
        buildings.failures["collision"] + buildings.failures["budget"],
        n - buildings.successes,
        "every failure has its cause"
    );
    assert!(
        buildings
            .trial_results
            .iter()
            .all(|t| t.steps <= 300 && t.replans == 0),
        "the env's max_steps is the budget, and nothing is re-planned in an SLE"
    );
}

#[test]
fn the_sle_runner_refuses_an_episode_without_a_step_limit_and_bad_counts() {
    let cfg = EnvConfig {
        max_steps: 0,
        ..EnvConfig::default()
    };
    let e = evaluate_sle_runner(
        8.0,
        &cfg,
        || Constant(0),
        4,
        SEED,
        &RunnerConfig::buildings(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("max_steps"), "{e}");
    let e = evaluate_sle_runner(
        8.0,
        &EnvConfig::default(),
        || Constant(0),
        0,
        SEED,
        &RunnerConfig::buildings(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("trials"), "{e}");
    let bad = RunnerConfig {
        safety_margin_m: Some(f32::NAN),
        ..RunnerConfig::buildings()
    };
    let e = evaluate_sle_runner(8.0, &EnvConfig::default(), || Constant(0), 4, SEED, &bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("safety_margin_m"), "{e}");
}

#[test]
fn a_replayed_sle_runner_episode_is_the_evaluated_one_step_for_step() {
    let cfg = cfg();
    let runner = RunnerConfig::buildings();
    let n = 12;
    let report = evaluate_sle_runner(
        8.0,
        &cfg,
        || GreedyPusher::for_config(&cfg).unwrap(),
        n,
        SEED,
        &runner,
    )
    .unwrap();
    for row in &report.trial_results {
        let mut policy = GreedyPusher::for_config(&cfg).unwrap();
        let replay =
            tsd_sim::replay::replay_sle_runner_episode(8.0, &cfg, &mut policy, row.seed, &runner)
                .unwrap();
        assert!(
            replay.matches(row),
            "seed {}: {:?} against {row:?}",
            row.seed,
            replay.outcome
        );
        let rec = &replay.recording;
        assert_eq!(rec.n_steps() as u64, row.steps, "seed {}", row.seed);
        assert_eq!(rec.success, Some(row.success));
        // The whole square is in view, whatever the episode's layout.
        let (lo, hi) = rec.view.expect("an SLE view");
        assert!(lo.x < 0.0 && hi.x > 8.0, "{lo:?} {hi:?}");
    }
    assert_eq!(report.trial_results.len(), n, "a row for every episode");
}
