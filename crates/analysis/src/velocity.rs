//! The velocity distribution of a run: `a2`, `a3` and the binned `f(c)` from the speed
//! histogram `[output.speed_histogram]` (`/speed_histogram/{edges,counts,overflow,power_sums}`,
//! layout in `haff_scene::speed_histogram`), one histogram per independent unit
//! (an MD trajectory = a file; a DSMC replica), with standard errors between the units.
//!
//! Definitions (scale-invariant, [`haff_numerics::speed_histogram`]; docs/kinetic_theory.md
//! §1): `a2 = d <c^4>/((d+2) <c^2>^2) - 1`, `a3 = 1 + 3 a2 - d^2 <c^6>/((d+2)(d+4) <c^2>^3)`,
//! from the exact power sums (no binning bias). The first-Sonine theory is `a2 = c*/2` (E 12)
//! (van Noije & Ernst, Granular Matter 1, 57 (1998)) and the high-energy tail `exp(-A c)` with
//! `A = 2 sqrt2 Omega_d / (K_d zeta*)` (`Omega_d = 2, pi`: docs/physics.md, High-energy tail) ([`haff_theory::lorentz::tail_rate`],
//! docs/kinetic_theory.md §7) at the first-Sonine `zeta*` (E 14). Dimensionless throughout.
//!
//! A file without the histogram is refused ([`AnalysisError::NoSpeedHistogram`]); a malformed
//! one ([`AnalysisError::Data`]) names the dataset and what is wrong. Nothing is defaulted.

use std::path::{Path, PathBuf};

use haff_io::h5md::H5mdReader;
use haff_numerics::speed_histogram::{binned_moments, PowerSums};
use haff_numerics::stats::mean_and_std_error;
use haff_theory::Dim;

use crate::error::{AnalysisError, Result};

/// The H5MD root group of the speed histogram's elements, `/speed_histogram/<name>` (written by
/// `haff_scene::speed_histogram`, read by [`analyse_speed_paths`]).
pub const SPEED_HISTOGRAM_ROOT: &str = "speed_histogram";

/// Version of the JSON layout of [`SpeedReport`].
pub const SPEED_SCHEMA: &str = "haff-analyze-speed/1";

/// A value and its standard error between independent units (`None` with one unit).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// Mean over the units.
    pub value: f64,
    /// Standard error of the mean, `s/sqrt(R)`; `None` for one unit.
    pub std_error: Option<f64>,
}

/// One histogram unit (a trajectory or a replica).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Unit {
    /// The file.
    pub file: String,
    /// Index of the unit in its file (0 for an MD file).
    pub index: usize,
    /// `a2` of the unit, from its power sums.
    pub a2: f64,
    /// `a3` of the unit.
    pub a3: f64,
    /// Values counted (particles x samples).
    pub values: f64,
}

/// The velocity distribution of one alpha of one kind of run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SpeedGroup {
    /// "md" or "dsmc".
    pub kind: String,
    /// DSMC bath (`first_sonine`, `maxwellian`, `hcs`); `None` for MD.
    pub bath: Option<String>,
    /// Dimension.
    pub dim: u32,
    /// Restitution coefficient.
    pub alpha: f64,
    /// Particles per run.
    pub n_particles: i64,
    /// Packing fraction (MD).
    pub packing_fraction: Option<f64>,
    /// The species of an MD mixture (`--species`), `None` for one species. For a species
    /// other than the first the one-species theory (`a2_first_sonine`, its deviation, the
    /// tail rate) does not apply and is `null`.
    pub species: Option<String>,
    /// What `c` is (`/parameters@speed_histogram_speed`).
    pub speed: String,
    /// What a unit is (`/parameters@speed_histogram_unit`).
    pub unit: String,
    /// First `tau` counted.
    pub from_tau: f64,
    /// Sampling ticks counted per unit (the smallest over the files).
    pub samples: i64,
    /// The bin edges.
    pub edges: Vec<f64>,
    /// Counts summed over the units.
    pub counts: Vec<f64>,
    /// Overflow (`c >= c_max`) summed over the units.
    pub overflow: f64,
    /// `f(c)` per bin from the summed counts, normalised so that
    /// `integral f(c) S_d c^(d-1) dc = 1` (`S_d = 2 pi`, `4 pi`, the full solid angle; the overflow counts in
    /// the total): the mean of `f` over the bin's shell, `f = counts / (total S_d
    /// (hi^d - lo^d) / d)` (exact for the shell average; `c_mid^(d-1) width` would be 4/3 too
    /// small in the first bin for d = 3). The Maxwellian is `pi^(-d/2) exp(-c^2)`.
    pub f: Vec<f64>,
    /// The independent units.
    pub units: Vec<Unit>,
    /// `a2` (mean over the units, error between them).
    pub a2: Estimate,
    /// `a3`.
    pub a3: Estimate,
    /// `a2` and `a3` of all values pooled (ratio of the summed power sums).
    pub a2_pooled: f64,
    /// `a3` pooled.
    pub a3_pooled: f64,
    /// First-Sonine `a2 = c*/2` (E 12).
    pub a2_first_sonine: f64,
    /// `(a2 - a2_first_sonine) / std_error` (`None` with one unit).
    pub a2_deviation_std_errors: Option<f64>,
    /// Tail rate `A` of `exp(-A c)` at the first-Sonine `zeta*` (E 14); infinite at alpha = 1.
    pub tail_rate_first_sonine: f64,
    /// `|a2 from the bin centres - a2 exact|` of the pooled histogram and its bound from
    /// [`binned_moments`] (`None` if values overflowed).
    pub binning: Option<Binning>,
}

