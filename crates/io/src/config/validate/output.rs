//! Validation of `[output]` and of the outputs that depend on the engine's sampling.

use super::*;

impl Validator {
    pub(crate) fn check_output(&mut self, output: &OutputConfig) {
        if let Some(dir) = &output.dir {
            if dir.as_os_str().is_empty() {
                self.reject("output.dir", "\"\"", "a non-empty path");
            }
        }
        if let Some(author) = &output.author {
            if author.trim().is_empty() {
                self.reject("output.author", "\"\"", "a non-empty name");
            }
        }
        if let Some(traj) = &output.trajectory {
            if traj.every_samples == 0 {
                self.reject("output.trajectory.every_samples", 0, "an integer >= 1");
            }
            if !traj.position && !traj.velocity {
                self.reject(
                    "output.trajectory",
                    "position = false, velocity = false",
                    "at least one of position or velocity (or leave out the table)",
                );
            }
        }
        if let Some(h) = &output.speed_histogram {
            if !(1..=MAX_SPEED_HISTOGRAM_BINS).contains(&h.bins) {
                self.reject(
                    "output.speed_histogram.bins",
                    h.bins,
                    &format!("an integer, 1 <= bins <= {MAX_SPEED_HISTOGRAM_BINS}"),
                );
            }
            self.positive_range(
                "output.speed_histogram.c_max",
                h.c_max,
                Some(MAX_SPEED_HISTOGRAM_C_MAX),
                &format!(
                    "0 < c_max <= {} (c = v/v0, v0 = sqrt(2T/m))",
                    format_number(MAX_SPEED_HISTOGRAM_C_MAX)
                ),
            );
            if let Some(t) = h.from_tau {
                if !(t.is_finite() && t >= 0.0) {
                    self.reject(
                        "output.speed_histogram.from_tau",
                        format_number(t),
                        "a finite number >= 0 (tau of (E 36))",
                    );
                }
            }
        }
    }

    /// `[output.vacf]` keys of every engine: the format version and the ranges of its keys.
    pub(crate) fn check_vacf_keys(&mut self, v: &VacfOutput) {
        if self.version == 1 {
            self.reject(
                "output.vacf",
                "(a table)",
                "not in format_version 1 (set format_version = 2 to use [output.vacf]; \
                 docs/config.md)",
            );
        }
        self.positive_range(
            "output.vacf.window_tau",
            v.window_tau,
            None,
            "a finite number > 0 (tau of (E 36)), below the run length in tau less from_tau",
        );
        self.positive_range(
            "output.vacf.origins_every_tau",
            v.origins_every_tau,
            None,
            "a finite number > 0 (tau of (E 36))",
        );
        if v.window_tau.is_finite()
            && v.origins_every_tau.is_finite()
            && v.origins_every_tau > 0.0
            && v.window_tau / v.origins_every_tau > MAX_VACF_ACTIVE_ORIGINS
        {
            self.reject(
                "output.vacf.origins_every_tau",
                format_number(v.origins_every_tau),
                &format!(
                    "window_tau / origins_every_tau <= {} (each open origin stores N x d \
                     velocities)",
                    format_number(MAX_VACF_ACTIVE_ORIGINS)
                ),
            );
        }
        if let Some(t) = v.from_tau {
            if !(t.is_finite() && t >= 0.0) {
                self.reject(
                    "output.vacf.from_tau",
                    format_number(t),
                    "a finite number >= 0 (tau of (E 36))",
                );
            }
        }
    }

    /// `from_tau` (given or defaulted: `default_note` says which) and `window_tau` inside a run
    /// of `run_tau` in tau (`what` names the run length's key).
    pub(crate) fn check_vacf_window(
        &mut self,
        v: &VacfOutput,
        from: f64,
        run_tau: f64,
        default_note: &str,
        what: &str,
    ) {
        if !(from.is_finite() && run_tau.is_finite()) {
            return;
        }
        if from >= run_tau {
            let given = if v.from_tau.is_some() {
                ""
            } else {
                default_note
            };
            self.reject(
                "output.vacf.from_tau",
                format!("{}{given}", format_number(from)),
                &format!(
                    "0 <= from_tau < the run length in tau{what} ({})",
                    format_number(run_tau)
                ),
            );
        } else if v.window_tau.is_finite() && v.window_tau >= run_tau - from {
            self.reject(
                "output.vacf.window_tau",
                format_number(v.window_tau),
                &format!(
                    "0 < window_tau < the run length in tau{what} less from_tau ({} - {} = {})",
                    format_number(run_tau),
                    format_number(from),
                    format_number(run_tau - from)
                ),
            );
        }
    }

