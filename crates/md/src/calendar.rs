//! A calendar (bucket) queue for the event calendar: O(1) updates for the dilute gas, where
//! nearly every event is a cell crossing that moves its particle's key a short way forward.
//!
//! The keys are binned by time into buckets of width `w` ("virtual bucket" `floor((key -
//! base) / w)`, stored in bucket `virtual mod B`, `B` a power of two); each bucket is an
//! intrusive doubly linked list over particles, so an update is an unlink and a link (no
//! search, no allocation). The top is the smallest `(key, index)` of the lowest non-empty
//! virtual bucket, found by scanning that bucket (a few entries) and cached until an update
//! touches it. Keys of later laps sharing a physical bucket are skipped by their virtual
//! number. `+inf` keys wait in a list of their own. The order is the same total order by
//! `(key, index)` as every [`EventQueue`], so the engine's events are the same, event for event
//! (tests compare it with [`crate::ReferenceQueue`]).
//!
//! The width is chosen at every [`EventQueue::rebuild`] (the engine rebuilds at each clock
//! re-basing and rescale) from the keys: `w = 2 T_a / n`, `T_a` the mean time ahead of the
//! earliest key, so that the front buckets hold about two keys when the times ahead are spread
//! as an exponential of mean `T_a` (front density `n / T_a`); `B = 2^ceil(log2 n)` buckets
//! cover about `2 T_a`. Reference: R. Brown, "Calendar queues", Commun. ACM 31, 1220 (1988);
//! G. Paul, J. Comput. Phys. 221, 615 (2007) for event-driven MD.

use crate::queue::EventQueue;

/// "No particle" in the lists.
const NONE: u32 = u32::MAX;

/// Front-bucket occupancy aimed at by the width rule (keys per bucket near the top).
const KEYS_PER_FRONT_BUCKET: f64 = 2.0;

/// Smallest bucket count.
const MIN_BUCKETS: usize = 64;

/// Intrusive list links of one particle.
#[derive(Clone, Copy, Debug)]
struct Link {
    next: u32,
    prev: u32,
}

/// The calendar queue (module docs).
#[derive(Clone, Debug)]
pub struct CalendarQueue {
    /// Key of each particle.
    keys: Vec<f64>,
    /// List links of each particle (its bucket's list, or the `+inf` list).
    links: Vec<Link>,
    /// First particle of each physical bucket.
    heads: Vec<u32>,
    /// First particle with key `+inf`.
    inf_head: u32,
    /// Particles with a finite key.
    finite: usize,
    /// Origin of the virtual bucket numbers (the earliest key at the last rebuild).
    base: f64,
    /// `1 / w`.
    inv_width: f64,
    /// `B - 1`.
    mask: u64,
    /// No finite key has a virtual bucket below this.
    current: u64,
    /// The top, if known.
    cached: Option<(u32, f64)>,
}

impl Default for CalendarQueue {
    fn default() -> Self {
        CalendarQueue {
            keys: Vec::new(),
            links: Vec::new(),
            heads: Vec::new(),
            inf_head: NONE,
            finite: 0,
            base: 0.0,
            inv_width: 1.0,
            mask: 0,
            current: 0,
            cached: None,
        }
    }
}

impl CalendarQueue {
    /// Virtual bucket of a finite key (monotone in the key; keys below `base` go to 0).
    #[inline(always)]
    fn virtual_bucket(&self, key: f64) -> u64 {
        let x = (key - self.base) * self.inv_width;
        // `as` saturates: negative to 0, beyond u64 to u64::MAX (a far lap, still monotone).
        x as u64
    }

    #[inline(always)]
    fn head_of(&mut self, key: f64) -> &mut u32 {
        if key == f64::INFINITY {
            &mut self.inf_head
        } else {
            let b = (self.virtual_bucket(key) & self.mask) as usize;
            // SAFETY: `mask + 1 == heads.len()`.
            unsafe { self.heads.get_unchecked_mut(b) }
        }
    }

