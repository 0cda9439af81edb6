//! Prompt templates (minijinja). The files in `prompts/` are compiled into the binary as
//! defaults; a scenario or the command line may replace either with another file.

use crate::request::Tier;
use minijinja::{Environment, UndefinedBehavior};
use serde::Serialize;
use std::path::Path;
use thiserror::Error;

/// The built-in Global GPT template (`prompts/global.j2`).
pub const GLOBAL_TEMPLATE: &str = include_str!("../../prompts/global.j2");
/// The built-in On-Device GPT template (`prompts/on_device.j2`).
pub const ON_DEVICE_TEMPLATE: &str = include_str!("../../prompts/on_device.j2");

/// The Global tier's template name (the tier's name).
pub const GLOBAL: &str = Tier::Global.name();
/// The On-Device tier's template name (the tier's name).
pub const ON_DEVICE: &str = Tier::OnDevice.name();

/// A template that failed to load or render.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
#[error("prompt template `{template}`{}: {message}", line.map(|l| format!(" line {l}")).unwrap_or_default())]
pub struct PromptError {
    /// Template name (`global`, `on_device`) or file.
    pub template: String,
    /// Line in the template, if known.
    pub line: Option<usize>,
    /// What went wrong, naming the variable or expression where possible.
    pub message: String,
}

/// The two tiers' templates, ready to render.
pub struct PromptSet {
    env: Environment<'static>,
    sources: [(String, String); 2],
}

impl std::fmt::Debug for PromptSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PromptSet")
            .field("hashes", &self.hashes())
            .finish()
    }
}

fn to_prompt_error(template: &str, source: &str, e: &minijinja::Error) -> PromptError {
    let expression = e
        .range()
        .and_then(|r| source.get(r))
        .map(|s| format!(" at `{s}`"))
        .unwrap_or_default();
    PromptError {
        template: template.to_string(),
        line: e.line(),
        message: format!(
            "{}{expression}{}",
            e.kind(),
            e.detail().map(|d| format!(": {d}")).unwrap_or_default()
        ),
    }
}

impl PromptSet {
    /// The built-in templates.
    pub fn builtin() -> PromptSet {
        PromptSet::from_sources(GLOBAL_TEMPLATE.into(), ON_DEVICE_TEMPLATE.into())
            .expect("built-in templates compile")
    }

    /// Templates from text. Undefined variables are errors, not empty strings.
    pub fn from_sources(global: String, on_device: String) -> Result<PromptSet, PromptError> {
        let mut env = Environment::new();
        env.set_undefined_behavior(UndefinedBehavior::Strict);
        for (name, src) in [(GLOBAL, &global), (ON_DEVICE, &on_device)] {
            env.add_template_owned(name.to_string(), src.clone())
                .map_err(|e| to_prompt_error(name, src, &e))?;
        }
        Ok(PromptSet {
            env,
            sources: [(GLOBAL.into(), global), (ON_DEVICE.into(), on_device)],
        })
    }

    /// The built-in templates with either replaced by a file.
    pub fn with_files(
        global: Option<&Path>,
        on_device: Option<&Path>,
    ) -> Result<PromptSet, PromptError> {
        let read = |p: Option<&Path>, builtin: &str| -> Result<String, PromptError> {
            match p {
                None => Ok(builtin.to_string()),
                Some(p) => std::fs::read_to_string(p).map_err(|e| PromptError {
                    template: p.display().to_string(),
                    line: None,
                    message: format!("cannot read the file: {e}"),
                }),
            }
        };
        PromptSet::from_sources(
            read(global, GLOBAL_TEMPLATE)?,
            read(on_device, ON_DEVICE_TEMPLATE)?,
        )
    }

    /// Renders template `name` with `context`.
    pub fn render<S: Serialize>(&self, name: &str, context: &S) -> Result<String, PromptError> {
        let source = self
            .sources
            .iter()
            .find(|(n, _)| n == name)
            .map_or("", |(_, s)| s.as_str());
        let template = self
            .env
            .get_template(name)
            .map_err(|e| to_prompt_error(name, source, &e))?;
        template
            .render(minijinja::value::Serde(context))
            .map_err(|e| to_prompt_error(name, source, &e))
    }

    /// A short hash of each template's text, to detect prompt drift against a cassette.
    pub fn hashes(&self) -> [(String, String); 2] {
        self.sources.clone().map(|(name, src)| {
            let h = super::request::sha256_hex(src.as_bytes());
            (name, h[..16].to_string())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undefined_variables_are_named_with_their_line() {
        let set = PromptSet::from_sources("Hello\n{{ drone.idd }}\n".into(), "x".into()).unwrap();
        let err = set
            .render(GLOBAL, &serde_json::json!({"drone": {"id": 3}}))
            .unwrap_err();
        assert_eq!(err.template, "global");
        assert_eq!(err.line, Some(2));
        assert!(err.message.contains("drone.idd"), "{err}");
    }

    #[test]
    fn syntax_errors_are_reported_at_load() {
        let err = PromptSet::from_sources("{% for x in %}".into(), "x".into()).unwrap_err();
        assert_eq!(err.template, "global");
        assert_eq!(err.line, Some(1));
    }
}