/// The binning check of a pooled histogram.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Binning {
    /// `a2` from the bin centres.
    pub a2_binned: f64,
    /// `|<c^4>_binned - <c^4>| / <c^4>` bound (relative), from the bin widths.
    pub c4_relative_bound: f64,
}

/// The report of `haff-analyze --speed-distribution`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SpeedReport {
    /// [`SPEED_SCHEMA`].
    pub schema: &'static str,
    /// "haff-analyze VERSION".
    pub generator: String,
    /// One group per (kind, bath, dim, alpha, particles, packing fraction), sorted.
    pub groups: Vec<SpeedGroup>,
}

/// One file's histograms.
struct FileHistograms {
    path: PathBuf,
    kind: String,
    bath: Option<String>,
    dim: Dim,
    alpha: f64,
    /// Particles per run and (MD) packing fraction: files of one ensemble share them.
    n_particles: i64,
    packing_fraction: Option<f64>,
    /// `--species` and whether it is the mixture's first.
    species: Option<(String, bool)>,
    speed: String,
    unit: String,
    from_tau: f64,
    samples: i64,
    edges: Vec<f64>,
    counts: Vec<f64>,
    overflow: Vec<f64>,
    sums: Vec<PowerSums>,
}

fn data(path: &Path, object: &str, reason: impl Into<String>) -> AnalysisError {
    AnalysisError::Data {
        path: path.to_path_buf(),
        object: object.to_string(),
        reason: reason.into(),
    }
}

