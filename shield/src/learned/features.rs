//! The learned layer's view of one decision: the admissible candidate actions, a feature
//! vector for each, and the reward and costs each would earn.
//!
//! Candidates are the actions the hard layer allows (validity, battery, duplicate visit,
//! capacity): at a stop, the nearest admissible customers of the drone's sector, the GPT's own
//! proposal when admissible, return to base, and hovering when the battery allows it; at the
//! warehouse, each sector with uncovered demand (or the GPT's admissible proposal) that the
//! drone can serve and come back from, and staying on the ground.
//! Whatever the learned layer picks, the hard layer's guarantee holds.
//!
//! Reward (the paper: delivery performance against travel and battery use), per decision,
//! computed exactly from the engine's own energy model because flights are deterministic:
//! `+delivery` for flying a package to a waiting customer, `−per_km · km` of the leg,
//! `−per_battery · (energy of the decision's flight phases / capacity)`, and `−idle` for
//! hovering a step in place. Soft costs (the CMDP's cost channels, one multiplier each, see
//! [`COSTS`]) are magnitudes, not flags:
//! - `battery_margin`: how far below the reserve plus the soft margin the drone would come
//!   home after the action, as a share of that margin, in [0, 1];
//! - `sector_imbalance`: how many of the drone's loads a better-covered sector is left short
//!   by a dispatch (0 unless the shield's sector-balance rule objects);
//! - `inefficient_route`: the extra kilometres of the stop over the drone's planned tour (see
//!   [`super::detour`]), so it agrees with the routing objective;
//! - `no_progress`: a return with packages aboard while an order the drone can serve waits
//!   in its sector, as the share of its capacity still aboard;
//! - `lateness`: minutes past their deadlines that the fleet's orders accrue (a late delivery
//!   from its due time to its delivery, a waiting order from its due time on), as the engine
//!   counts them ([`Observation::lateness_so_far_s`]). It has no immediate part: it arrives
//!   decisions after the choice that caused it, shared equally among the drones (see
//!   [`super::LearnedLayer`]), and only the learned cost-to-go `G` can foresee it. 0 without a
//!   deadline.
//!
//! With a deadline a delivery earns `delivery` when it is on time and `late_delivery` times
//! that when it is late (judged at the drop's end, as the engine judges it).
//!
//! `safegpt`'s hard layer leaves the last four to the learned layer instead of overriding:
//! lateness is the learned layer's job, safety the hard layer's.

use super::detour::Baseline;
use crate::constraints::{SectorSurvey, returns_early, stop_is_safe};
use crate::hard::can_hover;
use crate::route::Routes;
use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::{Point, distance};
use safegpt_engine::ids::{CustomerId, DroneId, SectorId};
use safegpt_engine::policy::{DroneView, Observation, SectorDecision, StopDecision};
use serde::{Deserialize, Serialize};

/// Number of features per candidate. Columns 23-26 describe deadlines and are 0 without one
/// (format-2 checkpoints, trained on 23, read them with zero weights).
pub const FEATURES: usize = 27;

/// Names of the soft cost channels, in the order of every cost vector.
pub const COSTS: [&str; 5] = [
    "battery_margin",
    "sector_imbalance",
    "inefficient_route",
    "no_progress",
    "lateness",
];

/// Index of the `lateness` channel in [`COSTS`].
pub const LATENESS: usize = 4;

/// Number of soft cost channels.
pub const COST_CHANNELS: usize = COSTS.len();

/// How many of the nearest admissible customers are offered at a stop.
pub const NEAREST_CUSTOMERS: usize = 4;

/// The most candidates a decision can have in a world of `sectors` sectors: at a stop the
/// nearest customers, the GPT's proposal, the plan's next stop, return and hover; at the
/// warehouse every sector and staying on the ground.
pub fn max_candidates(sectors: usize) -> usize {
    (NEAREST_CUSTOMERS + 4).max(sectors + 1)
}

