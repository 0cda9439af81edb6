//! A small HTTP server on 127.0.0.1 that answers chat-completion requests from a script, to
//! test the client against good and bad servers. Bounded: it serves a fixed number of
//! connections and stops.

use crate::http::{read_request, respond};
use std::net::TcpListener;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// What the server does with one connection.
#[derive(Clone, Debug)]
pub enum Reply {
    /// A chat completion whose content is the given text.
    Ok(String),
    /// A raw HTTP status with a body and extra headers.
    Status(u16, String, Vec<(String, String)>),
    /// Accept and say nothing for this long.
    Hang(Duration),
    /// Close the connection right away.
    Reset,
    /// A 200 with this raw body.
    Raw(String),
}

/// A running fake server.
pub struct FakeLlm {
    /// `http://127.0.0.1:PORT/v1`.
    pub base_url: String,
    /// Every request received: (headers, body).
    pub received: Arc<Mutex<Vec<(String, String)>>>,
    handle: Option<JoinHandle<()>>,
}

/// The body of a chat completion answering `content`.
pub fn completion_body(content: &str) -> String {
    serde_json::json!({
        "id": "chatcmpl-1", "object": "chat.completion", "created": 1,
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 100, "completion_tokens": 7, "total_tokens": 107},
    })
    .to_string()
}

impl FakeLlm {
    /// Serves `script` in order, one reply per connection; after the script, every further
    /// connection gets `Ok(fallback)` until `limit` connections in all.
    pub fn start(script: Vec<Reply>, fallback: Option<String>, limit: usize) -> FakeLlm {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind loopback");
        let port = listener.local_addr().unwrap().port();
        let received = Arc::new(Mutex::new(Vec::new()));
        let log = received.clone();
        let handle = std::thread::spawn(move || {
            let mut script = script.into_iter();
            for stream in listener.incoming().take(limit) {
                let Ok(mut stream) = stream else { continue };
                let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
                let request = read_request(&stream).unwrap_or_default();
                log.lock()
                    .unwrap()
                    .push((request.head.clone(), request.body_text()));
                let reply = script
                    .next()
                    .or_else(|| fallback.clone().map(Reply::Ok))
                    .unwrap_or(Reply::Reset);
                match reply {
                    Reply::Ok(content) => {
                        respond(&mut stream, 200, &completion_body(&content), &[])
                    }
                    Reply::Raw(body) => respond(&mut stream, 200, &body, &[]),
                    Reply::Status(code, body, extra) => respond(&mut stream, code, &body, &extra),
                    Reply::Hang(d) => std::thread::sleep(d),
                    Reply::Reset => {}
                }
                let _ = stream.shutdown(std::net::Shutdown::Both);
            }
        });
        FakeLlm {
            base_url: format!("http://127.0.0.1:{port}/v1"),
            received,
            handle: Some(handle),
        }
    }

