//! Events that change the state: the binary collision (with the collapse protections and
//! the zero-time streak), the cell-wall crossing, and the collapse report.

#[allow(unused_imports)]
use super::*;

impl<V: Vector, Q: EventQueue> Simulation<V, Q> {
    #[inline(always)]
    pub(super) fn advance_particle(&mut self, i: u32) {
        let now = self.now;
        let h = &mut self.hot[i as usize];
        h.pos += h.vel * (now - h.time);
        h.time = now;
    }

    /// Separation `r_i - r_j` of two particles at their (common) current time, imaged
    /// through their cells exactly as a prediction images them; minimum image if the
    /// cells are not adjacent (only possible through round-off at a wall).
    pub(super) fn separation(&self, i: u32, j: u32) -> V {
        let ci = self.cold[i as usize].coords;
        let cj = self.cold[j as usize].coords;
        let mut shift = V::zero();
        let side = self.geometry.side;
        let mut adjacent = true;
        for k in 0..V::D {
            let (a, b) = (ci.as_ref()[k], cj.as_ref()[k]);
            let mut found = false;
            for o in 0..3 {
                let (ck, sk) = self.axis_neighbour(a, o);
                if ck == b {
                    shift.set(k, sk);
                    found = true;
                    break;
                }
            }
            adjacent &= found;
        }
        let ri = self.current_pos(i);
        let rj = self.current_pos(j);
        if adjacent {
            ri - (rj + shift)
        } else {
            let mut r = ri - rj;
            for k in 0..V::D {
                let x = r.get(k);
                r.set(k, x - side * (x / side).round());
            }
            r
        }
    }

