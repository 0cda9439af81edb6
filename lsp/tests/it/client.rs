//! A minimal LSP client over `lsp_server::Connection::memory()`, for the tests.

use lsp_server::{Connection, Message, Notification, Request, RequestId};
use serde_json::{Value, json};
use std::collections::VecDeque;
use std::thread::JoinHandle;
use std::time::Duration;

/// How long a test waits for one message before failing.
const WAIT: Duration = Duration::from_secs(60);

/// The client end of a server running on its own thread.
pub(crate) struct Client {
    conn: Connection,
    server: Option<JoinHandle<Result<(), safegpt_lsp::ServerError>>>,
    next_id: i32,
    /// Notifications received while waiting for something else.
    pending: VecDeque<Notification>,
}

impl Client {
    /// Starts a server and performs the initialize handshake.
    pub(crate) fn start() -> Client {
        let (server, conn) = Connection::memory();
        let handle = std::thread::spawn(move || safegpt_lsp::serve(&server));
        let mut c = Client {
            conn,
            server: Some(handle),
            next_id: 0,
            pending: VecDeque::new(),
        };
        let init = c.request("initialize", json!({ "capabilities": {} }));
        assert_eq!(init["capabilities"]["textDocumentSync"], json!(1), "{init}");
        c.notify("initialized", json!({}));
        c
    }

    /// Sends a request and returns its result (panics on an error response).
    pub(crate) fn request(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = RequestId::from(self.next_id);
        self.conn
            .sender
            .send(Message::Request(Request::new(
                id.clone(),
                method.into(),
                params,
            )))
            .expect("server gone");
        loop {
            match self.conn.receiver.recv_timeout(WAIT).expect("no answer") {
                Message::Response(r) if r.id == id => {
                    assert!(r.error.is_none(), "{method}: {:?}", r.error);
                    return r.result.unwrap_or(Value::Null);
                }
                Message::Notification(n) => self.pending.push_back(n),
                other => panic!("unexpected {other:?}"),
            }
        }
    }

    /// Sends a notification.
    pub(crate) fn notify(&mut self, method: &str, params: Value) {
        self.conn
            .sender
            .send(Message::Notification(Notification::new(
                method.into(),
                params,
            )))
            .expect("server gone");
    }

    /// Opens a document.
    pub(crate) fn open(&mut self, uri: &str, text: &str) {
        self.notify(
            "textDocument/didOpen",
            json!({ "textDocument": { "uri": uri, "languageId": "scn", "version": 1, "text": text } }),
        );
    }

    /// Replaces a document's text (full sync).
    pub(crate) fn change(&mut self, uri: &str, version: i32, text: &str) {
        self.notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": uri, "version": version }, "contentChanges": [{ "text": text }] }),
        );
    }

    /// The next diagnostics published for `uri` (skipping other notifications).
    pub(crate) fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        loop {
            let n = match self.pending.pop_front() {
                Some(n) => n,
                None => match self
                    .conn
                    .receiver
                    .recv_timeout(WAIT)
                    .expect("no diagnostics")
                {
                    Message::Notification(n) => n,
                    other => panic!("unexpected {other:?}"),
                },
            };
            if n.method == "textDocument/publishDiagnostics" && n.params["uri"] == uri {
                return n.params["diagnostics"]
                    .as_array()
                    .cloned()
                    .unwrap_or_default();
            }
        }
    }

    /// A position request (`textDocument/hover`, `completion`, `definition`) at `line`,
    /// `character` (UTF-16).
    pub(crate) fn at(&mut self, method: &str, uri: &str, line: u32, character: u32) -> Value {
        self.request(
            method,
            json!({ "textDocument": { "uri": uri }, "position": { "line": line, "character": character } }),
        )
    }

    /// Shuts the server down and checks that it ends cleanly.
    pub(crate) fn shutdown(mut self) {
        assert_eq!(self.request("shutdown", Value::Null), Value::Null);
        self.notify("exit", Value::Null);
        let handle = self.server.take().expect("running");
        handle
            .join()
            .expect("server panicked")
            .expect("server failed");
    }
}

/// The `(line, character)` in UTF-16 units of the first `needle` in `text`, plus `skip` bytes.
pub(crate) fn pos(text: &str, needle: &str, skip: usize) -> (u32, u32) {
    let at = text.find(needle).unwrap_or_else(|| panic!("no `{needle}`")) + skip;
    let line = text[..at].matches('\n').count() as u32;
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    (line, text[start..at].encode_utf16().count() as u32)
}

/// The file URI of `path`.
pub(crate) fn uri(path: &std::path::Path) -> String {
    lsp_types::Url::from_file_path(path)
        .expect("absolute")
        .to_string()
}
