//! The ε of ε-greedy exploration: linear from `start_e` to `end_e` over a duration, then flat
//! (cleanrl's `linear_schedule`). The duration is measured in environment steps or in episodes
//! ([`crate::ExplorationUnit`]).

/// ε after `t` units of a linear decay from `start_e` to `end_e` lasting `duration` units.
///
/// A zero duration gives `end_e` at once.
pub fn linear_schedule(start_e: f32, end_e: f32, duration: f64, t: f64) -> f32 {
    if duration <= 0.0 {
        return end_e;
    }
    let frac = (t / duration).clamp(0.0, 1.0) as f32;
    start_e + frac * (end_e - start_e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsilon_falls_linearly_then_stays_at_end_e() {
        assert_eq!(linear_schedule(1.0, 0.1, 100.0, 0.0), 1.0);
        assert!((linear_schedule(1.0, 0.1, 100.0, 50.0) - 0.55).abs() < 1e-6);
        assert!((linear_schedule(1.0, 0.1, 100.0, 100.0) - 0.1).abs() < 1e-6);
        assert!((linear_schedule(1.0, 0.1, 100.0, 1e9) - 0.1).abs() < 1e-6);
        assert_eq!(
            linear_schedule(1.0, 0.1, 0.0, 0.0),
            0.1,
            "zero duration is end_e"
        );
    }
}
