//! Limits shared by every HTTP client of the process that talks to one server: at most
//! `[llm] concurrency` requests in flight and at most `[llm] requests_per_minute` started in
//! any 60 s window. A sweep runs many episodes at once; each has its own client, and the
//! gate keeps them together within what the server (or its rate limit) allows.
//!
//! The gate only delays requests; it never changes what is sent or in which order an episode
//! applies the replies, so results do not depend on it.

use std::collections::{BTreeMap, VecDeque};
use std::sync::{Arc, Condvar, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// A concurrency and rate limit.
#[derive(Debug)]
pub struct Gate {
    max_in_flight: usize,
    per_window: u32,
    window: Duration,
    state: Mutex<State>,
    freed: Condvar,
}

#[derive(Debug, Default)]
struct State {
    in_flight: usize,
    started: VecDeque<Instant>,
}

/// A request's place in the gate; dropping it frees the place.
#[derive(Debug)]
pub struct Permit<'a> {
    gate: &'a Gate,
}

impl Drop for Permit<'_> {
    fn drop(&mut self) {
        let mut s = self.gate.state.lock().unwrap_or_else(|e| e.into_inner());
        s.in_flight = s.in_flight.saturating_sub(1);
        self.gate.freed.notify_all();
    }
}

impl Gate {
    /// At most `max_in_flight` requests at once (at least 1) and `per_minute` starts per
    /// minute (0: no rate limit).
    pub fn new(max_in_flight: usize, per_minute: u32) -> Gate {
        Gate::with_window(max_in_flight, per_minute, Duration::from_secs(60))
    }

    /// As [`Gate::new`] with another window than a minute (for tests).
    pub fn with_window(max_in_flight: usize, per_window: u32, window: Duration) -> Gate {
        Gate {
            max_in_flight: max_in_flight.max(1),
            per_window,
            window,
            state: Mutex::new(State::default()),
            freed: Condvar::new(),
        }
    }

    /// The process-wide gate of the server at `base_url`, made with these limits the first
    /// time it is asked for.
    pub fn shared(base_url: &str, max_in_flight: usize, per_minute: u32) -> Arc<Gate> {
        static GATES: OnceLock<Mutex<BTreeMap<String, Arc<Gate>>>> = OnceLock::new();
        let gates = GATES.get_or_init(|| Mutex::new(BTreeMap::new()));
        let mut map = gates.lock().unwrap_or_else(|e| e.into_inner());
        map.entry(base_url.to_string())
            .or_insert_with(|| Arc::new(Gate::new(max_in_flight, per_minute)))
            .clone()
    }

    /// Waits for a place: fewer than the limit in flight and, with a rate limit, fewer than
    /// the limit started within the last window.
    pub fn enter(&self) -> Permit<'_> {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            let now = Instant::now();
            while s
                .started
                .front()
                .is_some_and(|t| now.duration_since(*t) >= self.window)
            {
                s.started.pop_front();
            }
            let rate_ok = self.per_window == 0 || s.started.len() < self.per_window as usize;
            if s.in_flight < self.max_in_flight && rate_ok {
                s.in_flight += 1;
                if self.per_window > 0 {
                    s.started.push_back(now);
                }
                return Permit { gate: self };
            }
            let wait = if rate_ok {
                self.window
            } else {
                s.started.front().map_or(self.window, |t| {
                    self.window.saturating_sub(now.duration_since(*t))
                })
            };
            s = self
                .freed
                .wait_timeout(s, wait.max(Duration::from_millis(1)))
                .map(|(g, _)| g)
                .unwrap_or_else(|e| e.into_inner().0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn no_more_than_the_limit_are_in_flight() {
        let gate = Gate::new(3, 0);
        let now = AtomicUsize::new(0);
        let peak = AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..12 {
                s.spawn(|| {
                    let _p = gate.enter();
                    let n = now.fetch_add(1, Ordering::SeqCst) + 1;
                    peak.fetch_max(n, Ordering::SeqCst);
                    std::thread::sleep(Duration::from_millis(15));
                    now.fetch_sub(1, Ordering::SeqCst);
                });
            }
        });
        assert_eq!(peak.load(Ordering::SeqCst), 3);
    }

    #[test]
    fn starts_per_window_are_limited() {
        let window = Duration::from_millis(300);
        let gate = Gate::with_window(8, 4, window);
        let t0 = Instant::now();
        for _ in 0..4 {
            drop(gate.enter());
        }
        assert!(t0.elapsed() < window, "the first four pass at once");
        drop(gate.enter());
        assert!(
            t0.elapsed() >= window,
            "the fifth waits for the window to slide"
        );
    }
}
