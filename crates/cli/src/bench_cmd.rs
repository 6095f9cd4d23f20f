//! `haff bench`: engine throughput on this machine (a command, not a timed test).

use anyhow::Result;
use haff_md::bench::{run_case_with, BenchOptions, QueueKind};
use haff_theory::Dim;

/// What `haff bench md` measures.
pub struct MdBenchArgs {
    /// The cases, in order.
    pub cases: Vec<MdCase>,
    /// Event queue.
    pub queue: QueueKind,
    /// Cell side override (sigma).
    pub cell_side: Option<f64>,
    /// TC model's contact duration (real time units; 0 = off).
    pub tc: f64,
    /// Elastic threshold (real velocity units; 0 = off).
    pub elastic_threshold: f64,
}

/// One benchmark case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MdCase {
    /// Dimension.
    pub dim: Dim,
    /// Packing fraction.
    pub phi: f64,
    /// Particle number.
    pub n: usize,
    /// Restitution coefficient of the timed part.
    pub alpha: f64,
    /// Timed collisions per particle (2 x binary collisions / N).
    pub collisions_per_particle: f64,
    /// Elastic warm-up, collisions per particle (2 x binary collisions / N).
    pub warmup: f64,
    /// Print the bond-orientational order of the timed state (dense fluids).
    pub order: bool,
}

/// The d x phi x N x alpha grid of the command-line options.
pub fn grid_cases(
    dims: &[Dim],
    phis: &[f64],
    ns: &[usize],
    alphas: &[f64],
    collisions_per_particle: f64,
    warmup: f64,
) -> Vec<MdCase> {
    let mut cases = Vec::new();
    for &dim in dims {
        for &phi in phis {
            for &n in ns {
                for &alpha in alphas {
                    cases.push(MdCase {
                        dim,
                        phi,
                        n,
                        alpha,
                        collisions_per_particle,
                        warmup,
                        order: phi > 0.25,
                    });
                }
            }
        }
    }
    cases
}

/// The named suites of `--suite` (elastic, as the engines it is compared with; timed
/// lengths chosen so that each case runs about a second on this machine kind).
pub fn suite_cases(names: &str) -> Result<Vec<MdCase>> {
    let case = |d: u32, phi: f64, n: usize, timed: f64, warmup: f64| MdCase {
        dim: if d == 2 { Dim::Two } else { Dim::Three },
        phi,
        n,
        alpha: 1.0,
        collisions_per_particle: timed,
        warmup,
        order: phi > 0.25,
    };
    let mut cases = Vec::new();
    for name in names.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let mut add = |list: &[MdCase]| cases.extend_from_slice(list);
        match name {
            "dilute" => add(&[
                case(2, 5e-4, 6400, 40.0, 4.0),
                case(3, 5e-4, 10_000, 10.0, 4.0),
            ]),
            "dense" => add(&[
                case(3, 0.3, 30_000, 40.0, 4.0),
                case(3, 0.45, 30_000, 40.0, 4.0),
                case(3, 0.49, 30_000, 40.0, 4.0),
                case(2, 0.3, 30_000, 40.0, 4.0),
                case(2, 0.6, 30_000, 40.0, 4.0),
                case(2, 0.7, 30_000, 40.0, 4.0),
            ]),
            "large" => add(&[
                case(2, 0.1, 10_000, 40.0, 4.0),
                case(2, 0.1, 1_000_000, 0.4, 0.4),
                case(3, 0.1, 10_000, 40.0, 4.0),
                case(3, 0.1, 1_000_000, 0.4, 0.4),
            ]),
            "huge" => add(&[case(2, 0.1, 10_000_000, 0.1, 0.1)]),
            "all" => {
                cases.extend(suite_cases("dilute,dense,large")?);
            }
            other => anyhow::bail!(
                "--suite: {other:?} is not a suite; allowed: dilute, dense, large, huge, all \
                 (comma separated)"
            ),
        }
    }
    if cases.is_empty() {
        anyhow::bail!("--suite: empty; allowed: dilute, dense, large, huge, all (comma separated)");
    }
    Ok(cases)
}

/// One line describing this machine: CPU model, cores, memory, and the haff version.
pub fn machine_description() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find_map(|l| {
            l.strip_prefix("model name")
                .and_then(|r| r.split(':').nth(1))
        })
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|| "unknown CPU".to_string());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
    let mem_gib = meminfo
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))
        .and_then(|r| r.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(0.0, |kb| kb / (1024.0 * 1024.0));
    format!(
        "{model}, {cores} core(s), {mem_gib:.1} GiB; haff {}",
        crate::CREATOR_VERSION
    )
}

/// Peak resident memory of this process so far (VmHWM), bytes.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb * 1024)
}

