//! Formatting through the code of `safegpt fmt` ([`safegpt_dsl::format_named`]): one edit
//! that replaces the whole document, none when it is already formatted, and no answer when
//! the text does not parse.

use crate::position::LineIndex;
use lsp_types::TextEdit;

/// The edits that format `text`, or `None` if it does not parse.
pub(crate) fn format(name: &str, text: &str) -> Option<Vec<TextEdit>> {
    let formatted = safegpt_dsl::format_named(name, text).ok()?;
    if formatted == text {
        return Some(Vec::new());
    }
    Some(vec![TextEdit::new(LineIndex::new(text).whole(), formatted)])
}