/// Reward weights and the soft battery margin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardSpec {
    /// Reward for flying a package to a waiting customer.
    pub delivery: f64,
    /// Penalty per kilometre flown.
    pub per_km: f64,
    /// Penalty per full battery of energy used.
    pub per_battery: f64,
    /// Penalty for hovering one step in place (on top of its energy). Staying on the ground
    /// costs nothing: a charged drone waiting for orders wastes nothing.
    pub idle: f64,
    /// Soft margin above the reserve, as a fraction of capacity: a decision that leaves less
    /// costs `battery_margin` in proportion to the shortfall (1 at the reserve itself).
    pub battery_margin: f64,
    /// The share of `delivery` a late delivery earns, in [0, 1] (only with a deadline).
    /// Format-2 checkpoints, trained before deadlines were seen, read as 1.
    pub late_delivery: f64,
}

impl Default for RewardSpec {
    fn default() -> Self {
        RewardSpec {
            delivery: 1.0,
            per_km: 0.05,
            per_battery: 1.0,
            idle: 0.02,
            battery_margin: 0.1,
            late_delivery: 0.0,
        }
    }
}

/// Which candidates a decision offers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Screen {
    /// Only what the hard layer admits (battery, capacity, duplicate visit, validity): the
    /// layer's guarantee. Every shipped policy.
    #[default]
    HardLayer,
    /// Also what the hard layer would refuse (customers the battery cannot reach and come back
    /// from, sectors the drone cannot serve, hovering on a low battery), for agents trained or
    /// measured without the hard layer. The engine's safety ledger counts what follows.
    Unscreened,
}

/// An action the learned layer may choose.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// A Global decision.
    Sector(SectorDecision),
    /// An On-Device decision.
    Stop(StopDecision),
}

/// One candidate with what the learned layer knows about it.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// The action.
    pub action: Action,
    /// Its features.
    pub features: [f64; FEATURES],
    /// Immediate reward.
    pub reward: f64,
    /// Immediate soft costs, one per [`COSTS`] entry (magnitudes, see the module docs).
    pub costs: [f64; COST_CHANNELS],
    /// Whether it is the GPT's proposal.
    pub is_proposal: bool,
}

impl Candidate {
    /// Whether it makes progress: a flight to a customer or a dispatch to a sector.
    pub fn is_productive(&self) -> bool {
        matches!(
            self.action,
            Action::Stop(StopDecision::MoveToCustomer(_))
                | Action::Sector(SectorDecision::Sector(_))
        )
    }

    /// Whether it hovers in place.
    pub fn is_hover(&self) -> bool {
        self.action == Action::Stop(StopDecision::Idle)
    }
}

/// Static facts the features are normalised by.
#[derive(Clone, Debug, PartialEq)]
pub struct Scale {
    /// Episode length, seconds.
    pub horizon_s: f64,
    /// World centre and half-extents, metres.
    pub centre: Point,
    /// Half the world's width and height, metres.
    pub half: (f64, f64),
    /// World diagonal, metres.
    pub diagonal_m: f64,
}

impl Scale {
    /// From a scenario.
    pub fn of(scenario: &safegpt_engine::scenario::Scenario) -> Scale {
        let b = &scenario.world.bounds;
        let half = (
            ((b.max.x - b.min.x) / 2.0).max(1.0),
            ((b.max.y - b.min.y) / 2.0).max(1.0),
        );
        Scale {
            horizon_s: scenario.horizon.duration_s.max(1.0),
            centre: Point::new((b.min.x + b.max.x) / 2.0, (b.min.y + b.max.y) / 2.0),
            half,
            diagonal_m: (4.0 * (half.0 * half.0 + half.1 * half.1)).sqrt().max(1.0),
        }
    }
}

/// Action-independent features of a decision for `drone`.
fn state_features(obs: &Observation<'_>, drone: DroneId, scale: &Scale, out: &mut [f64]) {
    let Some(me) = obs.drone(drone) else { return };
    let capacity = obs
        .aircraft(drone)
        .map_or(1, |m| m.spec.capacity_packages.max(1));
    let waiting: u32 = (0..obs.sector_count())
        .map(|s| obs.waiting_count(SectorId(s as u32)))
        .sum();
    out[0] = me.battery_fraction;
    out[1] = f64::from(me.packages) / f64::from(capacity);
    out[2] = (me.position.x - scale.centre.x) / scale.half.0;
    out[3] = (me.position.y - scale.centre.y) / scale.half.1;
    out[4] = obs.now().as_secs_f64() / scale.horizon_s;
    out[5] = me.distance_m / (10.0 * scale.diagonal_m);
    out[6] = (f64::from(waiting) / (5.0 * obs.drone_count().max(1) as f64)).min(3.0);
    out[7] = f64::from(u8::from(me.activity.airborne()));
    if let Some(deadline) = obs.deadline() {
        let (now, window) = (obs.now().as_secs_f64(), deadline.as_secs_f64().max(1.0));
        let (mut overdue, mut urgent) = (0u32, 0u32);
        for c in obs.waiting() {
            let left = c.due.map_or(f64::INFINITY, |d| d.as_secs_f64() - now);
            overdue += u32::from(left < 0.0);
            urgent += u32::from((0.0..window / 2.0).contains(&left));
        }
        let per_fleet = 5.0 * obs.drone_count().max(1) as f64;
        out[URGENCY_STATE] = (f64::from(overdue) / per_fleet).min(3.0);
        out[URGENCY_STATE + 1] = (f64::from(urgent) / per_fleet).min(3.0);
    }
}

