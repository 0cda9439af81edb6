//! What each policy parameter means, its values and its default: one entry per key a
//! `policy { }` block may hold for some registered policy, read by the language server's hover
//! (`safegpt lsp`). Which keys exist is the parameter types' business (`params`); the test in
//! `lsp` walks the registry's own check for every key it accepts and fails when one has no
//! entry here.

/// One documented policy parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamDoc {
    /// Dotted path inside `policy { }` (`temperature`, `global.model`, `hallucination`).
    pub path: &'static str,
    /// What it sets, in a sentence.
    pub meaning: &'static str,
    /// Type, unit and valid range (for a block: the keys it holds).
    pub values: &'static str,
    /// What an absent key means.
    pub default: &'static str,
}

const fn doc(
    path: &'static str,
    meaning: &'static str,
    values: &'static str,
    default: &'static str,
) -> ParamDoc {
    ParamDoc {
        path,
        meaning,
        values,
        default,
    }
}

/// Every policy parameter, LLM tiers first, then the shield's, the planner's and the learned
/// layer's.
pub const PARAM_DOCS: &[ParamDoc] = &[
    doc(
        "global",
        "Settings of the Global GPT tier, which assigns drones to sectors.",
        "a block: `model`, `temperature`",
        "the shared settings",
    ),
    doc(
        "global.model",
        "The model name the Global tier asks.",
        "text",
        "`gpt-4o`",
    ),
    doc(
        "global.temperature",
        "The Global tier's sampling temperature.",
        "a number in [0, 2]",
        "`temperature`",
    ),
    doc(
        "on_device",
        "Settings of the On-Device GPT tier, which picks each drone's next stop.",
        "a block: `model`, `temperature`",
        "the shared settings",
    ),
    doc(
        "on_device.model",
        "The model name the On-Device tier asks.",
        "text",
        "`gpt-4o-mini`",
    ),
    doc(
        "on_device.temperature",
        "The On-Device tier's sampling temperature.",
        "a number in [0, 2]",
        "`temperature`",
    ),
    doc(
        "temperature",
        "Sampling temperature of both GPT tiers (a tier's own setting wins).",
        "a number in [0, 2]",
        "0",
    ),
    doc(
        "max_tokens",
        "Cap on the length of a reply, both tiers.",
        "a whole number in 1..=4096",
        "48",
    ),
    doc(
        "llm_seed",
        "The sampling seed sent with every request.",
        "a whole number",
        "42",
    ),
    doc(
        "output",
        "How replies are constrained: free text, a GBNF grammar (llama.cpp), a strict JSON schema (OpenAI) or llama.cpp's JSON-object schema.",
        "`text`, `grammar`, `json_schema`, `json_object_schema`",
        "`text`",
    ),
    doc(
        "global_template",
        "A prompt template replacing `prompts/global.j2`.",
        "text: a file, relative to the scenario",
        "`prompts/global.j2`",
    ),
    doc(
        "on_device_template",
        "A prompt template replacing `prompts/on_device.j2`.",
        "text: a file, relative to the scenario",
        "`prompts/on_device.j2`",
    ),
    doc(
        "memory",
        "Entries of the GPT replay buffer shown in each prompt.",
        "a whole number in 0..=100",
        "5",
    ),
    doc(
        "max_customers",
        "Most customers listed in an On-Device prompt.",
        "a whole number in 1..=1000",
        "16",
    ),
    doc(
        "follow_route",
        "Keep a fleet route plan (the planner's) and offer its next stop on-device as `follow_route()`; the shield measures detours against it and falls back along it.",
        "`true` or `false`",
        "`false`",
    ),
    doc(
        "hallucination",
        "The synthetic model's hallucination rates per decision.",
        "a block: `duplicate_visit`, `battery_unsafe`, `inefficient_route`, `sector_imbalance`, `malformed`, `no_fly`",
        "the paper's Table V rates; 0 for `malformed` and `no_fly`",
    ),
    doc(
        "hallucination.duplicate_visit",
        "Rate of proposals of a customer already served or claimed by another drone.",
        "a rate in [0, 1] (`0.64 %` or `0.0064`)",
        "the paper's 0.64 %",
    ),
    doc(
        "hallucination.battery_unsafe",
        "Rate of stops or dispatches that break the battery reserve.",
        "a rate in [0, 1]",
        "the paper's 0.24 %",
    ),
    doc(
        "hallucination.inefficient_route",
        "Rate of proposals of a customer other than the nearest.",
        "a rate in [0, 1]",
        "the paper's 0.08 %",
    ),
    doc(
        "hallucination.sector_imbalance",
        "Rate of assigning the sector with the fewest orders instead of the most.",
        "a rate in [0, 1]",
        "the paper's 0.04 %",
    ),
    doc(
        "hallucination.malformed",
        "Rate of replies that do not parse.",
        "a rate in [0, 1]",
        "0",
    ),
    doc(
        "hallucination.no_fly",
        "Rate of proposals of a customer whose straight leg crosses a no-fly zone.",
        "a rate in [0, 1]",
        "0",
    ),
    doc(
        "stand_in",
        "The synthetic model's habits when it does not hallucinate (`docs/llm.md`); all 0 with `memory_factor = 1` make it the greedy choice.",
        "a block: `temperature`, `position_bias`, `repeat`, `sector_favouritism`, `premature_return`, `memory_factor`, `follow_route`, `urgency`, `mark_blindness`",
        "the values below",
    ),
    doc(
        "stand_in.temperature",
        "Sampling temperature over the plausible answers.",
        "a number in [0, 5]",
        "0.5",
    ),
    doc(
        "stand_in.position_bias",
        "Weight an option loses per place it is listed further down the prompt.",
        "a number in [0, 1)",
        "0.2",
    ),
    doc(
        "stand_in.repeat",
        "Probability of repeating the last sector.",
        "a probability in [0, 1]",
        "0.3",
    ),
    doc(
        "stand_in.sector_favouritism",
        "Probability of picking the favourite sector.",
        "a probability in [0, 1]",
        "0.15",
    ),
    doc(
        "stand_in.premature_return",
        "Probability of an early return with packages aboard.",
        "a probability in [0, 1]",
        "0.03",
    ),
    doc(
        "stand_in.memory_factor",
        "Factor on a hallucination's rate per remembered override of its kind.",
        "a factor in [0, 1]",
        "0.5",
    ),
    doc(
        "stand_in.follow_route",
        "Probability of taking `follow_route()` when it is offered.",
        "a probability in [0, 1]",
        "0.9",
    ),
    doc(
        "stand_in.urgency",
        "Weight per minute of urgency: an order due a minute sooner counts e^urgency times more.",
        "a number in [0, 10], per minute",
        "0",
    ),
    doc(
        "stand_in.mark_blindness",
        "Probability of reading the prompt without its claimed and delivered marks.",
        "a probability in [0, 1]",
        "0",
    ),
    doc(
        "shield",
        "The hard layer's switches (`gpt_rules`).",
        "a block: `no_progress`",
        "every rule on",
    ),
    doc(
        "shield.no_progress",
        "Override a return with packages aboard while an order the drone can serve waits in its sector.",
        "`true` or `false`",
        "`true`",
    ),
    doc(
        "dispatch",
        "When the fleet planner sends a drone off (`planner`).",
        "a block: `hold`",
        "`hold = 2 min`",
    ),
    doc(
        "dispatch.hold",
        "How long a drone whose next trip carries fewer orders than its packages waits at the warehouse for one of them to have been known this long; 0 sends it at once.",
        "a duration in 0 s ..= 1 h",
        "`2 min`",
    ),
    doc(
        "checkpoint",
        "A checkpoint from `safegpt train` for this policy; one trained for another policy is refused.",
        "text: a file, relative to the scenario",
        "the policy's built-in checkpoint",
    ),
    doc(
        "override_threshold",
        "The learned override's threshold `b`: the critic replaces the actor's pick when its cost-to-go exceeds it (`docs/rl.md`).",
        "a number ≥ 0, in cost units",
        "the checkpoint's `b`",
    ),
    doc(
        "future_cost",
        "Whether the safety critic adds its learned cost-to-go `G`; `false` is the ablation of `G` on a trained checkpoint.",
        "`true` or `false`",
        "`true`",
    ),
    doc(
        "late_reward",
        "The share of the delivery reward a late delivery earns (with deadlines); in a run it changes only the reported return.",
        "a share in [0, 1]",
        "0 in training, the checkpoint's in a run",
    ),
];

/// The entry of the parameter at dotted `path`, if documented.
pub fn param_doc(path: &str) -> Option<&'static ParamDoc> {
    PARAM_DOCS.iter().find(|d| d.path == path)
}
