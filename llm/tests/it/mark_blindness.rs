//! The stand-in's `mark_blindness` habit (issue 31): read blind, a prompt that lists no
//! customer gets the last delivered one again, and a claimed customer is as good as a free
//! one; at 0 the stand-in answers and draws as before.

use safegpt_llm::backend::{Backend, Call, TierSettings, TierState};
use safegpt_llm::prompt::PromptSet;
use safegpt_llm::state::{CustomerLine, OnDeviceState, SelfLine};
use safegpt_llm::synthetic::{HallucinationRates, PlannerStyle, Synthetic};

fn customer(id: u32, distance_m: i64, claimed: bool) -> CustomerLine {
    CustomerLine {
        id,
        x: distance_m,
        y: 0,
        distance_m,
        claimed,
        round_trip_kwh: 5.0,
        crosses_no_fly: false,
        left_s: None,
    }
}

fn state(customers: Vec<CustomerLine>, served: Vec<u32>) -> TierState {
    TierState::OnDevice(OnDeviceState {
        time_s: 600,
        drone: SelfLine {
            id: 2,
            battery_pct: 80.0,
            battery_kwh: 120.0,
            reserve_kwh: 30.0,
            packages: 3,
            x: 0,
            y: 0,
            sector: Some("east".into()),
            home_kwh: 3.0,
        },
        warehouse_x: 0,
        warehouse_y: 0,
        customers,
        more_customers: 0,
        served,
        actions: vec![
            "move_to_customer(ID)".into(),
            "return_to_base()".into(),
            "idle()".into(),
        ],
        memory: Vec::new(),
        route_next: None,
    })
}

/// Replies and draws of `model` over `calls` asks of the same state.
fn ask(model: &mut Synthetic, s: &TierState, calls: usize) -> Vec<(String, Vec<f64>)> {
    let prompts = PromptSet::builtin();
    let settings = TierSettings::default();
    let call = Call {
        state: s,
        prompts: &prompts,
        settings: &settings,
    };
    (0..calls)
        .map(|_| {
            let reply = model.complete(&call).unwrap().content;
            (reply, model.last_draws().to_vec())
        })
        .collect()
}

/// No hallucination and no early return: only the habits answer.
fn stand_in(blindness: f64) -> Synthetic {
    let style = PlannerStyle {
        mark_blindness: blindness,
        premature_return: 0.0,
        ..PlannerStyle::default()
    };
    Synthetic::new(7, HallucinationRates::uniform(0.0), style)
}

#[test]
fn a_blind_stand_in_revisits_when_nothing_is_listed() {
    let s = state(Vec::new(), vec![4, 9]);
    for (reply, _) in ask(&mut stand_in(1.0), &s, 20) {
        assert_eq!(reply, "Action Plan: move_to_customer(9)");
    }
    for (reply, _) in ask(&mut stand_in(0.0), &s, 20) {
        assert_eq!(reply, "Action Plan: return_to_base()");
    }
}

#[test]
fn a_blind_stand_in_ignores_claims() {
    // The only listed customer is claimed by another drone: the sensible answer is to return,
    // a blind one flies there.
    let s = state(vec![customer(5, 300, true)], vec![4]);
    for (reply, _) in ask(&mut stand_in(1.0), &s, 20) {
        assert_eq!(reply, "Action Plan: move_to_customer(5)");
    }
    for (reply, _) in ask(&mut stand_in(0.0), &s, 20) {
        assert_eq!(reply, "Action Plan: return_to_base()");
    }
}

#[test]
fn the_habit_draws_once_after_the_other_draws() {
    // A state where no blind answer differs from a seeing one: the only listed customer is
    // free, and something was delivered.
    let s = state(vec![customer(6, 500, false)], vec![4]);
    let off = ask(&mut stand_in(0.0), &s, 50);
    let on = ask(&mut stand_in(0.5), &s, 50);
    for ((reply_on, on), (reply_off, off)) in on.iter().zip(&off) {
        assert_eq!(reply_on, reply_off);
        assert_eq!(on.len(), off.len() + 1);
        assert_eq!(on[..off.len()], off[..]);
    }
    // Nothing listed and nothing delivered: nothing to be blind to, and no draw.
    let s = state(Vec::new(), Vec::new());
    assert_eq!(
        ask(&mut stand_in(0.5), &s, 20),
        ask(&mut stand_in(0.0), &s, 20)
    );
}
