//! Peak memory of a gas run (`bath = "hcs"`) against [`haff_dsmc::hcs_gas::estimated_peak_bytes`].
//! Each case runs in a fresh process (this test binary started again with the case in an
//! environment variable), so no earlier allocation is reused. Linux only: reads `VmHWM` and
//! `VmRSS` from `/proc/self/status`; elsewhere the test reports and passes.

use haff_dsmc::hcs_gas::{estimated_peak_bytes, HcsParams, HcsSimulation, DEFAULT_RESCALE_DROP};
use haff_dsmc::{DsmcError, Method};
use haff_theory::Dim;

const CASE_VAR: &str = "HAFF_HCS_MEMORY_CASE";
const N: usize = 200_000;

fn status_bytes(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn measure(replicas: usize) {
    let Some(before) = status_bytes("VmRSS:") else {
        return;
    };
    let params = HcsParams {
        dim: Dim::Three,
        alpha: 0.5,
        method: Method::Msd,
        n_particles: N,
        replicas,
        sample_taus: (0..=10).map(|k| 0.1 * k as f64).collect(),
        fit_from_tau: 0.5,
        seed: 1,
        stream: 0,
        rescale_drop: DEFAULT_RESCALE_DROP,
        speed_histogram: None,
        intruders: None,
        rotation: None,
    };
    let estimate = estimated_peak_bytes(params.dim, N, replicas, params.sample_taus.len(), 0);
    let out = HcsSimulation::new(params)
        .expect("valid")
        .run(|_, _| Ok::<(), DsmcError>(()))
        .expect("run");
    assert!(out.outcome.collisions > 0);
    if let Some(peak) = status_bytes("VmHWM:") {
        println!("MEASURED {} {estimate}", peak.saturating_sub(before));
    }
}

/// 2e5 spheres, 11 samples, 2 threads, in 10 gases and in N/2 gases of two particles: the
/// measured peak growth of the resident set stays below the estimate, and below 100 bytes per
/// particle with 10 gases (72 bytes of particle state).
#[test]
fn gas_peak_memory_is_below_the_estimate() {
    if let Ok(case) = std::env::var(CASE_VAR) {
        measure(case.parse().expect("replica count"));
        return;
    }
    for (replicas, per_particle_bound) in [(10, 100.0), (N / 2, f64::INFINITY)] {
        let exe = std::env::current_exe().expect("test binary");
        let out = std::process::Command::new(exe)
            .args([
                "--exact",
                "gas_peak_memory_is_below_the_estimate",
                "--nocapture",
            ])
            .args(["--test-threads", "1"])
            .env(CASE_VAR, replicas.to_string())
            .env("RAYON_NUM_THREADS", "2")
            .output()
            .expect("child runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        // The harness prints "test <name> ... " before the child's line.
        let Some(line) = stdout
            .lines()
            .find_map(|l| l.split_once("MEASURED").map(|(_, rest)| rest))
        else {
            eprintln!("no /proc/self/status: memory not measured");
            return;
        };
        let v: Vec<u64> = line
            .split_whitespace()
            .map(|x| x.parse().expect("number"))
            .collect();
        let (peak, estimate) = (v[0], v[1]);
        println!(
            "replicas {replicas}: peak growth {peak} B ({:.1} B/particle), estimate {estimate} B",
            peak as f64 / N as f64
        );
        assert!(
            peak <= estimate,
            "replicas {replicas}: {peak} > estimate {estimate}"
        );
        assert!(
            (peak as f64 / N as f64) < per_particle_bound,
            "replicas {replicas}: {peak} bytes"
        );
    }
}