    /// A log or `every_time` grid: the VACF's lags are the samples, which must be uniform in
    /// tau (`every_time` is not while the gas cools: the haff-analyze checks of the mean lags
    /// refused such a DSMC file at alpha = 0.5, tau 5 to 20, after the run). On a grid
    /// uniform in tau (DSMC `every_tau`; MD `every_collisions_per_particle`, about half of it
    /// in tau, (E 36)) the window must hold [`MIN_VACF_LAG_INTERVALS`] sampling intervals: with
    /// fewer, every origin reaches fewer than the 3 lags the Green–Kubo quadrature needs
    /// (`haff_analysis::vacf::MIN_LAGS`) and the run would record a VACF nobody can integrate.
    pub(crate) fn check_vacf_grid(
        &mut self,
        v: &VacfOutput,
        grid: SamplingGrid,
        table: &str,
        uniform: &str,
    ) {
        let spacing = match grid {
            SamplingGrid::Log { points, .. } => {
                self.reject(
                    "output.vacf",
                    format!("(a table, with {table}.sampling.log_points = {points})"),
                    &format!(
                        "a sampling grid uniform in tau ({table}.sampling.{uniform}): the VACF's \
                         lags are the run's samples"
                    ),
                );
                return;
            }
            SamplingGrid::EveryTime(dt) => {
                // Uniform in time is not uniform in tau while the gas cools (dtau/dt falls as
                // sqrt(T(t))): one lag index is a different tau lag for each origin, so the
                // per-lag average mixes lags (biased where C is curved) and, over a long run,
                // the mean lags stop increasing and haff-analyze refuses the whole file.
                self.reject(
                    "output.vacf",
                    format!(
                        "(a table, with {table}.sampling.every_time = {})",
                        format_number(dt)
                    ),
                    &format!(
                        "a sampling grid uniform in tau ({table}.sampling.{uniform}): with \
                         every_time one lag index is a different lag in tau for each origin \
                         while the gas cools"
                    ),
                );
                return;
            }
            SamplingGrid::EveryTau(x) => Some((
                x,
                format!("{table}.sampling.every_tau = {}", format_number(x)),
            )),
            SamplingGrid::EveryCollisionsPerParticle(c) => Some((
                0.5 * c,
                format!(
                    "{table}.sampling.every_collisions_per_particle = {}, about {} in tau",
                    format_number(c),
                    format_number(0.5 * c)
                ),
            )),
        };
        if let Some((h, what)) = spacing {
            let need = MIN_VACF_LAG_INTERVALS * h;
            if h.is_finite()
                && h > 0.0
                && v.window_tau.is_finite()
                && v.window_tau < need * (1.0 - 1e-9)
            {
                self.reject(
                    "output.vacf.window_tau",
                    format_number(v.window_tau),
                    &format!(
                        "window_tau >= {} sampling intervals in tau ({what}: >= {}): the \
                         Green-Kubo integral needs lag 0 and at least two more; raise window_tau \
                         or sample more often",
                        format_number(MIN_VACF_LAG_INTERVALS),
                        format_number(need)
                    ),
                );
            }
        }
    }

    /// `[output.vacf]` of an MD scene: a uniform grid, and with a run given in collisions per
    /// particle `from_tau` and `window_tau` inside the run (about half the collisions per
    /// particle in tau, as for the speed histogram; a run in `time` is not bounded here).
    pub(crate) fn check_md_vacf(&mut self, md: &MdScene, output: &OutputConfig) {
        let Some(v) = &output.vacf else { return };
        self.check_vacf_keys(v);
        self.check_vacf_grid(v, md.sampling_grid(), "md", "every_collisions_per_particle");
        if let Some(cpp) = md.run.collisions_per_particle {
            self.check_vacf_window(
                v,
                v.md_from_tau(),
                0.5 * cpp,
                " (the MD default; set from_tau lower or run longer)",
                ", about half of md.run.collisions_per_particle",
            );
        }
    }

