//! `haff bench md` as a user calls it: the named suites, their argument errors, and the table's
//! columns (events per collision is the ratio of the two rates, and counts at least the
//! collision and its crossings).

mod common;

use common::haff;

/// The data rows of a `haff bench md` table, split into columns.
fn rows(stdout: &str) -> Vec<Vec<String>> {
    stdout
        .lines()
        .filter(|l| l.trim_start().starts_with(['2', '3']) && l.split_whitespace().count() >= 14)
        .map(|l| l.split_whitespace().map(str::to_string).collect())
        .collect()
}

/// Runs `haff bench md ARGS` in a fresh directory; it must succeed. Returns stdout and its rows.
fn bench_ok(args: &[&str]) -> (String, Vec<Vec<String>>) {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut all = vec!["bench", "md"];
    all.extend_from_slice(args);
    let out = haff(dir.path(), &all);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = rows(&stdout);
    (stdout, table)
}

#[test]
fn unknown_suite_is_refused_with_the_allowed_names() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = haff(dir.path(), &["bench", "md", "--suite", "dilute,bogus"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--suite")
            && stderr.contains("\"bogus\"")
            && stderr.contains("dilute, dense, large, huge, all"),
        "{stderr}"
    );
}

#[test]
fn suite_and_grid_options_do_not_mix() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = haff(
        dir.path(),
        &["bench", "md", "--suite", "dilute", "--phi", "0.1"],
    );
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--suite") && stderr.contains("--phi"),
        "{stderr}"
    );
}

#[test]
fn events_per_collision_is_the_ratio_of_the_rates() {
    let (stdout, table) = bench_ok(&[
        "--dim",
        "2,3",
        "--phi",
        "0.01",
        "--n",
        "600",
        "--alpha",
        "1",
        "--collisions-per-particle",
        "4",
        "--warmup",
        "1",
    ]);
    assert!(stdout.contains("machine: "), "{stdout}");
    assert_eq!(table.len(), 2, "{stdout}");
    for row in table {
        let num = |k: usize| row[k].parse::<f64>().expect("number");
        let (coll_s, events_s, ev_coll, cross_coll) = (num(7), num(8), num(9), num(10));
        // The rates are printed rounded to integers, ev/coll to 0.01.
        let ratio = events_s / coll_s;
        assert!(
            (ratio - ev_coll).abs() <= 0.01 + ratio * 2.0 / coll_s,
            "{row:?}"
        );
        // Every collision is an event, and so is every crossing.
        assert!(ev_coll >= 1.0 + cross_coll - 0.01, "{row:?}");
    }
}

#[test]
fn dense_cases_report_their_bond_order() {
    let (stdout, table) = bench_ok(&[
        "--dim",
        "3",
        "--phi",
        "0.01,0.45",
        "--n",
        "800",
        "--alpha",
        "1",
        "--collisions-per-particle",
        "2",
        "--warmup",
        "2",
    ]);
    assert_eq!(table.len(), 2, "{stdout}");
    // Dilute: no order column value; dense: Q6 in [0, 1] and its S6.
    assert_eq!(table[0][14], "-", "{stdout}");
    let q6: f64 = table[1][14].parse().expect("Q6");
    assert!((0.0..=1.0).contains(&q6), "{stdout}");
    assert_eq!(table[1][15], "(S6", "{stdout}");
}
