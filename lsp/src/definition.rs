//! Go to definition: from an `import` string to the imported file, and from a name to the
//! label it refers to, in the document or any file it imports.

use crate::documents::{Documents, import_target};
use crate::position::LineIndex;
use crate::syntax::{self, Role, Tok};
use crate::vocabulary;
use lsp_types::{Location, Position, Range, Url};

/// Where the thing at `position` of the document `uri` (text `text`) is defined.
pub(crate) fn definition(
    docs: &Documents,
    uri: &Url,
    text: &str,
    position: Position,
) -> Option<Location> {
    let offset = LineIndex::new(text).offset(position);
    let cx = syntax::context(text, offset);
    let token = cx.token?;
    if cx.role == Role::Import {
        let imp = syntax::imports(text)
            .into_iter()
            .find(|i| i.start == token.start)?;
        let target = import_target(uri, &imp.path)?;
        if !target.is_file() {
            return None;
        }
        let target = std::fs::canonicalize(&target).unwrap_or(target);
        return Some(Location::new(
            Url::from_file_path(target).ok()?,
            Range::default(),
        ));
    }
    if token.kind != Tok::Ident {
        return None;
    }
    let files = docs.closure(uri, text);
    let found = vocabulary::defined(&files)
        .into_iter()
        .find(|d| d.label.name == cx.word)?;
    let range = LineIndex::new(&found.file.text).range(found.label.start, found.label.end);
    Some(Location::new(found.file.uri.clone(), range))
}
