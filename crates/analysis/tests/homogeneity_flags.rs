//! Clustering and vortex flags in both directions: homogeneous gases must not be flagged,
//! clustered ones (density) and ones with a growing coarse-grained flow (vortices) must be, from
//! about when the deviation sets in; the D* window of a full MD analysis is cut to the
//! homogeneous period and the report says so.

mod common;

use std::path::PathBuf;

use glam::DVec2;
use haff_analysis::analysis::{analyse, Settings};
use haff_analysis::homogeneity::{self, HomogeneityRule};
use haff_analysis::input::{HomogeneitySeries, Inputs, MdTrajectory, Outcome};
use haff_analysis::plateau::block_bounds;
use haff_md::observables::CoarseGrid;
use haff_md::Vector;
use haff_theory::{d0_enskog, Dim, HaffCooling};

/// Ratio series `[member][sample]`: `1 + noise` with `excess(tau)` added.
fn series(
    members: usize,
    tau: &[f64],
    noise: f64,
    excess: impl Fn(f64) -> f64,
    seed: u64,
) -> Vec<Vec<f64>> {
    let mut r = common::rng(seed);
    (0..members)
        .map(|_| {
            tau.iter()
                .map(|&t| 1.0 + excess(t) + noise * common::gauss(&mut r))
                .collect()
        })
        .collect()
}

#[test]
fn synthetic_series_flag_clustering_and_vortices_only_when_present() {
    let tau: Vec<f64> = (0..=200).map(|i| i as f64 * 0.1).collect();
    let bounds = block_bounds(&tau, 20);
    let rule = HomogeneityRule::default();
    let flat = |_: f64| 0.0;
    let growing = |t: f64| if t > 12.0 { 0.5 * (t - 12.0) } else { 0.0 };
    for seed in 0..5 {
        // Homogeneous: ratios 1 with the scatter of a 16-cell grid (~0.2 per sample).
        let d = series(10, &tau, 0.2, flat, seed);
        let f = series(10, &tau, 0.25, flat, 50 + seed);
        let h = homogeneity::analyse(&d, &f, &bounds, &tau, &tau, &rule);
        assert!(
            !h.clustering && !h.vortices && h.end_block.is_none(),
            "seed {seed}: {h:?}"
        );
        // Clustering from tau = 12 (density ratio reaching 5 at tau = 20).
        let dc = series(10, &tau, 0.2, growing, 100 + seed);
        let h = homogeneity::analyse(&dc, &f, &bounds, &tau, &tau, &rule);
        assert!(h.clustering && !h.vortices, "seed {seed}: {h:?}");
        let until = h
            .homogeneous_until_tau
            .expect("end of the homogeneous period");
        // The ratio passes 1.5 + 3 se at tau ~ 13.2: flagged from the block after.
        assert!(
            (12.0..15.0).contains(&until),
            "seed {seed}: homogeneous until {until}"
        );
        // Vortices: the flow ratio grows, the density does not.
        let fv = series(10, &tau, 0.25, growing, 200 + seed);
        let h = homogeneity::analyse(&d, &fv, &bounds, &tau, &tau, &rule);
        assert!(h.vortices && !h.clustering, "seed {seed}: {h:?}");
        assert!((12.0..15.0).contains(&h.homogeneous_until_tau.unwrap_or(0.0)));
    }
}

