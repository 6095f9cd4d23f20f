//! What a trajectory records: the observables' specs, the loop state a checkpoint saves, the sampler.

use super::*;

/// Collisions between two looks at the wall clock (for checkpoints) inside one sampling
/// interval: a clock read per chunk, never one per event.
pub(crate) const CHECKPOINT_CHUNK_COLLISIONS: u64 = 100_000;

/// One observable of a trajectory file, in the order the file holds them.
pub(crate) struct ObservableSpec {
    pub(crate) name: &'static str,
    pub(crate) unit: &'static str,
    pub(crate) width: usize,
}

/// The observables a scene asks for, in file order.
///
/// `species`: the number of `[[md.species]]` (0 for one species); with them the temperature
/// of each species and (with `msd = "all"`) its mean-square displacement are written too, one
/// column per species in table order.
pub(crate) fn observable_specs(
    obs: &MdObservables,
    tagged: usize,
    d: usize,
    species: usize,
    rough: bool,
) -> Vec<ObservableSpec> {
    let spec = |name, unit, width| ObservableSpec { name, unit, width };
    let mut specs = Vec::new();
    if obs.temperature {
        specs.push(spec("temperature", "T(0)", 1));
        specs.push(spec("ln_temperature", "ln(T / T(0))", 1));
        if species > 0 {
            specs.push(spec("species_temperature", "T(0)", species));
        }
    }
    if obs.kinetic_energy {
        specs.push(spec("kinetic_energy", "T(0)", 1));
    }
    if obs.momentum {
        specs.push(spec("momentum", "sqrt(m T(0))", d));
    }
    if obs.collisions {
        specs.push(spec("collisions_per_particle", "1", 1));
        specs.push(spec(
            "tau",
            "1 (E 36) with g_e nu0, Haff-exact quadrature between samples",
            1,
        ));
        if species > 0 {
            // Collisions suffered per particle of each species since the origin: their
            // count-weighted mean is collisions_per_particle.
            specs.push(spec("species_collisions_per_particle", "1", species));
        }
    }
    if tagged > 0 {
        specs.push(spec("msd", "sigma^2", 1));
        if species > 0 && obs.msd == MsdParticles::All {
            specs.push(spec("species_msd", "sigma^2", species));
        }
    }
    if obs.a2 {
        // A mixture's velocities mix masses: the kurtosis is each species' own.
        if species > 0 {
            specs.push(spec("species_a2", "1", species));
        } else {
            specs.push(spec("a2", "1", 1));
        }
    }
    if obs.homogeneity {
        for name in [
            "homogeneity/density_rms",
            "homogeneity/density_rms_ideal",
            "homogeneity/flow_energy_ratio",
            "homogeneity/flow_energy_ratio_ideal",
        ] {
            specs.push(spec(name, "1", 1));
        }
    }
    if rough {
        // Rough particles (docs/config.md "Rough particles"): always, they are what a rough
        // scene asks about.
        specs.push(spec(
            "rotation/temperature_ratio",
            "T_rot/T_tr, T_rot = I <omega^2>/d_r, T_tr = m <v^2>/d",
            1,
        ));
        specs.push(spec("rotation/temperature", "T(0) (T_rot)", 1));
        specs.push(spec(
            "rotation/a2",
            "1 (d_r <W^4>/((d_r + 2) <W^2>^2) - 1, W = sigma omega/2)",
            1,
        ));
        specs.push(spec("rotation/a11", "1 (<v^2 W^2>/(<v^2> <W^2>) - 1)", 1));
        if species > 0 {
            // A mixture: each species' T_rot (the cumulants above are the first species').
            specs.push(spec(
                "rotation/species_temperature",
                "T(0) (T_rot of each species)",
                species,
            ));
        }
    }
    specs
}