/// Reads and checks one file's speed histograms (of `species` in an MD mixture).
fn read_file(path: &Path, species: Option<&str>) -> Result<FileHistograms> {
    let r = H5mdReader::open(path)?;
    let mixture = match r.parameter_str("speed_histogram_species") {
        Ok(names) => Some(names.split(',').map(str::to_string).collect::<Vec<_>>()),
        Err(haff_io::h5md::H5mdError::NotFound { .. }) => None,
        Err(e) => return Err(e.into()),
    };
    let (root, species) = match (&mixture, species) {
        (None, None) => (SPEED_HISTOGRAM_ROOT.to_string(), None),
        (Some(names), None) => {
            return Err(data(
                path,
                "attribute /parameters@speed_histogram_species",
                format!(
                    "a mixture's histograms are per species: give --species (one of {})",
                    names.join(", ")
                ),
            ))
        }
        (None, Some(name)) => {
            return Err(data(
                path,
                "attribute /parameters@speed_histogram_species",
                format!("--species {name}: the file is not of a mixture (no species histograms)"),
            ))
        }
        (Some(names), Some(name)) => match names.iter().position(|n| n == name) {
            Some(k) => (
                format!("{SPEED_HISTOGRAM_ROOT}_{name}"),
                Some((name.to_string(), k == 0)),
            ),
            None => {
                return Err(data(
                    path,
                    "attribute /parameters@speed_histogram_species",
                    format!("--species {name}: not one of {}", names.join(", ")),
                ))
            }
        },
    };
    let root = root.as_str();
    let names = r.series_names(root)?;
    if !names.iter().any(|n| n == "counts") {
        // The layout of haff up to commit 9e20dfd, which MDAnalysis could not open: named, not
        // read (the file holds a histogram, so "not found" would mislead).
        if r.observable_names()?
            .iter()
            .any(|n| n == "speed_histogram/counts")
        {
            return Err(data(
                path,
                "group /observables/speed_histogram",
                "the histogram of an earlier haff (now in /speed_histogram); run the config \
                 again with this haff",
            ));
        }
        return Err(AnalysisError::NoSpeedHistogram {
            path: path.to_path_buf(),
        });
    }
    let kind = r.parameter_str("kind")?;
    let kind_is_md = kind == "md";
    let bath = if kind == "dsmc" {
        Some(r.parameter_str("bath")?)
    } else {
        None
    };
    let dim = match r.parameter_i64("dim")? {
        2 => Dim::Two,
        3 => Dim::Three,
        d => {
            return Err(data(
                path,
                "attribute /parameters@dim",
                format!("{d}: not 2 or 3"),
            ))
        }
    };
    let alpha = r.parameter_f64("alpha")?;
    let units = r.parameter_i64("speed_histogram_units")?;
    let bins = r.parameter_i64("speed_histogram_bins")?;
    if units < 1 || bins < 1 {
        return Err(data(
            path,
            "attributes /parameters@speed_histogram_{units,bins}",
            format!("units = {units}, bins = {bins}: both must be >= 1"),
        ));
    }
    let (units, bins) = (units as usize, bins as usize);
    let last_row = |name: &str, width: usize| -> Result<Vec<f64>> {
        let ts = r.series(root, name)?;
        let object = format!("dataset /{root}/{name}/value");
        if ts.is_empty() {
            return Err(data(path, &object, "no row"));
        }
        if ts.width != width {
            return Err(data(
                path,
                &object,
                format!("width {}, expected {width}", ts.width),
            ));
        }
        let row = ts.row(ts.len() - 1).to_vec();
        if row.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(data(path, &object, "a negative or non-finite value"));
        }
        Ok(row)
    };
    let edges = last_row("edges", bins + 1)?;
    if edges.windows(2).any(|w| w[1] <= w[0]) {
        return Err(data(
            path,
            "dataset /speed_histogram/edges/value",
            "edges not strictly increasing",
        ));
    }
    let counts = last_row("counts", units * bins)?;
    let overflow = last_row("overflow", units)?;
    let sums_row = last_row("power_sums", 4 * units)?;
    let sums: Vec<PowerSums> = sums_row
        .chunks_exact(4)
        .map(|c| PowerSums::from_array([c[0], c[1], c[2], c[3]]))
        .collect();
    for (j, s) in sums.iter().enumerate() {
        let binned: f64 = counts[j * bins..(j + 1) * bins].iter().sum::<f64>() + overflow[j];
        if s.n < 2.0 {
            return Err(data(
                path,
                "dataset /speed_histogram/power_sums/value",
                format!(
                    "unit {j} counted {} values: no sample reached from_tau (run longer or lower \
                     [output.speed_histogram] from_tau)",
                    s.n
                ),
            ));
        }
        if binned != s.n {
            return Err(data(
                path,
                "dataset /speed_histogram/power_sums/value",
                format!("unit {j}: {} values but {binned} counted in the bins", s.n),
            ));
        }
    }
    Ok(FileHistograms {
        path: path.to_path_buf(),
        species,
        kind,
        bath,
        dim,
        alpha,
        n_particles: r.parameter_i64("n_particles")?,
        packing_fraction: if kind_is_md {
            Some(r.parameter_f64("packing_fraction")?)
        } else {
            None
        },
        speed: r.parameter_str("speed_histogram_speed")?,
        unit: r.parameter_str("speed_histogram_unit")?,
        from_tau: r.parameter_f64("speed_histogram_from_tau")?,
        samples: r.parameter_i64("speed_histogram_samples")?,
        edges,
        counts,
        overflow,
        sums,
    })
}

/// The `*.h5` files of the inputs (directories expanded, sorted).
fn expand(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    if paths.is_empty() {
        return Err(AnalysisError::NoInput);
    }
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|error| AnalysisError::Io {
                    path: p.clone(),
                    error,
                })?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "h5"))
                .collect();
            if files.is_empty() {
                return Err(AnalysisError::EmptyDirectory { path: p.clone() });
            }
            files.sort();
            out.extend(files);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// Reads every file (directories: their `*.h5`), groups them by (kind, bath, dim, alpha,
