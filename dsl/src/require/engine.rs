//! The engine's own validation errors (a backstop behind the checks) as diagnostics.

use super::Checker;
use crate::diagnostics::Diag;
use safegpt_engine::scenario::{CustomerGroup, ScenarioError};

impl Checker<'_> {
    /// The field that contributes most to a [`ScenarioError::TooLarge`] quantity, for its
    /// position: the largest fleet group, the horizon, or the largest customer group.
    fn too_large_field(&self, what: &str) -> String {
        let s = self.scenario;
        let largest = |sizes: Vec<f64>| {
            sizes
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|(i, _)| i)
        };
        match what {
            "fleet size" => largest(s.fleet.iter().map(|g| g.count as f64).collect())
                .map_or_else(|| "fleet".into(), |i| format!("fleet[{i}].count")),
            "decision steps in the horizon" => "horizon".into(),
            "customers" => {
                let sizes = s
                    .customers
                    .generated
                    .iter()
                    .map(CustomerGroup::expected_count)
                    .collect();
                match largest(sizes) {
                    Some(i) => format!("customers.generated[{i}]"),
                    None => "customers.explicit[0]".into(),
                }
            }
            _ => String::new(),
        }
    }

    /// Maps the engine's own validation errors (a backstop) to diagnostics.
    pub(crate) fn engine_errors(&mut self, errors: Vec<ScenarioError>) {
        for e in errors {
            let (code, field) = match &e {
                ScenarioError::OutOfRange { field, .. } => {
                    ("scn::engine::out_of_range", field.clone())
                }
                ScenarioError::BadReference { field, .. } => {
                    ("scn::engine::reference", field.clone())
                }
                ScenarioError::Geometry(_) => ("scn::engine::geometry", "world".to_string()),
                ScenarioError::TooLarge { what, limit, .. } => {
                    let sp = self.span(&self.too_large_field(what));
                    self.diags.push(
                        Diag::error(
                            "scn::engine::too_large",
                            sp,
                            format!("the engine refuses this scenario: {e}"),
                        )
                        .label("too large")
                        .help(format!(
                            "one episode runs on one machine, so the engine caps {what} at {limit} \
                             (see docs/reliability.md); split the study into smaller scenarios"
                        )),
                    );
                    continue;
                }
            };
            let sp = self.span(&field);
            self.diags.push(
                Diag::error(code, sp, format!("the engine refuses this scenario: {e}"))
                    .label("set here")
                    .help("change the value so that the engine's constraint holds"),
            );
        }
    }
}
