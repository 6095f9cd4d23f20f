use super::*;

fn loop_state(speed_histogram: Option<SpeedHistogram>) -> LoopState {
    LoopState {
        k: 7,
        target: Some(Mark::Collisions(1234)),
        samples: 3,
        tau_e36: 2.5,
        last: (10.0, -0.25),
        max_haff_deviation: 1e-3,
        non_finite_haff_ratios: 0,
        max_density: Some(0.1),
        max_flow: None,
        temperature0: 1.0,
        cpu_before: Some(4.0),
        wall_before: 5.0,
        series: Series::default(),
        recorded: Recorded::default(),
        unwrapped_start: vec![1.0, 2.0, 3.0, 4.0],
        speed_histogram,
        vacf: None,
        species_collisions_origin: None,
        species_speed_histograms: None,
    }
}

/// A checkpoint of the layout before `[output.speed_histogram]` (the same bytes without
/// the trailing histogram tag) still decodes, with no histogram; one with a histogram
/// decodes to the same counts and sums; a cut one is refused.
#[test]
fn checkpoints_with_and_without_the_histogram_field_decode() {
    let bytes = loop_state(None).encode();
    // The histogram tag, then the VACF tag, are the last fields.
    let (old, tags) = bytes.split_at(bytes.len() - 16);
    assert_eq!(
        tags, [0u8; 16],
        "the histogram and VACF tags are the last fields"
    );
    for b in [&bytes[..], old, &bytes[..bytes.len() - 8]] {
        let st = LoopState::decode(b).expect("decodes");
        assert!(st.speed_histogram.is_none());
        assert_eq!((st.k, st.samples, st.unwrapped_start.len()), (7, 3, 4));
    }
    let mut h = SpeedHistogram::new(4, 2.0);
    h.add_sample([0.1, 0.7, 1.9, 2.5]);
    let st = LoopState::decode(&loop_state(Some(h.clone())).encode()).expect("decodes");
    let back = st.speed_histogram.expect("histogram");
    assert_eq!(back.counts, h.counts);
    assert_eq!((back.overflow, back.samples), (h.overflow, h.samples));
    assert_eq!(back.sums.to_array(), h.sums.to_array());
    let with = loop_state(Some(h)).encode();
    assert!(LoopState::decode(&with[..with.len() - 3]).is_err());
}

/// A checkpoint with a VACF in progress (open origins, per-lag sums) decodes to the same
/// state and continues to the same sums as the uninterrupted accumulator; one without the
/// VACF field (before `[output.vacf]`) decodes with none; a cut one is refused.
#[test]
fn checkpoints_keep_the_vacf_state() {
    let spec = crate::vacf::MdVacfSpec {
        window_tau: 1.0,
        origins_every_tau: 0.5,
        from_tau: 0.0,
    };
    let mut a = crate::vacf::MdVacf::new();
    let frame =
        |s: u64| -> Vec<f64> { (0..6).map(|i| ((s * 7 + i) as f64 * 0.37).sin()).collect() };
    for s in 0..5 {
        a.add_sample(&spec, 0.3 * s as f64, s, &frame(s), 0.4);
    }
    let mut st = loop_state(None);
    st.vacf = Some(a.clone());
    let bytes = st.encode();
    let mut back = LoopState::decode(&bytes).expect("decodes");
    assert_eq!(back, st);
    assert!(LoopState::decode(&bytes[..bytes.len() - 5]).is_err());
    let mut b = back.vacf.take().expect("vacf");
    for s in 5..9 {
        a.add_sample(&spec, 0.3 * s as f64, s, &frame(s), 0.4);
        b.add_sample(&spec, 0.3 * s as f64, s, &frame(s), 0.4);
    }
    assert_eq!(a, b);
    // Lag 0 of every origin is the mean |w|^2 = <|v|^2> / T; here T is not the frames'
    // own, so compare with the direct sum. Samples 0.3 apart in tau, origin targets 0.5
    // apart: the first samples at or past 0, 0.5, 1, 1.5, 2 are at tau 0, 0.6, 1.2, 1.5,
    // 2.1 (samples 0, 2, 4, 5, 7).
    assert_eq!(a.origins[0], 5.0);
    let direct: f64 = [0u64, 2, 4, 5, 7]
        .iter()
        .map(|&s| frame(s).iter().map(|v| v * v / 0.4).sum::<f64>())
        .sum();
    assert!((a.value[0] - direct).abs() < 1e-12 * direct);
}

/// A grid far finer than the dynamics (every_collisions_per_particle = 2e-300:
/// astronomically many marks round to the same collision count) finds its next mark at
/// once; the old loop stepped through the marks one by one, for ever.
#[test]
fn next_mark_skips_marks_that_round_to_the_present() {
    let params = MdParams {
        n_particles: 200,
        packing_fraction: 0.05,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut sim = Simulation::<DVec2>::new(&params, &mut rng).expect("init");
    sim.advance(Stop::at_collisions(500), &mut NoObserver)
        .expect("advance");
    let end = Mark::Collisions(2000);
    // Marks finer than one collision (5000 of them per collision here) or than the
    // time between collisions, but with representable indices.
    for (grid, k0) in [
        (SamplingGrid::EveryCollisionsPerParticle(2e-6), 0),
        (SamplingGrid::EveryCollisionsPerParticle(2e-6), 7),
        (SamplingGrid::EveryTime(1e-9), 0),
        (SamplingGrid::EveryCollisionsPerParticle(1.0), 0),
        (SamplingGrid::EveryTime(0.01), 3),
    ] {
        let (k, mark) = next_mark(grid, k0, 200, end, &sim).expect("a mark ahead");
        assert!(k > k0);
        assert!(!mark.reached(&sim), "{grid:?}");
        // The first one: the mark before it is reached (or is the one given).
        if k > k0 + 1 {
            let before = sampling_mark(grid, k - 1, 200, end).expect("mark");
            assert!(before.reached(&sim), "{grid:?}: mark {} not reached", k - 1);
        }
    }
    // every_collisions_per_particle = 2e-300: the next mark's index (2.5e300) is beyond u64, so no mark lies
    // ahead and the run goes to its end (the config check refuses such grids first).
    for grid in [
        SamplingGrid::EveryCollisionsPerParticle(2e-300),
        SamplingGrid::EveryTime(1e-300),
    ] {
        assert!(next_mark(grid, 0, 200, end, &sim).is_none(), "{grid:?}");
    }
}
