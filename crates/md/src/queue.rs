//! The event calendar: one pending event per particle (its earliest), keyed
//! by particle index.
//!
//! All implementations order events by the same deterministic total order:
//! by time, then by particle index. So for the same inputs they yield the
//! identical event sequence, which tests check.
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

/// The default queue of the engine: the two-level [`BlockQueue`] (blocks under a winner
/// tree). Measured with `haff bench md` against the former blocks of 32 under a 4-ary
/// heap: 18% more collisions/s for dilute gases (`phi = 5e-4`, where the queue was a
/// quarter of the time, now an eighth), 8-11% for dense ones (`phi = 0.45` in 3D, `0.7` in
/// 2D), 18-26% at `N = 1e6`. The 4-ary [`HeapQueue`] alone is slower still for `N >= 1e5`,
/// where its lower levels miss the cache. A calendar (bucket) queue (Brown, Commun. ACM 31,
/// 1220 (1988): intrusive bucket lists, O(1) updates, width from the spread of the keys)
/// measured slower than both twice: in an earlier version, and again against this one
/// (issue 11, `haff bench md`, three alternating runs on an AMD EPYC: 142 k vs 172 k
/// collisions/s for disks at `phi = 5e-4`, 43 k vs 53 k for spheres, 230 k vs 400 k at
/// `N = 1e6`): 16% fewer instructions, but its bucket-list walks mispredict, and every
/// scanned entry's key is a random load. It was dropped again.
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

/// `-0.0` and `0.0` get the same bits (`+ 0.0`), as in the [`ReferenceQueue`] (equal keys,
/// ordered by index).
#[inline(always)]
fn entry(key: f64, id: u32) -> Entry {
    (u128::from(key_bits(key + 0.0)) << 32) | u128::from(id)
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

/// Particles per block of the [`BlockQueue`] (a multiple of 16: the block scan works on
/// groups of sixteen keys). 16 counted fewer instructions per event than 8 or 32 in the
/// dilute benchmarks (a scan of 8 more keys costs more than one more tree level).
pub const BLOCK: usize = 16;
const _: () = assert!(BLOCK % 16 == 0 && BLOCK <= 64);

/// Heap bytes per particle of the default queue, rounded up: 8 for its keys, and per
/// block of [`BLOCK`] particles at most four 16-byte tree nodes (the tree has two nodes
/// per leaf, and its leaves are the blocks rounded up to a power of two), so 4 more for
/// `BLOCK = 16` (for resource estimates; [`EventQueue::memory_bytes`] is the exact figure).
pub(crate) const BYTES_PER_PARTICLE: usize = 8 + 4 * 16 / BLOCK;

/// A node of the [`BlockQueue`]'s tree: a particle and its key's order-preserving bits.
/// 16 bytes, aligned: a node and its sibling share a cache line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(16))]
struct Node {
    key: u64,
    id: u32,
}

impl Node {
    /// Pads the tree past the last block: after every real node in the order (a `+inf`
    /// key has bits below `u64::MAX`); its particle `u32::MAX` means "none".
    const PAD: Node = Node {
        key: u64::MAX,
        id: u32::MAX,
    };

    /// `-0.0` and `0.0` get the same bits (`+ 0.0` turns the one into the other): they
    /// are equal keys, ordered by index, as in the block scan and the [`ReferenceQueue`].
    #[inline(always)]
    fn new(key: f64, id: u32) -> Node {
        Node {
            key: key_bits(key + 0.0),
            id,
        }
    }
}

/// `winner` becomes `sibling` if `sibling`'s key bits are below `limit` (a plain
/// comparison of the key bits, or a `<=` expressed as `<` of the bits minus one).
///
/// A conditional move, not a branch: which of two subtrees holds the smaller key is a coin
/// toss near the root, so a branch there mispredicts every other time. (LLVM turns a
/// select on the loop-carried winner into a branch, hence the `asm!`.)
#[inline(always)]
fn take_if_below(winner: &mut Node, sibling: Node, limit: u64) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: register-only instructions (a compare and two conditional moves).
    unsafe {
        std::arch::asm!(
            "cmp {limit}, {wk}",
            "cmovb {wk}, {sk}",
            "cmovb {wi:e}, {si:e}",
            limit = in(reg) limit,
            sk = in(reg) sibling.key,
            si = in(reg) sibling.id,
            wk = inout(reg) winner.key,
            wi = inout(reg) winner.id,
            options(pure, nomem, nostack),
        );
    }
    #[cfg(not(target_arch = "x86_64"))]
    if limit < winner.key {
        *winner = sibling;
    }
}

