//! A short soak over the SLE and the bundled maps finds nothing.

use tsd_decomp::Map;
use tsd_sim::soak;

#[test]
fn a_short_soak_over_every_bundled_map_finds_no_violation() {
    let maps: Vec<Map> = Map::bundled_names()
        .into_iter()
        .map(|n| Map::bundled(n).expect("bundled maps load"))
        .collect();
    let report = soak(&maps, 20_000, 7);
    assert_eq!(report.steps, 20_000);
    assert_eq!(report.maps.len(), maps.len() + 1);
    assert!(report.passed(), "violations: {:#?}", report.violations);
    for m in &report.maps {
        assert!(m.episodes > 1, "{}: only {} episodes", m.map, m.episodes);
    }
}

fn test_map(name: &str) -> Map {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../maps/test/").to_string() + name;
    Map::load(&path).expect("the test map loads")
}

#[test]
fn a_soak_on_a_given_map_covers_the_sle_and_that_map() {
    let report = soak(&[test_map("two_rooms.toml")], 2_000, 3);
    let names: Vec<&str> = report.maps.iter().map(|m| m.map.as_str()).collect();
    assert_eq!(names.len(), 2, "the SLE and the map: {names:?}");
    assert_eq!(names[0], "sle6");
    assert_eq!(report.maps[1].steps, 1_000, "an equal share per map");
    assert!(report.passed(), "violations: {:#?}", report.violations);
}

#[test]
fn the_sim_bench_on_a_map_names_it_and_counts_its_walls_and_resets() {
    let cfg = tsd_sim::SimBenchConfig {
        map: Some(test_map("room.toml")),
        single_steps: 200,
        batch_steps: 200,
        n_envs: 2,
        threads: 2,
        rounds: 1,
        resets: 3,
        ..tsd_sim::SimBenchConfig::default()
    };
    let b = tsd_sim::bench_sim(&cfg).expect("the bench runs on the room");
    assert_eq!(b.map, "room");
    assert_eq!(b.wall_segments, 8, "a square room and a square pillar");
    assert_eq!(b.resets, 3);
    assert_eq!(b.single_steps, 200);
    for (name, v) in [
        ("steps_per_s_single", b.steps_per_s_single),
        ("steps_per_s_batch", b.steps_per_s_batch),
        ("steps_per_s_independent", b.steps_per_s_independent),
        ("batch_efficiency", b.batch_efficiency),
        ("us_per_reset_median", b.us_per_reset_median),
        ("us_per_world_rebuild_median", b.us_per_world_rebuild_median),
        ("ms_env_build", b.ms_env_build),
    ] {
        assert!(v.is_finite() && v > 0.0, "{name} = {v}");
    }
}

#[test]
fn the_sim_bench_on_a_map_with_no_room_for_a_placement_is_an_error() {
    let cramped = Map::from_toml_str(
        "name = \"cramped\"\nboundary = [[0.0, 0.0], [1.2, 0.0], [1.2, 1.2], [0.0, 1.2]]\n",
        "cramped",
    )
    .expect("a valid map");
    let cfg = tsd_sim::SimBenchConfig {
        map: Some(cramped),
        single_steps: 10,
        batch_steps: 10,
        rounds: 1,
        resets: 1,
        ..tsd_sim::SimBenchConfig::default()
    };
    let err = tsd_sim::bench_sim(&cfg).expect_err("no placement fits");
    assert!(err.to_string().contains("cramped"), "{err}");
}