/// particles per run, MD packing fraction) and reports the velocity distribution of each group.
pub fn analyse_speed_paths(paths: &[PathBuf], species: Option<&str>) -> Result<SpeedReport> {
    let files = expand(paths)?
        .iter()
        .map(|p| read_file(p, species))
        .collect::<Result<Vec<_>>>()?;
    let mut groups: Vec<Vec<FileHistograms>> = Vec::new();
    for f in files {
        let same = |g: &Vec<FileHistograms>| {
            let h = &g[0];
            h.kind == f.kind
                && h.bath == f.bath
                && h.dim == f.dim
                && h.alpha == f.alpha
                && h.n_particles == f.n_particles
                && h.packing_fraction == f.packing_fraction
                && h.species == f.species
        };
        match groups.iter_mut().find(|g| same(g)) {
            Some(g) => g.push(f),
            None => groups.push(vec![f]),
        }
    }
    groups.sort_by(|a, b| {
        let (x, y) = (&a[0], &b[0]);
        (&x.kind, &x.bath, u32::from(x.dim))
            .cmp(&(&y.kind, &y.bath, u32::from(y.dim)))
            .then(x.alpha.total_cmp(&y.alpha))
            .then(x.n_particles.cmp(&y.n_particles))
            .then(
                x.packing_fraction
                    .unwrap_or(0.0)
                    .total_cmp(&y.packing_fraction.unwrap_or(0.0)),
            )
    });
    Ok(SpeedReport {
        schema: SPEED_SCHEMA,
        generator: format!("haff-analyze {}", env!("CARGO_PKG_VERSION")),
        groups: groups.iter().map(|g| group(g)).collect::<Result<_>>()?,
    })
}

fn group(files: &[FileHistograms]) -> Result<SpeedGroup> {
    let first = &files[0];
    let d = first.dim.as_f64() as usize;
    for f in &files[1..] {
        if f.edges != first.edges || f.from_tau != first.from_tau || f.speed != first.speed {
            return Err(data(
                &f.path,
                "group /speed_histogram",
                format!(
                    "edges, from_tau or the meaning of c differ from {} (same alpha, kind and \
                     dimension): not one ensemble",
                    first.path.display()
                ),
            ));
        }
    }
    let bins = first.edges.len() - 1;
    let mut counts = vec![0.0; bins];
    let mut overflow = 0.0;
    let mut pooled = PowerSums::default();
    let mut units = Vec::new();
    for f in files {
        for (j, s) in f.sums.iter().enumerate() {
            for (o, c) in counts.iter_mut().zip(&f.counts[j * bins..(j + 1) * bins]) {
                *o += c;
            }
            overflow += f.overflow[j];
            pooled.add(s);
            units.push(Unit {
                file: f.path.display().to_string(),
                index: j,
                a2: s.a2(d),
                a3: s.a3(d),
                values: s.n,
            });
        }
    }
    let estimate = |x: Vec<f64>| {
        let (m, se) = mean_and_std_error(&x);
        Estimate {
            value: m,
            std_error: (x.len() >= 2).then_some(se),
        }
    };
    let a2 = estimate(units.iter().map(|u| u.a2).collect());
    let a3 = estimate(units.iter().map(|u| u.a3).collect());
    // The one-species theory is the gas's: not another species' of a mixture.
    let gas = first.species.as_ref().is_none_or(|(_, is_first)| *is_first);
    let a2_first_sonine = if gas {
        haff_theory::hcs::a2(first.alpha, first.dim)
    } else {
        f64::NAN
    };
    let total = counts.iter().sum::<f64>() + overflow;
    let omega = match first.dim {
        Dim::Two => 2.0 * std::f64::consts::PI,
        Dim::Three => 4.0 * std::f64::consts::PI,
    };
    let f: Vec<f64> = first
        .edges
        .windows(2)
        .zip(&counts)
        .map(|(e, &c)| {
            let shell = omega * (e[1].powi(d as i32) - e[0].powi(d as i32)) / d as f64;
            c / (total * shell)
        })
        .collect();
    let binning = binned_moments(&first.edges, &counts, overflow).map(|(m, bound)| Binning {
        a2_binned: haff_numerics::speed_histogram::a2_from_moments(d, m[0], m[1]),
        c4_relative_bound: bound[1] / (pooled.c4 / pooled.n),
    });
    Ok(SpeedGroup {
        kind: first.kind.clone(),
        bath: first.bath.clone(),
        dim: u32::from(first.dim),
        alpha: first.alpha,
        n_particles: first.n_particles,
        packing_fraction: first.packing_fraction,
        species: first.species.as_ref().map(|(name, _)| name.clone()),
        speed: first.speed.clone(),
        unit: first.unit.clone(),
        from_tau: first.from_tau,
        samples: files.iter().map(|f| f.samples).min().unwrap_or(0),
        edges: first.edges.clone(),
        counts,
        overflow,
        f,
        a2_deviation_std_errors: a2
            .std_error
            .filter(|_| gas)
            .map(|se| (a2.value - a2_first_sonine) / se),
        a2,
        a3,
        a2_pooled: pooled.a2(d),
        a3_pooled: pooled.a3(d),
        a2_first_sonine,
        tail_rate_first_sonine: if gas {
            haff_theory::lorentz::tail_rate(
                first.dim,
                haff_theory::hcs::zeta_star(first.alpha, first.dim),
            )
        } else {
            f64::NAN
        },
        binning,
        units,
    })
}