/// Four tree nodes on one cache line: two sibling pairs (a replay step reads one line).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct NodeLine([Node; 4]);

/// The keys of one block, on whole cache lines (aligned loads in the block scan).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct KeyBlock([f64; BLOCK]);

/// A two-level queue: particles in blocks of [`BLOCK`] consecutive indices, and a
/// winner (tournament) tree over the blocks whose leaves hold each block's minimum
/// `(key, index)` and whose every inner node holds the smaller of its two children.
///
/// Why this shape: nearly every update is of the top particle, whose key grows (a cell
/// crossing or a collision moves its next event on). That update rescans its block (one
/// or two cache lines, branch-free) and replays the path from the block's leaf to the
/// root: one comparison of the path's entry with the sibling per level. The path is
/// known from the block index alone, so all its loads issue at once (a heap's sift-down
/// path depends on each comparison: at `N = 1e6`, where the lower levels miss the cache,
/// its misses come one after the other), and a replay has no data-dependent branch.
/// An update of a particle that is not its block's minimum and stays so touches only
/// its key.
///
/// Exact `(time, index)` order: blocks hold increasing index ranges, left subtrees lower
/// ones, so a tie of keys won by the left child and, within a block, by the first position
/// is won by the lower particle index.
#[derive(Clone, Debug, Default)]
pub struct BlockQueue {
    /// Keys, padded with `+inf` to whole blocks.
    keys: Vec<KeyBlock>,
    /// The winner tree: node 1 the root, node `k`'s children `2k` and `2k + 1`, the leaf of
    /// block `b` node `leaves + b`; leaves past the last block are [`Node::PAD`] (node 0 is
    /// unused). A node is the smaller of its children by `(key, index)`: by key, and on a
    /// tie the left child (lower indices), so it is the smallest of its subtree. Node `k`
    /// is entry `k % 4` of line `k / 4`.
    tree: Vec<NodeLine>,
    /// Number of leaves (a power of two, at least 1).
    leaves: usize,
    /// Tree depth: `leaves = 1 << depth`.
    depth: u32,
    n: usize,
}

/// The smallest `(key, index)` of `keys`, the block starting at particle `first`.
///
/// Two passes over the block, both branch-free: the minimum key (eight independent running
/// minima), then the first position holding it (a bit mask of equal keys).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn scan_block(keys: &KeyBlock, first: usize) -> Node {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of the x86-64 baseline; every load reads two keys inside `keys`,
    // whose start is 64-byte aligned (`KeyBlock`), so each aligned 16-byte load is aligned.
    unsafe {
        let p = keys.0.as_ptr();
        let load = |j: usize| _mm_load_pd(p.add(j));
        // `minpd(a, b)` is `a < b ? a : b`: no NaN is ever stored, so this is the minimum.
        let mut m = [load(0), load(2), load(4), load(6)];
        for g in (8..BLOCK).step_by(8) {
            for (l, ml) in m.iter_mut().enumerate() {
                *ml = _mm_min_pd(load(g + 2 * l), *ml);
            }
        }
        let m01 = _mm_min_pd(m[0], m[1]);
        let m23 = _mm_min_pd(m[2], m[3]);
        let pair = _mm_min_pd(m01, m23);
        let low = _mm_min_sd(pair, _mm_unpackhi_pd(pair, pair));
        let min = _mm_unpacklo_pd(low, low);
        // One bit per key equal to the minimum: compare eight keys (four 2-lane masks),
        // keep one 32-bit half of each 64-bit lane, narrow to bytes, take the sign bits.
        let mut mask = 0u64;
        for g in (0..BLOCK).step_by(16) {
            let eq = |j: usize| _mm_castpd_ps(_mm_cmpeq_pd(load(g + j), min));
            let q0 = _mm_castps_si128(_mm_shuffle_ps::<0b10_00_10_00>(eq(0), eq(2)));
            let q1 = _mm_castps_si128(_mm_shuffle_ps::<0b10_00_10_00>(eq(4), eq(6)));
            let q2 = _mm_castps_si128(_mm_shuffle_ps::<0b10_00_10_00>(eq(8), eq(10)));
            let q3 = _mm_castps_si128(_mm_shuffle_ps::<0b10_00_10_00>(eq(12), eq(14)));
            let bytes = _mm_packs_epi16(_mm_packs_epi32(q0, q1), _mm_packs_epi32(q2, q3));
            mask |= (_mm_movemask_epi8(bytes) as u32 as u64) << g;
        }
        let at = mask.trailing_zeros() as usize;
        Node::new(_mm_cvtsd_f64(low), (first + at) as u32)
    }
}

