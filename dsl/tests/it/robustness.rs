//! Bad input never panics: random bytes, and random mutations of the shipped scenarios, go
//! through loading and formatting.

use proptest::prelude::*;
use safegpt_dsl::{format_source, load_str};

const SAMPLES: &[&str] = &[
    include_str!("../../../scenarios/paper.scn"),
    include_str!("../../../scenarios/downtown_nofly.scn"),
    include_str!("../../../scenarios/mixed_fleet.scn"),
    include_str!("../../../scenarios/fleet_sweep.scn"),
    include_str!("../../../scenarios/tight_battery.scn"),
];

fn exercise(text: &str) {
    // Imports resolve against a directory that does not exist, so they fail cleanly.
    let _ = load_str(
        "/nonexistent-dir/x.scn",
        text,
        &["fleet.size=3".to_string()],
    );
    if let Ok(f) = format_source(text) {
        assert_eq!(
            format_source(&f).ok().as_deref(),
            Some(f.as_str()),
            "fmt not idempotent on:\n{text}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn random_text_never_panics(s in "\\PC{0,200}") {
        exercise(&s);
    }

    #[test]
    fn mutated_scenarios_never_panic(
        which in 0..SAMPLES.len(),
        edits in prop::collection::vec((any::<prop::sample::Index>(), 0u8..3, "[ -~\n]{0,3}"), 1..6),
    ) {
        let mut text = SAMPLES[which].to_string();
        for (at, kind, ins) in edits {
            let mut cut = at.index(text.len().max(1));
            while !text.is_char_boundary(cut) { cut -= 1; }
            match kind {
                0 => text.insert_str(cut, &ins),
                1 => { let end = (cut + ins.len().max(1)).min(text.len()); if text.is_char_boundary(end) { text.replace_range(cut..end, ""); } }
                _ => { let end = (cut + 1).min(text.len()); if text.is_char_boundary(end) { text.replace_range(cut..end, &ins); } }
            }
        }
        exercise(&text);
    }
}

#[test]
fn set_overrides_are_checked() {
    let src = "param drones = 4\nworld { bounds = square(1 km) }\nfleet { size = drones\naircraft = small_quadrotor }\nchargers { power = 1 kW }\ncustomers { generate { count = 3 } }\nhorizon = 10 min\n";
    let ok = load_str(
        "t.scn",
        src,
        &["drones=7".into(), "seed=9".into(), "policy=safegpt".into()],
    )
    .unwrap();
    assert_eq!(
        (
            ok.scenario.fleet_size(),
            ok.scenario.seed,
            ok.scenario.policy.name.as_str()
        ),
        (7, 9, "safegpt")
    );
    let bad = load_str(
        "t.scn",
        src,
        &[
            "drones=7 kg".into(),
            "fleet.sise=3".into(),
            "horizon".into(),
        ],
    )
    .unwrap_err();
    assert_eq!(
        bad.codes(),
        vec!["scn::set::type", "scn::name::key", "scn::set::syntax"],
        "{}",
        bad.render_human()
    );
    assert!(bad.render_human().contains("<--set 2>"));
}

/// A file without a `policy` block flies `greedy`; `--set policy.KEY=...` edits that default
/// block instead of asking for a name, so a sweep over policies can take policy parameters
/// from the command line. A block written in the file still needs its name.
#[test]
fn set_inside_an_absent_policy_block_keeps_the_default_name() {
    let src = "world { bounds = square(1 km) }\nfleet { size = 2\naircraft = small_quadrotor }\nchargers { power = 1 kW }\ncustomers { generate { count = 3 } }\nhorizon = 10 min\n";
    let sets = ["policy.temperature=0.3".to_string()];
    let ok = load_str("t.scn", src, &sets).unwrap();
    assert_eq!(ok.scenario.policy.name, "greedy");
    assert_eq!(ok.scenario.policy.params["temperature"], 0.3);
    let then_named = load_str(
        "t.scn",
        src,
        &["policy.temperature=0.3".into(), "policy=safegpt".into()],
    )
    .unwrap();
    assert_eq!(then_named.scenario.policy.name, "safegpt");
    let written = format!("{src}policy {{ temperature = 0.3 }}\n");
    let bad = load_str("t.scn", &written, &[]).unwrap_err();
    assert_eq!(bad.codes(), vec!["scn::missing"], "{}", bad.render_human());
}
