#![allow(missing_docs, clippy::print_stdout)]
use rand::{Rng, SeedableRng};
use tsd_decomp::Map;
use tsd_sim::{EnvConfig, PushEnv};
fn main() {
    let map = Map::bundled(&std::env::args().nth(1).unwrap()).unwrap();
    let mut env = PushEnv::on_map(map.clone(), EnvConfig::default()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut hist: Vec<String> = vec![];
    let mut a = 0;
    let mut ep = 0;
    env.reset(0).unwrap();
    let mut found = 0;
    for _ in 0..400000 {
        if rng.random::<f32>() >= 0.75 { a = rng.random_range(0..5); }
        let r = env.step(a).unwrap();
        let i = env.info();
        let (bv, bw) = env.world().box_velocity();
        let depth = env.world().box_corners().iter().filter(|c| !map.is_free(**c)).map(|c| map.distance_to_walls(*c)).fold(0.0f32, f32::max);
        hist.push(format!("a {a} robot ({:.3},{:.3}) h {:.2} box ({:.3},{:.3}) yaw {:.3} v ({:.3},{:.3}) w {:.3} depth {:.4} gap {:.4}", i.robot_pos.x, i.robot_pos.y, i.robot_heading_rad, i.box_pos.x, i.box_pos.y, i.box_yaw_rad, bv.x, bv.y, bw, depth, env.world().robot_wall_gap()));
        if depth > 0.02 {
            for h in &hist[hist.len().saturating_sub(6)..] { println!("{h}"); }
            println!("---");
            found += 1;
            if found > 3 { break; }
        }
        if r.terminated || r.truncated || depth > 0.02 { ep += 1; env.reset(ep).unwrap(); hist.clear(); }
    }
}