/// A trajectory's samples, kept in memory until its file is written in one pass at the end.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Recorded {
    /// Step (collision count) and real time of each sample.
    pub(crate) steps: Vec<i64>,
    pub(crate) times: Vec<f64>,
    /// Per observable (in [`observable_specs`] order), `width` values per sample.
    pub(crate) values: Vec<Vec<f64>>,
    /// Particle frames: step, time, and `N d` positions / images / velocities each.
    pub(crate) frame_steps: Vec<i64>,
    pub(crate) frame_times: Vec<f64>,
    pub(crate) frame_positions: Vec<f64>,
    pub(crate) frame_images: Vec<i32>,
    pub(crate) frame_velocities: Vec<f64>,
    /// Rough particles with velocity frames: `N d_r` angular velocities per frame (real units
    /// `sqrt(T(0)/m)/sigma`; disks the `z` component).
    pub(crate) frame_angular_velocities: Vec<f64>,
}

/// Everything the sampling loop carries between samples besides the engine: what a checkpoint
/// saves with the engine state.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LoopState {
    /// Index of the last sampling mark taken or aimed at.
    pub(crate) k: u64,
    /// The mark being advanced to (`None`: the end of the run).
    pub(crate) target: Option<Mark>,
    pub(crate) samples: usize,
    pub(crate) tau_e36: f64,
    /// (real time, ln T) of the previous sample.
    pub(crate) last: (f64, f64),
    pub(crate) max_haff_deviation: f64,
    pub(crate) non_finite_haff_ratios: usize,
    pub(crate) max_density: Option<f64>,
    pub(crate) max_flow: Option<f64>,
    /// Temperature at the origin (units of T(0)): 1 after the equilibration, the frame's
    /// temperature for a start from a frame.
    pub(crate) temperature0: f64,
    /// CPU and wall seconds the trajectory used before the current process took it up (0
    /// for a fresh start; what a checkpoint recorded when resumed), so that a resumed task's
    /// cost counts every segment. `None`: the CPU clock was unavailable in some segment.
    pub(crate) cpu_before: Option<f64>,
    pub(crate) wall_before: f64,
    pub(crate) series: Series,
    pub(crate) recorded: Recorded,
    /// Unwrapped start positions of the tagged particles (MSD), `d` numbers each.
    pub(crate) unwrapped_start: Vec<f64>,
    /// `[output.speed_histogram]`: the trajectory's histogram so far.
    pub(crate) speed_histogram: Option<SpeedHistogram>,
    /// `[output.vacf]`: the trajectory's velocity autocorrelation so far.
    pub(crate) vacf: Option<crate::vacf::MdVacf>,
    /// With `[[md.species]]`: each species' collision count at the origin
    /// (`Simulation::species_collision_counts`), from which its collisions per particle are
    /// counted.
    pub(crate) species_collisions_origin: Option<Vec<u64>>,
    /// `[output.speed_histogram]` with `[[md.species]]`: each species' histogram so far (of
    /// `c` about its own mean velocity and temperature); `speed_histogram` is then `None`.
    pub(crate) species_speed_histograms: Option<Vec<SpeedHistogram>>,
}

fn encode_histogram(e: &mut Enc, h: &SpeedHistogram) {
    e.f64(h.c_max());
    e.f64s(&h.counts_f64());
    e.u64(h.overflow);
    e.f64s(&h.sums.to_array());
    e.u64(h.samples);
}

fn decode_histogram(d: &mut Dec) -> std::result::Result<SpeedHistogram, String> {
    let c_max = d.f64()?;
    let counts = d.f64s()?;
    let mut h = SpeedHistogram::new(counts.len(), c_max);
    h.counts = counts.iter().map(|&c| c as u64).collect();
    h.overflow = d.u64()?;
    let sums = d.f64s()?;
    let sums: [f64; 4] = sums
        .try_into()
        .map_err(|_| "speed histogram power sums of the wrong length".to_string())?;
    h.sums = PowerSums::from_array(sums);
    h.samples = d.u64()?;
    Ok(h)
}

impl Mark {
    pub(crate) fn encode(this: Option<Mark>, e: &mut Enc) {
        match this {
            None => e.u64(0),
            Some(Mark::Collisions(c)) => {
                e.u64(1);
                e.u64(c);
            }
            Some(Mark::Time(t)) => {
                e.u64(2);
                e.f64(t);
            }
        }
    }

