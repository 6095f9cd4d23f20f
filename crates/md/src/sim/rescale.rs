//! Long-run controls: clock re-basing, the temperature rescale, the float-range guard, the
//! collapse protections in engine units, and the origin reset of the start protocol.

#[allow(unused_imports)]
use super::*;

impl<V: Vector, Q: EventQueue> Simulation<V, Q> {
    /// Shift every stored time by `-now` and divide the differences by `factor`
    /// (`t' = (t - now)/factor`, monotone); the clock becomes 0.
    pub(super) fn rebase(&mut self, factor: f64) {
        let now = self.now;
        let inv = 1.0 / factor;
        for (h, c) in self.hot.iter_mut().zip(self.cold.iter_mut()) {
            h.time = (h.time - now) * inv;
            c.t_coll = (c.t_coll - now) * inv;
            c.t_cross = (c.t_cross - now) * inv;
            c.t_last = (c.t_last - now) * inv;
        }
        self.engine_offset += now;
        self.real_base += self.scale * now;
        if self.stall_time.is_finite() {
            self.stall_time = (self.stall_time - now) * inv;
        }
        self.now = 0.0;
    }

    /// The rescale of long cooling runs (module docs). Returns false (and does
    /// nothing) if the kinetic energy is not positive.
    pub(super) fn rescale<O: EventObserver>(&mut self, observer: &mut O) -> bool {
        self.sync();
        let n = self.hot.len() as f64;
        let mut sum = V::zero();
        let mut speeds = 0.0;
        // The centre-of-mass velocity u = sum m v / sum m (masses 1 without a mixture).
        let mut total_mass = n;
        match self.mix.as_deref() {
            None => {
                for h in &self.hot {
                    sum += h.vel;
                    speeds += h.vel.length_squared().sqrt();
                }
            }
            Some(t) => {
                total_mass = 0.0;
                for h in &self.hot {
                    let m = t.mass[h.species as usize];
                    sum += h.vel * m;
                    speeds += m * h.vel.length_squared().sqrt();
                    total_mass += m;
                }
            }
        }
        let momentum_ratio_removed = if speeds > 0.0 {
            sum.length_squared().sqrt() / speeds
        } else {
            0.0
        };
        let u = sum / total_mass;
        for h in self.hot.iter_mut() {
            h.vel -= u;
        }
        let ke = self.kinetic_energy_exact();
        let t_engine = 2.0 * ke / (n * V::D as f64);
        if !(t_engine > 0.0 && t_engine.is_finite()) {
            return false;
        }
        let s = (1.0 / t_engine).sqrt();
        for h in self.hot.iter_mut() {
            h.vel *= s;
        }
        // Spins scale with the velocities (the rough rule is linear in both).
        if let Some(rs) = self.rough.as_deref_mut() {
            for w in rs.spin.iter_mut() {
                for x in w.iter_mut() {
                    *x *= s;
                }
            }
            rs.kinetic = rs.kinetic_exact();
        }
        // Durations shrink by s: t' = (t - now)/s. Collision predictions survive (relative
        // velocities are unchanged by the centre-of-mass shift); crossings are recomputed.
        self.rebase(s);
        self.scale *= s;
        self.ln_scale += s.ln();
        self.refresh_protection();
        self.kinetic = self.kinetic_energy_exact();
        self.kinetic_ref = self.kinetic;
        for i in 0..self.hot.len() as u32 {
            self.predict_crossing(i);
        }
        self.rebuild_queue();
        self.counts.rescales += 1;
        observer.on_rescale(&RescaleRecord {
            real_time: self.real_base,
            engine_temperature_before: t_engine,
            factor: s,
            cumulative_scale: self.scale,
            momentum_ratio_removed,
        });
        true
    }

    /// [`MdError::BeyondFloatRange`] once the real time or the velocity scale has passed
    /// [`FLOAT_RANGE_LIMIT`] (checked at each rescale and re-basing, where both change).
    // The negated comparisons are deliberate: they also catch NaN.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub(super) fn check_float_range(&self) -> Result<(), MdError> {
        use crate::error::RangeQuantity;
        let quantity = if !(self.real_base <= FLOAT_RANGE_LIMIT) {
            RangeQuantity::RealTime
        } else if !(self.scale <= FLOAT_RANGE_LIMIT) {
            RangeQuantity::VelocityScale
        } else {
            return Ok(());
        };
        Err(MdError::BeyondFloatRange {
            quantity,
            limit: FLOAT_RANGE_LIMIT,
            ln_temperature: self.ln_temperature(),
            collisions_per_particle: self.collisions_per_particle(),
        })
    }

    /// The collapse protections in the current engine units: `tc / S` and
    /// `(threshold S)^2` (`dt_real = S dt_engine`, `v_engine = S v_real`).
    pub(super) fn refresh_protection(&mut self) {
        self.tc_engine = self.params.tc / self.scale;
        let v = self.params.elastic_threshold * self.scale;
        self.threshold_engine_sq = v * v;
    }

    /// Make the current state the origin: remove the centre-of-mass velocity,
    /// scale velocities to `T = 1`, clocks and counts to zero, `S = 1`.
    pub fn reset_origin(&mut self) {
        self.rescale(&mut NoObserver);
        self.scale = 1.0;
        self.ln_scale = 0.0;
        self.refresh_protection();
        self.idle_events = 0;
        self.stall_count = 0;
        self.real_base = 0.0;
        self.engine_offset = 0.0;
        self.counts = EventCounts::default();
        self.next_rebase_at = REBASE_EVERY_N * self.hot.len() as u64;
    }
}
