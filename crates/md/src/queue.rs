//! The event calendar: one pending event per particle (its earliest), keyed
//! by particle index.
//!
//! Both implementations order events by the same deterministic total order:
//! by time, then by particle index. So for the same inputs they yield the
//! identical event sequence, which a test checks.
//!
//! Keys are engine times (finite, `>= 0`, or `+inf` for "no event"); NaN is never stored.

use ordered_float::OrderedFloat;
use priority_queue::PriorityQueue;
use std::cmp::Reverse;

/// An indexed priority queue over particles `0..n`: every particle always
/// has exactly one key (its earliest event time); the engine changes keys in
/// place and reads the minimum.
pub trait EventQueue {
    /// The queue's name in a saved engine state ([`crate::Simulation::save_state`]): a state is
    /// restored only into the queue that saved it.
    const NAME: &'static str;
    /// A queue over `keys.len()` particles, particle `i` with key `keys[i]`.
    fn from_keys(keys: &[f64]) -> Self;
    /// Replace every key (`keys.len()` must be the particle count), rebuilding the order.
    fn rebuild(&mut self, keys: &[f64]);
    /// Set the key of particle `i`.
    fn update(&mut self, i: u32, key: f64);
    /// The particle with the smallest `(key, index)` and its key; `None` if there are no
    /// particles. (`&mut`: an implementation may cache what it found.)
    fn top(&mut self) -> Option<(u32, f64)>;
    /// Particles likely to be on top after the current top's key changes (to prefetch
    /// their data); entries `>= n` mean "none". A hint only: no effect on results.
    #[inline]
    fn runners_up(&self) -> [u32; 4] {
        [u32::MAX; 4]
    }
    /// Heap memory held (capacity times element size of its buffers), in bytes.
    fn memory_bytes(&self) -> usize;
    /// The key of particle `i` (`i < n`). With [`EventQueue::rebuild`] it saves and restores
    /// a queue exactly: every implementation orders by `(key, index)`, a total order, so the
    /// sequence of tops depends only on the keys, not on the internal layout.
    fn key_of(&self, i: u32) -> f64;
}

/// The default queue of the engine: the two-level [`BlockQueue`] (the 4-ary heap is
/// as fast for `N = 1e4`, and 20-60% slower for `N = 1e5`, where its lower levels
/// miss the cache; a calendar (bucket) queue, which touches a random node per bucket
/// entry, measured slower than both and was dropped).
pub type FastQueue = BlockQueue;

/// A heap entry: the key's order-preserving bits and the particle, packed into one
/// `u128` (`key_bits << 32 | particle`), so the `(time, index)` order is one
/// integer comparison (branch-free selects in the sift).
type Entry = u128;

/// Larger than every real entry (a `+inf` key has bits below `u64::MAX`): pads
/// the last group of children so that every group has four.
const SENTINEL: Entry = u128::MAX;

/// Order-preserving map of an `f64` to `u64` (IEEE-754 total order; for the
/// non-negative keys of the engine, just the bits).
#[inline(always)]
fn key_bits(key: f64) -> u64 {
    let b = key.to_bits();
    // Negative numbers: flip all bits; non-negative: flip the sign bit.
    if b >> 63 == 1 {
        !b
    } else {
        b | (1 << 63)
    }
}

#[inline(always)]
fn key_from_bits(bits: u64) -> f64 {
    f64::from_bits(if bits >> 63 == 1 {
        bits & !(1 << 63)
    } else {
        !bits
    })
}

#[inline(always)]
fn entry(key: f64, id: u32) -> Entry {
    (u128::from(key_bits(key)) << 32) | u128::from(id)
}

#[inline(always)]
fn entry_id(e: Entry) -> u32 {
    e as u32
}

#[inline(always)]
fn entry_key(e: Entry) -> f64 {
    key_from_bits((e >> 32) as u64)
}

/// Four heap entries on one cache line: the children of a node.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Line([Entry; 4]);

