//! The numbers of a finished alpha: its JSON summary and the printed report.

use super::*;

/// The numbers of one finished alpha.
pub(crate) struct AlphaResult {
    pub(crate) alpha: f64,
    pub(crate) file: PathBuf,
    pub(crate) dim: haff_theory::Dim,
    pub(crate) outcome: Outcome,
    pub(crate) fit_from_tau: f64,
    pub(crate) tau_end: f64,
    pub(crate) clipped_mass: f64,
    pub(crate) n_particles: usize,
    pub(crate) wall_seconds: f64,
    pub(crate) cpu_seconds: Option<f64>,
    pub(crate) last: LastSample,
    /// `bath = "hcs"`: the gas's own shape and cooling; `None` for a prescribed bath.
    pub(crate) hcs: Option<HcsSummary>,
    /// `[dsmc.intruder]`: the intruder's D0* and T0/T against its theory; `None` for particles
    /// of the gas.
    pub(crate) intruder: Option<IntruderSummary>,
    /// `[dsmc.rough]`: the rotational window means against the Maxwellian theory
    /// (docs/kinetic_theory.md §9); `None` for smooth particles.
    pub(crate) rough: Option<RoughSummary>,
}

/// A rough gas's rotation and its theory.
pub(crate) struct RoughSummary {
    /// The particles (alpha, beta, kappa), checked.
    pub(crate) particles: haff_theory::rough::Rough,
    /// `T_rot/T_tr` at the start.
    pub(crate) start_ratio: f64,
    /// `T_rot/T_tr`, rotational `a2`, `a11` over the window.
    pub(crate) rotation: haff_dsmc::hcs_gas::RotationOutcome,
}

impl RoughSummary {
    /// The Maxwellian HCS `T_rot/T_tr` (`None` for `beta = -1`: none exists).
    pub(crate) fn temperature_ratio_maxwellian(&self, dim: haff_theory::Dim) -> Option<f64> {
        self.particles.temperature_ratio(dim).ok()
    }

    fn to_json(&self, dim: haff_theory::Dim) -> Value {
        let p = &self.particles;
        let est = |e: &haff_dsmc::Estimate| json!({"value": e.value, "std_error": e.std_error, "replicas": e.replicas});
        json!({
            "beta": p.beta,
            "kappa": p.kappa,
            "start_ratio": self.start_ratio,
            "temperature_ratio": est(&self.rotation.temperature_ratio),
            "rotational_a2": est(&self.rotation.a2),
            "a11": est(&self.rotation.a11),
            "theory": {
                "approximation": "Maxwellian translational and rotational distributions \
                                  (docs/kinetic_theory.md §9)",
                "temperature_ratio_maxwellian": self.temperature_ratio_maxwellian(dim),
                "cooling_rate_maxwellian": p.cooling_rate(dim),
                "d_star_first_sonine": p.d_star_first_sonine(dim),
            },
        })
    }

    fn print(&self, dim: haff_theory::Dim) {
        let r = &self.rotation;
        let theta = match self.temperature_ratio_maxwellian(dim) {
            Some(t) => format!(
                "{t:.5}, deviation {:+.2}%",
                100.0 * (r.temperature_ratio.value / t - 1.0)
            ),
            None => "none: beta = -1, the rotation keeps its start".to_string(),
        };
        println!(
            "  rough (beta = {}, kappa = {}): T_rot/T_tr = {:.5} +- {} (Maxwellian HCS {theta}); \
             rotational a2 = {:.5} +- {}, a11 = {:.5} +- {}",
            self.particles.beta,
            self.particles.kappa,
            r.temperature_ratio.value,
            or_na(r.temperature_ratio.std_error, 5),
            r.a2.value,
            or_na(r.a2.std_error, 5),
            r.a11.value,
            or_na(r.a11.std_error, 5),
        );
    }
}

/// The gas an intruder run's intruders move in, for its theory.
#[derive(Clone, Copy, Debug)]
pub(crate) enum IntruderGas {
    /// A prescribed bath (the tracer limit of its equation).
    Prescribed(BathKind),
    /// The gas engine, the tracer limit: the gas's own HCS.
    GasTracer,
    /// The gas engine, a binary mixture with this number fraction of intruders.
    GasMixture(f64),
}

