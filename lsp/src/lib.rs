//! The language server of the `.scn` scenario language (`safegpt lsp`), over stdio.
//!
//! It answers what `safegpt check` and `safegpt fmt` would, as the user types:
//!
//! - **diagnostics** (`diagnostics`): each open document loaded as `check` loads a file
//!   (`safegpt_lab::load`, with the policy registry's parameter check), from the unsaved
//!   text of every open document; the same codes, spans, messages and help;
//! - **hover** (`hover`): a key's meaning, unit, valid values and default from the dsl's
//!   block tables (`safegpt_dsl::schema`, the tables the checker reads), units, policies
//!   (the registry's summaries), aircraft presets, keywords and labels;
//! - **completion** (`completion`): the enclosing block's keys and blocks, units, policy
//!   names, presets and the labels of the document and its imports;
//! - **go to definition** (`definition`) of imports and labels, across imports;
//! - **formatting** (`formatting`) through `safegpt fmt`'s code.
//!
//! Columns are UTF-16 code units (`position`). Hover, completion and definition read a
//! forgiving token view (`syntax`), so they work on text that does not parse yet.
//!
//! *Invariant:* the server decides nothing about validity of its own: every diagnostic is
//! the dsl's, and every documented name comes from the table the checker uses.
//! *Invariant:* bad input never ends the server: a request that panics is answered with an
//! internal error.
//!
//! ```
//! use lsp_server::{Connection, Message};
//! let (server, client) = Connection::memory();
//! let thread = std::thread::spawn(move || safegpt_lsp::serve(&server));
//! let init = lsp_server::Request::new(1.into(), "initialize".into(), serde_json::json!({"capabilities": {}}));
//! client.sender.send(Message::Request(init)).unwrap();
//! let Ok(Message::Response(r)) = client.receiver.recv() else { panic!() };
//! assert!(r.result.unwrap()["capabilities"]["hoverProvider"].as_bool().unwrap());
//! # client.sender.send(Message::Notification(lsp_server::Notification::new("initialized".into(), serde_json::json!({})))).unwrap();
//! # client.sender.send(Message::Request(lsp_server::Request::new(2.into(), "shutdown".into(), serde_json::Value::Null))).unwrap();
//! # let _ = client.receiver.recv();
//! # client.sender.send(Message::Notification(lsp_server::Notification::new("exit".into(), serde_json::Value::Null))).unwrap();
//! # thread.join().unwrap().unwrap();
//! ```

mod completion;
mod definition;
mod diagnostics;
mod documents;
mod formatting;
mod hover;
mod position;
mod server;
mod syntax;
mod vocabulary;

pub use position::LineIndex;
pub use server::{ServerError, capabilities, serve};

/// Runs the server on standard input and output until the client sends `exit`.
pub fn run_stdio() -> Result<(), ServerError> {
    let (connection, io_threads) = lsp_server::Connection::stdio();
    serve(&connection)?;
    drop(connection);
    io_threads.join()?;
    Ok(())
}

/// For the tests of the documentation tables: the hover text of a statement's first word
/// inside the blocks `blocks` (outermost first), as the server shows it.
#[doc(hidden)]
pub fn head_hover(blocks: &[&str], word: &str) -> Option<String> {
    let blocks: Vec<String> = blocks.iter().map(|b| b.to_string()).collect();
    hover::head_doc(&blocks, word)
}

/// The parameter names some registered policy takes at `path` inside `policy { }` (empty:
/// the block itself), as the registry's own check lists them when it meets an unknown key
/// there. For the test that every accepted parameter has hover text.
#[doc(hidden)]
pub fn policy_parameter_names(path: &[&str]) -> Vec<String> {
    vocabulary::parameter_names(path)
}

#[cfg(test)]
mod robustness {
    use crate::documents::Documents;
    use lsp_types::{Position, Url};
    use proptest::prelude::*;

    /// Text made of the language's own pieces and awkward characters.
    fn scn_text() -> impl Strategy<Value = String> {
        let piece = prop::sample::select(vec![
            "world", "{", "}", " ", "\n", "=", "\"", "#", "(", ")", ",", ";", "1", "-2.5e3", "..",
            "m/s", "%", "import", "require", "policy", "name", "é", "𝄞", "\r\n", "\\", "aircraft",
            "quad", "sector", "x", "steps of", "\u{feff}",
        ]);
        prop::collection::vec(piece, 0..40).prop_map(|v| v.concat())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(safegpt_test_support::proptest_cases(256)))]

        /// Every request at every position of any text answers without panicking, and
        /// positions round-trip through byte offsets.
        #[test]
        fn requests_never_panic(text in scn_text(), line in 0u32..6, character in 0u32..30) {
            let docs = Documents::default();
            let uri = Url::parse("file:///nonexistent/p.scn").unwrap();
            let at = Position::new(line, character);
            let _ = crate::hover::hover(&docs, &uri, &text, at);
            let _ = crate::completion::complete(&docs, &uri, &text, at);
            let _ = crate::definition::definition(&docs, &uri, &text, at);
            let _ = crate::formatting::format("p.scn", &text);
            let ix = crate::LineIndex::new(&text);
            for (i, _) in text.char_indices() {
                prop_assert_eq!(ix.offset(ix.position(i)), i);
            }
        }
    }
}