    // The negated comparison is deliberate: it also catches NaN.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub(super) fn collide<O: EventObserver>(
        &mut self,
        i: u32,
        j: u32,
        observer: &mut O,
    ) -> Result<bool, MdError> {
        let now = self.now;
        self.advance_particle(i);
        self.advance_particle(j);
        let r = self.separation(i, j);
        let (vi, vj) = (self.hot[i as usize].vel, self.hot[j as usize].vel);
        let g = vi - vj;
        let b = r.dot(g);
        if !(b < 0.0) {
            // Grazing contact that round-off turned receding: nothing to do but re-predict
            // (the same expression now gives b >= 0, so this cannot repeat).
            self.counts.null_collisions += 1;
            for p in [i, j] {
                self.predict_full(p);
                let k = self.key(p);
                self.queue.update(p, k);
            }
            return Ok(false);
        }
        let r2 = r.length_squared();
        // One species: equal masses (each takes half the impulse), restitution `alpha`. A
        // mixture: the pair's restitution, its masses' shares `m_j/(m_i+m_j)`, `m_i/(m_i+m_j)`
        // and half the reduced mass, from the tables (the same operations: equal unit masses
        // give the one-species bits).
        let (mut alpha, share_i, share_j, half_mu) = match self.mix.as_deref() {
            None => (self.alpha, 0.5, 0.5, 0.25),
            Some(t) => {
                let (si, sj) = (
                    self.hot[i as usize].species as usize,
                    self.hot[j as usize].species as usize,
                );
                (
                    t.alpha[si * t.k + sj],
                    t.share[si * t.k + sj],
                    t.share[sj * t.k + si],
                    t.half_reduced_mass[si * t.k + sj],
                )
            }
        };
        if alpha < 1.0 {
            let (ti, tj) = (self.cold[i as usize].t_last, self.cold[j as usize].t_last);
            // TC model: elastic if either collided less than tc ago (real time, held in
            // engine units as tc / S).
            let tc = self.tc_engine;
            if tc > 0.0 && (now - ti < tc || now - tj < tc) {
                alpha = 1.0;
            }
            // Elastic below a normal relative speed |s.g| = |b| / |r| (real velocity units,
            // held in engine units squared as (threshold S)^2).
            if self.threshold_engine_sq > 0.0 && b * b < self.threshold_engine_sq * r2 {
                alpha = 1.0;
            }
        }
        // docs/physics.md, Collision rule: v_i' = v_i - (1+alpha) m_j/(m_i+m_j) (s.g) s,
        // v_j' = v_j + (1+alpha) m_i/(m_i+m_j) (s.g) s, with s (s.g) = r (r.g)/r^2 (no square
        // root). Equal masses: the same delta on both keeps momentum exact up to the rounding
        // of the two additions; unequal ones to the rounding of the two shares.
        let f_i = share_i * (1.0 + alpha) * b / r2;
        let f_j = share_j * (1.0 + alpha) * b / r2;
        let sg2 = b * b / r2;
        // Energy lost (mu/2)(1 - alpha^2)(s.g)^2, mu = m_i m_j/(m_i+m_j) the reduced mass
        // (docs/physics.md; m/4 for equal masses), with 1 - alpha^2 = (1-a)(1+a).
        let loss = half_mu * (1.0 - alpha) * (1.0 + alpha) * sg2;
        let loss = if self.rough.is_some() {
            // Rough particles (module `rough`), out of line: the smooth path is the smooth
            // engine's.
            self.collide_rough(i, j, r, r2, b, (vi, vj), (f_i, f_j), loss)
        } else {
            self.hot[i as usize].vel = vi - r * f_i;
            self.hot[j as usize].vel = vj + r * f_j;
            self.kinetic -= loss;
            loss
        };
        self.counts.collisions += 1;
        let real_time = self.real_base + self.scale * now;
        self.recent[self.recent_next] = Recent { real_time, i, j };
        self.recent_next = (self.recent_next + 1) % RECENT;
        for (p, q) in [(i, j), (j, i)] {
            let h = &mut self.hot[p as usize];
            h.counter = h.counter.wrapping_add(1);
            let c = &mut self.cold[p as usize];
            if c.t_last == now {
                c.zero_streak += 1;
                if c.zero_streak >= ZERO_TIME_LIMIT {
                    let count = u32::from(c.zero_streak);
                    if self.all_elastic() {
                        // An elastic gas does not collapse: a zero-time loop there is an
                        // overlapping configuration or a numerical failure.
                        return Err(MdError::NoProgress {
                            events: u64::from(count),
                            what: "of one particle colliding at the same time in an elastic \
                                   gas",
                            i: self.id_of_slot[p as usize] as usize,
                            engine_time: now,
                        });
                    }
                    return Err(MdError::InelasticCollapse {
                        i: self.id_of_slot[p as usize] as usize,
                        j: self.id_of_slot[q as usize] as usize,
                        count,
                        engine_time: now,
                        real_time,
                        collisions_per_particle: self.collisions_per_particle(),
                        report: self.collapse_report(),
                    });
                }
            } else {
                c.zero_streak = 0;
            }
            c.t_last = now;
        }
        observer.on_collision(&CollisionRecord {
            engine_time: now,
            real_time,
            i: self.id_of_slot[i as usize] as usize,
            j: self.id_of_slot[j as usize] as usize,
            normal_speed: sg2.sqrt(),
            alpha,
            energy_loss: loss,
            collisions: self.counts.collisions,
        });
        for p in [i, j] {
            self.predict_full(p);
            self.predict_crossing(p);
            let k = self.key(p);
            self.queue.update(p, k);
        }
        Ok(true)
    }

    pub(super) fn cross<O: EventObserver>(
        &mut self,
        i: u32,
        axis: usize,
        dir: i8,
        observer: &mut O,
    ) {
        self.advance_particle(i);
        self.unlink(i);
        let side = self.geometry.side;
        let m = self.m;
        {
            let cold = &mut self.cold[i as usize];
            let hot = &mut self.hot[i as usize];
            let c = &mut cold.coords.as_mut()[axis];
            *c += i32::from(dir);
            // Through the periodic boundary: wrap the position and count the image.
            if *c == m {
                *c = 0;
                let x = hot.pos.get(axis);
                hot.pos.set(axis, x - side);
                cold.image.as_mut()[axis] += 1;
            } else if *c < 0 {
                *c = m - 1;
                let x = hot.pos.get(axis);
                hot.pos.set(axis, x + side);
                cold.image.as_mut()[axis] -= 1;
            }
        }
        let coords = self.cold[i as usize].coords;
        self.cold[i as usize].cell = self.flat(&coords);
        self.link(i);
        self.counts.cell_crossings += 1;
        observer.on_cell_crossing(&CrossingRecord {
            engine_time_bits: self.now.to_bits(),
            i: self.id_of_slot[i as usize] as usize,
            axis,
            direction: i32::from(dir),
        });
        // The candidate is the earliest collision with the old neighbourhood, all of
        // which is still around; "none" (NONE) is as good an answer as a partner whose
        // trajectory has not changed. Only a stale partner forces a full search.
        let cold = &self.cold[i as usize];
        let valid =
            cold.partner == NONE || self.hot[cold.partner as usize].counter == cold.partner_counter;
        if valid {
            self.predict_layer(i, axis, dir);
        } else {
            self.predict_full(i);
        }
        self.predict_crossing(i);
        let k = self.key(i);
        self.queue.update(i, k);
    }

    /// The last collisions of the gas (the ring of [`RECENT`]), for the collapse error:
    /// who took part and their rate against the Enskog collision rate of the whole gas,
    /// `(N/2) g_e nu0(T)`, `nu0 = K_d n sigma^(d-1) sqrt(T/m)` (E 35), `g_e` (E 45), evaluated
    /// in logarithms so that it holds below the float range of `T`.
    pub(super) fn collapse_report(&self) -> crate::error::CollapseReport {
        let filled = (self.counts.collisions as usize).min(RECENT);
        let entries =
            (0..filled).map(|k| self.recent[(self.recent_next + RECENT - 1 - k) % RECENT]);
        let mut ids: Vec<usize> = Vec::new();
        let (mut first, mut last) = (f64::INFINITY, f64::NEG_INFINITY);
        for e in entries {
            for p in [e.i, e.j] {
                let id = self.id_of_slot[p as usize] as usize;
                if !ids.contains(&id) {
                    ids.push(id);
                }
            }
            first = first.min(e.real_time);
            last = last.max(e.real_time);
        }
        ids.sort_unstable();
        const LISTED: usize = 16;
        let more = ids.len() > LISTED;
        ids.truncate(LISTED);
        let span = if filled > 0 { last - first } else { 0.0 };
        let rate_over_enskog = (filled > 1 && span > 0.0).then(|| {
            let dim = V::DIM;
            let n = self.hot.len() as f64;
            let density = self.number_density();
            let g_e = dim.contact_value(self.params.packing_fraction);
            // nu0 at T = 1 times sqrt(T): ln nu0(T) = ln nu0(1) + ln T / 2.
            let ln_enskog = (0.5 * n * g_e * haff_theory::nu0(density, 1.0, SIGMA, 1.0, dim)).ln()
                + 0.5 * self.ln_temperature();
            ((filled - 1) as f64 / span).ln() - ln_enskog
        });
        crate::error::CollapseReport {
            collisions: filled,
            particles: ids,
            more_particles: more,
            real_span: span,
            rate_over_enskog: rate_over_enskog.map(f64::exp),
        }
    }
}
