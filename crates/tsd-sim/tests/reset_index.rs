//! Resets on floors of hundreds of small obstacles place everything exactly where they did
//! before the placement's map queries went through [`tsd_decomp::MapIndex`]: the placements of
//! many seeds, as f32 bit patterns, hash to the values recorded with the brute-force queries
//! (`Map::is_free` and `Map::distance_to_walls` over every obstacle).

use tsd_decomp::Map;
use tsd_sim::{EnvConfig, PushEnv, SleRegime};

/// FNV-1a over the bit patterns of the episode starts of seeds `0..n`.
fn placements_hash(env: &mut PushEnv, n: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f32| {
        for b in x.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for seed in 0..n {
        env.reset(seed).expect("a reset");
        let i = env.info();
        for x in [
            i.robot_pos.x,
            i.robot_pos.y,
            i.robot_heading_rad,
            i.box_pos.x,
            i.box_pos.y,
            i.box_yaw_rad,
            i.goal.x,
            i.goal.y,
        ] {
            eat(x);
        }
    }
    h
}

fn repo_file(rel: &str) -> String {
    format!("{}/../../{rel}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn resets_on_cluttered_floors_place_as_before() {
    let mut moved = Vec::new();
    for (file, expected) in [
        ("maps/floors/many_legs.yaml", 0xda27_3c9a_19f5_ceee),
        ("maps/bench/legs_hall.toml", 0x1fe7_1962_126c_1540),
        ("maps/floors/dining_room.yaml", 0xd09b_7e25_716a_9f5e),
    ] {
        let map = Map::resolve(&repo_file(file)).expect("the floor loads");
        let mut env = PushEnv::on_map(map, EnvConfig::default()).expect("an env");
        let got = placements_hash(&mut env, 300);
        if got != expected {
            moved.push(format!("{file}: {got:#018x}, recorded {expected:#018x}"));
        }
    }
    assert!(moved.is_empty(), "the resets moved: {moved:?}");
}

#[test]
fn the_building_clutter_regime_draws_as_before() {
    let cfg = EnvConfig {
        sle_regime: SleRegime::BuildingsClutter,
        ..EnvConfig::default()
    };
    let mut env = PushEnv::sle(8.0, cfg).expect("an env");
    let got = placements_hash(&mut env, 200);
    assert_eq!(
        got, 0x07a4_b5ab_b2cb_0b4d,
        "the clutter regime's resets moved"
    );
}