/// An indexed 4-ary min-heap of particles (the entries in an
/// array of cache lines, a second array the heap position of each particle).
///
/// Node `k` sits at slot `k + 3`, so the four children `4k+1 .. 4k+4` of node
/// `k` fill exactly line `k + 1`: a sift step reads one cache line. A 4-ary
/// heap has half the depth of a binary one, which pays off for the sift that
/// follows nearly every event.
#[derive(Clone, Debug, Default)]
pub struct HeapQueue {
    lines: Vec<Line>,
    position: Vec<u32>,
    len: usize,
}

impl HeapQueue {
    #[inline(always)]
    fn get(&self, k: usize) -> Entry {
        let p = k + 3;
        self.lines[p >> 2].0[p & 3]
    }

    #[inline(always)]
    fn set(&mut self, k: usize, e: Entry) {
        let p = k + 3;
        self.lines[p >> 2].0[p & 3] = e;
        self.position[entry_id(e) as usize] = k as u32;
    }

    #[inline(always)]
    fn sift_up(&mut self, mut k: usize, e: Entry) {
        while k > 0 {
            let parent = (k - 1) >> 2;
            let p = self.get(parent);
            if e < p {
                self.set(k, p);
                k = parent;
            } else {
                break;
            }
        }
        self.set(k, e);
    }

    #[inline(always)]
    fn sift_down(&mut self, mut k: usize, e: Entry) {
        let n = self.len;
        while 4 * k + 1 < n {
            let c = self.lines[k + 1].0;
            // Minimum of the four children without data-dependent branches.
            let (a, ia) = if c[1] < c[0] { (c[1], 1) } else { (c[0], 0) };
            let (b, ib) = if c[3] < c[2] { (c[3], 3) } else { (c[2], 2) };
            let (m, im) = if b < a { (b, ib) } else { (a, ia) };
            if m < e {
                self.set(k, m);
                k = 4 * k + 1 + im;
            } else {
                break;
            }
        }
        self.set(k, e);
    }

    fn heapify(&mut self) {
        let n = self.len;
        if n > 1 {
            for k in (0..=(n - 2) / 4).rev() {
                let e = self.get(k);
                self.sift_down(k, e);
            }
        }
    }
}

impl EventQueue for HeapQueue {
    const NAME: &'static str = "heap";

    fn key_of(&self, i: u32) -> f64 {
        entry_key(self.get(self.position[i as usize] as usize))
    }

    fn from_keys(keys: &[f64]) -> Self {
        let mut q = HeapQueue::default();
        q.rebuild(keys);
        q
    }

    fn rebuild(&mut self, keys: &[f64]) {
        let n = keys.len();
        self.len = n;
        // Slots 0..3 are padding, n + 3 entries, then sentinels to fill the last line and
        // one more line (the children line of the last nodes is always allocated).
        let lines = (n + 3).div_ceil(4) + 1;
        self.lines.clear();
        if self.lines.capacity() < lines {
            self.lines.reserve_exact(lines);
            crate::memory::advise_huge_pages(&self.lines);
        }
        self.lines.resize(lines, Line([SENTINEL; 4]));
        self.position.clear();
        self.position.resize(n, 0);
        for (i, &key) in keys.iter().enumerate() {
            self.set(i, entry(key, i as u32));
        }
        self.heapify();
    }

    #[inline]
    fn update(&mut self, i: u32, key: f64) {
        let k = self.position[i as usize] as usize;
        let old = self.get(k);
        let e = entry(key, i);
        if e < old {
            self.sift_up(k, e);
        } else {
            self.sift_down(k, e);
        }
    }

    #[inline]
    fn top(&mut self) -> Option<(u32, f64)> {
        if self.len == 0 {
            None
        } else {
            let e = self.get(0);
            Some((entry_id(e), entry_key(e)))
        }
    }

    #[inline]
    fn runners_up(&self) -> [u32; 4] {
        match self.lines.get(1) {
            Some(line) => line.0.map(entry_id),
            None => [u32::MAX; 4],
        }
    }

    fn memory_bytes(&self) -> usize {
        self.lines.capacity() * std::mem::size_of::<Line>()
            + self.position.capacity() * std::mem::size_of::<u32>()
    }
}

/// Particles per block of the [`BlockQueue`].
pub const BLOCK: usize = 32;