/// An intruder run's result against its theory (docs/kinetic_theory.md §8).
pub(crate) struct IntruderSummary {
    /// `"tracer"` or `"mixture"`, and the mixture's number fraction of intruders.
    pub(crate) coupling: (&'static str, Option<f64>),
    pub(crate) mass_ratio: f64,
    pub(crate) size_ratio: f64,
    pub(crate) alpha0: f64,
    /// `D0* = D0/D0_ref` and its standard error (from D* of the gas's units).
    pub(crate) d0_star: f64,
    pub(crate) d0_star_std_error: Option<f64>,
    /// `T0/T` of the gas species at the last sample, its standard error.
    pub(crate) temperature_ratio: f64,
    pub(crate) temperature_ratio_std_error: Option<f64>,
    /// Maxwellian-approximation `T0/T` (of the mixture at its fraction, §8.9) and the
    /// first-Sonine tracer `D0*` (`None` in a mixture: no theory at finite fraction).
    pub(crate) temperature_ratio_maxwellian: f64,
    pub(crate) d0_star_first_sonine: Option<f64>,
    /// The converged theory of the run's equation (its bath), or why it is missing.
    pub(crate) converged: std::result::Result<IntruderConverged, String>,
}

/// The converged theory an intruder run is compared with.
pub(crate) struct IntruderConverged {
    /// Which gas model: the prescribed Maxwellian bath exactly, or the first-Sonine bath
    /// unclipped (the run clips it where negative: an approximation, said in `note`).
    pub(crate) gas: &'static str,
    pub(crate) note: &'static str,
    pub(crate) temperature_ratio: f64,
    pub(crate) d0_star: f64,
    pub(crate) spread_last_terms: f64,
}

impl IntruderSummary {
    /// The summary of a finished intruder run: `d_star` is `D/D0` of the gas.
    pub(crate) fn new(
        dim: haff_theory::Dim,
        alpha: f64,
        bath: IntruderGas,
        tagged: haff_dsmc::sim::TaggedSpecies,
        d_star: &haff_dsmc::Estimate,
        last: &LastSample,
    ) -> Result<IntruderSummary> {
        use haff_theory::intruder::{
            converged, d0_reference, d0_star_first_sonine, mixture_temperature_ratio,
            temperature_ratio, GasModel,
        };
        let intruder = match tagged.intruder(alpha) {
            Ok(i) => i,
            Err(e) => bail!("dsmc.intruder: {e}"),
        };
        let to_star = 0.5 * dim.as_f64() / d0_reference(&intruder, dim);
        let gamma = match bath {
            IntruderGas::GasMixture(x) => mixture_temperature_ratio(&intruder, x, dim),
            _ => temperature_ratio(&intruder, dim),
        };
        let gamma = match gamma {
            Ok(g) => g,
            Err(e) => bail!("dsmc.intruder: {e}"),
        };
        let first = match (bath, d0_star_first_sonine(&intruder, dim)) {
            (IntruderGas::GasMixture(_), _) => None,
            (_, Ok(d)) => d,
            (_, Err(e)) => bail!("dsmc.intruder: {e}"),
        };
        let coupling = match bath {
            IntruderGas::GasMixture(x) => ("mixture", Some(x)),
            _ => ("tracer", None),
        };
        let model = match bath {
            IntruderGas::GasMixture(_) => None,
            IntruderGas::GasTracer => Some((
                "sonine_hcs",
                "the gas's HCS with its Sonine cumulants a2, a3 (linear approximation), cooling \
                 at that distribution's exact rate: the gas engine's gas up to higher cumulants",
                GasModel::SonineHcs,
            )),
            IntruderGas::Prescribed(BathKind::Maxwellian) => Some((
                "prescribed_maxwellian",
                "the run's equation: a Maxwellian bath cooling with (E 14)",
                GasModel::PrescribedMaxwellian,
            )),
            IntruderGas::Prescribed(BathKind::FirstSonine) => Some((
                "first_sonine",
                "the first-Sonine bath unclipped (the run clips it where negative: the clipped \
                 mass is in the file)",
                GasModel::FirstSonine,
            )),
        };
        let converged = match model {
            None => Err(
                "a binary mixture at finite fraction: the Boltzmann-Lorentz (tracer) \
                         theory does not apply; T0/T in the Maxwellian approximation only \
                         (docs/kinetic_theory.md §8.9)"
                    .into(),
            ),
            Some((gas, note, model)) => converged(
                &intruder,
                dim,
                model,
                CONVERGED_TERMS,
                CONVERGED_TERMS,
                None,
            )
            .map(|c| IntruderConverged {
                gas,
                note,
                temperature_ratio: c.temperature_ratio,
                d0_star: c.d0_star,
                spread_last_terms: c.spread_last_terms,
            })
            .map_err(|e| e.to_string()),
        };
        Ok(IntruderSummary {
            coupling,
            mass_ratio: tagged.mass_ratio,
            size_ratio: tagged.size_ratio,
            alpha0: tagged.alpha0,
            d0_star: d_star.value * to_star,
            d0_star_std_error: d_star.std_error.map(|e| e * to_star),
            temperature_ratio: last.temperature_ratio,
            temperature_ratio_std_error: last.temperature_ratio_std_error,
            temperature_ratio_maxwellian: gamma,
            d0_star_first_sonine: first,
            converged,
        })
    }

