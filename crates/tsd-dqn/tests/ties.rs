//! Ties between Q-values go to the lowest action index, masked or not (the rule of `argmax`,
//! numpy's `argmax`, `Policy.act` in Python and the ONNX model's documentation).

use tsd_dqn::{GreedyPolicy, QNetwork};
use tsd_sim::Policy;

/// A one-layer network whose Q-values are `bias` whatever the observation (zero weights).
fn constant_q(bias: &[f32]) -> GreedyPolicy {
    let obs_dim = 3;
    let mut params = vec![0.0; obs_dim * bias.len()];
    params.extend_from_slice(bias);
    GreedyPolicy::new(QNetwork::from_params(&[obs_dim, bias.len()], params).unwrap())
}

#[test]
fn act_masked_breaks_exact_ties_toward_the_lowest_allowed_index() {
    let obs = [0.3, -1.0, 2.0];
    let mut p = constant_q(&[1.0, 3.0, 3.0, 2.0, 3.0]);
    assert_eq!(p.act(&obs), 1, "argmax takes the first of equal values");
    assert_eq!(
        p.act_masked(&obs, &[true; 5]),
        1,
        "nothing masked: the same as act"
    );
    assert_eq!(p.act_masked(&obs, &[true, false, true, true, true]), 2);
    assert_eq!(p.act_masked(&obs, &[true, false, false, true, true]), 4);
    assert_eq!(p.act_masked(&obs, &[true, false, false, true, false]), 3);
    let mut flat = constant_q(&[0.5; 5]);
    assert_eq!(flat.act_masked(&obs, &[false, true, true, true, true]), 1);
    assert_eq!(flat.act_masked(&obs, &[true; 5]), 0);
}

#[test]
fn act_masked_never_picks_nan_and_falls_back_when_nothing_is_allowed() {
    let obs = [0.0; 3];
    let mut p = constant_q(&[f32::NAN, 1.0, 1.0, f32::NAN, 0.0]);
    assert_eq!(p.act_masked(&obs, &[true; 5]), 1);
    assert_eq!(p.act_masked(&obs, &[true, false, false, true, true]), 4);
    assert_eq!(
        p.act_masked(&obs, &[true, false, false, true, false]),
        0,
        "all allowed values NaN: the first allowed action"
    );
    assert_eq!(p.act_masked(&obs, &[false; 5]), p.act(&obs));
}