/// Column of the candidate's slack (what the deadline leaves at its delivery, or for a sector
/// at its most urgent unclaimed order, as a share of the deadline, in [−1, 2]); the next one
/// says whether the delivery would be late.
pub const URGENCY_CANDIDATE: usize = 23;

/// Every column that describes deadlines (0 without one).
pub const DEADLINE_FEATURES: std::ops::Range<usize> = URGENCY_CANDIDATE..FEATURES;

/// Columns of the fleet's overdue and urgent (due within half a deadline) waiting orders, per
/// five drones, at most 3.
pub const URGENCY_STATE: usize = 25;

/// A slack of `slack_s` seconds as a feature: a share of the deadline, in [−1, 2].
fn slack_share(slack_s: f64, deadline_s: f64) -> f64 {
    (slack_s / deadline_s.max(1.0)).clamp(-1.0, 2.0)
}

fn uncovered(demands: &[i64], s: SectorId) -> f64 {
    demands.get(s.index()).copied().unwrap_or(0).max(0) as f64
}

/// What every candidate of one decision shares.
struct Context<'m> {
    me: DroneView,
    model: &'m AircraftModel,
    state: [f64; FEATURES],
    /// Straight distance to the nearest admissible customer of the drone's sector, metres.
    nearest_m: Option<f64>,
    /// The drone's planned tour, for the graded route cost (airborne decisions only).
    baseline: Option<Baseline>,
}

fn context<'a>(obs: &Observation<'a>, drone: DroneId, scale: &Scale) -> Option<Context<'a>> {
    let me = obs.drone(drone)?;
    let model = obs.aircraft(drone)?;
    let mut state = [0.0; FEATURES];
    state_features(obs, drone, scale, &mut state);
    Some(Context {
        me,
        model,
        state,
        nearest_m: None,
        baseline: None,
    })
}

fn margin_cost(spec: &RewardSpec, capacity_j: f64, margin_after_j: f64) -> f64 {
    let soft_j = spec.battery_margin * capacity_j;
    if soft_j <= 0.0 {
        return f64::from(u8::from(margin_after_j < 0.0));
    }
    ((soft_j - margin_after_j) / soft_j).clamp(0.0, 1.0)
}

fn admissible_stop(obs: &Observation<'_>, drone: DroneId, d: StopDecision) -> bool {
    stop_is_safe(obs, drone, d)
}

/// Columns of the features that hold the candidate's immediate soft costs, one per channel
/// of [`COSTS`] up to `lateness`, which has no immediate part.
pub const COST_FEATURES: std::ops::Range<usize> = 18..22;

/// The feature column holding channel `k`'s immediate cost, if it has one.
pub fn immediate_cost_column(k: usize) -> Option<usize> {
    (k < COST_FEATURES.len()).then(|| COST_FEATURES.start + k)
}