    pub(crate) fn to_json(&self) -> Value {
        let mut out = json!({
            "coupling": self.coupling.0,
            "fraction": self.coupling.1,
            "mass_ratio": self.mass_ratio,
            "size_ratio": self.size_ratio,
            "alpha0": self.alpha0,
            "d0_star": self.d0_star,
            "d0_star_std_error": self.d0_star_std_error,
            "temperature_ratio": self.temperature_ratio,
            "temperature_ratio_std_error": self.temperature_ratio_std_error,
            "temperature_ratio_maxwellian": self.temperature_ratio_maxwellian,
            "d0_star_first_sonine": self.d0_star_first_sonine,
        });
        match &self.converged {
            Ok(c) => {
                out["converged"] = json!({
                    "gas": c.gas,
                    "note": c.note,
                    "terms": CONVERGED_TERMS,
                    "temperature_ratio": c.temperature_ratio,
                    "d0_star": c.d0_star,
                    "spread_last_terms": c.spread_last_terms,
                });
            }
            Err(why) => out["converged_unavailable"] = json!(why),
        }
        out
    }

    pub(crate) fn print(&self) {
        println!(
            "  intruder m0/m = {}, sigma0/sigma = {}, alpha0 = {}: D0* = D0/D0_ref = {:.5} +- {}; \
             T0/T = {:.5} +- {}",
            self.mass_ratio,
            self.size_ratio,
            self.alpha0,
            self.d0_star,
            or_na(self.d0_star_std_error, 5),
            self.temperature_ratio,
            or_na(self.temperature_ratio_std_error, 5)
        );
        match self.coupling {
            ("mixture", Some(x)) => println!(
                "  binary mixture, intruder fraction {x}: T0/T of the gas species; theory: \
                 Maxwellian T0/T {:.5} (docs/kinetic_theory.md §8.9); no D0 theory at finite \
                 fraction",
                self.temperature_ratio_maxwellian
            ),
            _ => println!(
                "  theory: Maxwellian T0/T {:.5}, first Sonine D0* {}",
                self.temperature_ratio_maxwellian,
                or_na(self.d0_star_first_sonine, 5)
            ),
        }
        match &self.converged {
            Ok(c) => {
                let sigmas = self
                    .d0_star_std_error
                    .map(|se| format!("{:+.1} standard errors", (self.d0_star - c.d0_star) / se))
                    .unwrap_or_else(|| "standard error n/a".into());
                println!(
                    "  converged ({}, K = {CONVERGED_TERMS}): T0/T {:.5}, D0* {:.5} (spread {:.1e}); \
                     D0* deviation {sigmas}",
                    c.gas, c.temperature_ratio, c.d0_star, c.spread_last_terms
                );
            }
            Err(why) => println!("  converged theory not available: {why}"),
        }
    }
}

/// `K_max` of the converged intruder theory a run is compared with.
pub(crate) const CONVERGED_TERMS: usize = 10;

/// What a `bath = "hcs"` run adds to its summary: time averages over `tau >= fit_from_tau`
/// with standard errors between the replicas (gases), and the engine's counters.
pub(crate) struct HcsSummary {
    pub(crate) a2: haff_dsmc::Estimate,
    pub(crate) a3: haff_dsmc::Estimate,
    pub(crate) cooling_rate: haff_dsmc::Estimate,
    pub(crate) candidates: u64,
    pub(crate) rescales: u64,
    pub(crate) max_com_speed: f64,
    pub(crate) final_time: f64,
}

/// The invariants of the last sample (module docs of `haff_dsmc::sim`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct LastSample {
    pub(crate) ln_temperature_bath: f64,
    pub(crate) temperature_ratio: f64,
    pub(crate) temperature_ratio_std_error: Option<f64>,
    pub(crate) tagged_collisions_per_particle: f64,
    pub(crate) tagged_collisions_std_error: Option<f64>,
    pub(crate) expected_collisions_per_particle: f64,
}

