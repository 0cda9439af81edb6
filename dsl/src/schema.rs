//! The documented tables of what each block may hold.
//!
//! The lowering checks a block's statements against its [`BlockDoc`] (through
//! `lower::Fields`), so the list of accepted names and their documentation are one table: a
//! key cannot be added to the language without an entry here, and the tests fail when an
//! entry's meaning is empty. The language server shows the same entries on hover and offers
//! them as completions.
//!
//! The `policy` block is open: apart from `name`, its keys are the policies' parameters,
//! checked by the layer that owns the policies ([`safegpt_engine::scenario::PolicyCatalog`]).

use crate::units::{self, Dim};

/// How a name is written inside its block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    /// `key = value`.
    Key,
    /// `kind [label] { ... }`: a nested block, documented by its own [`BlockDoc`].
    Block,
    /// `kind label = value`: a labelled definition.
    Definition,
}

impl Form {
    /// How the form is written, for hover text (`name = value`, `name { ... }`).
    pub fn template(self, name: &str) -> String {
        match self {
            Form::Key => format!("{name} = value"),
            Form::Block => format!("{name} {{ ... }}"),
            Form::Definition => format!("{name} NAME = value"),
        }
    }
}

/// One name a block accepts, with what it means.
#[derive(Clone, Copy, Debug)]
pub struct KeyDoc {
    /// The name as written.
    pub name: &'static str,
    /// Key, nested block or definition.
    pub form: Form,
    /// What it sets, in a sentence or two.
    pub meaning: &'static str,
    /// The dimension of its quantity, if it takes one (the units come from
    /// [`units::UNITS`]).
    pub dim: Option<Dim>,
    /// What values it takes and which are valid (`""` for a nested block).
    pub range: &'static str,
    /// Its value when it is left out (`""`: required, or no default).
    pub default: &'static str,
}

/// A block kind and the names it accepts.
#[derive(Clone, Copy, Debug)]
pub struct BlockDoc {
    /// The block's kind as written (`world`); `""` for the top level of a file.
    pub kind: &'static str,
    /// What the block describes.
    pub meaning: &'static str,
    /// The names it accepts, in the order the documentation lists them.
    pub entries: &'static [KeyDoc],
    /// Whether it also takes names not listed here (the policy's parameters).
    pub open: bool,
}

impl BlockDoc {
    /// The entry for `name` written in `form`.
    pub fn entry(&self, name: &str, form: Form) -> Option<&'static KeyDoc> {
        self.entries
            .iter()
            .find(|e| e.form == form && e.name == name)
    }

    /// The entry for `name` in any form.
    pub fn any(&self, name: &str) -> Option<&'static KeyDoc> {
        self.entries.iter().find(|e| e.name == name)
    }

    /// Whether `name` is accepted in `form`.
    pub fn accepts(&self, name: &str, form: Form) -> bool {
        self.entry(name, form).is_some()
    }

    /// The names accepted in `form`, in table order.
    pub fn names(&self, form: Form) -> impl Iterator<Item = &'static str> + '_ {
        self.entries
            .iter()
            .filter(move |e| e.form == form)
            .map(|e| e.name)
    }

    /// The block a nested block of kind `kind` is read with, when this block accepts it.
    pub fn child(&self, kind: &str) -> Option<&'static BlockDoc> {
        self.accepts(kind, Form::Block)
            .then(|| nested(self.kind, kind))
            .flatten()
    }
}

const fn key(
    name: &'static str,
    meaning: &'static str,
    dim: Option<Dim>,
    range: &'static str,
    default: &'static str,
) -> KeyDoc {
    KeyDoc {
        name,
        form: Form::Key,
        meaning,
        dim,
        range,
        default,
    }
}

const fn block(name: &'static str, meaning: &'static str, default: &'static str) -> KeyDoc {
    KeyDoc {
        name,
        form: Form::Block,
        meaning,
        dim: None,
        range: "",
        default,
    }
}

const fn def(name: &'static str, meaning: &'static str, range: &'static str) -> KeyDoc {
    KeyDoc {
        name,
        form: Form::Definition,
        meaning,
        dim: None,
        range,
        default: "",
    }
}

