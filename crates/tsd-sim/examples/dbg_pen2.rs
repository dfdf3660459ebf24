#![allow(missing_docs, clippy::print_stdout)]
use tsd_decomp::Map;
use tsd_sim::{PhysicsConfig, Vec2, World};
fn run(name: &str, cfg: PhysicsConfig, substeps: usize) {
    let map = Map::bundled("corridor").unwrap();
    let mut worst = 0.0f32;
    for k in 0..20 {
        let mut w = World::new(&map, &cfg, 0.2, substeps).unwrap();
        w.set_box_pose(Vec2::new(11.4, 1.75), 3.0 + 0.01 * k as f32);
        w.set_robot_pose(Vec2::new(11.44 + 0.01 * k as f32, 1.40), 1.5);
        for i in 0..30 {
            let a = if i < 15 { (0.3, 0.0) } else if (i / 3 + k) % 2 == 0 { (0.3, -1.0) } else { (0.3, 1.0) };
            w.step(a.0, a.1);
            let depth = w.box_corners().iter().map(|c| c.y - 2.0).fold(0.0f32, f32::max);
            worst = worst.max(depth);
        }
    }
    println!("{name:30} worst corner depth {worst:.4}");
}
fn main() {
    for (sub, it) in [(1, 4), (2, 1), (2, 2), (3, 1), (3, 2), (4, 1), (2, 4)] {
        let t = std::time::Instant::now();
        run(&format!("substeps {sub} iters {it}"), PhysicsConfig { solver_iterations: it, ..Default::default() }, sub);
        println!("   {:.2} s", t.elapsed().as_secs_f64());
    }
}
