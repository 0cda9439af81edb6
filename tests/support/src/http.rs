//! Reading one HTTP/1.1 request off a socket, for the loopback servers the tests start.

use std::io::{BufRead, BufReader, Read};
use std::net::TcpStream;

/// One request as a test server saw it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Request {
    /// The request line and the headers, as sent (with their `\r\n`s), without the blank line.
    pub head: String,
    /// The body, `Content-Length` bytes of it (short if the client sent fewer).
    pub body: Vec<u8>,
}

impl Request {
    /// The body as text (invalid UTF-8 replaced).
    pub fn body_text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

/// Reads the request line, the headers and a `Content-Length` body from `stream`. `None` when
/// the stream cannot be read at all or the body is cut short.
pub fn read_request(stream: &TcpStream) -> Option<Request> {
    let mut reader = BufReader::new(stream.try_clone().ok()?);
    let (mut head, mut length) = (String::new(), 0usize);
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).ok()? == 0 || line == "\r\n" {
            break;
        }
        if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
            length = v.trim().parse().unwrap_or(0);
        }
        head.push_str(&line);
    }
    let mut body = vec![0; length];
    reader.read_exact(&mut body).ok()?;
    Some(Request { head, body })
}

/// Writes a complete response: `status`, a JSON content type, the body's length, `extra`
/// headers, `Connection: close`, then `body`. Write errors are ignored (the client may have
/// gone, which is what some tests are about).
pub fn respond(stream: &mut TcpStream, status: u16, body: &str, extra: &[(String, String)]) {
    use std::io::Write;
    let mut head = format!(
        "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n",
        body.len()
    );
    for (k, v) in extra {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    let _ = stream.write_all(head.as_bytes());
    let _ = stream.write_all(body.as_bytes());
}
