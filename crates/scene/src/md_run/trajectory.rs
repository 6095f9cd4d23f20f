//! One trajectory: its start, checkpoints, event loop and file.

use super::*;

/// The parameters every trajectory file of the scene holds, in file order.
pub(crate) struct FileParameters {
    pub(crate) dim: usize,
    pub(crate) n: usize,
    pub(crate) density: f64,
    pub(crate) box_side: f64,
    pub(crate) cell_side: f64,
    pub(crate) contact_value: f64,
    pub(crate) nu0_initial: f64,
    pub(crate) equilibration: f64,
}

/// Writes the trajectory's file in one pass from its buffered samples: to `<file>.partial`
/// (removing a stale one of a killed run), then renamed to `<file>` and the directory synced,
/// so a killed run never leaves a half-written `.h5`. The bytes depend only on the buffered
/// data (the same calls in the same order; HDF5 object times are off).
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_trajectory_file(
    scene: &Scene,
    md: &MdScene,
    job: &Job,
    path: &Path,
    p: &FileParameters,
    specs: &[ObservableSpec],
    st: &LoopState,
    outcome: &Outcome,
) -> Result<()> {
    let partial = partial_path(path);
    crate::checkpoint::remove_stale_partial(&partial)?;
    let mut writer = H5mdWriter::create(
        &partial,
        &RunInfo {
            author: scene.output.author_name(),
            creator_version: CREATOR_VERSION,
            config_text: &scene.source_text,
            seed: scene.seed,
        },
    )?;
    // Chunks no longer than the run (the file is written once, its length known).
    writer.expect_rows(st.recorded.steps.len());
    writer.set_parameter_str("kind", "md")?;
    writer.set_parameter_i64("dim", p.dim as i64)?;
    writer.set_parameter_i64("n_particles", p.n as i64)?;
    writer.set_parameter_f64("packing_fraction", md.packing_fraction)?;
    writer.set_parameter_f64("number_density", p.density)?;
    writer.set_parameter_f64("box_side", p.box_side)?;
    writer.set_parameter_f64("cell_side", p.cell_side)?;
    writer.set_parameter_f64("alpha", job.alpha)?;
    writer.set_parameter_i64("alpha_index", job.alpha_index as i64)?;
    writer.set_parameter_i64("trajectory", job.trajectory as i64)?;
    writer.set_parameter_str("trajectory_seed", &job.seed.to_string())?;
    writer.set_parameter_f64("contact_value", p.contact_value)?;
    writer.set_parameter_f64("nu0_initial", p.nu0_initial)?;
    writer.set_parameter_f64("equilibration_collisions_per_particle", p.equilibration)?;
    if let Some(start) = &md.start {
        writer.set_parameter_str("start_from", &start.from.display().to_string())?;
        writer.set_parameter_i64("start_frame", start.frame as i64)?;
    }
    let mixture = species::md_mixture(md);
    if let Some(m) = &mixture {
        species::write_parameters(&writer, m, md)?;
    }
    if let Some(r) = &md.rough {
        let kappa = r.kappa_or_default(md.dim);
        let theory = haff_theory::rough::Rough::new(job.alpha, r.beta, kappa, md.dim)?;
        writer.set_parameter_f64("beta", r.beta)?;
        writer.set_parameter_f64("kappa", kappa)?;
        writer.set_parameter_f64("rough_start_ratio", r.start_ratio)?;
        if let Some(b) = r.beta0 {
            writer.set_parameter_f64("beta0", b)?;
        }
        for (k, kappa) in species_kappas(md).iter().enumerate() {
            writer.set_parameter_f64(&format!("species_{k}_kappa"), *kappa)?;
        }
        writer.set_parameter_str(
            "temperature_meaning",
            "temperature, tau and D0: the translational T_tr = m <v^2>/d; \
             rotation/temperature is T_rot = I <omega^2>/d_r",
        )?;
        // The one-species theory only: a rough mixture has none in haff.
        if md.species.is_empty() {
            if let Ok(theta) = theory.temperature_ratio(md.dim) {
                writer.set_parameter_f64("rough_temperature_ratio_maxwellian", theta)?;
            }
            writer
                .set_parameter_f64("rough_cooling_rate_maxwellian", theory.cooling_rate(md.dim))?;
            writer.set_parameter_f64(
                "rough_d_star_first_sonine",
                theory.d_star_first_sonine(md.dim),
            )?;
        }
    }
    let mut observables = Vec::with_capacity(specs.len());
    for s in specs {
        observables.push(if s.width == 1 && s.name != "momentum" {
            writer.add_scalar_observable(s.name, Some(s.unit))?
        } else {
            writer.add_vector_observable(s.name, s.width, Some(s.unit))?
        });
    }
    let mut particles = match &scene.output.trajectory {
        Some(t) => {
            let fields = ParticleFields {
                position: t.position,
                image: t.position,
                velocity: t.velocity,
            };
            let edges = vec![p.box_side; p.dim];
            let w = writer.add_particles("all", &edges, fields, p.n)?;
            // Reduced units (README "Units and conventions"), in `reduced_unit`: H5MD's `unit`
            // takes SI strings, which reduced units have none of (haff_io::h5md "Units").
            if t.position {
                w.set_reduced_unit("position", "sigma")?;
            }
            if t.velocity {
                w.set_reduced_unit("velocity", "sqrt(T(0)/m)")?;
            }
            // The config asks for at least one of the two, so box and time are there.
            w.set_reduced_unit("box", "sigma")?;
            w.set_reduced_unit("time", "sigma sqrt(m/T(0))")?;
            if let Some(m) = &mixture {
                let (species, mass, diameter) = species::particle_constants(m);
                writer.add_particle_constants("all", &species, &mass, &diameter)?;
            }
            let mut w = w;
            if md.rough.is_some() && t.velocity {
                writer.add_angular_velocity(&mut w, if p.dim == 2 { 1 } else { 3 })?;
                w.set_reduced_unit("angular_velocity", "sqrt(T(0)/m)/sigma")?;
            }
            Some(w)
        }
        None => None,
    };
    let r = &st.recorded;
    for (w, values) in observables.iter_mut().zip(&r.values) {
        w.append_block(&r.steps, &r.times, values)?;
    }
    if let Some(w) = particles.as_mut() {
        let per_frame = p.n * p.dim;
        let want_pos = !r.frame_positions.is_empty();
        let want_vel = !r.frame_velocities.is_empty();
        for (f, (&step, &time)) in r.frame_steps.iter().zip(&r.frame_times).enumerate() {
            let range = f * per_frame..(f + 1) * per_frame;
            w.append_frame(
                step,
                time,
                want_pos.then(|| &r.frame_positions[range.clone()]),
                want_pos.then(|| &r.frame_images[range.clone()]),
                want_vel.then(|| &r.frame_velocities[range.clone()]),
            )?;
            if !r.frame_angular_velocities.is_empty() {
                let width = r.frame_angular_velocities.len() / r.frame_steps.len() / p.n;
                let per = p.n * width;
                w.append_angular_velocity(
                    step,
                    time,
                    &r.frame_angular_velocities[f * per..(f + 1) * per],
                )?;
            }
        }
    }
    let histogram_meta = |speed| {
        let last = r.steps.len().checked_sub(1);
        crate::speed_histogram::Meta {
            from_tau: scene
                .output
                .speed_histogram
                .as_ref()
                .map_or(0.0, |s| s.md_from_tau()),
            speed,
            unit: "trajectory (this file)",
            step: last.map_or(0, |i| r.steps[i]),
            time: last.map_or(0.0, |i| r.times[i]),
        }
    };
    if let Some(h) = &st.speed_histogram {
        crate::speed_histogram::write(
            &writer,
            std::slice::from_ref(h),
            &histogram_meta(crate::speed_histogram::GAS_SPEED),
        )?;
    }
    if let (Some(hs), Some(mixture)) = (&st.species_speed_histograms, &mixture) {
        let names: Vec<String> = mixture.species.iter().map(|s| s.name.clone()).collect();
        crate::speed_histogram::write_species(
            &writer,
            &names,
            hs,
            &histogram_meta(crate::speed_histogram::SPECIES_SPEED),
        )?;
    }
    if let (Some(v), Some(spec)) = (&st.vacf, &scene.output.vacf) {
        let last = r.steps.len().checked_sub(1);
        // A run given in time whose tau never reached from_tau opened no origin: one lag
        // with no origin (origins = 0), not an empty dataset.
        let pad = |x: Vec<f64>| if x.is_empty() { vec![0.0] } else { x };
        let (value, lag_tau, origins) = (
            pad(v.finish_value(p.n)),
            pad(v.lag_tau.clone()),
            pad(v.origins.clone()),
        );
        crate::vacf::write(
            &writer,
            1,
            value.len(),
            &value,
            &lag_tau,
            &origins,
            &crate::vacf::Meta {
                window_tau: spec.window_tau,
                origins_every_tau: spec.origins_every_tau,
                from_tau: spec.md_from_tau(),
                unit: "trajectory",
                temperature: crate::vacf::MEASURED_TEMPERATURE,
                step: last.map_or(0, |i| r.steps[i]),
                time: last.map_or(0.0, |i| r.times[i]),
            },
        )?;
    }
    writer.set_parameter_str("outcome", outcome.name())?;
    if let Some(message) = outcome.message() {
        writer.set_parameter_str("outcome_message", message)?;
    }
    drop(observables);
    drop(particles);
    writer.finish()?;
    std::fs::rename(&partial, path)
        .with_context(|| format!("cannot rename {} to {}", partial.display(), path.display()))?;
    sync_parent(path)
        .with_context(|| format!("cannot sync the directory of {}", path.display()))?;
    Ok(())
}