    #[inline(always)]
    fn link(&mut self, i: u32, key: f64) {
        let head = self.head_of(key);
        let old = std::mem::replace(head, i);
        self.links[i as usize] = Link {
            next: old,
            prev: NONE,
        };
        if old != NONE {
            self.links[old as usize].prev = i;
        }
        if key != f64::INFINITY {
            self.finite += 1;
            let v = self.virtual_bucket(key);
            if v < self.current {
                self.current = v;
            }
        }
    }

    #[inline(always)]
    fn unlink(&mut self, i: u32, key: f64) {
        let Link { next, prev } = self.links[i as usize];
        if prev == NONE {
            *self.head_of(key) = next;
        } else {
            self.links[prev as usize].next = next;
        }
        if next != NONE {
            self.links[next as usize].prev = prev;
        }
        if key != f64::INFINITY {
            self.finite -= 1;
        }
    }

    /// The smallest `(key, index)` of a list, among the keys in virtual bucket `only` (all
    /// keys of the list if `None`).
    #[inline(always)]
    fn list_min(&self, mut j: u32, only: Option<u64>) -> Option<(u32, f64)> {
        let mut best: Option<(u32, f64)> = None;
        while j != NONE {
            let k = self.keys[j as usize];
            let here = only.is_none_or(|v| self.virtual_bucket(k) == v);
            if here && best.is_none_or(|(b, bk)| k < bk || (k == bk && j < b)) {
                best = Some((j, k));
            }
            j = self.links[j as usize].next;
        }
        best
    }

    /// Find the top when it is not cached.
    fn find_top(&mut self) -> Option<(u32, f64)> {
        if self.finite == 0 {
            return self.list_min(self.inf_head, None);
        }
        // Walk the buckets from the current one; after a whole lap without a key of its own
        // lap, jump straight to the earliest key (keys far ahead of the bucket horizon).
        for _ in 0..=self.mask {
            let b = (self.current & self.mask) as usize;
            if let Some(found) = self.list_min(self.heads[b], Some(self.current)) {
                return Some(found);
            }
            self.current += 1;
        }
        let mut earliest: Option<(u32, f64)> = None;
        for (j, &k) in self.keys.iter().enumerate() {
            if k != f64::INFINITY && earliest.is_none_or(|(_, ek)| k < ek) {
                earliest = Some((j as u32, k));
            }
        }
        let (_, k) = earliest?;
        self.current = self.virtual_bucket(k);
        let b = (self.current & self.mask) as usize;
        self.list_min(self.heads[b], Some(self.current))
    }
}

impl EventQueue for CalendarQueue {
    const NAME: &'static str = "calendar";

    fn from_keys(keys: &[f64]) -> Self {
        let mut q = CalendarQueue::default();
        q.rebuild(keys);
        q
    }

    fn rebuild(&mut self, keys: &[f64]) {
        let n = keys.len();
        self.keys.clear();
        self.keys.extend_from_slice(keys);
        self.links.clear();
        self.links.resize(
            n,
            Link {
                next: NONE,
                prev: NONE,
            },
        );
        let buckets = n.next_power_of_two().max(MIN_BUCKETS);
        self.heads.clear();
        self.heads.resize(buckets, NONE);
        self.mask = buckets as u64 - 1;
        self.inf_head = NONE;
        self.finite = 0;
        // Width from the spread of the finite keys ahead of the earliest one.
        let (mut count, mut earliest, mut sum) = (0usize, f64::INFINITY, 0.0f64);
        for &k in keys {
            if k != f64::INFINITY {
                count += 1;
                earliest = earliest.min(k);
            }
        }
        for &k in keys {
            if k != f64::INFINITY {
                sum += k - earliest;
            }
        }
        let mean_ahead = if count > 0 { sum / count as f64 } else { 0.0 };
        let width = KEYS_PER_FRONT_BUCKET * mean_ahead / count.max(1) as f64;
        self.base = if earliest.is_finite() { earliest } else { 0.0 };
        self.inv_width = if width > 0.0 && width.is_finite() {
            1.0 / width
        } else {
            1.0
        };
        self.current = u64::MAX;
        // Link in reverse so each list runs in increasing index order (no effect on the order
        // of tops, which is by (key, index)).
        for i in (0..n as u32).rev() {
            self.link(i, keys[i as usize]);
        }
        if self.finite == 0 {
            self.current = 0;
        }
        self.cached = None;
    }

