//! The learned override's rules on hand-made `Q_c` matrices (candidates × channels): what each
//! one compares, in which units, and where it sends an overridden decision.

use ndarray::{Array2, array};
use safegpt_shield::learned::agent::{AgentConfig, OverrideRule, acceptable, with_override};

fn config() -> AgentConfig {
    AgentConfig {
        override_threshold: 0.15,
        channel_thresholds: [0.15, 0.15, 0.5, 0.15, 2.0],
        ..AgentConfig::default()
    }
}

/// Candidate 0: 0.3 km of extra route, nothing else. Candidate 1: 0.1 of battery margin and
/// 1.5 minutes of lateness. Candidate 2: the cheapest productive one. All productive.
fn qc() -> Array2<f64> {
    array![
        [0.0, 0.0, 0.3, 0.0, 0.0],
        [0.1, 0.0, 0.0, 0.0, 1.5],
        [0.0, 0.0, 0.0, 0.0, 0.0],
    ]
}

fn over(rule: OverrideRule, lambdas: &[f64]) -> Vec<bool> {
    rule.margins(qc().view(), &[true; 3], &config(), lambdas)
        .iter()
        .map(|m| *m > 0.0)
        .collect()
}

#[test]
fn excess_sums_mixed_units_against_one_threshold() {
    assert_eq!(over(OverrideRule::Excess, &[0.0; 5]), [true, true, false]);
    assert_eq!(over(OverrideRule::Absolute, &[0.0; 5]), [true, true, false]);
}

#[test]
fn per_channel_compares_each_channel_in_its_own_unit() {
    // 0.3 km is within the route's 0.5 km, 1.5 min within lateness's 2 min, but 0.1 of
    // battery margin is within 0.15 too: nothing fires.
    assert_eq!(
        over(OverrideRule::PerChannel, &[0.0; 5]),
        [false, false, false]
    );
    let mut strict = config();
    strict.channel_thresholds[4] = 1.0;
    let fired = OverrideRule::PerChannel.margins(qc().view(), &[true; 3], &strict, &[0.0; 5]);
    assert!(fired[1] > 0.0 && fired[0] <= 0.0, "{fired:?}");
}

#[test]
fn lambda_weighted_ignores_channels_within_their_budgets() {
    assert_eq!(
        over(OverrideRule::LambdaWeighted, &[0.0; 5]),
        [false, false, false]
    );
    // λ on lateness only: candidate 1 is (10 · 1.5) / 11 ≈ 1.36 above the floor.
    assert_eq!(
        over(OverrideRule::LambdaWeighted, &[0.0, 0.0, 0.0, 0.0, 10.0]),
        [false, true, false]
    );
}

#[test]
fn an_overridden_choice_goes_to_the_likeliest_acceptable_candidate() {
    let margins = OverrideRule::Excess.margins(qc().view(), &[true; 3], &config(), &[0.0; 5]);
    let totals: Vec<f64> = qc().rows().into_iter().map(|r| r.sum()).collect();
    let p = with_override(&[0.5, 0.3, 0.2], &margins, &totals, &[true; 3]);
    assert_eq!(p, vec![0.0, 0.0, 1.0]);
}

/// When every productive candidate is over the limit, the least-over one stays acceptable:
/// the override does not send the drone to wait. Broken on purpose (no rescue), the waiting
/// candidate takes the mass.
#[test]
fn the_override_never_leaves_only_waiting() {
    // Two customers, each over on a different channel; hovering is over on none.
    let qc = array![
        [0.0, 0.0, 0.8, 0.0, 0.0],
        [0.4, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0],
    ];
    let productive = [true, true, false];
    let margins = OverrideRule::PerChannel.margins(qc.view(), &productive, &config(), &[0.0; 5]);
    assert!(
        margins[0] > 0.0 && margins[1] > 0.0 && margins[2] <= 0.0,
        "{margins:?}"
    );
    let totals: Vec<f64> = qc.rows().into_iter().map(|r| r.sum()).collect();
    let ok = acceptable(&margins, &totals, &productive);
    assert_eq!(
        ok,
        vec![false, true, true],
        "the least-over customer is rescued"
    );
    let p = with_override(&[0.5, 0.25, 0.25], &margins, &totals, &productive);
    assert_eq!(p, vec![0.0, 0.75, 0.25]);
}

#[test]
fn rules_have_names() {
    for (name, rule) in OverrideRule::ALL {
        assert_eq!(OverrideRule::parse(name), Ok(rule));
    }
    assert!(
        OverrideRule::parse("sum")
            .unwrap_err()
            .contains("per_channel")
    );
}