    /// `[output.vacf]` of a DSMC scene: a prescribed bath (tagged gas particles or intruders:
    /// `C` is of the tagged velocities in the bath's thermal unit, whatever their mass), a
    /// uniform grid, `from_tau` and `window_tau` inside the run.
    pub(crate) fn check_dsmc_vacf(&mut self, dsmc: &DsmcScene, output: &OutputConfig) {
        let Some(v) = &output.vacf else { return };
        self.check_vacf_keys(v);
        if dsmc.bath == BathDistribution::Hcs {
            self.reject(
                "output.vacf",
                "(a table, with dsmc.bath = \"hcs\")",
                "only with bath = \"first_sonine\" or \"maxwellian\" (not supported by the \
                 gas engine)",
            );
        }
        self.check_vacf_grid(v, dsmc.sampling_grid(), "dsmc", "every_tau");
        if let Some(run) = dsmc.run.tau {
            self.check_vacf_window(v, v.dsmc_from_tau(dsmc), run, " (dsmc.fit_from_tau)", "");
        }
    }

    /// `[output.speed_histogram]` of an MD scene whose run is given in collisions per
    /// particle: `from_tau` (given or its default) below the run length in tau, which is about
    /// half the collisions per particle (`2 x binary collisions / N`; (E 36) counts binary
    /// collisions, version 1's `run.collisions_per_particle` counted them too). A later
    /// `from_tau` would leave the histogram empty, which the run would only find at its end.
    /// A run given in `time` is not bounded here (its length in tau is measured).
    pub(crate) fn check_md_histogram_window(&mut self, md: &MdScene, output: &OutputConfig) {
        let Some(h) = &output.speed_histogram else {
            return;
        };
        let Some(cpp) = md.run.collisions_per_particle else {
            return;
        };
        let run_tau = match self.version {
            1 => cpp,
            _ => 0.5 * cpp,
        };
        let t = h.md_from_tau();
        if t.is_finite() && cpp.is_finite() && t >= run_tau {
            let given = if h.from_tau.is_some() {
                ""
            } else {
                " (the MD default; set from_tau lower or run longer)"
            };
            self.reject(
                "output.speed_histogram.from_tau",
                format!("{}{given}", format_number(t)),
                &format!(
                    "0 <= from_tau < the run length in tau, about half of md.run.\
                     collisions_per_particle ({})",
                    format_number(run_tau)
                ),
            );
        }
    }

    /// `[output.speed_histogram]` of a DSMC scene: `from_tau` inside its run, and the
    /// histograms of all replicas within [`MAX_SPEED_HISTOGRAM_CELLS`].
    pub(crate) fn check_dsmc_histogram_window(&mut self, dsmc: &DsmcScene, output: &OutputConfig) {
        let Some(h) = &output.speed_histogram else {
            return;
        };
        if dsmc.bath == BathDistribution::Hcs && dsmc.intruder.is_some() {
            self.reject(
                "output.speed_histogram",
                "(a table, with [dsmc.intruder] and dsmc.bath = \"hcs\")",
                "not with intruders in the gas engine yet (its histogram is of one species)",
            );
        }
        // One histogram per replica, 8 bytes per bin, in memory until the end of the run.
        let cells = (h.bins as u128) * (dsmc.replicas as u128);
        if h.bins >= 1 && cells > MAX_SPEED_HISTOGRAM_CELLS as u128 {
            self.reject(
                "output.speed_histogram.bins",
                h.bins,
                &format!(
                    "bins x dsmc.replicas ({}) <= {MAX_SPEED_HISTOGRAM_CELLS} (one histogram per \
                     replica, 8 bytes a bin)",
                    dsmc.replicas
                ),
            );
        }
        let Some(t) = h.from_tau else { return };
        let given_tau = match self.version {
            1 => dsmc.run.collisions_per_particle,
            _ => dsmc.run.tau,
        };
        if let Some(run) = given_tau {
            if t.is_finite() && t >= run {
                self.reject(
                    "output.speed_histogram.from_tau",
                    format_number(t),
                    &format!(
                        "0 <= from_tau < the run length in tau ({})",
                        format_number(run)
                    ),
                );
            }
        }
    }
}