    pub(crate) fn decode(d: &mut Dec) -> std::result::Result<Option<Mark>, String> {
        Ok(match d.u64()? {
            0 => None,
            1 => Some(Mark::Collisions(d.u64()?)),
            2 => Some(Mark::Time(d.f64()?)),
            tag => return Err(format!("unknown sampling mark kind {tag}")),
        })
    }
}

pub(crate) fn encode_option(e: &mut Enc, x: Option<f64>) {
    match x {
        None => e.u64(0),
        Some(v) => {
            e.u64(1);
            e.f64(v);
        }
    }
}

pub(crate) fn decode_option(d: &mut Dec) -> std::result::Result<Option<f64>, String> {
    Ok(match d.u64()? {
        0 => None,
        1 => Some(d.f64()?),
        tag => return Err(format!("bad option tag {tag}")),
    })
}

impl LoopState {
    pub(crate) fn encode(&self) -> Vec<u8> {
        let mut e = Enc::default();
        e.u64(self.k);
        Mark::encode(self.target, &mut e);
        e.u64(self.samples as u64);
        e.f64(self.tau_e36);
        e.f64(self.last.0);
        e.f64(self.last.1);
        e.f64(self.max_haff_deviation);
        e.u64(self.non_finite_haff_ratios as u64);
        encode_option(&mut e, self.max_density);
        encode_option(&mut e, self.max_flow);
        e.f64(self.temperature0);
        encode_option(&mut e, self.cpu_before);
        e.f64(self.wall_before);
        e.f64s(&self.series.time);
        e.f64s(&self.series.ln_temperature);
        e.f64s(&self.series.tau);
        match &self.series.homogeneity {
            None => e.u64(0),
            Some(h) => {
                e.u64(1);
                for v in h {
                    e.f64s(v);
                }
            }
        }
        let r = &self.recorded;
        e.i64s(&r.steps);
        e.f64s(&r.times);
        e.u64(r.values.len() as u64);
        for v in &r.values {
            e.f64s(v);
        }
        e.i64s(&r.frame_steps);
        e.f64s(&r.frame_times);
        e.f64s(&r.frame_positions);
        e.i32s(&r.frame_images);
        e.f64s(&r.frame_velocities);
        e.f64s(&self.unwrapped_start);
        match &self.speed_histogram {
            None => e.u64(0),
            Some(h) => {
                e.u64(1);
                encode_histogram(&mut e, h);
            }
        }
        match &self.vacf {
            None => e.u64(0),
            Some(v) => {
                e.u64(1);
                v.encode(&mut e);
            }
        }
        match &self.species_collisions_origin {
            None => e.u64(0),
            Some(c) => {
                e.u64(1);
                e.u64(c.len() as u64);
                for &x in c {
                    e.u64(x);
                }
            }
        }
        match &self.species_speed_histograms {
            None => e.u64(0),
            Some(hs) => {
                e.u64(1);
                e.u64(hs.len() as u64);
                for h in hs {
                    encode_histogram(&mut e, h);
                }
            }
        }
        // Rough particles' angular-velocity frames (tag 0 for every smooth scene).
        if self.recorded.frame_angular_velocities.is_empty() {
            e.u64(0);
        } else {
            e.u64(1);
            e.f64s(&self.recorded.frame_angular_velocities);
        }
        e.bytes
    }