/// Each species' `kappa` of a rough mixture: its own, else `[md.rough] kappa`, else the uniform
/// solid's.
pub(crate) fn species_kappas(md: &MdScene) -> Vec<f64> {
    let default = md
        .rough
        .map_or(haff_theory::rough::kappa_uniform(md.dim), |r| {
            r.kappa_or_default(md.dim)
        });
    md.species
        .iter()
        .map(|s| s.kappa.unwrap_or(default))
        .collect()
}

/// The start frame of `[md.start]`: positions and velocities (as saved) of frame `frame`.
pub(crate) fn start_frame<V: Vector>(start: &MdStart, n: usize) -> Result<(Vec<V>, Vec<V>)> {
    let what = || {
        format!(
            "md.start.from = \"{}\", frame {}",
            start.from.display(),
            start.frame
        )
    };
    let reader = H5mdReader::open(&start.from).with_context(what)?;
    let position = reader
        .particle_frames("all", "position")
        .with_context(what)?;
    let velocity = reader
        .particle_frames("all", "velocity")
        .with_context(what)?;
    let frames = position.len().min(velocity.len());
    let f = usize::try_from(start.frame).unwrap_or(usize::MAX);
    if f >= frames {
        bail!(
            "{}: allowed: 0 <= frame < {frames} (the frames with positions and velocities)",
            what()
        );
    }
    if position.n_particles != n || position.dimension != V::D || velocity.dimension != V::D {
        bail!(
            "{}: allowed: a file of {n} particles in dimension {}; it has {} in dimension {}",
            what(),
            V::D,
            position.n_particles,
            position.dimension
        );
    }
    let to_vectors = |values: &[f64]| -> Vec<V> {
        values
            .chunks_exact(V::D)
            .map(|c| {
                let mut v = V::zero();
                for (k, &x) in c.iter().enumerate() {
                    v.set(k, x);
                }
                v
            })
            .collect()
    };
    Ok((to_vectors(position.frame(f)), to_vectors(velocity.frame(f))))
}