impl AlphaResult {
    pub(crate) fn theory(&self) -> [(DStarForm, f64); DStarForm::ALL.len()] {
        DStarForm::ALL.map(|f| (f, d_star(f, self.alpha, self.dim)))
    }

    /// Deviation from (E 31) in percent and, with a standard error, in standard errors; for
    /// rough particles from their first-Sonine `D*` (docs/kinetic_theory.md §9.4).
    pub(crate) fn deviation(&self) -> (f64, Option<f64>) {
        let theory = match &self.rough {
            Some(r) => r.particles.d_star_first_sonine(self.dim),
            None => d_star(DStarForm::FirstSonine, self.alpha, self.dim),
        };
        let e = &self.outcome.d_star;
        (
            100.0 * (e.value / theory - 1.0),
            e.std_error
                .map(|se| (e.value - theory) / se)
                .filter(|x| x.is_finite()),
        )
    }

    pub(crate) fn to_json(&self) -> Value {
        let e = &self.outcome.d_star;
        let (percent, sigmas) = self.deviation();
        let theory: serde_json::Map<String, Value> = self
            .theory()
            .iter()
            .map(|(f, v)| (f.name().to_string(), json!(v)))
            .collect();
        let mut out = serde_json::Map::new();
        let mut put = |key: &str, value: Value| {
            out.insert(key.to_string(), value);
        };
        put("alpha", json!(self.alpha));
        put(
            "file",
            json!(self
                .file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())),
        );
        put("d_star", json!(e.value));
        put("d_star_replicas", json!(e.replicas));
        if let Some(i) = &self.intruder {
            // The self-diffusion forms do not apply to an intruder: its theory instead.
            put(
                "d_star_unit",
                json!("D/D0 of the gas (E 32); the intruder's D0* is in intruder"),
            );
            put("intruder", i.to_json());
        } else if let Some(r) = &self.rough {
            // The smooth forms do not apply: the rough theory instead.
            put("rough", r.to_json(self.dim));
            put("deviation_from_first_sonine_percent", json!(percent));
        } else {
            put("theory", Value::Object(theory));
            put("deviation_from_first_sonine_percent", json!(percent));
        }
        put("fit_from_tau", json!(self.fit_from_tau));
        put("fit_to_tau", json!(self.tau_end));
        put("fit_points", json!(self.outcome.fit_points));
        put("clipped_mass", json!(self.clipped_mass));
        put("collisions", json!(self.outcome.collisions));
        // Prescribed bath: each collision is one tagged particle's event; the gas (bath =
        // "hcs"): each binary collision counts for both partners.
        let per_collision = if self.hcs.is_some() { 2.0 } else { 1.0 };
        put(
            "tagged_collisions_per_particle",
            json!(per_collision * self.outcome.collisions as f64 / self.n_particles as f64),
        );
        let last = &self.last;
        put(
            "expected_tagged_collisions_per_particle",
            json!(last.expected_collisions_per_particle),
        );
        put("final_ln_temperature_bath", json!(last.ln_temperature_bath));
        if let Some(h) = &self.hcs {
            // The gas's own shape and cooling (bath = "hcs"), against the first-Sonine theory.
            put("a2", json!(h.a2.value));
            put("a2_replicas", json!(h.a2.replicas));
            put("a3", json!(h.a3.value));
            put("a3_replicas", json!(h.a3.replicas));
            put("cooling_rate", json!(h.cooling_rate.value));
            put("cooling_rate_replicas", json!(h.cooling_rate.replicas));
            if self.rough.is_none() {
                put(
                    "a2_van_noije_ernst",
                    json!(haff_theory::a2(self.alpha, self.dim)),
                );
                put(
                    "cooling_rate_first_sonine",
                    json!(zeta_star(self.alpha, self.dim)),
                );
            }
            put("candidates", json!(h.candidates));
            put(
                "candidates_per_collision",
                json!(h.candidates as f64 / self.outcome.collisions.max(1) as f64),
            );
            put("rescales", json!(h.rescales));
            put("max_center_of_mass_speed", json!(h.max_com_speed));
            put("final_real_time", json!(h.final_time));
            for (key, e) in [
                ("a2_std_error", &h.a2),
                ("a3_std_error", &h.a3),
                ("cooling_rate_std_error", &h.cooling_rate),
            ] {
                match e.std_error.filter(|x| x.is_finite()) {
                    Some(x) => put(key, json!(x)),
                    None => put(&format!("{key}_unavailable"), json!(NO_STD_ERROR)),
                }
            }
        }
        put("final_temperature_ratio", json!(last.temperature_ratio));
        put("wall_seconds", json!(self.wall_seconds));
        // Values that may not exist: the value, or a note saying why it is missing.
        let one_particle = "one tagged particle: no spread to estimate an error from";
        let optional = [
            ("d_star_std_error", e.std_error, NO_STD_ERROR),
            (
                "deviation_from_first_sonine_std_errors",
                sigmas.filter(|_| self.intruder.is_none()),
                if self.intruder.is_some() {
                    "an intruder: compared with its own theory (intruder)"
                } else {
                    "no standard error of D* (one replica)"
                },
            ),
            (
                "final_temperature_ratio_std_error",
                last.temperature_ratio_std_error,
                one_particle,
            ),
            (
                "final_tagged_collisions_std_error",
                last.tagged_collisions_std_error,
                one_particle,
            ),
            (
                "cpu_seconds",
                self.cpu_seconds,
                "/proc/self/stat is not readable on this system",
            ),
            (
                "collisions_per_second",
                Some(self.outcome.collisions as f64 / self.wall_seconds).filter(|x| x.is_finite()),
                "the wall time is below the clock resolution",
            ),
        ];
        for (key, value, why) in optional {
            match value.filter(|x| x.is_finite()) {
                Some(x) => out.insert(key.to_string(), json!(x)),
                None => out.insert(format!("{key}_unavailable"), json!(why)),
            };
        }
        Value::Object(out)
    }
}