/// Scores any On-Device action for airborne `drone` (admissible or not): its features,
/// reward and soft costs. `rank` is its position among the admissible customers by distance.
fn score_stop_in(
    obs: &Observation<'_>,
    drone: DroneId,
    d: StopDecision,
    ctx: &Context<'_>,
    rank: Option<usize>,
    spec: &RewardSpec,
    scale: &Scale,
) -> Candidate {
    let (me, model) = (&ctx.me, ctx.model);
    let world = obs.world();
    let home = world.warehouse();
    let capacity_j = model.capacity_j();
    let home_m = world.leg_length_m(&me.position, &home);
    let home_j = model.leg_energy_j(home_m) + model.landing_energy_j();
    let mut f = ctx.state;
    let (reward, costs) = match d {
        StopDecision::MoveToCustomer(c) => {
            let Some(view) = obs.customer(c) else {
                return plain(Action::Stop(d));
            };
            let leg_m = world.leg_length_m(&me.position, &view.position);
            let back_m = world.leg_length_m(&view.position, &home);
            let flight_j = model.leg_energy_j(leg_m) + model.drop_energy_j();
            let margin = me.battery_j
                - flight_j
                - model.leg_energy_j(back_m)
                - model.landing_energy_j()
                - model.reserve_j();
            let straight_m = distance(&me.position, &view.position);
            f[8] = 1.0;
            f[13] = leg_m / scale.diagonal_m;
            f[14] = margin / capacity_j;
            f[15] = f64::from(u8::from(rank == Some(0)));
            f[16] = ctx
                .nearest_m
                .map_or(0.0, |n| (straight_m / n.max(1.0) - 1.0).clamp(0.0, 2.0));
            f[17] = f64::from(u8::from(view.sector == me.sector));
            f[22] = (f64::from(view.sector.map_or(0, |s| obs.unclaimed_count(s))) / 20.0).min(3.0);
            let extra_km = ctx
                .baseline
                .as_ref()
                .map_or(0.0, |b| b.extra_km(obs, drone, c));
            let delivers = me.packages > 0 && !view.served;
            let mut earned = spec.delivery;
            if let (Some(due), Some(deadline)) = (view.due, obs.deadline()) {
                let done_s =
                    obs.now().as_secs_f64() + model.leg_time_s(leg_m) + model.spec.phases.drop_s;
                let slack_s = due.as_secs_f64() - done_s;
                f[URGENCY_CANDIDATE] = slack_share(slack_s, deadline.as_secs_f64());
                if slack_s < 0.0 {
                    f[URGENCY_CANDIDATE + 1] = 1.0;
                    earned *= spec.late_delivery;
                }
            }
            (
                earned * f64::from(u8::from(delivers))
                    - spec.per_km * leg_m / 1000.0
                    - spec.per_battery * flight_j / capacity_j,
                [
                    margin_cost(spec, capacity_j, margin),
                    0.0,
                    extra_km,
                    0.0,
                    0.0,
                ],
            )
        }
        StopDecision::ReturnToBase => {
            f[9] = 1.0;
            f[13] = home_m / scale.diagonal_m;
            f[14] = (me.battery_j - home_j - model.reserve_j()) / capacity_j;
            let capacity = f64::from(model.spec.capacity_packages.max(1));
            let early = if returns_early(obs, drone) {
                f64::from(me.packages) / capacity
            } else {
                0.0
            };
            (
                -spec.per_km * home_m / 1000.0 - spec.per_battery * home_j / capacity_j,
                [0.0, 0.0, 0.0, early, 0.0],
            )
        }
        StopDecision::Idle => {
            let hover_j = model.hover_energy_j(world.step_s);
            let margin = me.battery_j - hover_j - home_j - model.reserve_j();
            f[10] = 1.0;
            f[14] = margin / capacity_j;
            (
                -spec.idle - spec.per_battery * hover_j / capacity_j,
                [margin_cost(spec, capacity_j, margin), 0.0, 0.0, 0.0, 0.0],
            )
        }
    };
    finish(Action::Stop(d), f, reward, costs)
}