/// A trajectory restored from its checkpoint, or why the checkpoint is refused.
#[allow(clippy::too_many_arguments)]
pub(crate) fn read_checkpoint<V: Vector, Q: EventQueue>(
    path: &Path,
    owner: &Owner,
    params: &MdParams,
    alpha: f64,
    roughness: Option<haff_md::Roughness>,
    species_roughness: Option<&haff_md::SpeciesRoughness>,
    specs: &[ObservableSpec],
    sampler: &Sampler,
) -> std::result::Result<(Simulation<V, Q>, LoopState), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read it: {e}"))?;
    let (loop_bytes, engine_bytes) = crate::checkpoint::decode(&bytes, owner)?;
    let sim = Simulation::<V, Q>::from_state_bytes(engine_bytes).map_err(|e| e.to_string())?;
    let saved = sim.params();
    let same = saved.n_particles == params.n_particles
        && saved.packing_fraction.to_bits() == params.packing_fraction.to_bits()
        && saved.cell_side.map(f64::to_bits) == params.cell_side.map(f64::to_bits)
        && saved.tc.to_bits() == params.tc.to_bits()
        && saved.elastic_threshold.to_bits() == params.elastic_threshold.to_bits()
        && saved.rescale_below.to_bits() == params.rescale_below.to_bits()
        && sim.alpha().to_bits() == alpha.to_bits();
    if !same {
        return Err(format!(
            "its engine parameters ({saved:?}) are not this task's ({params:?}, alpha = {alpha})"
        ));
    }
    if sim.roughness() != roughness {
        return Err(format!(
            "its roughness ({:?}) is not this task's ({roughness:?})",
            sim.roughness()
        ));
    }
    if let (Some(saved), Some(want)) = (sim.species_roughness(), species_roughness) {
        if saved.beta0.map(f64::to_bits) != want.beta0.map(f64::to_bits)
            || saved
                .kappa
                .iter()
                .map(|x| x.to_bits())
                .ne(want.kappa.iter().map(|x| x.to_bits()))
        {
            return Err(format!(
                "its species roughness ({saved:?}) is not this task's ({want:?})"
            ));
        }
    }
    let st = LoopState::decode(loop_bytes)?;
    st.check_shape(specs, sampler)?;
    Ok((sim, st))
}