    pub(crate) fn decode(bytes: &[u8]) -> std::result::Result<LoopState, String> {
        let mut d = Dec::new(bytes);
        let k = d.u64()?;
        let target = Mark::decode(&mut d)?;
        let samples = d.u64()? as usize;
        let tau_e36 = d.f64()?;
        let last = (d.f64()?, d.f64()?);
        let max_haff_deviation = d.f64()?;
        let non_finite_haff_ratios = d.u64()? as usize;
        let max_density = decode_option(&mut d)?;
        let max_flow = decode_option(&mut d)?;
        let temperature0 = d.f64()?;
        let cpu_before = decode_option(&mut d)?;
        let wall_before = d.f64()?;
        let mut series = Series {
            time: d.f64s()?,
            ln_temperature: d.f64s()?,
            tau: d.f64s()?,
            homogeneity: None,
        };
        series.homogeneity = match d.u64()? {
            0 => None,
            1 => Some([d.f64s()?, d.f64s()?, d.f64s()?, d.f64s()?]),
            tag => return Err(format!("bad homogeneity tag {tag}")),
        };
        let steps = d.i64s()?;
        let times = d.f64s()?;
        let columns = d.u64()?;
        if columns > 64 {
            return Err(format!("{columns} observables"));
        }
        let values = (0..columns)
            .map(|_| d.f64s())
            .collect::<std::result::Result<_, _>>()?;
        let recorded = Recorded {
            steps,
            times,
            values,
            frame_steps: d.i64s()?,
            frame_times: d.f64s()?,
            frame_positions: d.f64s()?,
            frame_images: d.i32s()?,
            frame_velocities: d.f64s()?,
            frame_angular_velocities: Vec::new(),
        };
        let unwrapped_start = d.f64s()?;
        // Checkpoints written before `[output.speed_histogram]` existed end here: no histogram
        // (and `check_shape` refuses them for a scene that asks for one).
        let tag = if d.at_end() { 0 } else { d.u64()? };
        let speed_histogram = match tag {
            0 => None,
            1 => Some(decode_histogram(&mut d)?),
            tag => return Err(format!("bad speed histogram tag {tag}")),
        };
        // Checkpoints written before `[output.vacf]` existed end here: no VACF (and
        // `check_shape` refuses them for a scene that asks for one).
        let tag = if d.at_end() { 0 } else { d.u64()? };
        let vacf = match tag {
            0 => None,
            1 => Some(crate::vacf::MdVacf::decode(&mut d)?),
            tag => return Err(format!("bad VACF tag {tag}")),
        };
        // Checkpoints written before species collisions were counted end here (and
        // `check_shape` refuses them for a mixture that asks for collisions).
        let tag = if d.at_end() { 0 } else { d.u64()? };
        let species_collisions_origin = match tag {
            0 => None,
            1 => {
                let k = d.u64()?;
                if k > 64 {
                    return Err(format!("{k} species"));
                }
                Some(
                    (0..k)
                        .map(|_| d.u64())
                        .collect::<std::result::Result<Vec<u64>, _>>()?,
                )
            }
            tag => return Err(format!("bad species collisions tag {tag}")),
        };
        let tag = if d.at_end() { 0 } else { d.u64()? };
        let species_speed_histograms = match tag {
            0 => None,
            1 => {
                let k = d.u64()?;
                if k > 64 {
                    return Err(format!("{k} species histograms"));
                }
                Some(
                    (0..k)
                        .map(|_| decode_histogram(&mut d))
                        .collect::<std::result::Result<Vec<_>, _>>()?,
                )
            }
            tag => return Err(format!("bad species speed histogram tag {tag}")),
        };
        let mut recorded = recorded;
        let tag = if d.at_end() { 0 } else { d.u64()? };
        match tag {
            0 => {}
            1 => recorded.frame_angular_velocities = d.f64s()?,
            tag => return Err(format!("bad angular velocity tag {tag}")),
        }
        d.finish()?;
        Ok(LoopState {
            k,
            target,
            samples,
            tau_e36,
            cpu_before,
            wall_before,
            last,
            max_haff_deviation,
            non_finite_haff_ratios,
            max_density,
            max_flow,
            temperature0,
            series,
            recorded,
            unwrapped_start,
            speed_histogram,
            vacf,
            species_collisions_origin,
            species_speed_histograms,
        })
    }