    /// Waits for the server thread (it stops after `limit` connections).
    pub fn join(mut self) {
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// What a [`ConcurrentFakeLlm`] saw.
#[derive(Clone, Debug, Default)]
pub struct Flights {
    /// Requests read and not yet answered.
    pub in_flight: usize,
    /// The most requests that were in flight at once.
    pub max_in_flight: usize,
    /// The prompt (last message) of every request, in order of arrival.
    pub arrivals: Vec<String>,
    /// Arrival numbers, in the order the replies were sent.
    pub replies: Vec<usize>,
}

/// A server that answers every connection on its own thread: the reply is `answer(prompt)`,
/// sent after `delay(arrival number)`. It counts the requests in flight, so tests can check
/// that calls overlap and stay within a bound. Stops when dropped.
pub struct ConcurrentFakeLlm {
    /// `http://127.0.0.1:PORT/v1`.
    pub base_url: String,
    /// What it saw so far.
    pub flights: Arc<Mutex<Flights>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl ConcurrentFakeLlm {
    /// Starts the server on a free loopback port.
    pub fn start(answer: fn(&str) -> String, delay: fn(usize) -> Duration) -> ConcurrentFakeLlm {
        use std::sync::atomic::Ordering;
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind loopback");
        listener
            .set_nonblocking(true)
            .expect("non-blocking listener");
        let port = listener.local_addr().unwrap().port();
        let flights = Arc::new(Mutex::new(Flights::default()));
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (log, halt) = (flights.clone(), stop.clone());
        let handle = std::thread::spawn(move || {
            while !halt.load(Ordering::Relaxed) {
                let mut stream = match listener.accept() {
                    Ok((stream, _)) => stream,
                    Err(_) => {
                        std::thread::sleep(Duration::from_millis(2));
                        continue;
                    }
                };
                let log = log.clone();
                std::thread::spawn(move || {
                    let _ = stream.set_nonblocking(false);
                    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
                    let request = read_request(&stream).unwrap_or_default();
                    let body: serde_json::Value =
                        serde_json::from_slice(&request.body).unwrap_or_default();
                    let prompt = body["messages"]
                        .as_array()
                        .and_then(|m| m.last())
                        .and_then(|m| m["content"].as_str())
                        .unwrap_or("")
                        .to_string();
                    let arrival = {
                        let mut f = log.lock().unwrap();
                        f.arrivals.push(prompt.clone());
                        f.in_flight += 1;
                        f.max_in_flight = f.max_in_flight.max(f.in_flight);
                        f.arrivals.len() - 1
                    };
                    std::thread::sleep(delay(arrival));
                    let reply = completion_body(&answer(&prompt));
                    {
                        let mut f = log.lock().unwrap();
                        f.in_flight -= 1;
                        f.replies.push(arrival);
                    }
                    respond(&mut stream, 200, &reply, &[]);
                    let _ = stream.shutdown(std::net::Shutdown::Both);
                });
            }
        });
        ConcurrentFakeLlm {
            base_url: format!("http://127.0.0.1:{port}/v1"),
            flights,
            stop,
            handle: Some(handle),
        }
    }

    /// A copy of what it saw so far.
    pub fn flights(&self) -> Flights {
        self.flights.lock().unwrap().clone()
    }
}

impl Drop for ConcurrentFakeLlm {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The fake model: a pure function of the prompt that depends on the drone, so a reply paired
/// with another request shows. Global: of the sectors with unclaimed orders, most first, the
/// one at the drone's id (modulo their number); idle if none. On-Device: of the unclaimed
/// customers listed, the one at the drone's id, while packages are left; else home.
pub fn plausible_answer(prompt: &str) -> String {
    let number_after = |marker: &str| -> Option<usize> {
        let rest = &prompt[prompt.find(marker)? + marker.len()..];
        let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
        digits.parse().ok()
    };
    let drone = number_after("You fly delivery drone ")
        .or_else(|| number_after("Drone "))
        .unwrap_or(0);
    let pick = |n: usize| (n > 0).then(|| drone % n);
    if prompt.contains("Action Plan:") {
        let packages = prompt
            .split(" packages left")
            .next()
            .and_then(|head| head.rsplit(' ').next())
            .and_then(|n| n.parse::<u32>().ok())
            .unwrap_or(0);
        let free: Vec<u32> = prompt
            .lines()
            .skip_while(|l| !l.starts_with("Customers waiting"))
            .skip(1)
            .take_while(|l| l.starts_with("- "))
            .filter(|l| !l.contains("claimed by another drone"))
            .filter_map(|l| l[2..].split(':').next()?.trim().parse().ok())
            .collect();
        match pick(free.len()) {
            Some(i) if packages > 0 => format!("Action Plan: move_to_customer({})", free[i]),
            _ => "Action Plan: return_to_base()".into(),
        }
    } else {
        let mut open: Vec<(u32, String)> = prompt
            .lines()
            .skip_while(|l| !l.starts_with("Orders per sector"))
            .skip(1)
            .take_while(|l| l.starts_with("- "))
            .filter_map(|l| {
                let (name, counts) = l[2..].split_once(": ")?;
                let unclaimed = counts.split(" / ").nth(1)?.trim().parse::<u32>().ok()?;
                (unclaimed > 0).then(|| (unclaimed, name.to_string()))
            })
            .collect();
        open.sort_by_key(|(unclaimed, _)| std::cmp::Reverse(*unclaimed));
        match pick(open.len()) {
            Some(i) => format!("Decision: go_to_sector_{}", open[i].1),
            None => "Decision: idle".into(),
        }
    }
}
