//! Loading scenarios the way every command does: the scenario language's load with the
//! registry's check of policy parameters, so a misspelt or out-of-range policy parameter is
//! reported at its file, line and column before anything runs.

use safegpt_dsl::{Diagnostics, Loaded};
use std::path::Path;

/// Reads `path` with `--set` overrides and `--sweep` axes, checking every policy block the
/// load builds (the sweep's runs included) against the registry
/// ([`safegpt_policies::CATALOG`]: the policy names and [`safegpt_policies::params::check`]).
/// `shared_policies`: the parameters will serve several policies (`compare`, or `sweep
/// --policies`), so a key is accepted when any policy takes it. A `--set policy=NAME` that
/// switches the file's policy leaves out the keys of the file's policy that `NAME` does not
/// take; they are listed in [`Loaded::warnings`] (see
/// [`safegpt_engine::scenario::PolicyCatalog::switch`]).
pub fn load_scenario(
    path: &Path,
    sets: &[String],
    axes: &[String],
    shared_policies: bool,
) -> Result<Loaded, Diagnostics> {
    safegpt_dsl::load_file_checked(
        path,
        sets,
        axes,
        Some(safegpt_policies::CATALOG),
        shared_policies,
    )
}
