//! The lidar's wall casts (`tsd_sim::wall_rays`) read what the single wall polyline reads.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier2d::prelude::{Ray, RayCast};
use tsd_decomp::Map;
use tsd_sim::building_sle::{add_clutter, draw_layout};
use tsd_sim::wall_rays::WallRays;
use tsd_sim::world::wall_polyline;
use tsd_sim::Vec2;

/// Every beam reads exactly what the single wall polyline reads, on furnished layouts
/// (small obstacles kept apart) and on the bundled maps (none small).
#[test]
fn the_casts_are_the_wall_polylines_bit_for_bit() {
    let mut maps: Vec<Map> = Map::bundled_names()
        .into_iter()
        .map(|n| Map::bundled(n).unwrap())
        .collect();
    let hall = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../maps/bench/legs_hall.toml"
    );
    maps.push(Map::load(hall).unwrap());
    for seed in 0..30u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut lay = draw_layout(8.0, &mut rng);
        add_clutter(&mut lay, 8.0, &tsd_decomp::ObjectSpec::default(), &mut rng);
        maps.push(lay.map);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let beams = |n: usize| -> Vec<Vec2> {
        (0..n)
            .map(|i| {
                let a = std::f32::consts::TAU * i as f32 / n as f32;
                Vec2::new(a.cos(), a.sin())
            })
            .collect()
    };
    let (mut kept_apart, mut hits) = (0, 0);
    for map in &maps {
        let rays = WallRays::new(map);
        kept_apart += rays.small_obstacles();
        let walls = wall_polyline(map);
        let (lo, hi) = map.bounds();
        for k in 0..200 {
            let n = [24, 360, 1, 48][k % 4];
            let dirs = beams(n);
            let mut out = vec![0.0; n];
            let o = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
            if !map.is_free(o) {
                continue;
            }
            let rot = Vec2::from_angle(rng.random_range(-3.2..3.2f32));
            rays.cast(o, rot, &dirs, 3.5, &mut out);
            for (d, got) in dirs.iter().zip(&out) {
                let ray = Ray::new(o, rot.rotate(*d));
                let want = walls.cast_local_ray(&ray, 3.5, true).unwrap_or(3.5);
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "{}: {got} != {want}",
                    map.name
                );
                hits += usize::from(want < 3.5);
            }
        }
    }
    assert!(
        kept_apart > 500 && hits > 10_000,
        "{kept_apart} small obstacles, {hits} hits"
    );
}