/// The top level of a file.
pub const TOP: BlockDoc = BlockDoc {
    kind: "",
    meaning: "A scenario file: one experiment's world, aircraft, fleet, chargers, customers, horizon, seed, policy and outputs.",
    entries: &[
        key(
            "name",
            "The scenario's name, shown in reports and used for output folders.",
            None,
            "a string",
            "the file name without `.scn`",
        ),
        key(
            "seed",
            "The root seed from which every random stream of an episode is derived (customers, the synthetic model, training).",
            None,
            "a whole number >= 0",
            "1",
        ),
        key(
            "horizon",
            "How long an episode may last and the length of one decision step.",
            Some(units::TIME),
            "`N steps of T`, `D in steps of T`, or a duration `D` (steps of 10 s); durations > 0",
            "required",
        ),
        key(
            "end",
            "When an episode stops once every customer is served: at the last delivery, or when every drone in service has landed. The horizon stops it in any case.",
            None,
            "`last_delivery` or `all_home`",
            "`last_delivery`",
        ),
        key(
            "cadence",
            "When drones in flight are asked for a decision: only at events (a chosen leg is flown to its end), or also at every step boundary.",
            None,
            "`at_events` or `every_step`",
            "`at_events`",
        ),
        block(
            "world",
            "The geometry: bounds, warehouse, sectors and no-fly zones.",
            "required",
        ),
        block(
            "aircraft",
            "An aircraft type, named by its label and built from a preset with overrides; several are allowed.",
            "the presets, by name",
        ),
        block(
            "fleet",
            "The drones: one group of `size` aircraft, or several `group` blocks.",
            "required",
        ),
        block(
            "chargers",
            "The charging pads at the warehouse.",
            "required",
        ),
        block(
            "customers",
            "Who receives a package, where and when: listed, labelled and generated customers.",
            "required",
        ),
        block(
            "policy",
            "Which registered policy flies the fleet, and its parameters.",
            "`name = greedy`",
        ),
        block(
            "outputs",
            "What `safegpt run` writes and where.",
            "no trace, `[json]`",
        ),
    ],
    open: false,
};

/// `world { }`.
pub const WORLD: BlockDoc = BlockDoc {
    kind: "world",
    meaning: "The geometry of the delivery area: its bounds, the warehouse, the sectors drones are assigned to, and the zones they may not enter.",
    entries: &[
        key(
            "bounds",
            "The rectangle customers live in.",
            Some(units::LENGTH),
            "`square(side)`, `rect(width, height)` (both centred on the origin) or `box((x_min, y_min), (x_max, y_max))`; sides > 0",
            "required",
        ),
        key(
            "warehouse",
            "Where drones take off, land and charge.",
            Some(units::LENGTH),
            "a point `(x, y)` inside the bounds and outside every no-fly zone",
            "`(0 m, 0 m)`",
        ),
        def(
            "sector",
            "A named region of the world; a customer belongs to the first sector containing it. Without sectors the world has the four compass sectors around the warehouse.",
            "`compass(east|north|west|south)` or `polygon(p1, p2, p3, ...)`",
        ),
        def(
            "no_fly",
            "A named zone no drone may fly through; legs are routed around it.",
            "`circle(centre, radius)` or `polygon(p1, p2, p3, ...)`",
        ),
        key(
            "origin",
            "The geographic point the local metric plane is centred on: with it, `latlon(lat, lon)` may be written wherever a point is, and GeoJSON files may be imported. Projected azimuthally equidistant on WGS84 (docs/scn.md, Geography).",
            None,
            "`latlon(lat, lon)` in degrees, latitude in [-90, 90], longitude in [-180, 180]",
            "none (metre coordinates only)",
        ),
        def(
            "geojson",
            "Sectors, no-fly zones, the warehouse, charging pads and customers imported from a GeoJSON file (Polygon, MultiPolygon, Point features, named by a property); needs `origin`.",
            "`file(\"path.geojson\", kind = no_fly|sector|warehouse|charger|customer, kind_key = \"kind\", name_key = \"name\")`, the path relative to the scenario",
        ),
    ],
    open: false,
};