/// The smallest `(key, index)` of `keys`, the block starting at particle `first`
/// (portable version: the minimum key, then its first position).
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn scan_block(keys: &KeyBlock, first: usize) -> Node {
    let mut m = [f64::INFINITY; 8];
    for chunk in keys.0.chunks_exact(8) {
        for (ml, &k) in m.iter_mut().zip(chunk) {
            *ml = if k < *ml { k } else { *ml };
        }
    }
    let min = m
        .iter()
        .fold(f64::INFINITY, |a, &b| if b < a { b } else { a });
    let at = keys.0.iter().position(|&k| k == min).unwrap_or(0);
    Node::new(min, (first + at) as u32)
}

impl BlockQueue {
    #[inline(always)]
    fn node(&self, k: usize) -> Node {
        self.tree[k >> 2].0[k & 3]
    }

    #[inline(always)]
    fn set_node(&mut self, k: usize, node: Node) {
        self.tree[k >> 2].0[k & 3] = node;
    }

    /// Set the leaf of block `b` to `leaf` and replay the path to the root: every node on
    /// it becomes the smaller of its child on the path and that child's sibling.
    #[inline(always)]
    fn replay(&mut self, b: usize, leaf: Node) {
        let mut k = self.leaves + b;
        assert!(k < 4 * self.tree.len(), "block {b} out of range");
        let tree = self.tree.as_mut_ptr().cast::<Node>();
        let mut winner = leaf;
        // SAFETY: the lines hold `4 * tree.len() >= 2 * leaves` nodes contiguously
        // (`NodeLine` is an array of four without padding) and `k < 4 * tree.len()`
        // (checked above); `k ^ 1` stays below `2 * leaves` (a power of two) and `k` only
        // shrinks.
        unsafe {
            *tree.add(k) = winner;
            let step = |k: &mut usize, winner: &mut Node| {
                let sibling = *tree.add(*k ^ 1);
                // A left sibling (`k` odd) wins ties: `sibling.key <= winner.key` is
                // `sibling.key - 1 < winner.key` (no key but a NaN has bits 0: `-inf`
                // has `2^52 - 1`).
                let limit = sibling.key.wrapping_sub(*k as u64 & 1);
                take_if_below(winner, sibling, limit);
                *k >>= 1;
                *tree.add(*k) = *winner;
            };
            if self.depth & 1 == 1 {
                step(&mut k, &mut winner);
            }
            for _ in 0..self.depth / 2 {
                step(&mut k, &mut winner);
                step(&mut k, &mut winner);
            }
        }
    }

    /// Start loading what the update of block `b` will read: its keys and the lowest
    /// [`PREFETCH_LEVELS`] nodes of its path (the upper levels stay cached).
    #[inline(always)]
    fn prefetch_block(&self, b: usize) {
        prefetch(&self.keys, b, 0);
        prefetch(&self.keys, b, 64);
        let mut k = self.leaves + b;
        for _ in 0..PREFETCH_LEVELS {
            prefetch(&self.tree, k >> 2, 0);
            k >>= 1;
        }
    }
}

/// Trees with this many leaves (blocks) or more prefetch the top's block and path in
/// [`EventQueue::top`]: by its update (after the event's prediction) the loads have
/// landed. Smaller trees (up to `N = 64 Ki` particles, 128 KiB of nodes) stay in cache.
const PREFETCH_FROM_LEAVES: usize = 1 << 12;

/// Path levels prefetched: the levels of more than 2 Ki nodes (32 KiB) for `N = 1e6`.
const PREFETCH_LEVELS: usize = 6;