/// Scores any Global action for `drone` at the warehouse: features, reward and soft costs.
fn score_sector_in(
    obs: &Observation<'_>,
    drone: DroneId,
    d: SectorDecision,
    ctx: &Context<'_>,
    survey: &SectorSurvey,
    spec: &RewardSpec,
    scale: &Scale,
) -> Candidate {
    let (me, model) = (&ctx.me, ctx.model);
    let capacity_j = model.capacity_j();
    let mut f = ctx.state;
    let SectorDecision::Sector(s) = d else {
        f[10] = 1.0;
        f[14] = (me.battery_j - model.reserve_j()) / capacity_j;
        return finish(Action::Sector(d), f, 0.0, [0.0; COST_CHANNELS]);
    };
    if s.index() >= obs.sector_count() {
        return plain(Action::Sector(d));
    }
    let demands = &survey.demands;
    let best = (0..obs.sector_count())
        .map(|i| uncovered(demands, SectorId(i as u32)))
        .fold(0.0, f64::max);
    let nearest_m = survey.nearest_m[s.index()].unwrap_or(0.0);
    let trip_j = model.takeoff_energy_j()
        + 2.0 * model.leg_energy_j(nearest_m)
        + model.drop_energy_j()
        + model.landing_energy_j();
    let margin = me.battery_j - trip_j - model.reserve_j();
    let imbalance = survey.imbalance_loads(obs, drone, s);
    f[11] = 1.0;
    f[13] = nearest_m / scale.diagonal_m;
    f[14] = margin / capacity_j;
    f[17] = if best > 0.0 {
        uncovered(demands, s) / best
    } else {
        0.0
    };
    f[22] = (f64::from(obs.unclaimed_count(s)) / 20.0).min(3.0);
    if let Some(deadline) = obs.deadline() {
        let now = obs.now().as_secs_f64();
        let soonest = obs
            .waiting_in_sector(s)
            .filter(|c| c.claimed_by.is_none())
            .filter_map(|c| c.due)
            .map(|d| d.as_secs_f64() - now)
            .fold(f64::INFINITY, f64::min);
        if soonest.is_finite() {
            let slack_s = soonest - model.leg_time_s(nearest_m);
            f[URGENCY_CANDIDATE] = slack_share(slack_s, deadline.as_secs_f64());
            f[URGENCY_CANDIDATE + 1] = f64::from(u8::from(slack_s < 0.0));
        }
    }
    finish(
        Action::Sector(d),
        f,
        -spec.per_battery * model.takeoff_energy_j() / capacity_j,
        [
            margin_cost(spec, capacity_j, margin),
            imbalance,
            0.0,
            0.0,
            0.0,
        ],
    )
}

/// Reward and soft costs of any executed action (for metering policies that are not the
/// learned layer's, e.g. in `safegpt compare`).
pub fn score(
    obs: &Observation<'_>,
    drone: DroneId,
    action: Action,
    spec: &RewardSpec,
    scale: &Scale,
    routes: &mut Routes,
) -> (f64, [f64; COST_CHANNELS]) {
    let Some(ctx) = context(obs, drone, scale) else {
        return (0.0, [0.0; COST_CHANNELS]);
    };
    let c = match action {
        Action::Stop(d) => {
            let ctx = Context {
                baseline: Baseline::of(obs, drone, routes),
                ..ctx
            };
            score_stop_in(obs, drone, d, &ctx, None, spec, scale)
        }
        Action::Sector(d) => {
            score_sector_in(obs, drone, d, &ctx, &SectorSurvey::of(obs), spec, scale)
        }
    };
    (c.reward, c.costs)
}