    /// Whether the buffers fit the scene (a checkpoint of the same config always does).
    pub(crate) fn check_shape(
        &self,
        specs: &[ObservableSpec],
        sampler: &Sampler,
    ) -> std::result::Result<(), String> {
        let n = self.samples;
        let r = &self.recorded;
        let series_ok = self.series.time.len() == n
            && self.series.ln_temperature.len() == n
            && self.series.tau.len() == n
            && self.series.homogeneity.is_some() == sampler.homogeneity
            && self
                .series
                .homogeneity
                .as_ref()
                .is_none_or(|h| h.iter().all(|v| v.len() == n));
        let values_ok = r.values.len() == specs.len()
            && r.values
                .iter()
                .zip(specs)
                .all(|(v, s)| v.len() == n * s.width);
        let frames = r.frame_steps.len();
        let per_frame = sampler.n * sampler.d;
        let frames_ok = r.frame_times.len() == frames
            && r.frame_positions.len()
                == if sampler.want_pos {
                    frames * per_frame
                } else {
                    0
                }
            && r.frame_images.len()
                == if sampler.want_pos {
                    frames * per_frame
                } else {
                    0
                }
            && r.frame_velocities.len()
                == if sampler.want_vel {
                    frames * per_frame
                } else {
                    0
                }
            && r.frame_angular_velocities.len()
                == match sampler.rotational_dof {
                    Some(dr) if sampler.want_vel => frames * sampler.n * dr,
                    _ => 0,
                };
        if !(series_ok && values_ok && frames_ok && r.steps.len() == n && r.times.len() == n) {
            return Err(format!(
                "its buffered samples do not fit this scene's observables ({n} samples)"
            ));
        }
        if self.species_collisions_origin.is_some()
            != (sampler.collisions && !sampler.species_ranges.is_empty())
        {
            return Err("its per-species collision counts do not fit this scene".into());
        }
        let mixture = !sampler.species_ranges.is_empty();
        let fits = |h: &SpeedHistogram, want: &HistogramSpec| {
            h.bins() == want.bins && h.c_max() == want.c_max
        };
        let histogram_ok = match (
            &self.speed_histogram,
            &self.species_speed_histograms,
            &sampler.speed_histogram,
        ) {
            (None, None, None) => true,
            (Some(h), None, Some(want)) => !mixture && fits(h, want),
            (None, Some(hs), Some(want)) => {
                mixture
                    && hs.len() == sampler.species_ranges.len()
                    && hs.iter().all(|h| fits(h, want))
            }
            _ => false,
        };
        if !histogram_ok {
            return Err("its speed histogram does not fit [output.speed_histogram]".to_string());
        }
        let vacf_ok = match (&self.vacf, &sampler.vacf) {
            (None, None) => true,
            (Some(v), Some(_)) => v.fits(sampler.n * sampler.d),
            _ => false,
        };
        if !vacf_ok {
            return Err("its velocity autocorrelation does not fit [output.vacf]".to_string());
        }
        if self.unwrapped_start.len() != sampler.tagged * sampler.d {
            return Err("its tagged start positions do not fit this scene".to_string());
        }
        Ok(())
    }
}

/// `[output.speed_histogram]` resolved for an MD scene.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HistogramSpec {
    pub(crate) bins: usize,
    pub(crate) c_max: f64,
    /// Samples with `tau (E 36) >= from_tau` count (less a round-off margin of 1e-9 relative,
    /// as in the DSMC engines, so that a sample at exactly `from_tau` counts).
    pub(crate) from_tau: f64,
}

/// What a sample measures, and the scratch it measures with.
pub(crate) struct Sampler {
    pub(crate) n: usize,
    pub(crate) d: usize,
    pub(crate) tagged: usize,
    pub(crate) homogeneity: bool,
    pub(crate) a2: bool,
    pub(crate) temperature: bool,
    pub(crate) kinetic_energy: bool,
    pub(crate) momentum: bool,
    pub(crate) collisions: bool,
    pub(crate) frame_every: Option<u64>,
    pub(crate) want_pos: bool,
    pub(crate) want_vel: bool,
    /// (E 36) prefactor: half the Enskog collision frequency at T = 1, `g_e nu0(1) / 2`.
    pub(crate) half_nu_at_unit_t: f64,
    /// `[output.speed_histogram]`, if asked for.
    pub(crate) speed_histogram: Option<HistogramSpec>,
    /// `[output.vacf]`, if asked for.
    pub(crate) vacf: Option<crate::vacf::MdVacfSpec>,
    pub(crate) haff: HaffCooling,
    /// The id blocks of `[[md.species]]` (empty for one species).
    pub(crate) species_ranges: Vec<(usize, usize)>,
    /// Per-species MSD columns (`msd = "all"` with species).
    pub(crate) species_msd: bool,
    /// Rough particles: their rotational degrees of freedom (the rotation columns, and
    /// angular velocities with the velocity frames); `None` when smooth.
    pub(crate) rotational_dof: Option<usize>,
}