pub(crate) fn run_trajectory<V: Vector, Q: EventQueue>(
    scene: &Scene,
    md: &MdScene,
    job: &Job,
    out_dir: &Path,
    progress: &Progress,
    options: &RunOptions,
) -> Result<TrajectoryResult> {
    if md.dim != V::DIM {
        bail!(
            "internal: trajectory of a d = {} point run with {}-dimensional vectors",
            u32::from(md.dim),
            V::D
        );
    }
    let started = Instant::now();
    let started_cpu = thread_cpu_seconds();
    let seed = job.seed;
    let path = out_dir.join(&job.file);
    if path.exists() {
        return Err(haff_io::h5md::H5mdError::AlreadyExists { path }.into());
    }
    let ckpt = checkpoint_path(&path);
    let owner = Owner {
        task: job.file.display().to_string(),
        seed,
        config_hash: crate::seeds::key_hash(&scene.source_text),
    };
    let checkpoint_every = options
        .checkpoint_every
        .or_else(|| scene.output.checkpoint_interval())
        .filter(|d| !d.is_zero());
    let params = MdParams {
        n_particles: md.n_particles,
        packing_fraction: md.packing_fraction,
        alpha: 1.0,
        cell_side: md.engine.cell_side,
        tc: md.engine.tc,
        elastic_threshold: md.engine.elastic_threshold,
        rescale_below: md.engine.rescale_below.unwrap_or(DEFAULT_RESCALE_BELOW),
        mixture: species::md_mixture(md),
    };
    let species_ranges = params
        .mixture
        .as_ref()
        .map(species::species_ranges)
        .unwrap_or_default();
    let n = md.n_particles;
    let dim = V::DIM;
    let density = dim.number_density(md.packing_fraction, 1.0);
    let contact_value = dim.contact_value(md.packing_fraction);
    let obs = &md.observables;
    let tagged = match obs.msd {
        MsdParticles::None => 0,
        MsdParticles::All => n,
        MsdParticles::Tagged => obs.tagged.unwrap_or(n).min(n),
    };
    let rough = md.rough.map(|r| {
        (
            haff_md::Roughness {
                beta: r.beta,
                kappa: r.kappa_or_default(dim),
            },
            r.start_ratio,
        )
    });
    let specs = observable_specs(obs, tagged, V::D, species_ranges.len(), rough.is_some());
    let trajectory_output = scene.output.trajectory.as_ref();
    let mut sampler = Sampler {
        n,
        d: V::D,
        tagged,
        homogeneity: obs.homogeneity,
        a2: obs.a2,
        temperature: obs.temperature,
        kinetic_energy: obs.kinetic_energy,
        momentum: obs.momentum,
        collisions: obs.collisions,
        frame_every: trajectory_output.map(|t| t.every_samples),
        want_pos: trajectory_output.is_some_and(|t| t.position),
        want_vel: trajectory_output.is_some_and(|t| t.velocity),
        half_nu_at_unit_t: 0.5 * contact_value * nu0(density, 1.0, 1.0, 1.0, dim),
        speed_histogram: scene
            .output
            .speed_histogram
            .as_ref()
            .map(|h| HistogramSpec {
                bins: h.bins,
                c_max: h.c_max,
                from_tau: h.md_from_tau(),
            }),
        vacf: scene.output.vacf.as_ref().map(|v| crate::vacf::MdVacfSpec {
            window_tau: v.window_tau,
            origins_every_tau: v.origins_every_tau,
            from_tau: v.md_from_tau(),
        }),
        // Replaced below by the law from the start temperature.
        haff: HaffCooling::new(job.alpha, dim, density, 1.0, 1.0, 1.0, contact_value),
        species_msd: !species_ranges.is_empty() && obs.msd == MsdParticles::All,
        species_ranges,
        rotational_dof: rough.map(|_| if V::D == 2 { 1 } else { 3 }),
    };

    let resumed = if options.resume && ckpt.exists() {
        match read_checkpoint::<V, Q>(
            &ckpt,
            &owner,
            &params,
            job.alpha,
            rough.map(|r| r.0),
            rough
                .map(|(r, _)| haff_md::SpeciesRoughness {
                    beta: r.beta,
                    beta0: md.rough.and_then(|x| x.beta0),
                    kappa: if md.species.is_empty() {
                        vec![r.kappa]
                    } else {
                        species_kappas(md)
                    },
                })
                .as_ref(),
            &specs,
            &sampler,
        ) {
            Ok(restored) => {
                eprintln!("haff: {}: resumed from its checkpoint", path.display());
                Some(restored)
            }
            Err(why) => {
                eprintln!(
                    "haff: warning: checkpoint {} refused: {why}; the trajectory restarts from \
                     the beginning",
                    ckpt.display()
                );
                None
            }
        }
    } else {
        None
    };
    let advancing = resumed.is_some();
    let (mut sim, mut st) = match resumed {
        Some(restored) => restored,
        None => {
            let sim = match &md.start {
                Some(start) => {
                    let (positions, velocities) = start_frame::<V>(start, n)?;
                    Simulation::<V, Q>::from_state(&params, &positions, &velocities).with_context(
                        || {
                            format!(
                                "md.start.from = \"{}\", frame {}",
                                start.from.display(),
                                start.frame
                            )
                        },
                    )?
                }
                None => {
                    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
                    let mut sim = Simulation::<V, Q>::new(&params, &mut rng)?;
                    sim.equilibrate(md.equilibration_collisions_per_particle)?;
                    sim
                }
            };
            let mut sim = sim;
            if let Some((roughness, start_ratio)) = rough {
                // The spins at the origin, from their own stream (the smooth start's numbers
                // are untouched), Maxwellian at T_rot = start_ratio T_tr.
                let mut spin_rng = Xoshiro256PlusPlus::seed_from_u64(crate::seeds::key_hash(
                    &format!("rough spins {seed}"),
                ));
                if md.species.is_empty() {
                    sim.enable_rotation(roughness, start_ratio, &mut spin_rng)
                } else {
                    sim.enable_rotation_species(
                        &haff_md::SpeciesRoughness {
                            beta: roughness.beta,
                            beta0: md.rough.and_then(|r| r.beta0),
                            kappa: species_kappas(md),
                        },
                        start_ratio,
                        &mut spin_rng,
                    )
                }
                .context("md.rough")?;
            }
            let mut start = Vec::with_capacity(tagged * V::D);
            for p in sim.unwrapped_positions().take(tagged) {
                start.extend((0..V::D).map(|k| p.get(k)));
            }
            let st = LoopState {
                k: 0,
                target: None,
                samples: 0,
                tau_e36: 0.0,
                cpu_before: Some(0.0),
                wall_before: 0.0,
                last: (0.0, sim.ln_temperature()),
                max_haff_deviation: 0.0,
                non_finite_haff_ratios: 0,
                max_density: None,
                max_flow: None,
                // T(0) = 1 by the equilibration's final rescale (the unit of temperature);
                // a frame's own temperature in the units of the run that wrote it.
                temperature0: if md.start.is_some() {
                    sim.temperature()
                } else {
                    1.0
                },
                series: Series {
                    homogeneity: obs.homogeneity.then(Default::default),
                    ..Series::default()
                },
                recorded: Recorded {
                    values: specs.iter().map(|_| Vec::new()).collect(),
                    ..Recorded::default()
                },
                unwrapped_start: start,
                speed_histogram: sampler
                    .speed_histogram
                    .filter(|_| sampler.species_ranges.is_empty())
                    .map(|h| SpeedHistogram::new(h.bins, h.c_max)),
                species_speed_histograms: sampler
                    .speed_histogram
                    .filter(|_| !sampler.species_ranges.is_empty())
                    .map(|h| {
                        (0..sampler.species_ranges.len())
                            .map(|_| SpeedHistogram::new(h.bins, h.c_max))
                            .collect()
                    }),
                vacf: sampler.vacf.map(|_| crate::vacf::MdVacf::new()),
                species_collisions_origin: (sampler.collisions
                    && !sampler.species_ranges.is_empty())
                .then(|| sim.species_collision_counts()),
            };
            (sim, st)
        }
    };
    sim.set_alpha(job.alpha)?;
    // Haff's law with the Enskog-corrected cooling rate and first-Sonine zeta* (E 9, E 14),
    // from the temperature at the origin.
    sampler.haff = HaffCooling::new(
        job.alpha,
        dim,
        density,
        st.temperature0,
        1.0,
        1.0,
        contact_value,
    );
    if let Some((r, _)) = rough.filter(|_| md.species.is_empty()) {
        // Rough particles cool at their own rate (docs/kinetic_theory.md §9.3, Maxwellian):
        // Haff's law of the translational temperature once T_rot/T_tr has settled.
        sampler.haff.zeta_star =
            haff_theory::rough::Rough::new(job.alpha, r.beta, r.kappa, dim)?.cooling_rate(dim);
    }
    let nu0_initial = nu0(density, st.temperature0, 1.0, 1.0, dim);
    let file_parameters = FileParameters {
        dim: V::D,
        n,
        density: sim.number_density(),
        box_side: sim.box_side(),
        cell_side: sim.cell_side(),
        contact_value,
        nu0_initial,
        equilibration: if md.start.is_some() {
            0.0
        } else {
            md.equilibration_collisions_per_particle
        },
    };

    // Scratch of the snapshot observables, filled only when asked for.
    let unwrapped_start: Vec<V> = st
        .unwrapped_start
        .chunks_exact(V::D)
        .map(|c| {
            let mut v = V::zero();
            for (k, &x) in c.iter().enumerate() {
                v.set(k, x);
            }
            v
        })
        .collect();
    let mut positions: Vec<V> = Vec::new();
    let mut velocities: Vec<V> = Vec::new();
    let mut grid = obs
        .homogeneity
        .then(|| CoarseGrid::<V>::new(obs.coarse_grid, sim.box_side()));

    let end = match (md.run.collisions_per_particle, md.run.time) {
        (Some(c), _) => Mark::Collisions(binary_collisions(c, n) as u64),
        (None, Some(t)) => Mark::Time(t),
        (None, None) => bail!("md.run: no run length (validation should have caught it)"),
    };
    let grid_kind = md.sampling_grid();
    if let SamplingGrid::EveryTau(_) = grid_kind {
        bail!("md.sampling.every_tau: MD samples on every_collisions_per_particle, every_time or log_points (validation should have caught it)");
    }
    let mut reported = 0u64;
    let mut outcome = Outcome::Completed;
    let mut last_checkpoint = Instant::now();
    // A restored trajectory is between two samples, advancing to `st.target`.
    let mut skip_sample = advancing;
    loop {
        if !skip_sample {
            sampler.sample(
                &sim,
                &mut st,
                &mut grid,
                &mut positions,
                &mut velocities,
                &unwrapped_start,
            );
            let done = (end.fraction(&sim).clamp(0.0, 1.0) * PROGRESS_UNITS as f64) as u64;
            if done > reported {
                progress.advance(done - reported);
                reported = done;
            }
            if end.reached(&sim) || outcome != Outcome::Completed {
                break;
            }
            if st.samples as u64 >= MAX_SAMPLES_PER_RUN {
                outcome = Outcome::Stopped {
                    kind: "resource_bound",
                    message: format!(
                        "the sampling grid asks for more than {MAX_SAMPLES_PER_RUN} samples in \
                         one trajectory (md.sampling); stopped at the limit, at {:.4} collisions \
                         per particle; use a coarser grid",
                        collisions_per_particle(sim.collisions(), n)
                    ),
                };
                break;
            }
            // Advance to the next sampling mark that lies ahead, or to the end.
            st.target = match next_mark(grid_kind, st.k, n, end, &sim) {
                Some((index, mark)) => {
                    st.k = index;
                    Some(mark)
                }
                None => None,
            };
        }
        skip_sample = false;
        let stop = match st.target {
            Some(mark) => end.first_of(mark),
            None => end.stop(),
        };
        // In chunks of collisions, with a look at the wall clock between them (cutting a run
        // into `advance` calls does not change its events).
        loop {
            if let Some(every) = checkpoint_every {
                if last_checkpoint.elapsed() >= every {
                    // The cost so far goes into the checkpoint (and back out: the loop
                    // state's own fields keep the segments before this process).
                    let (cpu0, wall0) = (st.cpu_before, st.wall_before);
                    st.cpu_before = cpu0
                        .zip(thread_cpu_seconds().zip(started_cpu).map(|(a, b)| a - b))
                        .map(|(before, now)| before + now);
                    st.wall_before = wall0 + started.elapsed().as_secs_f64();
                    let bytes = crate::checkpoint::encode(&owner, &st.encode(), &sim.state_bytes());
                    (st.cpu_before, st.wall_before) = (cpu0, wall0);
                    if let Err(e) = crate::checkpoint::write_atomic(&ckpt, &bytes) {
                        eprintln!(
                            "haff: warning: cannot write the checkpoint {}: {e}; the run goes on \
                             without it",
                            ckpt.display()
                        );
                    }
                    last_checkpoint = Instant::now();
                }
            }
            let cap = sim.collisions().saturating_add(CHECKPOINT_CHUNK_COLLISIONS);
            let chunk = Stop {
                collisions: Some(stop.collisions.map_or(cap, |c| c.min(cap))),
                ..stop
            };
            match sim.advance(chunk, &mut NoObserver) {
                Ok(StopReason::Collisions)
                    if stop.collisions.is_none_or(|c| sim.collisions() < c) =>
                {
                    continue
                }
                Ok(StopReason::NoEvents) => outcome = Outcome::AtRest,
                Ok(_) => {}
                Err(err) => match Outcome::of_engine_error(&err) {
                    // Keep the samples so far; one more at the state of the stop.
                    Some(stop) => outcome = stop,
                    None => return Err(err.into()),
                },
            }
            break;
        }
    }
    progress.advance(PROGRESS_UNITS.saturating_sub(reported));
    write_trajectory_file(
        scene,
        md,
        job,
        &path,
        &file_parameters,
        &specs,
        &st,
        &outcome,
    )?;
    match std::fs::remove_file(&ckpt) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => {
            return Err(e).with_context(|| {
                format!(
                    "the file {} is complete, but its checkpoint cannot be removed",
                    path.display()
                )
            })
        }
    }
    let t = sim.real_time();
    let ln_temperature = sim.ln_temperature();
    Ok(TrajectoryResult {
        alpha: job.alpha,
        trajectory: job.trajectory,
        file: path,
        outcome: outcome.name().to_string(),
        outcome_message: outcome.message().map(str::to_string),
        samples: st.samples,
        collisions: sim.collisions(),
        collisions_per_particle: collisions_per_particle(sim.collisions(), n),
        real_time: t,
        reduced_time: t * nu0_initial,
        temperature: sim.temperature(),
        ln_temperature,
        temperature_over_haff: (ln_temperature - sampler.haff.ln_temperature(t)).exp(),
        max_haff_deviation: st.max_haff_deviation,
        non_finite_haff_ratios: st.non_finite_haff_ratios,
        max_density_rms_over_ideal: st.max_density,
        max_flow_ratio_over_ideal: st.max_flow,
        rescales: sim.event_counts().rescales,
        cpu_seconds: thread_cpu_seconds()
            .zip(started_cpu)
            .zip(st.cpu_before)
            .map(|((end, start), before)| before + end - start),
        wall_seconds: st.wall_before + started.elapsed().as_secs_f64(),
        rotational_temperature_ratio: specs
            .iter()
            .position(|s| s.name == "rotation/temperature_ratio")
            .and_then(|k| {
                let v = &st.recorded.values[k];
                let half = &v[v.len() / 2..];
                let finite: Vec<f64> = half.iter().copied().filter(|x| x.is_finite()).collect();
                (!finite.is_empty()).then(|| finite.iter().sum::<f64>() / finite.len() as f64)
            }),
        species_temperature_ratio: species::temperature_ratios(
            &specs,
            &st.recorded,
            sampler.species_ranges.len(),
        ),
        series: st.series,
    })
}