/// `aircraft NAME { }`.
pub const AIRCRAFT: BlockDoc = BlockDoc {
    kind: "aircraft",
    meaning: "An aircraft type: a preset whose parameters may be overridden. Fleets refer to it by its label.",
    entries: &[
        key(
            "preset",
            "The parameter set the aircraft starts from.",
            None,
            "`paper_table`, `derived` or `small_quadrotor`",
            "required",
        ),
        key(
            "cruise_speed",
            "Horizontal speed between stops.",
            Some(units::SPEED),
            "> 0",
            "the preset's",
        ),
        key(
            "capacity",
            "Packages carried per trip.",
            None,
            "a whole number >= 1",
            "the preset's",
        ),
        block(
            "battery",
            "The battery: capacity, initial charge, reserve and charge per visit.",
            "the preset's",
        ),
        block(
            "phases",
            "How long the hover phases of take-off, landing and a drop last.",
            "the preset's",
        ),
        block(
            "rotor",
            "The rotor-craft power model's parameters (Zeng et al.).",
            "the preset's",
        ),
    ],
    open: false,
};

/// `battery { }` inside an aircraft.
pub const BATTERY: BlockDoc = BlockDoc {
    kind: "battery",
    meaning: "The aircraft's battery.",
    entries: &[
        key(
            "capacity",
            "Usable energy of a full battery.",
            Some(units::ENERGY),
            "> 0",
            "the preset's",
        ),
        key(
            "initial",
            "Charge at the start of an episode, as a share of the capacity.",
            Some(units::FRACTION),
            "in (0 %, 100 %]",
            "the preset's",
        ),
        key(
            "reserve",
            "Share of the capacity a drone must keep on landing; flying below it is unsafe.",
            Some(units::FRACTION),
            "in [0 %, 100 %)",
            "the preset's",
        ),
        key(
            "charge_cap",
            "Most energy one visit to a charger adds.",
            Some(units::ENERGY),
            "> 0",
            "the preset's",
        ),
    ],
    open: false,
};

/// `phases { }` inside an aircraft.
pub const PHASES: BlockDoc = BlockDoc {
    kind: "phases",
    meaning: "Durations of the hover phases around a trip.",
    entries: &[
        key(
            "takeoff",
            "Hover time of a take-off.",
            Some(units::TIME),
            ">= 0",
            "the preset's",
        ),
        key(
            "landing",
            "Hover time of a landing.",
            Some(units::TIME),
            ">= 0",
            "the preset's",
        ),
        key(
            "drop",
            "Hover time of one package drop.",
            Some(units::TIME),
            ">= 0",
            "the preset's",
        ),
    ],
    open: false,
};

/// `rotor { }` inside an aircraft; its keys are those of the lowering's rotor table plus
/// `mass` (a test holds them together).
pub const ROTOR: BlockDoc = BlockDoc {
    kind: "rotor",
    meaning: "Parameters of the rotary-wing power model that gives hover and cruise power.",
    entries: &[
        key(
            "weight",
            "Weight of the loaded aircraft (a force).",
            Some(units::FORCE),
            "> 0",
            "the preset's",
        ),
        key(
            "mass",
            "Mass of the loaded aircraft; read as a weight of mass times 9.80665 m/s².",
            Some(units::MASS),
            "> 0",
            "the preset's",
        ),
        key(
            "air_density",
            "Density of the air.",
            Some(units::DENSITY),
            "> 0",
            "the preset's",
        ),
        key(
            "disc_area",
            "Area swept by the rotor.",
            Some(units::AREA),
            "> 0",
            "the preset's",
        ),
        key(
            "solidity",
            "Rotor solidity: blade area over disc area.",
            None,
            "a number >= 0",
            "the preset's",
        ),
        key(
            "blade_angular_velocity",
            "How fast the blades turn.",
            Some(units::ANGULAR_VELOCITY),
            "> 0",
            "the preset's",
        ),
        key(
            "rotor_radius",
            "Radius of the rotor.",
            Some(units::LENGTH),
            "> 0",
            "the preset's",
        ),
        key(
            "tip_speed",
            "Speed of a blade tip.",
            Some(units::SPEED),
            "> 0",
            "the preset's",
        ),
        key(
            "induced_velocity_hover",
            "Mean induced velocity of the rotor in hover.",
            Some(units::SPEED),
            "> 0",
            "the preset's",
        ),
        key(
            "fuselage_drag_ratio",
            "Fuselage drag ratio of the power model.",
            None,
            "a number >= 0",
            "the preset's",
        ),
        key(
            "profile_drag_coefficient",
            "Profile drag coefficient of the blades.",
            None,
            "a number >= 0",
            "the preset's",
        ),
        key(
            "induced_power_correction",
            "Correction factor of the induced power.",
            None,
            "a number >= 0",
            "the preset's",
        ),
    ],
    open: false,
};