impl Sampler {
    /// Takes the sample at the current state into `st` (its buffers and running extremes).
    pub(crate) fn sample<V: Vector, Q: EventQueue>(
        &self,
        sim: &Simulation<V, Q>,
        st: &mut LoopState,
        grid: &mut Option<CoarseGrid<V>>,
        positions: &mut Vec<V>,
        velocities: &mut Vec<V>,
        start: &[V],
    ) {
        let t = sim.real_time();
        let ln_temperature = sim.ln_temperature();
        // (E 36) tau = (1/2) int nu(T(t')) dt' with the Enskog collision frequency g_e nu0
        // (E 35) at the measured T(t), integrated over the samples by `sqrt_temperature_integral` (exact
        // when T follows a Haff law between two samples); in the dilute limit it is half the
        // counted collisions per particle (binary collisions / N).
        st.tau_e36 += self.half_nu_at_unit_t
            * sqrt_temperature_integral(st.last.0, st.last.1, t, ln_temperature);
        st.last = (t, ln_temperature);
        // T / T_Haff from the logarithms: exact where both underflow.
        let ratio = (ln_temperature - self.haff.ln_temperature(t)).exp();
        if ratio.is_finite() {
            st.max_haff_deviation = st.max_haff_deviation.max((ratio - 1.0).abs());
        } else {
            st.non_finite_haff_ratios += 1;
        }
        st.series.time.push(t);
        st.series.ln_temperature.push(ln_temperature);
        st.series.tau.push(st.tau_e36);
        let r = &mut st.recorded;
        r.steps.push(sim.collisions() as i64);
        r.times.push(t);
        let mut columns = r.values.iter_mut();
        let mut put = |values: &[f64]| {
            if let Some(c) = columns.next() {
                c.extend_from_slice(values);
            }
        };
        if self.temperature {
            put(&[sim.temperature()]);
            put(&[ln_temperature]);
            if !self.species_ranges.is_empty() {
                put(&sim.species_temperatures());
            }
        }
        if self.kinetic_energy {
            put(&[sim.kinetic_energy_real()]);
        }
        if self.momentum {
            let mut comps = [0.0; 3];
            sim.total_momentum_real().write_to_slice(&mut comps);
            put(&comps[..V::D]);
        }
        if self.collisions {
            put(&[collisions_per_particle(sim.collisions(), self.n)]);
            put(&[st.tau_e36]);
            if let Some(origin) = &st.species_collisions_origin {
                let now = sim.species_collision_counts();
                let per: Vec<f64> = self
                    .species_ranges
                    .iter()
                    .zip(now.iter().zip(origin))
                    .map(|(&(a, b), (&c, &o))| c.wrapping_sub(o) as f64 / (b - a).max(1) as f64)
                    .collect();
                put(&per);
            }
        }
        if self.tagged > 0 {
            positions.clear();
            positions.extend(sim.unwrapped_positions().take(self.tagged));
            put(&[mean_square_displacement(positions, start, self.tagged)]);
            if self.species_msd {
                put(&super::species::species_msd(
                    positions,
                    start,
                    &self.species_ranges,
                ));
            }
        }
        let histogram_due = self
            .speed_histogram
            .filter(|h| st.tau_e36 >= h.from_tau - 1e-9 * h.from_tau.max(1.0))
            .is_some();
        let species_histograms = st
            .species_speed_histograms
            .as_mut()
            .filter(|_| histogram_due);
        let histogram = st.speed_histogram.as_mut().filter(|_| histogram_due);
        let vacf = self.vacf.as_ref().zip(st.vacf.as_mut());
        if self.a2
            || self.homogeneity
            || histogram.is_some()
            || species_histograms.is_some()
            || vacf.is_some()
        {
            velocities.clear();
            velocities.extend(sim.velocities());
        }
        if let Some((spec, acc)) = vacf {
            // w = v / sqrt(T/m) with the frame's kinetic temperature in the same (rescaled)
            // units as the velocities: scale-invariant (m = 1; the total momentum is zero).
            let moments = VelocityMoments::of(velocities);
            acc.add_frame(
                spec,
                st.tau_e36,
                st.samples as u64,
                velocities,
                moments.temperature(),
            );
        }
        if self.a2 && !self.species_ranges.is_empty() {
            // Each species' a2 about its own mean velocity (mass-free: m cancels).
            let per: Vec<f64> = self
                .species_ranges
                .iter()
                .map(|&(a, b)| VelocityMoments::of(&velocities[a..b]).a2())
                .collect();
            put(&per);
        }
        if let Some(hs) = species_histograms {
            // Each species' c about its own mean velocity and temperature (mass-free).
            for (h, &(a, b)) in hs.iter_mut().zip(&self.species_ranges) {
                let slice = &velocities[a..b];
                let moments = VelocityMoments::of(slice);
                if moments.mean_c2 > 0.0 {
                    h.add_sample(scaled_speeds(slice, &moments));
                }
            }
        }
        if (self.a2 && self.species_ranges.is_empty()) || histogram.is_some() {
            let moments = VelocityMoments::of(velocities);
            if self.a2 && self.species_ranges.is_empty() {
                put(&[moments.a2()]);
            }
            // A gas at rest (T = 0, the `at_rest` end) has no speed scale v0: its sample has
            // no c and is not counted (it would put NaN into the power sums).
            if let Some(h) = histogram.filter(|_| moments.mean_c2 > 0.0) {
                h.add_sample(scaled_speeds(velocities, &moments));
            }
        }
        if let Some(g) = grid.as_mut() {
            positions.clear();
            positions.extend(sim.positions());
            // A mixture's flow is mass-weighted (haff_md::observables::Homogeneity).
            let h = if self.species_ranges.is_empty() {
                g.measure(positions, velocities)
            } else {
                g.measure_with_masses(positions, velocities, |i| sim.mass(i))
            };
            let values = [
                h.density_rms,
                h.density_rms_ideal,
                h.flow_energy_ratio,
                h.flow_energy_ratio_ideal,
            ];
            for x in values {
                put(&[x]);
            }
            if let Some(hs) = st.series.homogeneity.as_mut() {
                for (v, x) in hs.iter_mut().zip(values) {
                    v.push(x);
                }
            }
            let d = h.density_rms / h.density_rms_ideal;
            let f = h.flow_energy_ratio / h.flow_energy_ratio_ideal.max(f64::MIN_POSITIVE);
            st.max_density = Some(st.max_density.map_or(d, |m: f64| m.max(d)));
            st.max_flow = Some(st.max_flow.map_or(f, |m: f64| m.max(f)));
        }
        if self.rotational_dof.is_some() {
            // Spins at rest (start_ratio = 0 with beta = -1) have no cumulants: NaN, said by
            // the unit's definition (0/0), not replaced.
            let (a2_rot, a11) = sim.rotational_cumulants().unwrap_or((f64::NAN, f64::NAN));
            put(&[sim.rotational_temperature_ratio().unwrap_or(f64::NAN)]);
            put(&[sim.rotational_temperature().unwrap_or(f64::NAN)]);
            put(&[a2_rot]);
            put(&[a11]);
            if !self.species_ranges.is_empty() {
                put(&sim.species_rotational_temperatures().unwrap_or_default());
            }
        }
        if let Some(every) = self.frame_every {
            if st.samples as u64 % every == 0 {
                r.frame_steps.push(sim.collisions() as i64);
                r.frame_times.push(t);
                if self.want_pos {
                    for (i, p) in sim.positions().enumerate() {
                        r.frame_positions.extend((0..V::D).map(|k| p.get(k)));
                        r.frame_images.extend_from_slice(sim.image(i).as_ref());
                    }
                }
                if self.want_vel {
                    for v in sim.velocities_real() {
                        r.frame_velocities.extend((0..V::D).map(|k| v.get(k)));
                    }
                    if let Some(dr) = self.rotational_dof {
                        for i in 0..self.n {
                            if let Some(w) = sim.angular_velocity_real(i) {
                                r.frame_angular_velocities.extend_from_slice(&w[3 - dr..]);
                            }
                        }
                    }
                }
            }
        }
        st.samples += 1;
    }
}