/// Heap bytes per particle of the default queue, rounded up: 8 for its keys, and per
/// block of [`BLOCK`] particles a 4-byte minimum and a 16-byte heap entry with its 4-byte
/// position (for resource estimates; [`EventQueue::memory_bytes`] is the exact figure).
pub(crate) const BYTES_PER_PARTICLE: usize = 10;

/// A two-level queue: particles in blocks of [`BLOCK`] consecutive indices, each
/// block's minimum `(key, index)` kept, and a [`HeapQueue`] over the block minima.
///
/// An update touches its block's keys (one contiguous 256-byte run, rescanned only
/// when the block's minimum got later) and sifts in a heap `BLOCK` times smaller,
/// which stays in cache even for `N = 1e5`, where a per-particle heap's lower
/// levels miss the cache at every sift. Exact `(time, index)` order: blocks hold
/// increasing index ranges, so ties between block minima broken by block index are
/// broken by particle index.
#[derive(Clone, Debug, Default)]
pub struct BlockQueue {
    /// Keys, padded with `+inf` to whole blocks.
    keys: Vec<f64>,
    /// Per block: the particle with the smallest `(key, index)`.
    block_min: Vec<u32>,
    /// Heap over the blocks, keyed by their minimum.
    heap: HeapQueue,
    n: usize,
}

impl BlockQueue {
    /// The smallest `(key, index)` of block `b`: the smallest key, then its first index.
    #[inline(always)]
    fn scan_block(&self, b: usize) -> u32 {
        let keys = &self.keys[b * BLOCK..(b + 1) * BLOCK];
        // Two passes: the minimum with four independent running minima (a short
        // dependency chain, and packed `min` instructions), then its first position.
        let mut m = [f64::INFINITY; 4];
        for chunk in keys.chunks_exact(4) {
            for l in 0..4 {
                m[l] = if chunk[l] < m[l] { chunk[l] } else { m[l] };
            }
        }
        let m01 = if m[1] < m[0] { m[1] } else { m[0] };
        let m23 = if m[3] < m[2] { m[3] } else { m[2] };
        let min = if m23 < m01 { m23 } else { m01 };
        let at = keys.iter().position(|&k| k == min).unwrap_or(0);
        (b * BLOCK + at) as u32
    }
}

impl EventQueue for BlockQueue {
    const NAME: &'static str = "block";

    fn key_of(&self, i: u32) -> f64 {
        self.keys[i as usize]
    }

    fn from_keys(keys: &[f64]) -> Self {
        let mut q = BlockQueue::default();
        q.rebuild(keys);
        q
    }

    fn rebuild(&mut self, keys: &[f64]) {
        let n = keys.len();
        let blocks = n.div_ceil(BLOCK);
        self.n = n;
        self.keys.clear();
        if self.keys.capacity() < blocks * BLOCK {
            self.keys.reserve_exact(blocks * BLOCK);
            crate::memory::advise_huge_pages(&self.keys);
        }
        self.keys.extend_from_slice(keys);
        self.keys.resize(blocks * BLOCK, f64::INFINITY);
        self.block_min.clear();
        let mut minima = Vec::with_capacity(blocks);
        for b in 0..blocks {
            let m = self.scan_block(b);
            self.block_min.push(m);
            minima.push(self.keys[m as usize]);
        }
        self.heap.rebuild(&minima);
    }

    #[inline]
    fn update(&mut self, i: u32, key: f64) {
        let b = i as usize / BLOCK;
        let old = std::mem::replace(&mut self.keys[i as usize], key);
        let m = self.block_min[b];
        if m == i {
            if key > old {
                // The minimum got later: it may have passed another particle of the block.
                let m2 = self.scan_block(b);
                self.block_min[b] = m2;
                self.heap.update(b as u32, self.keys[m2 as usize]);
            } else {
                self.heap.update(b as u32, key);
            }
        } else {
            let km = self.keys[m as usize];
            if key < km || (key == km && i < m) {
                self.block_min[b] = i;
                self.heap.update(b as u32, key);
            }
        }
    }

    #[inline]
    fn top(&mut self) -> Option<(u32, f64)> {
        if self.n == 0 {
            return None;
        }
        let (b, key) = self.heap.top()?;
        Some((self.block_min[b as usize], key))
    }

