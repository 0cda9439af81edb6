//! The server loop: the initialize handshake, then one message at a time until `exit`.
//!
//! Text sync is full (each change carries the whole text). After every open, change, save or
//! close the diagnostics of every open document are recomputed and published, including an
//! empty list for each URI that had problems before and has none now.

use crate::documents::Documents;
use crate::{completion, definition, diagnostics, formatting, hover};
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types::notification::{
    DidChangeTextDocument, DidCloseTextDocument, DidOpenTextDocument, DidSaveTextDocument,
    Notification as _, PublishDiagnostics,
};
use lsp_types::request::{Completion, Formatting, GotoDefinition, HoverRequest, Request as _};
use lsp_types::{
    CompletionOptions, HoverProviderCapability, OneOf, PublishDiagnosticsParams,
    ServerCapabilities, TextDocumentSyncCapability, TextDocumentSyncKind, Url,
};
use std::collections::BTreeSet;

/// Why the server stopped other than by `exit`.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// The handshake or the transport failed.
    #[error("language server protocol error: {0}")]
    Protocol(#[from] lsp_server::ProtocolError),
    /// The client went away while the server was sending.
    #[error("the client closed the connection")]
    Disconnected,
    /// Reading or writing standard input and output failed.
    #[error("standard input or output failed: {0}")]
    Io(#[from] std::io::Error),
    /// A message could not be encoded.
    #[error("cannot encode a message: {0}")]
    Json(#[from] serde_json::Error),
}

/// What the server offers.
pub fn capabilities() -> ServerCapabilities {
    ServerCapabilities {
        text_document_sync: Some(TextDocumentSyncCapability::Kind(TextDocumentSyncKind::FULL)),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        completion_provider: Some(CompletionOptions {
            trigger_characters: Some(vec![" ".into(), "(".into()]),
            ..Default::default()
        }),
        definition_provider: Some(OneOf::Left(true)),
        document_formatting_provider: Some(OneOf::Left(true)),
        ..Default::default()
    }
}

/// Serves one client on `connection` until it sends `exit`.
pub fn serve(connection: &Connection) -> Result<(), ServerError> {
    let caps = serde_json::to_value(capabilities())?;
    let (id, _client) = connection.initialize_start()?;
    connection.initialize_finish(
        id,
        serde_json::json!({
            "capabilities": caps,
            "serverInfo": { "name": "safegpt-lsp", "version": env!("CARGO_PKG_VERSION") },
        }),
    )?;
    let mut state = State::default();
    for msg in &connection.receiver {
        match msg {
            Message::Request(req) => {
                if connection.handle_shutdown(&req)? {
                    return Ok(());
                }
                let resp = state.request(req);
                send(connection, Message::Response(resp))?;
            }
            Message::Notification(n) => {
                if state.notification(n) {
                    state.publish(connection)?;
                }
            }
            Message::Response(_) => {}
        }
    }
    Ok(())
}

fn send(connection: &Connection, msg: Message) -> Result<(), ServerError> {
    connection
        .sender
        .send(msg)
        .map_err(|_| ServerError::Disconnected)
}

#[derive(Default)]
struct State {
    docs: Documents,
    /// The URIs that were last published with problems.
    published: BTreeSet<Url>,
}

impl State {
    /// Applies a notification; returns whether the documents changed.
    fn notification(&mut self, n: Notification) -> bool {
        match n.method.as_str() {
            DidOpenTextDocument::METHOD => {
                if let Ok(p) =
                    n.extract::<lsp_types::DidOpenTextDocumentParams>(DidOpenTextDocument::METHOD)
                {
                    self.docs.set(p.text_document.uri, p.text_document.text);
                    return true;
                }
            }
            DidChangeTextDocument::METHOD => {
                if let Ok(p) = n.extract::<lsp_types::DidChangeTextDocumentParams>(
                    DidChangeTextDocument::METHOD,
                ) {
                    // Full sync: the last change holds the whole text.
                    if let Some(c) = p.content_changes.into_iter().last() {
                        self.docs.set(p.text_document.uri, c.text);
                        return true;
                    }
                }
            }
            DidSaveTextDocument::METHOD => return true,
            DidCloseTextDocument::METHOD => {
                if let Ok(p) =
                    n.extract::<lsp_types::DidCloseTextDocumentParams>(DidCloseTextDocument::METHOD)
                {
                    self.docs.close(&p.text_document.uri);
                    return true;
                }
            }
            _ => {}
        }
        false
    }

    /// Publishes the diagnostics of every open document, and clears the URIs that no longer
    /// have any.
    fn publish(&mut self, connection: &Connection) -> Result<(), ServerError> {
        let all = diagnostics::collect(&self.docs);
        let mut now = BTreeSet::new();
        let stale: Vec<Url> = self
            .published
            .iter()
            .filter(|u| !all.contains_key(*u))
            .cloned()
            .collect();
        for uri in stale {
            self.notify_diagnostics(connection, uri, Vec::new())?;
        }
        for (uri, list) in all {
            if !list.is_empty() {
                now.insert(uri.clone());
            }
            self.notify_diagnostics(connection, uri, list)?;
        }
        self.published = now;
        Ok(())
    }

    fn notify_diagnostics(
        &self,
        connection: &Connection,
        uri: Url,
        diagnostics: Vec<lsp_types::Diagnostic>,
    ) -> Result<(), ServerError> {
        let params = PublishDiagnosticsParams {
            uri,
            diagnostics,
            version: None,
        };
        send(
            connection,
            Message::Notification(Notification::new(
                PublishDiagnostics::METHOD.to_string(),
                params,
            )),
        )
    }

    /// Answers a request; a handler that panics answers with an internal error instead of
    /// ending the server.
    fn request(&mut self, req: Request) -> Response {
        let id = req.id.clone();
        let answer = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.answer(req)));
        match answer {
            Ok(r) => r,
            Err(_) => {
                Response::new_err(id, ErrorCode::InternalError as i32, "internal error".into())
            }
        }
    }

    fn answer(&mut self, req: Request) -> Response {
        let id = req.id.clone();
        match req.method.as_str() {
            HoverRequest::METHOD => self.with::<lsp_types::HoverParams, _>(id, req, |s, p| {
                let doc = p.text_document_position_params;
                let text = s.docs.get(&doc.text_document.uri)?.to_string();
                hover::hover(&s.docs, &doc.text_document.uri, &text, doc.position)
            }),
            Completion::METHOD => self.with::<lsp_types::CompletionParams, _>(id, req, |s, p| {
                let doc = p.text_document_position;
                let text = s.docs.get(&doc.text_document.uri)?.to_string();
                Some(lsp_types::CompletionResponse::Array(completion::complete(
                    &s.docs,
                    &doc.text_document.uri,
                    &text,
                    doc.position,
                )))
            }),
            GotoDefinition::METHOD => {
                self.with::<lsp_types::GotoDefinitionParams, _>(id, req, |s, p| {
                    let doc = p.text_document_position_params;
                    let text = s.docs.get(&doc.text_document.uri)?.to_string();
                    definition::definition(&s.docs, &doc.text_document.uri, &text, doc.position)
                        .map(lsp_types::GotoDefinitionResponse::Scalar)
                })
            }
            Formatting::METHOD => {
                self.with::<lsp_types::DocumentFormattingParams, _>(id, req, |s, p| {
                    let uri = p.text_document.uri;
                    let text = s.docs.get(&uri)?;
                    formatting::format(uri.path(), text)
                })
            }
            _ => Response::new_err(
                id,
                ErrorCode::MethodNotFound as i32,
                format!("unsupported request `{}`", req.method),
            ),
        }
    }

    /// Decodes the parameters, runs `f` and encodes its answer (`null` for `None`).
    fn with<P: serde::de::DeserializeOwned, R: serde::Serialize>(
        &mut self,
        id: RequestId,
        req: Request,
        f: impl FnOnce(&mut State, P) -> Option<R>,
    ) -> Response {
        match serde_json::from_value::<P>(req.params) {
            Ok(p) => Response::new_ok(id, f(self, p)),
            Err(e) => Response::new_err(id, ErrorCode::InvalidParams as i32, e.to_string()),
        }
    }
}
