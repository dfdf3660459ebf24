//! `tsd bench sim --object/--robot/--perturb/--map`: the report names what ran, and bad values
//! are refused by name.

mod common;
use common::tsd;

const TINY: [&str; 13] = [
    "bench",
    "sim",
    "--single-steps",
    "200",
    "--batch-steps",
    "100",
    "--n-envs",
    "1",
    "--rounds",
    "1",
    "--resets",
    "3",
    "--json",
];

fn bench(extra: &[&str]) -> serde_json::Value {
    let mut args: Vec<&str> = TINY.to_vec();
    args.extend_from_slice(extra);
    let out = tsd(&args);
    assert!(
        out.status.success(),
        "tsd {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn bench_sim_runs_the_object_robot_and_floor_given() {
    let d = bench(&[]);
    assert_eq!(d["object"], "box:0.4,mass=0.5,friction=0.5", "{d}");
    assert_eq!(d["sensing_off"], true, "{d}");
    let c = bench(&["--object", "cylinder:0.4", "--robot", "tb3_waffle_pi"]);
    assert_eq!(c["object"], "cylinder:0.4,mass=0.5,friction=0.5", "{c}");
    assert_ne!(c["robot_footprint"], d["robot_footprint"], "{c}");
    let legs = bench(&[
        "--map",
        "maps/bench/legs_hall.toml",
        "--perturb",
        "realistic",
    ]);
    assert_eq!(legs["map"], "legs_hall", "{legs}");
    assert_eq!(legs["obstacles"], 324, "{legs}");
    assert_eq!(legs["sensing_off"], false, "{legs}");
}

#[test]
fn bench_sim_refuses_a_bad_object_or_robot_by_name() {
    for (flag, value) in [("--object", "sphere:0.4"), ("--robot", "r2d2")] {
        let mut args: Vec<&str> = TINY.to_vec();
        args.extend_from_slice(&[flag, value]);
        let out = tsd(&args);
        assert!(!out.status.success(), "{flag} {value} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(value), "{flag} {value}: {err}");
    }
}
