//! What a policy reports about an episode (`EpisodeReport::policy_stats`): one typed format,
//! written by the policies and read back by `compare`, `sweep` and the viewer with the same
//! type. Each part is present only for the policies that have it.

use crate::{OverrideCounts, TierCounts};
use safegpt_engine::policy::PolicyData;
use safegpt_shield::hard::ShieldStats;
use safegpt_shield::learned::LearnedStats;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A policy's episode statistics.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PolicyStats {
    /// The LLM backend, as it describes itself (GPT policies).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub backend: Option<String>,
    /// Calls, replies and tokens per tier (`global`, `on_device`; GPT policies).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tiers: Option<BTreeMap<String, TierCounts>>,
    /// The backend's own counters (cassette hits, HTTP retries), as it reports them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub backend_stats: Option<serde_json::Value>,
    /// The hard layer's view (`gpt_rules`, `safegpt`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shield: Option<ShieldStats>,
    /// The learned layer's totals (`safegpt`, `rl_only`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub learned: Option<LearnedStats>,
    /// Overrides by layer (`safegpt`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub overrides: Option<OverrideCounts>,
    /// `classical`: sorties re-planned after new orders; `planner`: queue repairs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replans: Option<u64>,
    /// `classical`: tours cut short to keep the reserve.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shortened: Option<u64>,
    /// `classical`: sortie plans made; `planner`: fleet plans and repairs made.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sortie_plans: Option<u64>,
    /// `planner`: new orders added to a trip already in the air.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub absorbed: Option<u64>,
    /// GPT policies with `follow_route`: take-offs that boarded a trip of the fleet plan (the
    /// rest flew off the plan, to a sector where no queued trip starts).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boarded: Option<u64>,
    /// `planner` and GPT policies with `follow_route`: boarded trips longer than the drone's
    /// load (a smaller aircraft in a mixed fleet), of which it flew the first stops.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split: Option<u64>,
}

impl PolicyStats {
    /// The statistics an episode's policy returned, if it is one of this crate's (a policy
    /// without statistics, or from elsewhere, gives `None`).
    pub fn of(data: Option<&PolicyData>) -> Option<&PolicyStats> {
        data?.downcast_ref::<PolicyStats>()
    }

    /// Reads the statistics written into a report (`null`, for a policy without any, is
    /// empty). A value of another shape is an error naming the field that did not fit, not
    /// an empty set of statistics.
    pub fn from_report(value: &serde_json::Value) -> Result<PolicyStats, serde_json::Error> {
        if value.is_null() {
            return Ok(PolicyStats::default());
        }
        PolicyStats::deserialize(value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_report_of_another_shape_is_an_error_not_empty() {
        let wrong = serde_json::json!({ "replans": "many" });
        let e = PolicyStats::from_report(&wrong).unwrap_err();
        assert!(e.to_string().contains("invalid type"), "{e}");
        let empty = PolicyStats::from_report(&serde_json::Value::Null).unwrap();
        assert_eq!(empty, PolicyStats::default());
    }

    #[test]
    fn written_stats_read_back_the_same() {
        let s = PolicyStats {
            replans: Some(3),
            absorbed: Some(1),
            ..Default::default()
        };
        let data = PolicyData::new(s.clone());
        assert_eq!(PolicyStats::of(Some(&data)), Some(&s));
        assert_eq!(PolicyStats::from_report(&data.to_json()).unwrap(), s);
    }
}