/// A hint to load the cache line at byte `offset` of `data[j]` (nothing if `j` is out
/// of range). No effect on results.
#[inline(always)]
fn prefetch<T>(data: &[T], j: usize, offset: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(p) = data.get(j) {
        // SAFETY: a prefetch has no architectural effect, even of an invalid address;
        // this one is inside (or one line past the start of) a live element.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                (p as *const T).cast::<i8>().wrapping_add(offset),
            );
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (data, j, offset);
}

impl EventQueue for BlockQueue {
    const NAME: &'static str = "block";

    fn key_of(&self, i: u32) -> f64 {
        let i = i as usize;
        self.keys[i / BLOCK].0[i % BLOCK]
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
        if self.keys.capacity() < blocks {
            self.keys.reserve_exact(blocks);
            crate::memory::advise_huge_pages(&self.keys);
        }
        self.keys.extend(keys.chunks(BLOCK).map(|chunk| {
            let mut block = KeyBlock([f64::INFINITY; BLOCK]);
            block.0[..chunk.len()].copy_from_slice(chunk);
            block
        }));
        self.leaves = blocks.max(1).next_power_of_two();
        self.depth = self.leaves.trailing_zeros();
        self.tree.clear();
        self.tree
            .resize((2 * self.leaves).div_ceil(4), NodeLine([Node::PAD; 4]));
        for b in 0..blocks {
            let leaf = scan_block(&self.keys[b], b * BLOCK);
            self.set_node(self.leaves + b, leaf);
        }
        for k in (1..self.leaves).rev() {
            let (left, right) = (self.node(2 * k), self.node(2 * k + 1));
            self.set_node(k, if right.key < left.key { right } else { left });
        }
    }

    #[inline]
    fn update(&mut self, i: u32, key: f64) {
        let (b, slot) = (i as usize / BLOCK, i as usize % BLOCK);
        let old = std::mem::replace(&mut self.keys[b].0[slot], key);
        let leaf = self.node(self.leaves + b);
        let new = Node::new(key, i);
        let new_leaf = if leaf.id == i {
            if key <= old {
                // The minimum got earlier (or stayed): it stays the block's minimum.
                new
            } else {
                // The minimum got later: it may have passed another particle of the block.
                scan_block(&self.keys[b], b * BLOCK)
            }
        } else if (new.key, new.id) < (leaf.key, leaf.id) {
            new
        } else {
            // Not the block's minimum before nor after: the tree is unchanged.
            return;
        };
        self.replay(b, new_leaf);
    }

    #[inline]
    fn top(&mut self) -> Option<(u32, f64)> {
        if self.n == 0 {
            return None;
        }
        let root = self.node(1);
        if self.leaves >= PREFETCH_FROM_LEAVES {
            self.prefetch_block(root.id as usize / BLOCK);
        }
        Some((root.id, key_from_bits(root.key)))
    }

    #[inline]
    fn runners_up(&self) -> [u32; 4] {
        // The winners of the siblings of the top's path below the root: the second-smallest
        // entry is in the sibling subtree at depth `d` with probability about `2^-d` (its
        // share of the particles), so these four hold it nearly always (15 in 16).
        let mut out = [u32::MAX; 4];
        if self.n == 0 {
            return out;
        }
        let leaf = self.leaves + self.node(1).id as usize / BLOCK;
        for (d, o) in (1..=self.depth.min(4)).zip(out.iter_mut()) {
            *o = self.node((leaf >> (self.depth - d)) ^ 1).id;
        }
        out
    }

