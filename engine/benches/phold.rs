//! PHOLD on the engine's event queue, against a plain `BinaryHeap` loop doing the same work.
//!
//! PHOLD: N logical processes and a fixed population of P pending events. Processing an event
//! at LP i and time t bumps i's counter and schedules exactly one new event at
//! t + 0.1 + Exp(1.0) seconds, at a uniformly random LP with probability 0.9, else at i.
//!
//! Run with `cargo bench -p safegpt-engine --bench phold`. Prints events/s for both queues and
//! their ratio at P = 10,000 and P = 1,000,000, and the queue's bytes per pending event.

use safegpt_engine::queue::EventQueue;
use safegpt_engine::rng::{self, StreamRng, exponential, unit_f64};
use safegpt_engine::time::{SimDuration, SimTime};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::hint::black_box;
use std::time::Instant;

const LPS: u32 = 1000;
const LOOKAHEAD_S: f64 = 0.1;
const MEAN_S: f64 = 1.0;
const REMOTE: f64 = 0.9;

/// The PHOLD event payload: which LP it is for.
#[derive(Clone, Copy)]
enum PholdEvent {
    Arrive { lp: u32 },
}

fn next_hop(rng: &mut StreamRng, lp: u32) -> (SimDuration, u32) {
    let delay = SimDuration::from_secs_f64(LOOKAHEAD_S + exponential(rng, MEAN_S));
    let dest = if unit_f64(rng) < REMOTE {
        (unit_f64(rng) * LPS as f64) as u32
    } else {
        lp
    };
    (delay, dest)
}

fn initial(rng: &mut StreamRng, k: usize) -> (SimTime, u32) {
    let t = SimTime::ZERO + SimDuration::from_secs_f64(LOOKAHEAD_S + exponential(rng, MEAN_S));
    (t, (k % LPS as usize) as u32)
}

/// Returns (events/s, checksum, reserved bytes at the end).
fn engine_queue(pending: usize, events: u64) -> (f64, u64, usize) {
    let mut rng = rng::stream(42, "phold", 0);
    let mut q = EventQueue::with_capacity(pending);
    let mut counters = vec![0u64; LPS as usize];
    for k in 0..pending {
        let (t, lp) = initial(&mut rng, k);
        q.schedule(t, 0, PholdEvent::Arrive { lp });
    }
    let start = Instant::now();
    let mut last = SimTime::ZERO;
    for _ in 0..events {
        let Some((t, PholdEvent::Arrive { lp })) = q.pop() else {
            break;
        };
        counters[lp as usize] += 1;
        let (delay, dest) = next_hop(&mut rng, lp);
        q.schedule(t + delay, 0, PholdEvent::Arrive { lp: dest });
        last = t;
    }
    let secs = start.elapsed().as_secs_f64();
    let checksum = counters.iter().sum::<u64>() ^ last.0;
    (
        events as f64 / secs,
        black_box(checksum),
        q.reserved_bytes(),
    )
}

fn plain_heap(pending: usize, events: u64) -> (f64, u64) {
    let mut rng = rng::stream(42, "phold", 0);
    let mut heap: BinaryHeap<Reverse<(u64, u64, u32)>> = BinaryHeap::with_capacity(pending);
    let mut seq = 0u64;
    let mut counters = vec![0u64; LPS as usize];
    for k in 0..pending {
        let (t, lp) = initial(&mut rng, k);
        heap.push(Reverse((t.0, seq, lp)));
        seq += 1;
    }
    let start = Instant::now();
    let mut last = 0;
    for _ in 0..events {
        let Some(Reverse((t, _, lp))) = heap.pop() else {
            break;
        };
        counters[lp as usize] += 1;
        let (delay, dest) = next_hop(&mut rng, lp);
        heap.push(Reverse((t + delay.0, seq, dest)));
        seq += 1;
        last = t;
    }
    let secs = start.elapsed().as_secs_f64();
    let checksum = counters.iter().sum::<u64>() ^ last;
    (events as f64 / secs, black_box(checksum))
}

fn best_of<T>(runs: usize, mut f: impl FnMut() -> (f64, T)) -> (f64, T) {
    let mut best = f();
    for _ in 1..runs {
        let r = f();
        if r.0 > best.0 {
            best = r;
        }
    }
    best
}

fn main() {
    if std::env::args().any(|a| a == "--test" || a == "--list") {
        return;
    }
    println!("PHOLD: {LPS} LPs, lookahead {LOOKAHEAD_S} s, mean {MEAN_S} s, remote {REMOTE}");
    println!(
        "{:>10} {:>10} {:>16} {:>16} {:>7}",
        "pending", "events", "engine ev/s", "BinaryHeap ev/s", "ratio"
    );
    for (pending, events) in [(10_000usize, 10_000_000u64), (1_000_000, 3_000_000)] {
        let (engine, (sum_e, bytes)) = best_of(3, || {
            let (r, c, b) = engine_queue(pending, events);
            (r, (c, b))
        });
        let (plain, sum_p) = best_of(3, || plain_heap(pending, events));
        assert_eq!(sum_e, sum_p, "both loops must process the same events");
        println!(
            "{:>10} {:>10} {:>16.0} {:>16.0} {:>7.2}",
            pending,
            events,
            engine,
            plain,
            engine / plain
        );
        if pending == 1_000_000 {
            println!(
                "queue memory: {} B key + {} B slab slot (payload {} B) per pending event; \
                 reserved {:.1} B per pending event at {} pending",
                EventQueue::<PholdEvent>::KEY_BYTES,
                EventQueue::<PholdEvent>::SLOT_BYTES,
                std::mem::size_of::<PholdEvent>(),
                bytes as f64 / pending as f64,
                pending
            );
        }
    }
}