    #[inline]
    fn runners_up(&self) -> [u32; 4] {
        self.heap
            .runners_up()
            .map(|b| self.block_min.get(b as usize).copied().unwrap_or(u32::MAX))
    }

    fn memory_bytes(&self) -> usize {
        self.keys.capacity() * std::mem::size_of::<f64>()
            + self.block_min.capacity() * std::mem::size_of::<u32>()
            + self.heap.memory_bytes()
    }
}

/// The reference queue: the `priority-queue` crate (a hash-indexed binary
/// heap) with `ordered-float` keys. Simple and obviously right, several times
/// slower; used to check [`HeapQueue`] and [`BlockQueue`] event for event.
#[derive(Clone, Debug, Default)]
pub struct ReferenceQueue {
    queue: PriorityQueue<u32, Reverse<(OrderedFloat<f64>, u32)>>,
}

impl EventQueue for ReferenceQueue {
    const NAME: &'static str = "reference";

    fn key_of(&self, i: u32) -> f64 {
        self.queue
            .get_priority(&i)
            .map_or(f64::NAN, |Reverse((key, _))| key.into_inner())
    }

    fn from_keys(keys: &[f64]) -> Self {
        let mut q = ReferenceQueue {
            queue: PriorityQueue::with_capacity(keys.len()),
        };
        q.rebuild(keys);
        q
    }

    fn rebuild(&mut self, keys: &[f64]) {
        self.queue.clear();
        for (i, &key) in keys.iter().enumerate() {
            let i = i as u32;
            self.queue.push(i, Reverse((OrderedFloat(key), i)));
        }
    }

    fn update(&mut self, i: u32, key: f64) {
        self.queue
            .change_priority(&i, Reverse((OrderedFloat(key), i)));
    }

    fn top(&mut self) -> Option<(u32, f64)> {
        self.queue
            .peek()
            .map(|(&i, Reverse((key, _)))| (i, key.into_inner()))
    }

    fn memory_bytes(&self) -> usize {
        // The crate's internals are private: an estimate of its index map (item, priority,
        // hash) and its two index vectors.
        self.queue.capacity()
            * (std::mem::size_of::<(u32, Reverse<(OrderedFloat<f64>, u32)>)>()
                + 2 * std::mem::size_of::<usize>()
                + std::mem::size_of::<u64>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn drain_order<Q: EventQueue>(keys: &[f64], updates: &[(u32, f64)]) -> Vec<(u32, u64)> {
        let mut q = Q::from_keys(keys);
        for &(i, k) in updates {
            q.update(i, k);
        }
        // Drain by pushing each top to +inf.
        let mut out = Vec::new();
        for _ in 0..keys.len() {
            let (i, k) = q.top().expect("non-empty");
            out.push((i, k.to_bits()));
            q.update(i, f64::INFINITY);
        }
        out
    }

    #[test]
    fn fast_and_reference_agree_with_ties() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        // Many exact ties (keys on a coarse grid) exercise the index tie-break.
        let keys: Vec<f64> = (0..500)
            .map(|_| f64::from(rng.random_range(0..50u32)))
            .collect();
        let updates: Vec<(u32, f64)> = (0..2000)
            .map(|_| {
                (
                    rng.random_range(0..500u32),
                    f64::from(rng.random_range(0..50u32)),
                )
            })
            .collect();
        let a = drain_order::<HeapQueue>(&keys, &updates);
        let b = drain_order::<ReferenceQueue>(&keys, &updates);
        let d = drain_order::<BlockQueue>(&keys, &updates);
        assert_eq!(a, b);
        assert_eq!(a, d);
        // Sorted by (key, index).
        for w in a.windows(2) {
            let (ka, kb) = (f64::from_bits(w[0].1), f64::from_bits(w[1].1));
            assert!(ka < kb || (ka == kb && w[0].0 < w[1].0));
        }
    }

    #[test]
    fn empty_queue_has_no_top() {
        assert!(HeapQueue::from_keys(&[]).top().is_none());
        assert!(BlockQueue::from_keys(&[]).top().is_none());
        assert!(ReferenceQueue::from_keys(&[]).top().is_none());
    }
}
