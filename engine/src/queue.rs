//! The pending-event set: a binary heap of small keys over a slab of payloads.
//!
//! Events are ordered by `(time, class, insertion sequence)`: earlier time first, then lower
//! class, then first scheduled. The order therefore depends only on the order of
//! [`EventQueue::schedule`] calls, never on payloads or addresses. Cancellation is lazy: it
//! frees the slab slot and bumps the slot's generation, and [`EventQueue::pop`] skips heap
//! entries whose generation no longer matches.

use crate::time::SimTime;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Bits of the packed key used for the insertion sequence; the class takes the top 8 bits.
const SEQ_BITS: u32 = 56;

/// A handle to a scheduled event, for cancelling it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EventHandle {
    slot: u32,
    generation: u32,
}

/// The heap entry: 24 bytes. `order` packs the class (top 8 bits) and the sequence number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Key {
    time: u64,
    order: u64,
    slot: u32,
    generation: u32,
}

impl Key {
    #[inline(always)]
    fn rank(&self) -> u128 {
        ((self.time as u128) << 64) | self.order as u128
    }
}

impl Ord for Key {
    fn cmp(&self, other: &Self) -> Ordering {
        // Reversed: `BinaryHeap` is a max-heap and we want the earliest event on top. One
        // 128-bit comparison is cheaper than a lexicographic tuple comparison.
        other.rank().cmp(&self.rank())
    }
}

impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Asks the processor to bring `value`'s cache line closer; a hint with no effect on results.
#[inline(always)]
fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch only hints the cache; any address is allowed, and this one is a
    // live reference.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            (value as *const T).cast::<i8>(),
        );
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

struct Slot<E> {
    generation: u32,
    payload: Option<E>,
}

/// A deterministic priority queue of events with payload `E`.
pub struct EventQueue<E> {
    heap: BinaryHeap<Key>,
    slots: Vec<Slot<E>>,
    free: Vec<u32>,
    next_seq: u64,
    live: usize,
}

impl<E> Default for EventQueue<E> {
    fn default() -> Self {
        Self::new()
    }
}

impl<E> EventQueue<E> {
    /// An empty queue.
    pub fn new() -> Self {
        Self::with_capacity(0)
    }

    /// An empty queue with room for `n` pending events.
    pub fn with_capacity(n: usize) -> Self {
        EventQueue {
            heap: BinaryHeap::with_capacity(n),
            slots: Vec::with_capacity(n),
            free: Vec::new(),
            next_seq: 0,
            live: 0,
        }
    }

    /// Schedules `payload` at `time` with tie-break `class` (lower runs first).
    pub fn schedule(&mut self, time: SimTime, class: u8, payload: E) -> EventHandle {
        let slot = match self.free.pop() {
            Some(slot) => {
                self.slots[slot as usize].payload = Some(payload);
                slot
            }
            None => {
                self.slots.push(Slot {
                    generation: 0,
                    payload: Some(payload),
                });
                (self.slots.len() - 1) as u32
            }
        };
        let generation = self.slots[slot as usize].generation;
        let seq = self.next_seq;
        self.next_seq += 1;
        self.heap.push(Key {
            time: time.0,
            order: ((class as u64) << SEQ_BITS) | (seq & ((1 << SEQ_BITS) - 1)),
            slot,
            generation,
        });
        self.live += 1;
        EventHandle { slot, generation }
    }

    /// Cancels a pending event; returns its payload, or `None` if it already ran or was
    /// cancelled.
    pub fn cancel(&mut self, handle: EventHandle) -> Option<E> {
        let slot = self.slots.get_mut(handle.slot as usize)?;
        if slot.generation != handle.generation {
            return None;
        }
        let payload = slot.payload.take()?;
        slot.generation = slot.generation.wrapping_add(1);
        self.free.push(handle.slot);
        self.live -= 1;
        Some(payload)
    }

    /// Removes and returns the earliest live event.
    #[inline]
    pub fn pop(&mut self) -> Option<(SimTime, E)> {
        loop {
            let key = *self.heap.peek()?;
            // Read the top's slot before the heap sifts: with a million pending events both
            // miss the cache, and issued in this order the slot's load overlaps the sift-down
            // instead of following it (PHOLD at 1,000,000 pending, `benches/phold.rs`).
            let generation = self.slots[key.slot as usize].generation;
            self.heap.pop();
            // The next top's slot, for the next call (its line arrives while the caller
            // handles this event).
            if let Some(next) = self.heap.peek() {
                prefetch(&self.slots[next.slot as usize]);
            }
            if generation != key.generation {
                continue;
            }
            let slot = &mut self.slots[key.slot as usize];
            if let Some(payload) = slot.payload.take() {
                slot.generation = slot.generation.wrapping_add(1);
                self.free.push(key.slot);
                self.live -= 1;
                return Some((SimTime(key.time), payload));
            }
        }
    }

