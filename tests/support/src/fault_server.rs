//! A loopback HTTP server that misbehaves on purpose, one planned fault per connection (429
//! with `Retry-After`, 5xx, resets, stalled and truncated bodies, invalid JSON, a huge body),
//! for the fault-injection tests of the LLM client (`llm/tests/it/faults.rs`) and of the runs
//! above it (`tests/it/llm_faults.rs`).

use crate::fake_llm::completion_body;
use crate::http::read_request;
use std::io::Write;
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// What the server does with one connection.
#[derive(Clone, Debug)]
pub enum Fault {
    /// A chat completion answering this text.
    Ok(String),
    /// A status, a body and extra headers.
    Status(u16, String, Vec<(&'static str, String)>),
    /// Close without reading the request or answering (a reset).
    Reset,
    /// Send the headers and half the body, then stall for this long.
    StallMidBody(Duration),
    /// Promise a body, send half of it and close.
    Truncated,
    /// A 200 with this raw body.
    Raw(String),
    /// A 200 with a body of this many bytes, with or without `Content-Length`.
    Huge {
        /// Body length, bytes.
        bytes: usize,
        /// Whether `Content-Length` announces it.
        length_header: bool,
    },
    /// Read the request, wait this long, then answer with this text.
    Slow(Duration, String),
}

/// A misbehaving server: connection `i` gets `plan(i)`. Every connection is served on its
/// own thread, so a stalled one does not hold up the next. Stops when dropped.
pub struct FaultServer {
    /// `http://127.0.0.1:PORT/v1`.
    pub base_url: String,
    /// Connections accepted so far.
    connections: Arc<AtomicUsize>,
    /// Request bodies read, in order of arrival.
    pub requests: Arc<Mutex<Vec<String>>>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl FaultServer {
    /// Starts serving on a free loopback port; connection `i` gets `plan(i)`.
    pub fn start(plan: impl Fn(usize) -> Fault + Send + Sync + 'static) -> FaultServer {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind loopback");
        listener.set_nonblocking(true).unwrap();
        let port = listener.local_addr().unwrap().port();
        let connections = Arc::new(AtomicUsize::new(0));
        let requests = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (count, log, halt) = (connections.clone(), requests.clone(), stop.clone());
        let plan = Arc::new(plan);
        let handle = std::thread::spawn(move || {
            while !halt.load(Ordering::Relaxed) {
                let stream = match listener.accept() {
                    Ok((s, _)) => s,
                    Err(_) => {
                        std::thread::sleep(Duration::from_millis(2));
                        continue;
                    }
                };
                let i = count.fetch_add(1, Ordering::SeqCst);
                let fault = plan(i);
                let log = log.clone();
                std::thread::spawn(move || serve(stream, fault, &log));
            }
        });
        FaultServer {
            base_url: format!("http://127.0.0.1:{port}/v1"),
            connections,
            requests,
            stop,
            handle: Some(handle),
        }
    }

    /// Connections accepted so far.
    pub fn connections(&self) -> usize {
        self.connections.load(Ordering::SeqCst)
    }
}

impl Drop for FaultServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn head(status: u16, length: Option<usize>, extra: &[(&str, String)]) -> String {
    let mut h =
        format!("HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nConnection: close\r\n");
    if let Some(n) = length {
        h.push_str(&format!("Content-Length: {n}\r\n"));
    }
    for (k, v) in extra {
        h.push_str(&format!("{k}: {v}\r\n"));
    }
    h.push_str("\r\n");
    h
}

fn serve(mut stream: TcpStream, fault: Fault, log: &Mutex<Vec<String>>) {
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    if matches!(fault, Fault::Reset) {
        // Closing with the request unread makes the kernel answer with a reset.
        return;
    }
    let Some(body) = read_request(&stream).map(|r| r.body_text()) else {
        return;
    };
    log.lock().unwrap().push(body);
    let send = |stream: &mut TcpStream, status: u16, body: &str, extra: &[(&str, String)]| {
        let _ = stream.write_all(head(status, Some(body.len()), extra).as_bytes());
        let _ = stream.write_all(body.as_bytes());
    };
    match fault {
        Fault::Ok(content) => send(&mut stream, 200, &completion_body(&content), &[]),
        Fault::Slow(d, content) => {
            std::thread::sleep(d);
            send(&mut stream, 200, &completion_body(&content), &[]);
        }
        Fault::Status(code, body, extra) => send(&mut stream, code, &body, &extra),
        Fault::Raw(body) => send(&mut stream, 200, &body, &[]),
        Fault::Reset => {}
        Fault::StallMidBody(d) => {
            let body = completion_body("Decision: idle");
            let _ = stream.write_all(head(200, Some(body.len()), &[]).as_bytes());
            let _ = stream.write_all(&body.as_bytes()[..body.len() / 2]);
            let _ = stream.flush();
            std::thread::sleep(d);
        }
        Fault::Truncated => {
            let body = completion_body("Decision: idle");
            let _ = stream.write_all(head(200, Some(body.len()), &[]).as_bytes());
            let _ = stream.write_all(&body.as_bytes()[..body.len() / 2]);
        }
        Fault::Huge {
            bytes,
            length_header,
        } => {
            let _ = stream.write_all(head(200, length_header.then_some(bytes), &[]).as_bytes());
            let chunk = vec![b'x'; 64 * 1024];
            let mut sent = 0;
            while sent < bytes {
                let n = chunk.len().min(bytes - sent);
                if stream.write_all(&chunk[..n]).is_err() {
                    break; // the client stopped reading
                }
                sent += n;
            }
        }
    }
    let _ = stream.shutdown(std::net::Shutdown::Both);
}