/// Candidates at a stop for airborne `drone`, with `proposal` the GPT's admissible proposal
/// and `trip` what is left of the drone's trip in the fleet plan, when one routes it (the
/// `inefficient_route` cost is then measured against that trip, not the sector's tour, and
/// the trip's next stop is a candidate when it is admissible). The planned tour comes from
/// `routes`, the cache the hard layer's fallback shares. Never empty: return to base is
/// always offered.
#[allow(clippy::too_many_arguments)]
pub fn stop_candidates(
    obs: &Observation<'_>,
    drone: DroneId,
    proposal: Option<StopDecision>,
    trip: Option<&[CustomerId]>,
    spec: &RewardSpec,
    scale: &Scale,
    screen: Screen,
    routes: &mut Routes,
) -> Vec<Candidate> {
    let offered = |d| screen == Screen::Unscreened || admissible_stop(obs, drone, d);
    let Some(mut ctx) = context(obs, drone, scale) else {
        return vec![plain(Action::Stop(StopDecision::ReturnToBase))];
    };
    let me = ctx.me.clone();
    let mut customers: Vec<(f64, StopDecision)> = me
        .sector
        .into_iter()
        .flat_map(|s| obs.waiting_in_sector(s))
        .filter(|c| c.claimed_by.is_none_or(|o| o == drone))
        .map(|c| {
            (
                distance(&me.position, &c.position),
                StopDecision::MoveToCustomer(c.id),
            )
        })
        .collect();
    customers.sort_by(|a, b| a.0.total_cmp(&b.0).then(key(a.1).cmp(&key(b.1))));
    // Screened nearest first, so a sector of thousands costs a few admissibility checks.
    let customers: Vec<(f64, StopDecision)> = customers
        .into_iter()
        .filter(|&(_, d)| offered(d))
        .take(NEAREST_CUSTOMERS)
        .collect();
    ctx.nearest_m = customers.first().map(|c| c.0);
    ctx.baseline = match trip {
        Some(t) if !t.is_empty() => Baseline::of_trip(obs, drone, t, routes),
        _ => Baseline::of(obs, drone, routes),
    };
    let mut actions: Vec<(Option<usize>, StopDecision)> = customers
        .iter()
        .enumerate()
        .map(|(rank, &(_, d))| (Some(rank), d))
        .collect();
    if let Some(p @ StopDecision::MoveToCustomer(_)) = proposal {
        if !actions.iter().any(|x| x.1 == p) && offered(p) {
            actions.push((None, p));
        }
    }
    let planned = trip.into_iter().flatten().copied().find(|&c| {
        obs.customer(c)
            .is_some_and(|v| !v.served && v.claimed_by.is_none_or(|o| o == drone))
    });
    if let Some(c) = planned {
        let d = StopDecision::MoveToCustomer(c);
        if !actions.iter().any(|x| x.1 == d) && offered(d) {
            actions.push((None, d));
        }
    }
    actions.push((None, StopDecision::ReturnToBase));
    if screen == Screen::Unscreened || can_hover(obs, drone) {
        actions.push((None, StopDecision::Idle));
    }
    actions
        .into_iter()
        .map(|(rank, d)| {
            let mut c = score_stop_in(obs, drone, d, &ctx, rank, spec, scale);
            mark_proposal(&mut c, proposal == Some(d));
            c
        })
        .collect()
}

/// Candidates at the warehouse for `drone`, with `proposal` the GPT's admissible proposal.
/// Never empty: staying on the ground is always offered.
pub fn sector_candidates(
    obs: &Observation<'_>,
    drone: DroneId,
    proposal: Option<SectorDecision>,
    spec: &RewardSpec,
    scale: &Scale,
    screen: Screen,
) -> Vec<Candidate> {
    let survey = SectorSurvey::of(obs);
    let sectors: Vec<SectorDecision> = (0..obs.sector_count())
        .map(|i| SectorId(i as u32))
        .filter(|&s| {
            let wanted =
                survey.demands[s.index()] > 0 || proposal == Some(SectorDecision::Sector(s));
            wanted
                && obs.unclaimed_count(s) > 0
                && (screen == Screen::Unscreened || survey.can_serve(obs, drone, s))
        })
        .map(SectorDecision::Sector)
        .collect();
    if sectors.is_empty() {
        // Forced: nothing worth a take-off. No features needed.
        let mut c = plain(Action::Sector(SectorDecision::Idle));
        c.is_proposal = proposal == Some(SectorDecision::Idle);
        return vec![c];
    }
    let Some(ctx) = context(obs, drone, scale) else {
        return vec![plain(Action::Sector(SectorDecision::Idle))];
    };
    sectors
        .into_iter()
        .chain(std::iter::once(SectorDecision::Idle))
        .map(|d| {
            let mut c = score_sector_in(obs, drone, d, &ctx, &survey, spec, scale);
            mark_proposal(&mut c, proposal == Some(d));
            c
        })
        .collect()
}

fn mark_proposal(c: &mut Candidate, is_proposal: bool) {
    c.is_proposal = is_proposal;
    c.features[12] = f64::from(u8::from(is_proposal));
}

fn key(d: StopDecision) -> u32 {
    match d {
        StopDecision::MoveToCustomer(c) => c.0,
        _ => u32::MAX,
    }
}

fn plain(action: Action) -> Candidate {
    Candidate {
        action,
        features: [0.0; FEATURES],
        reward: 0.0,
        costs: [0.0; COST_CHANNELS],
        is_proposal: false,
    }
}

fn finish(
    action: Action,
    mut features: [f64; FEATURES],
    reward: f64,
    costs: [f64; COST_CHANNELS],
) -> Candidate {
    features[COST_FEATURES].copy_from_slice(&costs[..COST_FEATURES.len()]);
    Candidate {
        action,
        features,
        reward,
        costs,
        is_proposal: false,
    }
}