    /// The time of the earliest live event, dropping cancelled entries on the way.
    pub fn peek_time(&mut self) -> Option<SimTime> {
        while let Some(key) = self.heap.peek() {
            let slot = &self.slots[key.slot as usize];
            if slot.generation == key.generation && slot.payload.is_some() {
                return Some(SimTime(key.time));
            }
            self.heap.pop();
        }
        None
    }

    /// Number of live (scheduled, not cancelled) events.
    pub fn len(&self) -> usize {
        self.live
    }

    /// Whether no live event is pending.
    pub fn is_empty(&self) -> bool {
        self.live == 0
    }

    /// Bytes of one heap entry (the key), excluding the payload slab.
    pub const KEY_BYTES: usize = std::mem::size_of::<Key>();

    /// Bytes of one slab slot, including the payload.
    pub const SLOT_BYTES: usize = std::mem::size_of::<Slot<E>>();

    /// Bytes currently reserved by the heap and the slab (capacity, not length).
    pub fn reserved_bytes(&self) -> usize {
        self.heap.capacity() * Self::KEY_BYTES
            + self.slots.capacity() * Self::SLOT_BYTES
            + self.free.capacity() * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_is_24_bytes() {
        assert_eq!(EventQueue::<()>::KEY_BYTES, 24);
    }

    #[test]
    fn ties_are_fifo_within_class_and_classes_order() {
        let mut q = EventQueue::new();
        q.schedule(SimTime(5), 2, "b1");
        q.schedule(SimTime(5), 1, "a1");
        q.schedule(SimTime(5), 2, "b2");
        q.schedule(SimTime(3), 9, "early");
        q.schedule(SimTime(5), 1, "a2");
        let order: Vec<_> = std::iter::from_fn(|| q.pop().map(|(_, e)| e)).collect();
        assert_eq!(order, vec!["early", "a1", "a2", "b1", "b2"]);
    }

    #[test]
    fn cancel_is_lazy_and_generation_checked() {
        let mut q = EventQueue::new();
        let h1 = q.schedule(SimTime(1), 0, 1);
        let h2 = q.schedule(SimTime(2), 0, 2);
        assert_eq!(q.cancel(h1), Some(1));
        assert_eq!(q.cancel(h1), None, "double cancel");
        assert_eq!(q.len(), 1);
        // The freed slot is reused; the stale heap entry must not resurrect the new payload.
        let h3 = q.schedule(SimTime(3), 0, 3);
        assert_eq!(q.cancel(h1), None, "old handle after reuse");
        assert_eq!(q.peek_time(), Some(SimTime(2)));
        assert_eq!(q.pop(), Some((SimTime(2), 2)));
        assert_eq!(q.cancel(h2), None, "already ran");
        assert_eq!(q.pop(), Some((SimTime(3), 3)));
        assert_eq!(q.cancel(h3), None);
        assert_eq!(q.pop(), None);
        assert!(q.is_empty());
    }
}

#[cfg(test)]
mod phold_determinism {
    use super::*;
    use crate::rng::{self, exponential, fnv1a64, unit_f64};
    use crate::time::SimDuration;

    /// Hashes (time, lp) over a PHOLD run: 1,000 LPs, 1,000 pending, 200,000 events.
    fn phold_hash() -> u64 {
        let mut rng = rng::stream(42, "phold", 0);
        let mut q = EventQueue::new();
        for k in 0..1000u32 {
            let t = SimTime::ZERO + SimDuration::from_secs_f64(0.1 + exponential(&mut rng, 1.0));
            q.schedule(t, 0, k);
        }
        let mut bytes = Vec::new();
        for _ in 0..200_000 {
            let (t, lp) = q.pop().unwrap();
            bytes.extend_from_slice(&t.0.to_le_bytes());
            bytes.extend_from_slice(&lp.to_le_bytes());
            let delay = SimDuration::from_secs_f64(0.1 + exponential(&mut rng, 1.0));
            let dest = if unit_f64(&mut rng) < 0.9 {
                (unit_f64(&mut rng) * 1000.0) as u32
            } else {
                lp
            };
            q.schedule(t + delay, 0, dest);
        }
        assert_eq!(q.len(), 1000, "PHOLD keeps its population");
        fnv1a64(&bytes)
    }

    #[test]
    fn phold_event_sequence_is_reproducible() {
        assert_eq!(phold_hash(), phold_hash());
    }
}
