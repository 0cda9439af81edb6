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

/// [`load_scenario`] of a text not (or not yet) saved: `text` is the file at `path`, and an
/// import whose canonical path is in `overlay` is read from there (an editor's open buffers).
/// The language server uses it, so that it reports what `safegpt check` would.
pub fn load_scenario_text(
    path: &Path,
    text: &str,
    overlay: &safegpt_dsl::Overlay,
) -> Result<Loaded, Diagnostics> {
    let display = path.to_string_lossy();
    safegpt_dsl::load_text_checked(
        &display,
        text,
        path,
        overlay,
        Some(safegpt_policies::CATALOG),
    )
}
