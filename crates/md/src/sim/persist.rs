//! The saved engine state (checkpoints): encoding, decoding and validation.

#[allow(unused_imports)]
use super::*;

impl<V: Vector, Q: EventQueue> Simulation<V, Q> {
    /// The complete engine state as bytes (layout in [`crate::state`]): parameters, every
    /// per-particle record, the cell lists, the queue's keys, clocks, scale, counters, the ring
    /// of recent collisions and the progress detectors: everything that affects later events.
    /// Scratch buffers (re-filled before each use) and what the parameters determine (grid
    /// strides, stencil offsets, the pair-test kind) are rebuilt on load. The engine holds no
    /// RNG (it is used only by [`Simulation::new`]).
    ///
    /// Size: `24 d + 72` bytes per particle (120 for disks, 144 for spheres) plus 4 per cell
    /// and about 2 kB of header, scalars and the ring; a mixture adds its species table
    /// (format version 2; one species writes version 1, unchanged).
    pub fn state_bytes(&self) -> Vec<u8> {
        let n = self.n();
        let mut e = Encoder::default();
        e.bytes
            .reserve(n * (16 * V::D + 64) + 4 * self.heads.len() + 4096);
        e.bytes.extend_from_slice(STATE_MAGIC);
        // One species keeps the layout of version 1 (its checkpoints stay readable both ways);
        // a mixture adds its species after the parameters (version 2).
        e.u32(if self.params.mixture.is_some() {
            STATE_FORMAT_VERSION
        } else {
            1
        });
        e.u32(V::D as u32);
        e.str(Q::NAME);
        e.u64(n as u64);
        let p = &self.params;
        e.u64(p.n_particles as u64);
        e.f64(p.packing_fraction);
        e.f64(p.alpha);
        e.u8(u8::from(p.cell_side.is_some()));
        e.f64(p.cell_side.unwrap_or(0.0));
        e.f64(p.tc);
        e.f64(p.elastic_threshold);
        e.f64(p.rescale_below);
        if let Some(m) = &p.mixture {
            e.u32(m.species.len() as u32);
            for s in &m.species {
                e.str(&s.name);
                e.u64(s.count as u64);
                e.f64(s.mass);
                e.f64(s.diameter);
            }
            e.u8(u8::from(m.alpha0.is_some()));
            e.f64(m.alpha0.unwrap_or(0.0));
        }
        e.f64(self.geometry.side);
        e.u64(self.geometry.cells_per_axis as u64);
        e.f64(self.geometry.cell_side);
        let vector = |e: &mut Encoder, v: V| {
            for k in 0..V::D {
                e.f64(v.get(k));
            }
        };
        for h in &self.hot {
            vector(&mut e, h.pos);
            vector(&mut e, h.vel);
            e.f64(h.time);
            e.u32(h.counter);
        }
        for c in &self.cold {
            e.f64(c.t_coll);
            e.f64(c.t_cross);
            e.f64(c.t_last);
            e.u32(c.partner);
            e.u32(c.partner_counter);
            e.u32(c.cell);
            for &x in c.coords.as_ref() {
                e.i32(x);
            }
            for &x in c.image.as_ref() {
                e.i32(x);
            }
            e.u16(c.zero_streak);
            e.u8(c.cross_axis);
            e.u8(c.cross_dir as u8);
        }
        for l in &self.links {
            e.u32(l.next);
            e.u32(l.prev);
        }
        e.u64(self.heads.len() as u64);
        for &h in &self.heads {
            e.u32(h);
        }
        for i in 0..n as u32 {
            e.f64(self.queue.key_of(i));
        }
        for x in [
            self.now,
            self.engine_offset,
            self.real_base,
            self.scale,
            self.ln_scale,
            self.kinetic,
            self.kinetic_ref,
            self.alpha,
        ] {
            e.f64(x);
        }
        let c = self.counts;
        for x in [
            c.collisions,
            c.null_collisions,
            c.cell_crossings,
            c.invalidated,
            c.rescales,
            c.rebases,
            self.next_rebase_at,
        ] {
            e.u64(x);
        }
        for &id in &self.id_of_slot {
            e.u32(id);
        }
        e.f64(self.stall_time);
        e.u64(self.stall_count);
        e.u64(self.idle_events);
        e.f64(self.tc_engine);
        e.f64(self.threshold_engine_sq);
        for r in self.recent.iter() {
            e.f64(r.real_time);
            e.u32(r.i);
            e.u32(r.j);
        }
        e.u64(self.recent_next as u64);
        // Rough particles: a trailing section (smooth states end before it, byte for byte as
        // before; a build without rotation refuses it as bytes after the body's end).
        if let Some(r) = &self.rough {
            e.bytes.extend_from_slice(ROUGH_TAG);
            e.f64(r.roughness.beta);
            e.u8(u8::from(r.beta0.is_some()));
            e.f64(r.beta0.unwrap_or(0.0));
            e.u32(r.k as u32);
            for &k in &r.kappas {
                e.f64(k);
            }
            for w in &r.spin {
                for &x in w {
                    e.f64(x);
                }
            }
            e.f64(r.kinetic);
        }
        let sum = fnv1a64(&e.bytes);
        e.u64(sum);
        e.bytes
    }