    #[inline]
    fn update(&mut self, i: u32, key: f64) {
        let old = self.keys[i as usize];
        self.unlink(i, old);
        self.keys[i as usize] = key;
        self.link(i, key);
        if let Some((c, ck)) = self.cached {
            if c == i {
                self.cached = None;
            } else if key < ck || (key == ck && i < c) {
                self.cached = Some((i, key));
            }
        }
    }

    #[inline]
    fn top(&mut self) -> Option<(u32, f64)> {
        if self.cached.is_none() {
            self.cached = self.find_top();
        }
        self.cached
    }

    #[inline]
    fn runners_up(&self) -> [u32; 4] {
        // The next top most likely sits in the current bucket: its first two entries (no
        // loop, so no mispredicted exit).
        let head = self
            .heads
            .get((self.current & self.mask) as usize)
            .copied()
            .unwrap_or(NONE);
        let second = self.links.get(head as usize).map_or(NONE, |l| l.next);
        [head, second, NONE, NONE]
    }

    fn memory_bytes(&self) -> usize {
        self.keys.capacity() * std::mem::size_of::<f64>()
            + self.links.capacity() * std::mem::size_of::<Link>()
            + self.heads.capacity() * std::mem::size_of::<u32>()
    }

    fn key_of(&self, i: u32) -> f64 {
        self.keys[i as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::queue::ReferenceQueue;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Pops the top and moves it forward, as the engine does, with random other updates and
    /// ties: the same sequence of tops as the reference queue.
    fn same_tops(n: usize, spread: f64, seed: u64) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut keys: Vec<f64> = (0..n)
            .map(|i| match i % 7 {
                0 => f64::INFINITY,
                1 => 0.5,
                _ => rng.random::<f64>() * spread,
            })
            .collect();
        keys[n / 2] = 0.0;
        let mut cal = CalendarQueue::from_keys(&keys);
        let mut reference = ReferenceQueue::from_keys(&keys);
        for step in 0..20 * n {
            let a = cal.top();
            let b = reference.top();
            assert_eq!(
                a.map(|(i, k)| (i, k.to_bits())),
                b.map(|(i, k)| (i, k.to_bits())),
                "step {step}"
            );
            let Some((i, now)) = a else { break };
            // The top moves forward (a crossing: a little; a collision's partner: anywhere
            // ahead; sometimes to +inf and back).
            let next = match rng.random_range(0..10) {
                0 => f64::INFINITY,
                1 => now,
                2 => now + spread * rng.random::<f64>() * 50.0,
                _ => now + spread / n as f64 * rng.random::<f64>() * 4.0,
            };
            cal.update(i, next);
            reference.update(i, next);
            if rng.random_range(0..3) == 0 {
                let j = rng.random_range(0..n as u32);
                let k = if rng.random_range(0..4) == 0 {
                    f64::INFINITY
                } else {
                    now + rng.random::<f64>() * spread
                };
                cal.update(j, k);
                reference.update(j, k);
            }
            if step % (3 * n) == 0 {
                let keys: Vec<f64> = (0..n as u32).map(|i| reference.key_of(i)).collect();
                cal.rebuild(&keys);
            }
            assert_eq!(cal.key_of(i).to_bits(), reference.key_of(i).to_bits());
        }
    }

    #[test]
    fn calendar_gives_the_reference_order() {
        same_tops(1, 1.0, 1);
        same_tops(5, 1.0, 2);
        same_tops(200, 1.0, 3);
        same_tops(1000, 1e-6, 4);
        same_tops(3000, 1e6, 5);
    }

    #[test]
    fn all_infinite_and_empty() {
        let mut q = CalendarQueue::from_keys(&[]);
        assert!(q.top().is_none());
        let mut q = CalendarQueue::from_keys(&[f64::INFINITY; 3]);
        assert_eq!(q.top(), Some((0, f64::INFINITY)));
        q.update(2, 1.0);
        assert_eq!(q.top(), Some((2, 1.0)));
    }
}