/// Resets the peak resident memory (VmHWM) of this process to its current resident size
/// (Linux >= 4.0: `echo 5 > /proc/self/clear_refs`), so that the next reading is the peak
/// of what runs in between. False if the kernel does not allow it.
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Runs the MD cases on one core and prints the table.
pub fn bench_md(args: &MdBenchArgs) -> Result<()> {
    let mut failed = 0usize;
    println!("haff bench md: event-driven MD, one core");
    println!("machine: {}", machine_description());
    println!(
        "each case: an elastic warm-up (warmup, collisions per particle), then the timed part \
         (timed, collisions per particle; both partners counted)"
    );
    if args.queue != QueueKind::Fast {
        println!("event queue: {:?}", args.queue);
    }
    if args.tc > 0.0 || args.elastic_threshold > 0.0 {
        println!(
            "collapse protection: tc = {} (real time), elastic_threshold = {} (real velocity)",
            args.tc, args.elastic_threshold
        );
    }
    println!(
        "{:>2} {:>8} {:>8} {:>5} {:>6} {:>6} {:>7} {:>12} {:>12} {:>8} {:>10} {:>8} {:>10} {:>12} {:>16}",
        "d",
        "phi",
        "N",
        "alpha",
        "warmup",
        "timed",
        "cell",
        "coll/s",
        "events/s",
        "ev/coll",
        "cross/coll",
        "wall_s",
        "engine_B/N",
        "peak_rss_B/N",
        "order"
    );
    // Rates by (d, phi, N) for the size ratios printed at the end.
    let mut rates: Vec<(MdCase, f64)> = Vec::new();
    for case in &args.cases {
        let collisions =
            haff_theory::binary_collisions(case.collisions_per_particle, case.n) as u64;
        // Each case's own peak: a cumulative peak would mix in earlier, larger cases.
        let own_peak = reset_peak_rss();
        let options = BenchOptions {
            cell_side: args.cell_side,
            queue: args.queue,
            tc: args.tc,
            elastic_threshold: args.elastic_threshold,
            // The engine's warm-up counts binary collisions / N.
            warmup: Some(case.warmup),
            order: case.order,
        };
        match run_case_with(case.dim, case.n, case.phi, case.alpha, collisions, options) {
            Ok(r) => {
                rates.push((*case, r.collisions_per_s));
                println!(
                    "{:>2} {:>8} {:>8} {:>5} {:>6} {:>6} {:>7.2} {:>12.0} {:>12.0} {:>8.2} {:>10.2} {:>8.2} {:>10.1} {:>12} {:>16}",
                    u32::from(case.dim),
                    case.phi,
                    case.n,
                    case.alpha,
                    case.warmup,
                    case.collisions_per_particle,
                    r.cell_side,
                    r.collisions_per_s,
                    r.events_per_s,
                    r.events as f64 / r.collisions.max(1) as f64,
                    r.crossings_per_collision,
                    r.wall_s,
                    r.engine_bytes_per_particle,
                    peak_rss_bytes().map_or("-".to_string(), |b| format!(
                        "{:.0}{}",
                        b as f64 / case.n as f64,
                        if own_peak { "" } else { "*" }
                    )),
                    r.order.map_or("-".to_string(), |q| format!(
                        "{:.3} (S6 {:.1})",
                        q.value,
                        q.correlated_bonds()
                    ))
                )
            }
            Err(e) => {
                failed += 1;
                println!(
                    "{:>2} {:>8} {:>8} {:>5}  error: {e}",
                    u32::from(case.dim),
                    case.phi,
                    case.n,
                    case.alpha
                )
            }
        }
    }
    // Size ratios: the same d, phi and alpha at the largest N against the smallest.
    for (big, big_rate) in &rates {
        if let Some((small, small_rate)) = rates
            .iter()
            .filter(|(c, _)| {
                c.dim == big.dim && c.phi == big.phi && c.alpha == big.alpha && c.n < big.n
            })
            .min_by_key(|(c, _)| c.n)
        {
            println!(
                "rate ratio d = {}, phi = {}: N = {} / N = {}: {:.2}",
                u32::from(big.dim),
                big.phi,
                big.n,
                small.n,
                big_rate / small_rate
            );
        }
    }
    println!(
        "(ev/coll: events of every kind (collisions, cell crossings, stale predictions) per \
         collision; engine_B/N: bytes of the engine's arrays per particle; peak_rss_B/N: the \
         peak resident memory of the process during the case (start, warm-up and timed run, the \
         binary included), over N; * = the kernel refused to reset the peak, so it is the \
         process's peak so far; order: for phi > 0.25, the global bond-orientational order of the \
         timed state, Q6 (spheres; fcc 0.575) or |psi6| (disks; a triangular crystal 1), bonds \
         between the first and second neighbour shells (haff_md::order), and S6 = bonds x \
         order^2, the bonds per orientationally correlated region: of order 1-10 in a fluid \
         whatever N, growing like N in a crystal; - for phi <= 0.25 and for boxes smaller than \
         twice the bond cutoff)"
    );
    if failed > 0 {
        anyhow::bail!("{failed} benchmark case(s) could not run (see the table)");
    }
    Ok(())
}