/// `x` with `digits` decimals, or `n/a` if it does not exist.
pub(crate) fn or_na(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        _ => "n/a".to_string(),
    }
}

pub(crate) fn print_summary(r: &AlphaResult) {
    let e = &r.outcome.d_star;
    let (percent, sigmas) = r.deviation();
    let error = match e.std_error {
        Some(se) => format!("+- {se:.5}"),
        None => "(standard error n/a: one replica)".to_string(),
    };
    println!(
        "alpha {:.4}: D* = {:.5} {error} ({} replicas; fit over tau in [{}, {:.4}], {} samples)",
        r.alpha,
        e.value,
        e.replicas.len(),
        r.fit_from_tau,
        r.tau_end,
        r.outcome.fit_points
    );
    if let Some(i) = &r.intruder {
        println!("  (D* = D/D0 of the gas)");
        i.print();
    } else if let Some(rough) = &r.rough {
        println!(
            "  theory (rough, Maxwellian HCS, first Sonine): D* {:.5}",
            rough.particles.d_star_first_sonine(r.dim)
        );
        match sigmas {
            Some(sigmas) => {
                println!("  deviation from it: {percent:+.2}% = {sigmas:+.1} standard errors")
            }
            None => println!("  deviation from it: {percent:+.2}% (standard errors n/a)"),
        }
        rough.print(r.dim);
    } else {
        let theory: Vec<String> = r
            .theory()
            .iter()
            .map(|(f, v)| format!("{} {v:.5}", f.name()))
            .collect();
        println!("  theory: {}", theory.join(", "));
        match sigmas {
            Some(sigmas) => println!(
                "  deviation from first Sonine: {percent:+.2}% = {sigmas:+.1} standard errors"
            ),
            None => println!("  deviation from first Sonine: {percent:+.2}% (standard errors n/a)"),
        }
    }
    let last = &r.last;
    println!(
        "  end of run: ln(T_bath/T(0)) = {:.4}; T/T_bath = {:.5} +- {}; collisions per tagged \
         particle {:.4} +- {} (2 tau R = {:.4})",
        last.ln_temperature_bath,
        last.temperature_ratio,
        or_na(last.temperature_ratio_std_error, 5),
        last.tagged_collisions_per_particle,
        or_na(last.tagged_collisions_std_error, 4),
        last.expected_collisions_per_particle
    );
    if r.dim == haff_theory::Dim::Three && r.alpha == 1.0 && r.rough.is_none() {
        println!(
            "  elastic spheres: converged Chapman-Enskog D* = {CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES} \
             (deviation {:+.2}%)",
            100.0 * (e.value / CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES - 1.0)
        );
    }
    let cpu = r
        .cpu_seconds
        .map(|c| format!("{c:.1}"))
        .unwrap_or_else(|| "?".into());
    if let Some(h) = &r.hcs {
        let pm = |e: &haff_dsmc::Estimate| or_na(e.std_error, 5);
        // Smooth particles: the first-Sonine theory; rough ones: the Maxwellian rough theory
        // (no a2 theory for them here, docs/kinetic_theory.md §9.4).
        let (a2_theory, zeta_theory) = match &r.rough {
            None => (
                format!("van Noije-Ernst {:.5}", haff_theory::a2(r.alpha, r.dim)),
                format!("first Sonine {:.5}", zeta_star(r.alpha, r.dim)),
            ),
            Some(rough) => (
                "no theory for rough particles here".to_string(),
                format!(
                    "rough, Maxwellian {:.5}",
                    rough.particles.cooling_rate(r.dim)
                ),
            ),
        };
        println!(
            "  gas (bath = hcs): a2 = {:.5} +- {} ({a2_theory}), a3 = {:.5} +- {}, \
             zeta* = {:.5} +- {} ({zeta_theory}); {} binary collisions, {:.3} candidates \
             per collision, {} rescales, centre-of-mass speed <= {:.1e}; wall {:.2} s, CPU {cpu} s",
            h.a2.value,
            pm(&h.a2),
            h.a3.value,
            pm(&h.a3),
            h.cooling_rate.value,
            pm(&h.cooling_rate),
            r.outcome.collisions,
            h.candidates as f64 / r.outcome.collisions.max(1) as f64,
            h.rescales,
            h.max_com_speed,
            r.wall_seconds
        );
    } else {
        println!(
            "  clipped mass {:.3e}; {} collisions ({:.2} per tagged particle); wall {:.2} s, CPU \
             {cpu} s",
            r.clipped_mass,
            r.outcome.collisions,
            r.outcome.collisions as f64 / r.n_particles as f64,
            r.wall_seconds
        );
    }
    println!("  -> {}", r.file.display());
}
