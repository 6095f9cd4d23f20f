//! `haff-analyze`: D* with error bars, Haff's law, homogeneity and error against cost from
//! `haff run` output files (MD or DSMC). See `haff-analyze --help` and the crate docs of
//! `haff-analysis` for the rules it applies.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Parser, ValueEnum};
use haff_analysis::analysis::{Settings, TargetError};
use haff_analysis::finite_size::FiniteSizeSetting;
use haff_analysis::homogeneity::HomogeneityRule;
use haff_analysis::plateau::PlateauRule;
use haff_analysis::windows::WindowRule;
use haff_analysis::{report, sweep, velocity};

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Format {
    Table,
    Json,
    Csv,
}

/// Analyse haff runs: D* from the MSD plateau (MD reduced slope S(t), DSMC MSD) or the sine
/// decay, against the theory of Brey et al., Phys. Fluids 12, 876 (2000); Haff's law; the
/// homogeneity of the cooling state; and the error of D* against the CPU time spent.
///
/// Input: HDF5 files written by `haff run`, or directories (all *.h5 inside). MD files are
/// grouped by alpha (the trajectories of one scene); DSMC files by method and alpha. Files of
/// different kinds, dimensions or scenes cannot be mixed. CPU times are taken from the
/// summary.json beside the files.
///
/// A sweep's output folder (OUT/manifest.json and one subfolder per sweep point, no *.h5 of
/// its own) is analysed point by point: one row per (point, alpha) with D* = D/D0_E (E 46),
/// its standard error, the dilute first-Sonine D*(alpha) (E 31), their ratio, the homogeneity
/// verdicts, the trajectories and the CPU seconds (from the manifest, else summary.json). A
/// point that cannot be analysed is reported as a failed row.
#[derive(Debug, Parser)]
#[command(name = "haff-analyze", version)]
struct Args {
    /// HDF5 run files or directories holding them.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
    /// Write the output to FILE instead of standard output (an existing FILE is kept unless
    /// --force is given).
    #[arg(long, short = 'o', value_name = "FILE")]
    output: Option<PathBuf>,
    /// Replace an existing -o FILE.
    #[arg(long, requires = "output")]
    force: bool,
    /// Analysis blocks, equal in tau (E 36), for the plateau rule and the flags.
    #[arg(long, default_value_t = 20)]
    blocks: usize,
    /// Significance level of the plateau test (chi-squared p-value).
    #[arg(long, default_value_t = 0.05)]
    significance: f64,
    /// Fewest blocks a plateau may hold.
    #[arg(long, default_value_t = 4)]
    min_blocks: usize,
    /// Intervals of the plotted curves (S(t), local D*).
    #[arg(long, default_value_t = 100)]
    curve_points: usize,
    /// Clustering flag: threshold of density rms / ideal-gas value.
    #[arg(long, default_value_t = 1.5)]
    density_threshold: f64,
    /// Vortex flag: threshold of flow/thermal energy ratio / ideal-gas value.
    #[arg(long, default_value_t = 2.0)]
    flow_threshold: f64,
    /// Standard errors by which a homogeneity threshold must be exceeded.
    #[arg(long, default_value_t = 3.0)]
    flag_sigmas: f64,
    /// Do not cut the D* window to the homogeneous period.
    #[arg(long)]
    no_homogeneity_cut: bool,
    /// Standard errors of the Haff departure test (running fit).
    #[arg(long, default_value_t = 3.0)]
    haff_sigmas: f64,
    /// Sine fit ends before the mean amplitude drops below this many standard errors.
    #[arg(long, default_value_t = 3.0)]
    sine_snr: f64,
    /// Target standard error of D* for the cost prediction: absolute (0.005) or relative
    /// to the measured D* (0.5%).
    #[arg(long, value_name = "E")]
    target_error: Option<String>,
    /// Window-resolved D: the earliest start of a window, tau (E 36). Windows double in tau
    /// from the end of the usable range down to the last one starting at or after this.
    #[arg(long, default_value_t = 5.0, value_name = "TAU")]
    window_start: f64,
    /// Fewest doubling windows a plateau may hold (2: a factor 4 in time).
    #[arg(long, default_value_t = 2)]
    min_windows: usize,
    /// Add the Yeh-Hummer finite-size correction to the D* of elastic 3D MD groups,
    /// D_inf = D_L + 2.837297 T/(6 pi eta L), with the Enskog shear viscosity of hard spheres
    /// at the group's density (or --yeh-hummer-viscosity).
    #[arg(long)]
    yeh_hummer: bool,
    /// The shear viscosity for --yeh-hummer instead of Enskog's, in sqrt(m T(0))/sigma^2.
    #[arg(long, value_name = "ETA")]
    yeh_hummer_viscosity: Option<f64>,
    /// Instead of D*: the velocity distribution from the speed histogram of
    /// `[output.speed_histogram]` (MD and DSMC files, grouped by kind, bath, dimension and
    /// alpha): a2 and a3 from the exact power sums with standard errors between the
    /// independent trajectories (MD files) or replicas (DSMC), beside the first-Sonine
    /// a2 = c*/2 (E 12), and the binned f(c) (JSON). A file without the histogram is an error.
    #[arg(long)]
    speed_distribution: bool,
    /// MD mixtures (`[[md.species]]`): analyse the species of this name: D* from its own MSD
    /// and, for a species other than the first, D0* and T0/T against the tracer-limit theory
    /// of an intruder in the first species (docs/kinetic_theory.md §8).
    #[arg(long, value_name = "NAME")]
    species: Option<String>,
}