fn opt(x: Option<f64>, prec: usize) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{v:.prec$}"))
}

/// The table: one line per group.
pub fn to_table(r: &SpeedReport) -> String {
    let mut out = String::from(
        "speed distribution of c = v/v0 (v0 = sqrt(2T/m)); a2, a3 from the exact power sums, \
         +- standard error between independent units; theory: first Sonine a2 = c*/2 (E 12)\n",
    );
    out.push_str(&format!(
        "{:<5} {:<13} {:>2} {:>7} {:>8} {:>6} {:>9} {:>10} {:>9} {:>10} {:>9} {:>9} {:>8} {:>7}\n",
        "kind",
        "bath",
        "d",
        "alpha",
        "N",
        "units",
        "a2",
        "se(a2)",
        "a3",
        "se(a3)",
        "a2 (E12)",
        "dev/se",
        "from_tau",
        "A tail"
    ));
    for g in &r.groups {
        out.push_str(&format!(
            "{:<5} {:<13} {:>2} {:>7.4} {:>8} {:>6} {:>9.5} {:>10} {:>9.5} {:>10} {:>9.5} {:>9} {:>8.3} {:>7.3}\n",
            g.kind,
            // An MD mixture's species in the bath column (MD has no bath).
            g.bath
                .clone()
                .or_else(|| g.species.as_ref().map(|n| format!("species {n}")))
                .unwrap_or_else(|| "-".into()),
            g.dim,
            g.alpha,
            g.n_particles,
            g.units.len(),
            g.a2.value,
            opt(g.a2.std_error, 5),
            g.a3.value,
            opt(g.a3.std_error, 5),
            g.a2_first_sonine,
            opt(g.a2_deviation_std_errors, 2),
            g.from_tau,
            g.tail_rate_first_sonine,
        ));
        if g.units.len() < 2 {
            out.push_str("  (one unit: no standard error; run more trajectories or replicas)\n");
        }
    }
    out
}

/// JSON of the whole report.
pub fn to_json(r: &SpeedReport) -> serde_json::Result<String> {
    serde_json::to_string_pretty(r)
}

/// Columns of [`to_csv`].
pub const SPEED_CSV_COLUMNS: &[&str] = &[
    "kind",
    "bath",
    "dim",
    "alpha",
    "n_particles",
    "packing_fraction",
    "units",
    "from_tau",
    "samples",
    "a2",
    "a2_std_error",
    "a3",
    "a3_std_error",
    "a2_pooled",
    "a3_pooled",
    "a2_first_sonine",
    "a2_deviation_std_errors",
    "tail_rate_first_sonine",
];

/// CSV: one row per group; an empty cell is an error that does not exist (one unit).
pub fn to_csv(r: &SpeedReport) -> String {
    let mut out = SPEED_CSV_COLUMNS.join(",");
    out.push('\n');
    let o = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v}"));
    for g in &r.groups {
        let row = [
            g.kind.clone(),
            g.bath
                .clone()
                .or_else(|| g.species.as_ref().map(|n| format!("species {n}")))
                .unwrap_or_default(),
            g.dim.to_string(),
            format!("{}", g.alpha),
            g.n_particles.to_string(),
            o(g.packing_fraction),
            g.units.len().to_string(),
            format!("{}", g.from_tau),
            g.samples.to_string(),
            format!("{}", g.a2.value),
            o(g.a2.std_error),
            format!("{}", g.a3.value),
            o(g.a3.std_error),
            format!("{}", g.a2_pooled),
            format!("{}", g.a3_pooled),
            format!("{}", g.a2_first_sonine),
            o(g.a2_deviation_std_errors),
            if g.tail_rate_first_sonine.is_finite() {
                format!("{}", g.tail_rate_first_sonine)
            } else {
                String::new()
            },
        ];
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}
