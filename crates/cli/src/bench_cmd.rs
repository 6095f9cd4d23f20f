//! `haff bench`: engine throughput on this machine (a command, not a timed test).

use anyhow::Result;
use haff_md::bench::{run_case_with, BenchOptions, QueueKind};
use haff_theory::Dim;

/// What `haff bench md` measures.
pub struct MdBenchArgs {
    /// Dimensions to run.
    pub dims: Vec<Dim>,
    /// Packing fractions.
    pub phis: Vec<f64>,
    /// Particle numbers.
    pub ns: Vec<usize>,
    /// Restitution coefficients.
    pub alphas: Vec<f64>,
    /// Timed collisions per particle per case (2 x binary collisions / N).
    pub collisions_per_particle: f64,
    /// Cell side override (sigma).
    pub cell_side: Option<f64>,
    /// TC model's contact duration (real time units; 0 = off).
    pub tc: f64,
    /// Elastic threshold (real velocity units; 0 = off).
    pub elastic_threshold: f64,
    /// Elastic warm-up per case, collisions per particle (2 x binary collisions / N).
    pub warmup: f64,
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

/// Runs the MD table on one core and prints it.
pub fn bench_md(args: &MdBenchArgs) -> Result<()> {
    let mut failed = 0usize;
    println!("haff bench md: event-driven MD, one core");
    println!("machine: {}", machine_description());
    println!(
        "each case: {} elastic collisions per particle of warm-up, then {} collisions per particle timed",
        args.warmup,
        args.collisions_per_particle
    );
    if args.tc > 0.0 || args.elastic_threshold > 0.0 {
        println!(
            "collapse protection: tc = {} (real time), elastic_threshold = {} (real velocity)",
            args.tc, args.elastic_threshold
        );
    }
    println!(
        "{:>2} {:>8} {:>7} {:>5} {:>7} {:>12} {:>12} {:>10} {:>8} {:>12} {:>12}",
        "d",
        "phi",
        "N",
        "alpha",
        "cell",
        "coll/s",
        "events/s",
        "cross/coll",
        "wall_s",
        "engine_B/N",
        "peak_rss_B/N"
    );
    for &dim in &args.dims {
        for &phi in &args.phis {
            for &n in &args.ns {
                for &alpha in &args.alphas {
                    let collisions =
                        haff_theory::binary_collisions(args.collisions_per_particle, n) as u64;
                    // Each case's own peak: a cumulative peak would mix in earlier, larger cases.
                    let own_peak = reset_peak_rss();
                    let options = BenchOptions {
                        cell_side: args.cell_side,
                        queue: QueueKind::Fast,
                        tc: args.tc,
                        elastic_threshold: args.elastic_threshold,
                        // The engine's warm-up counts binary collisions / N.
                        warmup: Some(args.warmup),
                    };
                    match run_case_with(dim, n, phi, alpha, collisions, options) {
                        Ok(r) => println!(
                            "{:>2} {:>8} {:>7} {:>5} {:>7.2} {:>12.0} {:>12.0} {:>10.2} {:>8.2} {:>12.1} {:>12}",
                            u32::from(dim),
                            phi,
                            n,
                            alpha,
                            r.cell_side,
                            r.collisions_per_s,
                            r.events_per_s,
                            r.crossings_per_collision,
                            r.wall_s,
                            r.engine_bytes_per_particle,
                            peak_rss_bytes().map_or("-".to_string(), |b| format!(
                                "{:.0}{}",
                                b as f64 / n as f64,
                                if own_peak { "" } else { "*" }
                            ))
                        ),
                        Err(e) => {
                            failed += 1;
                            println!(
                                "{:>2} {:>8} {:>7} {:>5}  error: {e}",
                                u32::from(dim),
                                phi,
                                n,
                                alpha
                            )
                        }
                    }
                }
            }
        }
    }
    println!(
        "(engine_B/N: bytes of the engine's arrays per particle; peak_rss_B/N: the peak resident \
         memory of the process during the case (start, warm-up and timed run, the binary \
         included), over N; * = the kernel refused to reset the peak, so it is the process's \
         peak so far)"
    );
    if failed > 0 {
        anyhow::bail!("{failed} benchmark case(s) could not run (see the table)");
    }
    Ok(())
}
