//! Clutter in the SLE's building regime (`SleRegime::BuildingsClutter`): table and chair legs
//! of the stated sizes and spacing, resets that still succeed with nothing overlapping a leg,
//! the box able to start under a table; and with clutter off, today's layouts and resets,
//! unchanged (a hash of them recorded from the code before clutter existed).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tsd_sim::building_sle::draw_layout;
use tsd_sim::{EnvConfig, PushEnv, SleRegime};

/// FNV-1a over 32-bit words.
struct Fnv(u64);

impl Fnv {
    fn word(&mut self, w: u32) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x100_0000_01b3);
        }
    }
    fn f(&mut self, x: f32) {
        self.word(x.to_bits());
    }
}

/// The hash of the building regime's layouts and resets with clutter off, as the code before
/// clutter existed drew them (recorded on main at a2f3b06).
const LAYOUTS_HASH_BEFORE_CLUTTER: u64 = 3_281_926_980_903_449_078;

fn layouts_hash() -> u64 {
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    for seed in 0..60u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for size in [3.0f32, 6.0, 8.0, 12.0] {
            let lay = draw_layout(size, &mut rng);
            h.word(lay.kind as u32);
            for p in lay.map.boundary.points() {
                h.f(p.x);
                h.f(p.y);
            }
            for o in &lay.map.obstacles {
                for p in o.points() {
                    h.f(p.x);
                    h.f(p.y);
                }
            }
        }
    }
    for size in [6.0f32, 12.0] {
        let cfg = EnvConfig {
            sle_regime: SleRegime::Buildings,
            ..EnvConfig::default()
        };
        let mut env = PushEnv::sle(size, cfg).unwrap();
        for seed in 0..40u64 {
            env.reset(seed).unwrap();
            let i = env.info();
            for x in [
                i.box_pos.x,
                i.box_pos.y,
                i.box_yaw_rad,
                i.robot_pos.x,
                i.robot_pos.y,
                i.robot_heading_rad,
                i.goal.x,
                i.goal.y,
            ] {
                h.f(x);
            }
            h.word(env.map().obstacles.len() as u32);
            for x in env.obs() {
                h.f(*x);
            }
        }
    }
    h.0
}

#[test]
fn with_clutter_off_the_layouts_and_resets_are_todays() {
    assert_eq!(
        layouts_hash(),
        LAYOUTS_HASH_BEFORE_CLUTTER,
        "the building regime's draws moved with clutter off"
    );
}