/// `fleet { }`.
pub const FLEET: BlockDoc = BlockDoc {
    kind: "fleet",
    meaning: "The drones, numbered group by group.",
    entries: &[
        key(
            "size",
            "How many drones fly (one group).",
            None,
            "a whole number >= 1",
            "required without groups",
        ),
        key(
            "aircraft",
            "The aircraft type of the group: a declared aircraft's label or a preset.",
            None,
            "a name",
            "the one declared aircraft",
        ),
        block(
            "group",
            "A named group of drones of one aircraft type; several are allowed.",
            "",
        ),
    ],
    open: false,
};

/// `group NAME { }` inside the fleet.
pub const GROUP: BlockDoc = BlockDoc {
    kind: "group",
    meaning: "One group of identical drones.",
    entries: &[
        key(
            "size",
            "How many drones the group has.",
            None,
            "a whole number >= 1",
            "required",
        ),
        key(
            "aircraft",
            "The group's aircraft type: a declared aircraft's label or a preset.",
            None,
            "a name",
            "the one declared aircraft",
        ),
    ],
    open: false,
};

/// `chargers { }`.
pub const CHARGERS: BlockDoc = BlockDoc {
    kind: "chargers",
    meaning: "Charging pads at the warehouse; a landed drone waits in line when all are busy.",
    entries: &[
        key(
            "count",
            "How many pads there are.",
            None,
            "a whole number >= 1",
            "1",
        ),
        key(
            "power",
            "Charging power of one pad.",
            Some(units::POWER),
            "> 0",
            "required",
        ),
    ],
    open: false,
};

/// `customers { }`.
pub const CUSTOMERS: BlockDoc = BlockDoc {
    kind: "customers",
    meaning: "The orders of an episode: listed, labelled and generated customers.",
    entries: &[
        key(
            "list",
            "Explicit customers in order, each a point and optionally its arrival time.",
            Some(units::LENGTH),
            "a list of `(x, y)` or `(x, y, arrival)`",
            "none",
        ),
        key(
            "deadline",
            "Every order must be delivered this long after it arrives; a later delivery is a miss.",
            Some(units::TIME),
            "> 0",
            "no deadline",
        ),
        def(
            "customer",
            "A labelled customer.",
            "`(x, y)` or `(x, y, arrival)`",
        ),
        block(
            "generate",
            "A group of customers drawn at random from the seed; several are allowed.",
            "",
        ),
    ],
    open: false,
};

/// `generate [NAME] { }` inside the customers.
pub const GENERATE: BlockDoc = BlockDoc {
    kind: "generate",
    meaning: "A generated group of customers, drawn from its own random stream.",
    entries: &[
        key(
            "count",
            "How many customers the group has in total (with Poisson arrivals: at most this many).",
            None,
            "a whole number >= 1",
            "required unless `per_sector` or Poisson arrivals",
        ),
        key(
            "per_sector",
            "How many customers each sector gets, placed uniformly inside it.",
            None,
            "a whole number >= 1; not with `count` or `placement`",
            "",
        ),
        key(
            "placement",
            "Where the customers are drawn.",
            Some(units::LENGTH),
            "`uniform`, `uniform(SECTOR)`, `clustered(centers = [points], sigma = length)` or `weights(SECTOR = w, ...)`",
            "`uniform`",
        ),
        key(
            "arrivals",
            "When the orders arrive.",
            Some(units::RATE),
            "`at_start` or `poisson(rate = R, from = T0, until = T1)`",
            "`at_start`",
        ),
    ],
    open: false,
};

/// `policy { }`.
pub const POLICY: BlockDoc = BlockDoc {
    kind: "policy",
    meaning: "How the fleet is flown: a registered policy by name, and its parameters (every other key, checked against the policy).",
    entries: &[key(
        "name",
        "The registered policy that decides.",
        None,
        "a registered policy's name",
        "`greedy`",
    )],
    open: true,
};