    /// Writes [`Simulation::state_bytes`] to `w`.
    pub fn save_state(&self, mut w: impl std::io::Write) -> Result<(), MdError> {
        w.write_all(&self.state_bytes())
            .and_then(|()| w.flush())
            .map_err(|e| StateError::Io(e.to_string()).into())
    }

    /// Reads a state written by [`Simulation::save_state`] from `r` (to its end) and restores
    /// it: the result continues bit for bit as the saved simulation would have.
    pub fn load_state(mut r: impl std::io::Read) -> Result<Self, MdError> {
        let mut bytes = Vec::new();
        r.read_to_end(&mut bytes)
            .map_err(|e| StateError::Io(e.to_string()))?;
        Self::from_state_bytes(&bytes)
    }

    /// Restores a state from [`Simulation::state_bytes`]. Errors ([`MdError::State`]) name
    /// what is wrong: not a state (magic), another format version, dimension or queue, a
    /// truncated or altered file (checksum), or a value the engine cannot hold (every index,
    /// the cell lists and the slot permutation are checked, so a crafted state cannot make
    /// the engine read out of bounds or loop); never a panic.
    pub fn from_state_bytes(bytes: &[u8]) -> Result<Self, MdError> {
        Ok(Self::decode_state(bytes)?)
    }

    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub(super) fn decode_state(bytes: &[u8]) -> Result<Self, StateError> {
        let bad = |field: &'static str, why: String| StateError::Inconsistent { field, why };
        let mut d = Decoder::new(bytes);
        let magic =
            d.take(STATE_MAGIC.len(), "the magic number")
                .map_err(|_| StateError::Magic {
                    found: bytes[..bytes.len().min(8)].to_vec(),
                    expected: STATE_MAGIC,
                })?;
        if magic != STATE_MAGIC {
            return Err(StateError::Magic {
                found: magic.to_vec(),
                expected: STATE_MAGIC,
            });
        }
        let version = d.u32("the format version")?;
        if version != STATE_FORMAT_VERSION && version != 1 {
            return Err(StateError::Mismatch {
                field: "format version",
                found: version.to_string(),
                expected: format!("{STATE_FORMAT_VERSION} (the version this build reads)"),
            });
        }
        let dim = d.u32("the dimension")?;
        if dim as usize != V::D {
            return Err(StateError::Mismatch {
                field: "dimension",
                found: dim.to_string(),
                expected: format!("{} (the simulation restored into)", V::D),
            });
        }
        let queue = d.str("the queue name", 64)?;
        if queue != Q::NAME {
            return Err(StateError::Mismatch {
                field: "queue",
                found: format!("{queue:?}"),
                expected: format!("{:?} (the simulation restored into)", Q::NAME),
            });
        }
        let n64 = d.u64("the particle count")?;
        // The checksum covers every byte before it: check it before trusting any count.
        if bytes.len() < d.at + 8 {
            return Err(StateError::Truncated {
                field: "the body",
                offset: bytes.len(),
                len: bytes.len(),
            });
        }
        let body_end = bytes.len() - 8;
        let mut stored = [0u8; 8];
        stored.copy_from_slice(&bytes[body_end..]);
        let stored = u64::from_le_bytes(stored);
        let computed = fnv1a64(&bytes[..body_end]);
        if stored != computed {
            return Err(StateError::Checksum { stored, computed });
        }
        let mut d = Decoder::new(&bytes[..body_end]);
        d.take(d_header_len(&queue), "the header")?;
        let n = usize::try_from(n64)
            .ok()
            .filter(|&n| n >= 2 && n <= (u32::MAX / 2) as usize)
            .ok_or_else(|| bad("N", format!("{n64}: allowed 2 <= N <= 2^31 - 1")))?;
        let per_particle = 2 * 8 * V::D + 12 + 24 + 12 + 8 * V::D + 4 + 8 + 8 + 4;
        if d.remaining() < n.saturating_mul(per_particle) {
            return Err(StateError::Truncated {
                field: "the particles",
                offset: bytes.len(),
                len: bytes.len(),
            });
        }
        let params_n = d.u64("params.n_particles")?;
        if params_n != n64 {
            return Err(bad(
                "params.n_particles",
                format!("{params_n}, but N = {n}"),
            ));
        }
        let packing_fraction = d.f64("params.packing_fraction")?;
        let alpha = d.f64("params.alpha")?;
        let has_cell_side = d.u8("params.cell_side")?;
        let cell_side = d.f64("params.cell_side")?;
        let mut params = MdParams {
            n_particles: n,
            packing_fraction,
            alpha,
            cell_side: (has_cell_side != 0).then_some(cell_side),
            tc: d.f64("params.tc")?,
            elastic_threshold: d.f64("params.elastic_threshold")?,
            rescale_below: d.f64("params.rescale_below")?,
            mixture: None,
        };
        if version >= 2 {
            let k = d.u32("params.mixture")? as usize;
            if !(1..=crate::params::MAX_SPECIES).contains(&k) {
                return Err(bad("params.mixture", format!("{k} species")));
            }
            let mut species = Vec::with_capacity(k);
            for _ in 0..k {
                species.push(crate::params::Species {
                    name: d.str("params.mixture.name", 256)?,
                    count: d.u64("params.mixture.count")? as usize,
                    mass: d.f64("params.mixture.mass")?,
                    diameter: d.f64("params.mixture.diameter")?,
                });
            }
            let has_alpha0 = d.u8("params.mixture.alpha0")?;
            let alpha0 = d.f64("params.mixture.alpha0")?;
            params.mixture = Some(crate::params::Mixture {
                species,
                alpha0: (has_alpha0 != 0).then_some(alpha0),
            });
        }
        let geometry = params
            .geometry::<V>()
            .map_err(|e| bad("params", e.to_string()))?;
        let saved = Geometry {
            side: d.f64("geometry.side")?,
            cells_per_axis: d.u64("geometry.cells_per_axis")? as usize,
            cell_side: d.f64("geometry.cell_side")?,
        };
        if saved.side.to_bits() != geometry.side.to_bits()
            || saved.cells_per_axis != geometry.cells_per_axis
            || saved.cell_side.to_bits() != geometry.cell_side.to_bits()
        {
            return Err(bad(
                "geometry",
                format!("saved {saved:?}, but these parameters give {geometry:?} in this build"),
            ));
        }
        let m = geometry.cells_per_axis;
        let (stride, total, full_offsets, layer_offsets) = Self::layout(m);
        let vector = |d: &mut Decoder, field: &'static str| -> Result<V, StateError> {
            let mut v = V::zero();
            for k in 0..V::D {
                v.set(k, d.f64(field)?);
            }
            Ok(v)
        };
        let not_nan = |x: f64, field: &'static str| {
            if x.is_nan() {
                Err(bad(field, "NaN".to_string()))
            } else {
                Ok(x)
            }
        };
        let mut hot = Vec::with_capacity(n);
        advise_huge_pages(&hot);
        for _ in 0..n {
            hot.push(Hot {
                pos: vector(&mut d, "hot.pos")?,
                vel: vector(&mut d, "hot.vel")?,
                time: not_nan(d.f64("hot.time")?, "hot.time")?,
                counter: d.u32("hot.counter")?,
                species: 0,
            });
        }
        let index = |x: u32, limit: usize, field: &'static str| {
            if x == NONE || (x as usize) < limit {
                Ok(x)
            } else {
                Err(bad(field, format!("{x}, beyond {limit}")))
            }
        };
        let mut cold = Vec::with_capacity(n);
        advise_huge_pages(&cold);
        for slot in 0..n {
            let t_coll = not_nan(d.f64("cold.t_coll")?, "cold.t_coll")?;
            let t_cross = not_nan(d.f64("cold.t_cross")?, "cold.t_cross")?;
            let t_last = not_nan(d.f64("cold.t_last")?, "cold.t_last")?;
            let partner = index(d.u32("cold.partner")?, n, "cold.partner")?;
            let partner_counter = d.u32("cold.partner_counter")?;
            let cell = d.u32("cold.cell")?;
            let mut coords = V::Image::default();
            for x in coords.as_mut() {
                *x = d.i32("cold.coords")?;
                if !(0..m as i32).contains(x) {
                    return Err(bad("cold.coords", format!("{x} outside 0..{m}")));
                }
            }
            let mut image = V::Image::default();
            for x in image.as_mut() {
                *x = d.i32("cold.image")?;
            }
            let flat: u32 = coords
                .as_ref()
                .iter()
                .zip(&stride)
                .map(|(&c, &s)| c as u32 * s)
                .sum();
            if cell != flat {
                return Err(bad(
                    "cold.cell",
                    format!("slot {slot}: cell {cell}, but its coordinates give {flat}"),
                ));
            }
            let zero_streak = d.u16("cold.zero_streak")?;
            let cross_axis = d.u8("cold.cross_axis")?;
            let cross_dir = d.u8("cold.cross_dir")? as i8;
            if cross_axis as usize >= V::D || !(cross_dir == 1 || cross_dir == -1) {
                return Err(bad(
                    "cold.cross_axis",
                    format!("slot {slot}: axis {cross_axis}, direction {cross_dir}"),
                ));
            }
            cold.push(Cold {
                t_coll,
                t_cross,
                t_last,
                partner,
                partner_counter,
                cell,
                coords,
                image,
                zero_streak,
                cross_axis,
                cross_dir,
            });
        }
        let mut links = Vec::with_capacity(n);
        advise_huge_pages(&links);
        for _ in 0..n {
            links.push(Link {
                next: index(d.u32("links.next")?, n, "links.next")?,
                prev: index(d.u32("links.prev")?, n, "links.prev")?,
            });
        }
        let cells = d.u64("heads.len")?;
        if cells != total as u64 {
            return Err(bad("heads", format!("{cells} cells, the grid has {total}")));
        }
        if d.remaining() < total.saturating_mul(4) {
            return Err(StateError::Truncated {
                field: "heads",
                offset: d.at,
                len: bytes.len(),
            });
        }
        let mut heads = Vec::with_capacity(total);
        advise_huge_pages(&heads);
        for _ in 0..total {
            heads.push(index(d.u32("heads")?, n, "heads")?);
        }
        // Every list well formed: each particle in exactly one list, the one of its cell, with
        // matching back links (so no walk can loop).
        let mut seen = vec![false; n];
        for (c, &head) in heads.iter().enumerate() {
            let (mut j, mut prev) = (head, NONE);
            while j != NONE {
                let slot = j as usize;
                if seen[slot] || links[slot].prev != prev || cold[slot].cell as usize != c {
                    return Err(bad(
                        "links",
                        format!("the list of cell {c} is broken at slot {slot}"),
                    ));
                }
                seen[slot] = true;
                prev = j;
                j = links[slot].next;
            }
        }
        if let Some(slot) = seen.iter().position(|&s| !s) {
            return Err(bad("links", format!("slot {slot} is in no cell list")));
        }
        let mut keys = Vec::with_capacity(n);
        for _ in 0..n {
            keys.push(not_nan(d.f64("queue keys")?, "queue keys")?);
        }
        let now = d.f64("now")?;
        let engine_offset = d.f64("engine_offset")?;
        let real_base = d.f64("real_base")?;
        let scale = d.f64("scale")?;
        let ln_scale = d.f64("ln_scale")?;
        let kinetic = d.f64("kinetic")?;
        let kinetic_ref = d.f64("kinetic_ref")?;
        let alpha_now = d.f64("alpha")?;
        let counts = EventCounts {
            collisions: d.u64("counts")?,
            null_collisions: d.u64("counts")?,
            cell_crossings: d.u64("counts")?,
            invalidated: d.u64("counts")?,
            rescales: d.u64("counts")?,
            rebases: d.u64("counts")?,
        };
        let next_rebase_at = d.u64("next_rebase_at")?;
        let mut id_of_slot = Vec::with_capacity(n);
        let mut slot_of_id = vec![NONE; n];
        for slot in 0..n {
            let id = d.u32("id_of_slot")?;
            if id as usize >= n || slot_of_id[id as usize] != NONE {
                return Err(bad(
                    "id_of_slot",
                    format!("slot {slot}: id {id} out of range or repeated"),
                ));
            }
            slot_of_id[id as usize] = slot as u32;
            id_of_slot.push(id);
        }
        let stall_time = d.f64("stall_time")?;
        let stall_count = d.u64("stall_count")?;
        let idle_events = d.u64("idle_events")?;
        let tc_engine = d.f64("tc_engine")?;
        let threshold_engine_sq = d.f64("threshold_engine_sq")?;
        let mut recent = Box::new([Recent::default(); RECENT]);
        for r in recent.iter_mut() {
            r.real_time = d.f64("recent")?;
            r.i = d.u32("recent")?;
            r.j = d.u32("recent")?;
            if r.i as usize >= n || r.j as usize >= n {
                return Err(bad("recent", format!("slots {} {} beyond N", r.i, r.j)));
            }
        }
        let recent_next = d.u64("recent_next")? as usize;
        if recent_next >= RECENT {
            return Err(bad("recent_next", format!("{recent_next} >= {RECENT}")));
        }
        let rough = if d.remaining() > 0 {
            let tag = d.take(ROUGH_TAG.len(), "the rough section")?;
            if tag != ROUGH_TAG {
                return Err(bad(
                    "the body",
                    format!("{} bytes after its end", d.remaining() + ROUGH_TAG.len()),
                ));
            }
            let beta = d.f64("rough.beta")?;
            let has_beta0 = d.u8("rough.beta0")?;
            let beta0 = d.f64("rough.beta0")?;
            let k = d.u32("rough.kappa")? as usize;
            let species = params.mixture.as_ref().map_or(1, |m| m.species.len());
            if k != species {
                return Err(bad(
                    "rough.kappa",
                    format!("{k} values for {species} species"),
                ));
            }
            let mut kappas = Vec::with_capacity(k);
            for _ in 0..k {
                kappas.push(d.f64("rough.kappa")?);
            }
            let max = if V::D == 2 { 1.0 } else { 2.0 / 3.0 };
            let beta0 = (has_beta0 != 0).then_some(beta0);
            let betas_ok = [Some(beta), beta0]
                .iter()
                .flatten()
                .all(|b| (-1.0..=1.0).contains(b));
            if !(betas_ok && kappas.iter().all(|&x| x > 0.0 && x <= max)) {
                return Err(bad(
                    "rough",
                    format!(
                        "beta = {beta}, beta0 = {beta0:?}, kappa = {kappas:?}: allowed -1 <= beta \
                         <= 1, 0 < kappa <= {max}"
                    ),
                ));
            }
            if d.remaining() < n.saturating_mul(24) {
                return Err(StateError::Truncated {
                    field: "rough.spin",
                    offset: bytes.len(),
                    len: bytes.len(),
                });
            }
            let mut spin = Vec::with_capacity(n);
            for _ in 0..n {
                let w = [
                    d.f64("rough.spin")?,
                    d.f64("rough.spin")?,
                    d.f64("rough.spin")?,
                ];
                if !w.iter().all(|x| x.is_finite()) {
                    return Err(bad("rough.spin", format!("{w:?}: allowed finite numbers")));
                }
                spin.push(w);
            }
            let kinetic = d.f64("rough.kinetic")?;
            let (masses, species_of_id) = match &params.mixture {
                None => (vec![1.0], Vec::new()),
                Some(m) => (
                    m.species.iter().map(|s| s.mass).collect(),
                    (0..n).map(|id| m.species_of(id) as u32).collect(),
                ),
            };
            let first = super::Roughness {
                beta,
                kappa: kappas[0],
            };
            let mut state = RoughState::new(first, beta0, kappas, masses, species_of_id, spin);
            state.kinetic = kinetic;
            Some(Box::new(state))
        } else {
            None
        };
        if d.remaining() != 0 {
            return Err(bad(
                "the body",
                format!("{} bytes after its end", d.remaining()),
            ));
        }

        if !(0.0..=1.0).contains(&alpha_now) {
            return Err(bad(
                "alpha",
                format!("{alpha_now}: allowed 0 <= alpha <= 1"),
            ));
        }
        let mut sim = Simulation {
            params,
            geometry,
            m: m as i32,
            stride,
            full_offsets,
            layer_offsets,
            hot,
            cold,
            links,
            heads,
            queue: Q::from_keys(&keys),
            scratch_keys: keys,
            now,
            engine_offset,
            real_base,
            scale,
            ln_scale,
            kinetic,
            kinetic_ref,
            alpha: alpha_now,
            counts,
            next_rebase_at,
            id_of_slot,
            slot_of_id,
            sort_scratch: Vec::with_capacity(n),
            new_of_old: vec![0; n],
            branchless: packing_fraction >= BRANCHLESS_FROM_PHI,
            avx: cpu_has_avx(),
            stall_time,
            stall_count,
            idle_events,
            tc_engine,
            threshold_engine_sq,
            recent,
            recent_next,
            mix: None,
            rough,
        };
        // Species follow from the ids (blocks in species order) and the parameters.
        if let Some(mixture) = &sim.params.mixture {
            sim.mix = Some(Box::new(MixTables::new(mixture, alpha_now)));
            for (slot, h) in sim.hot.iter_mut().enumerate() {
                h.species = mixture.species_of(sim.id_of_slot[slot] as usize) as u32;
            }
        }
        sim.scratch_keys.clear();
        Ok(sim)
    }
}

/// Marks the rough section at the end of a state.
const ROUGH_TAG: &[u8; 8] = b"ROUGH\0\0\x01";

/// Bytes of the header before the body: magic, version, dimension, queue name, N.
pub(super) fn d_header_len(queue: &str) -> usize {
    STATE_MAGIC.len() + 4 + 4 + 4 + queue.len() + 8
}