#[test]
fn coarse_grid_of_clustered_and_uniform_gases() {
    // Six "trajectories" of 4000 disks in a box of side 200, 16 x 16 cells, at 40 times. The
    // clustered gas gathers a growing fraction of the particles (up to 30 %) into a disk of
    // radius 20 after time 20; the sheared gas gets a growing shear flow of up to 2 thermal
    // speeds after time 20.
    let (side, n, times) = (200.0, 4000, 40);
    let mut rng = common::rng(9);
    let mut uniform_d = Vec::new();
    let mut uniform_f = Vec::new();
    let mut cluster_d = Vec::new();
    let mut shear_f = Vec::new();
    for _ in 0..6 {
        let (mut ud, mut uf, mut cd, mut sf) = (vec![], vec![], vec![], vec![]);
        let mut grid = CoarseGrid::<DVec2>::new(16, side);
        for k in 0..times {
            let pos: Vec<DVec2> = (0..n)
                .map(|_| DVec2::random_uniform(&mut rng) * side)
                .collect();
            let vel: Vec<DVec2> = (0..n).map(|_| DVec2::random_gaussian(&mut rng)).collect();
            let growth = ((k as f64 - 20.0) / 20.0).max(0.0);
            let h = grid.measure(&pos, &vel);
            ud.push(h.density_rms / h.density_rms_ideal);
            uf.push(h.flow_energy_ratio / h.flow_energy_ratio_ideal);
            let clustered: Vec<DVec2> = pos
                .iter()
                .enumerate()
                .map(|(i, &r)| {
                    if (i as f64) < 0.3 * growth * n as f64 {
                        DVec2::new(100.0, 100.0) + (r / side - DVec2::splat(0.5)) * 40.0
                    } else {
                        r
                    }
                })
                .collect();
            let h = grid.measure(&clustered, &vel);
            cd.push(h.density_rms / h.density_rms_ideal);
            let sheared: Vec<DVec2> = pos
                .iter()
                .zip(&vel)
                .map(|(r, &v)| {
                    v + DVec2::new(
                        2.0 * growth * (2.0 * std::f64::consts::PI * r.y / side).sin(),
                        0.0,
                    )
                })
                .collect();
            let h = grid.measure(&pos, &sheared);
            sf.push(h.flow_energy_ratio / h.flow_energy_ratio_ideal);
        }
        uniform_d.push(ud);
        uniform_f.push(uf);
        cluster_d.push(cd);
        shear_f.push(sf);
    }
    let tau: Vec<f64> = (0..times).map(|k| k as f64).collect();
    let bounds = block_bounds(&tau, 13);
    let rule = HomogeneityRule::default();
    let h = homogeneity::analyse(&uniform_d, &uniform_f, &bounds, &tau, &tau, &rule);
    assert!(!h.clustering && !h.vortices, "uniform gas flagged: {h:?}");
    assert!(h.density.max_value < 1.3 && h.flow.max_value < 1.5, "{h:?}");
    let h = homogeneity::analyse(&cluster_d, &uniform_f, &bounds, &tau, &tau, &rule);
    assert!(h.clustering && !h.vortices, "cluster not flagged: {h:?}");
    let until = h.homogeneous_until_tau.expect("clustering onset");
    assert!(
        (20.0..=30.0).contains(&until),
        "clustering flagged from {until}"
    );
    let h = homogeneity::analyse(&uniform_d, &shear_f, &bounds, &tau, &tau, &rule);
    assert!(h.vortices && !h.clustering, "shear flow not flagged: {h:?}");
    assert!((20.0..=30.0).contains(&h.homogeneous_until_tau.unwrap_or(0.0)));
}