/// `outputs { }`.
pub const OUTPUTS: BlockDoc = BlockDoc {
    kind: "outputs",
    meaning: "What `safegpt run` writes into its output folder, and where that folder is.",
    entries: &[
        key(
            "trace",
            "Record the event trace and write it as `trace.jsonl`.",
            None,
            "`true` or `false`",
            "`false`",
        ),
        key(
            "formats",
            "Which files a run writes: `report.json`, `trace.jsonl` (implies `trace`), `drones.csv`.",
            None,
            "a list of `json`, `jsonl`, `csv`",
            "`[json]`",
        ),
        key(
            "dir",
            "The output folder of `run` and `sweep` without `--out`, relative to this file's folder.",
            None,
            "a string",
            "none",
        ),
        key(
            "metrics",
            "Removed from the language (no command read it); writing it is an error. Choose figures with `safegpt plot --metrics`.",
            None,
            "not accepted",
            "",
        ),
    ],
    open: false,
};

/// Every block table, the top level first.
pub const BLOCKS: &[&BlockDoc] = &[
    &TOP, &WORLD, &AIRCRAFT, &BATTERY, &PHASES, &ROTOR, &FLEET, &GROUP, &CHARGERS, &CUSTOMERS,
    &GENERATE, &POLICY, &OUTPUTS,
];

/// The table of a block of kind `kind` nested in a block of kind `parent` (`""` for the top
/// level), if the language has one.
pub fn nested(parent: &str, kind: &str) -> Option<&'static BlockDoc> {
    let child: &'static BlockDoc = match (parent, kind) {
        ("", "world") => &WORLD,
        ("", "aircraft") => &AIRCRAFT,
        ("", "fleet") => &FLEET,
        ("", "chargers") => &CHARGERS,
        ("", "customers") => &CUSTOMERS,
        ("", "policy") => &POLICY,
        ("", "outputs") => &OUTPUTS,
        ("aircraft", "battery") => &BATTERY,
        ("aircraft", "phases") => &PHASES,
        ("aircraft", "rotor") => &ROTOR,
        ("fleet", "group") => &GROUP,
        ("customers", "generate") => &GENERATE,
        _ => return None,
    };
    Some(child)
}

/// The table of the block reached by following `path` (block kinds from the top level), or
/// `None` once the path leaves the documented blocks (inside the policy's parameters).
pub fn at_path<'a>(path: impl IntoIterator<Item = &'a str>) -> Option<&'static BlockDoc> {
    let mut here: &'static BlockDoc = &TOP;
    for kind in path {
        here = here.child(kind)?;
    }
    Some(here)
}

/// A unit's hover line: what it measures and its factor to SI.
pub fn unit_doc(symbol: &str) -> Option<String> {
    let u = units::lookup(symbol)?;
    let si = units::canonical_symbol(u.dim);
    Some(if u.symbol == si {
        format!(
            "`{}`: a {} (the SI unit it is stored in)",
            u.symbol,
            units::dim_name(u.dim)
        )
    } else {
        format!(
            "`{}`: a {}; 1 {} = {} {}",
            u.symbol,
            units::dim_name(u.dim),
            u.symbol,
            u.to_si,
            si
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_entry_is_documented_and_unique() {
        for b in BLOCKS {
            assert!(
                !b.meaning.trim().is_empty(),
                "block `{}` has no meaning",
                b.kind
            );
            for (i, e) in b.entries.iter().enumerate() {
                assert!(
                    !e.meaning.trim().is_empty(),
                    "`{}` in `{}` has no meaning",
                    e.name,
                    b.kind
                );
                if e.form != Form::Block {
                    assert!(!e.range.trim().is_empty(), "`{}` has no range", e.name);
                }
                assert!(
                    b.entries[i + 1..].iter().all(|o| o.name != e.name),
                    "`{}` twice in `{}`",
                    e.name,
                    b.kind
                );
            }
        }
    }

    #[test]
    fn every_nested_block_has_its_table() {
        for b in BLOCKS {
            for name in b.names(Form::Block) {
                assert!(
                    b.child(name).is_some(),
                    "`{name}` in `{}` has no table",
                    b.kind
                );
            }
        }
        assert_eq!(
            at_path(["aircraft", "battery"]).map(|b| b.kind),
            Some("battery")
        );
        assert!(at_path(["policy", "global"]).is_none());
    }

    #[test]
    fn every_unit_has_a_doc() {
        for u in units::UNITS {
            assert!(unit_doc(u.symbol).is_some(), "{}", u.symbol);
        }
        assert!(unit_doc("kWh").unwrap().contains("energy"));
        assert!(unit_doc("furlong").is_none());
    }
}