fn parse_target(s: &str) -> Result<TargetError> {
    let s = s.trim();
    if let Some(p) = s.strip_suffix('%') {
        let v: f64 = p
            .trim()
            .parse()
            .with_context(|| format!("--target-error {s}: not a number followed by %"))?;
        Ok(TargetError::Relative(v / 100.0))
    } else {
        let v: f64 = s.parse().with_context(|| {
            format!("--target-error {s}: allowed: a number (0.005) or a percentage (0.5%)")
        })?;
        Ok(TargetError::Absolute(v))
    }
}

fn main() -> std::process::ExitCode {
    // Output piped into `head` and the like: end quietly on a closed pipe, as Unix tools do,
    // instead of panicking in println!.
    // SAFETY: setting a signal disposition to its default at the start of main, before any
    // thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("haff-analyze: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Writes the output to the file or standard output.
fn emit(args: &Args, text: &str) -> Result<()> {
    match &args.output {
        Some(path) => write_output_file(path, text, args.force)?,
        None => {
            let mut out = std::io::stdout().lock();
            // A closed pipe (e.g. `| head`) is not an error worth reporting.
            if let Err(e) = out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
                if e.kind() != std::io::ErrorKind::BrokenPipe {
                    return Err(e).context("cannot write to standard output");
                }
            }
        }
    }
    Ok(())
}

/// An existing `-o` file is not replaced without `--force`.
fn refuse_existing(path: &std::path::Path, force: bool) -> Result<()> {
    if !force && path.exists() {
        anyhow::bail!(
            "-o {}: the file exists; give --force to replace it, or another -o",
            path.display()
        );
    }
    Ok(())
}

/// Writes `text` to `path` through a temporary file renamed into place, so that a failed write
/// leaves no half file; an existing `path` is refused unless `force`.
fn write_output_file(path: &std::path::Path, text: &str, force: bool) -> Result<()> {
    refuse_existing(path, force)?;
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
}

/// The per-point analysis of a sweep folder. Exits non-zero if any point failed (after
/// writing the report, which holds the failed rows).
fn run_sweep(dir: &std::path::Path, settings: &Settings, args: &Args) -> Result<()> {
    let report = sweep::analyse_sweep(dir, settings)?;
    let text = match args.format {
        Format::Table => sweep::to_table(&report),
        Format::Json => sweep::to_json(&report).context("cannot format the report as JSON")?,
        Format::Csv => sweep::to_csv(&report),
    };
    emit(args, &text)?;
    if matches!(args.format, Format::Json | Format::Csv) || args.output.is_some() {
        for row in &report.rows {
            for n in &row.notes {
                match row.alpha {
                    Some(a) => eprintln!("haff-analyze: {} alpha = {a}: {n}", row.point),
                    None => eprintln!("haff-analyze: {}: {n}", row.point),
                }
            }
        }
    }
    if report.failed_points > 0 {
        anyhow::bail!(
            "{} of the sweep's point(s) could not be analysed (rows with status failed)",
            report.failed_points
        );
    }
    Ok(())
}

fn run() -> Result<()> {
    let args = Args::parse();
    // Refused before the analysis runs, not after it (the write checks again).
    if let Some(path) = &args.output {
        refuse_existing(path, args.force)?;
    }
    let settings = Settings {
        blocks: args.blocks,
        plateau: PlateauRule {
            significance: args.significance,
            min_blocks: args.min_blocks,
        },
        curve_points: args.curve_points,
        homogeneity: HomogeneityRule {
            density_threshold: args.density_threshold,
            flow_threshold: args.flow_threshold,
            sigmas: args.flag_sigmas,
        },
        homogeneity_cut: !args.no_homogeneity_cut,
        haff_sigmas: args.haff_sigmas,
        sine_snr: args.sine_snr,
        target_error: args.target_error.as_deref().map(parse_target).transpose()?,
        windows: WindowRule {
            first_tau: args.window_start,
            min_windows: args.min_windows,
        },
        finite_size: match (args.yeh_hummer, args.yeh_hummer_viscosity) {
            (_, Some(eta)) => Some(FiniteSizeSetting::Viscosity(eta)),
            (true, None) => Some(FiniteSizeSetting::Enskog),
            (false, None) => None,
        },
    };
    if args.speed_distribution {
        let report = velocity::analyse_speed_paths(&args.inputs, args.species.as_deref())?;
        let text = match args.format {
            Format::Table => velocity::to_table(&report),
            Format::Json => {
                velocity::to_json(&report).context("cannot format the report as JSON")?
            }
            Format::Csv => velocity::to_csv(&report),
        };
        return emit(&args, &text);
    }
    if let [dir] = args.inputs.as_slice() {
        if sweep::is_sweep_dir(dir) {
            return run_sweep(dir, &settings, &args);
        }
    }
    let report = haff_analysis::analyse_species(&args.inputs, args.species.as_deref(), &settings)?;
    let text = match args.format {
        Format::Table => report::to_table(&report),
        Format::Json => report::to_json(&report).context("cannot format the report as JSON")?,
        Format::Csv => report::to_csv(&report),
    };
    emit(&args, &text)?;
    if matches!(args.format, Format::Json | Format::Csv) || args.output.is_some() {
        for g in &report.groups {
            if let Some(v) = &g.hcs {
                for w in &v.warnings {
                    eprintln!("haff-analyze: HCS warning: {w}");
                }
            }
            for w in &g.notes {
                eprintln!("haff-analyze: alpha = {}: {w}", g.alpha);
            }
        }
        if !report.non_finite_fields.is_empty() {
            eprintln!(
                "haff-analyze: {} number(s) are not finite (null in JSON, empty in CSV): {}",
                report.non_finite_fields.len(),
                report.non_finite_fields.join(", ")
            );
        }
    }
    Ok(())
}