    fn memory_bytes(&self) -> usize {
        self.keys.capacity() * std::mem::size_of::<KeyBlock>()
            + self.tree.capacity() * std::mem::size_of::<NodeLine>()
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

    /// A key drawn from a mix that exercises ties (a coarse grid), `0`, `+inf` and
    /// continuous values; `negative_zero` adds `-0.0`, equal to `0.0`.
    fn mixed_key<R: Rng>(rng: &mut R, base: f64, negative_zero: bool) -> f64 {
        match rng.random_range(0..10u32) {
            0 => f64::INFINITY,
            1 => 0.0,
            2 if negative_zero => -0.0,
            3..=5 => base + f64::from(rng.random_range(0..8u32)),
            _ => base + 8.0 * rng.random::<f64>(),
        }
    }

    /// An engine-like run: the top's key moves on (a crossing or a collision), now and
    /// then another particle's key changes either way; returns every top, compared by key
    /// value (so `-0.0` and `0.0` agree) and particle.
    fn event_run<Q: EventQueue>(n: usize, seed: u64, negative_zero: bool) -> Vec<(u32, f64)> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let keys: Vec<f64> = (0..n)
            .map(|_| mixed_key(&mut rng, 0.0, negative_zero))
            .collect();
        let mut q = Q::from_keys(&keys);
        let mut tops = Vec::new();
        for step in 0..(20 * n).min(200_000) {
            let (i, t) = q.top().expect("n > 0");
            assert_eq!(q.key_of(i), t);
            tops.push((i, t));
            let base = if t.is_finite() { t } else { 0.0 };
            q.update(i, base + mixed_key(&mut rng, 0.0, false).min(8.0));
            if step % 3 == 0 {
                let j = rng.random_range(0..n as u32);
                q.update(j, mixed_key(&mut rng, base, negative_zero));
            }
            if step % 997 == 0 {
                // A rebuild from the current keys (as after a rebase) keeps the order.
                let now: Vec<f64> = (0..n as u32).map(|j| q.key_of(j)).collect();
                q.rebuild(&now);
            }
        }
        tops
    }

    #[test]
    fn queues_agree_top_for_top_in_engine_like_runs() {
        // Sizes around one block and around powers of two of blocks (padding leaves).
        // 70_000 particles: a tree large enough to prefetch (PREFETCH_FROM_LEAVES).
        for (s, n) in [
            1, 2, 3, 15, 16, 17, 31, 32, 33, 64, 65, 200, 513, 2049, 70_000,
        ]
        .into_iter()
        .enumerate()
        {
            let reference = event_run::<ReferenceQueue>(n, s as u64, false);
            assert_eq!(
                event_run::<BlockQueue>(n, s as u64, false),
                reference,
                "n = {n}"
            );
            assert_eq!(
                event_run::<HeapQueue>(n, s as u64, false),
                reference,
                "n = {n}"
            );
            let with_zeros = event_run::<ReferenceQueue>(n, 100 + s as u64, true);
            assert_eq!(
                event_run::<BlockQueue>(n, 100 + s as u64, true),
                with_zeros,
                "n = {n} with -0.0"
            );
            assert_eq!(
                event_run::<HeapQueue>(n, 100 + s as u64, true),
                with_zeros,
                "n = {n} with -0.0 (heap)"
            );
        }
    }

    /// Nanoseconds per event of a dilute-gas-like load: the top's key moves on by a
    /// uniform fraction of the key spread (a cell crossing), every tenth event another
    /// particle's too (a collision partner); the sum of the tops keeps the work alive.
    fn time_events<Q: EventQueue>(n: usize, events: usize) -> (f64, f64) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let keys: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
        let mut q = Q::from_keys(&keys);
        let mut sum = 0.0;
        let start = std::time::Instant::now();
        for e in 0..events {
            let (i, t) = q.top().expect("n > 0");
            sum += t;
            q.update(i, t + rng.random::<f64>());
            if e % 10 == 0 {
                let j = rng.random_range(0..n as u32);
                q.update(j, t + rng.random::<f64>());
            }
        }
        (start.elapsed().as_secs_f64() * 1e9 / events as f64, sum)
    }

    /// Not a check: the queues' speed for the record
    /// (`cargo test --release -p haff-md --lib queue_speed -- --ignored --nocapture`).
    #[test]
    #[ignore = "a benchmark: run by hand"]
    fn queue_speed() {
        for n in [10_000, 100_000, 1_000_000] {
            let events = 4_000_000;
            let (block, a) = time_events::<BlockQueue>(n, events);
            let (heap, b) = time_events::<HeapQueue>(n, events);
            assert_eq!(a, b);
            println!("N = {n:>8}: BlockQueue {block:6.1} ns/event, HeapQueue {heap:6.1} ns/event");
        }
    }

    #[test]
    fn empty_queue_has_no_top() {
        assert!(HeapQueue::from_keys(&[]).top().is_none());
        assert!(BlockQueue::from_keys(&[]).top().is_none());
        assert!(ReferenceQueue::from_keys(&[]).top().is_none());
    }
}