/// A synthetic MD trajectory of disks (alpha = 0.9): exact Haff cooling, an MSD growing with the
/// reduced slope `D*` of (E 39) plus noise, and homogeneity ratios that rise after `cluster_tau`.
fn md_trajectory(index: i64, d_star: f64, cluster_tau: Option<f64>, seed: u64) -> MdTrajectory {
    let (alpha, n, g_e) = (0.9, 6.366e-4, 1.00078);
    let haff = HaffCooling::new(alpha, Dim::Two, n, 1.0, 1.0, 1.0, g_e);
    let mut rng = common::rng(seed);
    let tau: Vec<f64> = (0..=300).map(|i| i as f64 * 0.1).collect();
    let time: Vec<f64> = tau.iter().map(|&t| haff.time(t)).collect();
    let ln_temperature: Vec<f64> = time.iter().map(|&t| haff.temperature(t).ln()).collect();
    let mut msd = vec![0.0];
    for i in 1..time.len() {
        let rate = |t: f64| {
            2.0 * 2.0 * d_star * d0_enskog(n, haff.temperature(t), 1.0, 1.0, Dim::Two, g_e)
        };
        let inc = 0.5 * (rate(time[i - 1]) + rate(time[i])) * (time[i] - time[i - 1]);
        msd.push(msd[i - 1] + inc * (1.0 + 0.1 * common::gauss(&mut rng)));
    }
    let ratio = |t: f64, scale: f64, r: &mut rand_xoshiro::Xoshiro256PlusPlus| {
        let excess = match cluster_tau {
            Some(c) if t > c => scale * (t - c),
            _ => 0.0,
        };
        1.0 + excess + 0.1 * common::gauss(r)
    };
    let density_rms: Vec<f64> = tau.iter().map(|&t| 0.1 * ratio(t, 1.0, &mut rng)).collect();
    let flow: Vec<f64> = tau
        .iter()
        .map(|&t| 0.01 * ratio(t, 0.0, &mut rng))
        .collect();
    MdTrajectory {
        path: PathBuf::from(format!("synthetic_{index}.h5")),
        alpha,
        dim: Dim::Two,
        n_particles: 6400,
        packing_fraction: 5e-4,
        number_density: n,
        contact_value: g_e,
        nu0_initial: haff_theory::nu0(n, 1.0, 1.0, 1.0, Dim::Two),
        equilibration_collisions_per_particle: 0.0,
        trajectory: index,
        trajectory_seed: index.to_string(),
        step: (0..tau.len() as i64).collect(),
        time,
        ln_temperature,
        temperature_source: "temperature",
        msd,
        tau: tau.clone(),
        homogeneity: Some(HomogeneitySeries {
            density_rms_ideal: vec![0.1; tau.len()],
            density_rms,
            flow_energy_ratio_ideal: vec![0.01; tau.len()],
            flow_energy_ratio: flow,
        }),
        outcome: Outcome::Completed,
        cpu_seconds: Ok(10.0),
        vacf: None,
        vacf_error: None,
        notes: Vec::new(),
        intruder: None,
        rough: None,
    }
}

#[test]
fn md_window_is_cut_to_the_homogeneous_period() {
    let d_star = 1.1;
    for (cluster, cut) in [(None, false), (Some(18.0), true)] {
        let trajs: Vec<MdTrajectory> = (0..8)
            .map(|j| md_trajectory(j, d_star, cluster, 40 + j as u64))
            .collect();
        let report =
            analyse(&Inputs::Md(vec![(0.9, trajs)]), &Settings::default()).expect("analysis");
        let g = &report.groups[0];
        let d = g.d_star.as_ref().expect("D*");
        let h = g.homogeneity.as_ref().expect("homogeneity");
        eprintln!(
            "cluster {cluster:?}: D* = {:.4} +- {:.4}, window tau {:.2}..{:.2}, homogeneous until {:?}",
            d.value, d.std_error, d.window.tau_start, d.window.tau_end, h.homogeneous_until_tau
        );
        assert_eq!(d.cut_to_homogeneous, cut);
        assert_eq!(h.clustering, cut);
        assert!(
            (d.value - d_star).abs() < 3.0 * d.std_error,
            "{} +- {}",
            d.value,
            d.std_error
        );
        if cut {
            let until = h
                .homogeneous_until_tau
                .expect("end of the homogeneous period");
            assert!((18.0..22.0).contains(&until), "homogeneous until {until}");
            assert!(
                d.window.tau_end <= until + 1e-9,
                "window ends at {} after {until}",
                d.window.tau_end
            );
            assert!(
                g.notes
                    .iter()
                    .any(|w| w.contains("clustering") && w.contains("cut")),
                "{:?}",
                g.notes
            );
        } else {
            assert!((d.window.tau_end - 30.0).abs() < 1e-9);
        }
    }
}
