//! Filling the page template: the stylesheet, the script and the data go inline.

use super::data::ViewData;

const TEMPLATE: &str = include_str!("viewer.html");
const STYLE: &str = include_str!("viewer.css");
const SCRIPT: &str = include_str!("viewer.js");

/// The complete page for `data`.
pub(crate) fn page(data: &ViewData) -> String {
    // Serialising plain data into a String cannot fail.
    let json = script_safe(&serde_json::to_string(data).unwrap_or_default());
    let title = data
        .episodes
        .iter()
        .map(|e| e.title.as_str())
        .collect::<Vec<_>>()
        .join(" | ");
    fill(TEMPLATE, |name| match name {
        "TITLE" => Some(escape_text(&format!("SafeGPT viewer: {title}"))),
        "STYLE" => Some(STYLE.to_string()),
        "SCRIPT" => Some(SCRIPT.to_string()),
        "DATA" => Some(json.clone()),
        _ => None,
    })
}

/// Replaces each `@@NAME@@` of `template` by `value(NAME)`, in one pass: inserted text is
/// never scanned again, so data cannot inject placeholders.
fn fill(template: &str, value: impl Fn(&str) -> Option<String>) -> String {
    let mut out = String::with_capacity(template.len() * 2);
    let mut rest = template;
    while let Some(start) = rest.find("@@") {
        let after = &rest[start + 2..];
        match after.find("@@") {
            Some(len) if is_name(&after[..len]) => match value(&after[..len]) {
                Some(v) => {
                    out.push_str(&rest[..start]);
                    out.push_str(&v);
                    rest = &after[len + 2..];
                }
                None => {
                    out.push_str(&rest[..start + 2]);
                    rest = after;
                }
            },
            _ => {
                out.push_str(&rest[..start + 2]);
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

fn is_name(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_uppercase())
}

/// JSON that can sit inside `<script type="application/json">`: `<`, `>` and `&` become
/// `\u` escapes, which only ever occur inside JSON strings, so the value is unchanged.
fn script_safe(json: &str) -> String {
    json.replace('<', "\\u003c")
        .replace('>', "\\u003e")
        .replace('&', "\\u0026")
}

fn escape_text(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_are_filled_once_and_data_cannot_close_the_script() {
        let out = fill("a @@X@@ b @@Y@@ @@lower@@", |n| match n {
            "X" => Some("@@Y@@".into()),
            "Y" => Some("2".into()),
            _ => None,
        });
        assert_eq!(out, "a @@Y@@ b 2 @@lower@@");
        let json = script_safe(r#"{"raw":"</script><b>&"}"#);
        assert!(!json.contains("</script>"));
        let back: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(back["raw"], "</script><b>&");
    }
}
