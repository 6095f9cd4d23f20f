//! `haff stress --quick` (the stress matrix's short form, run in CI): every case ends in one
//! named outcome, no invariant breaks, and the report is complete as text and JSON.

mod common;

use common::haff;

#[test]
fn quick_stress_matrix_holds_every_invariant() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = haff(dir.path(), &["stress", "--quick", "--json", "stress.json"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "haff stress --quick failed:\n{stdout}\n{stderr}"
    );
    let text = std::fs::read_to_string(dir.path().join("stress.json")).expect("report");
    let report: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert_eq!(report["schema"], "haff-stress-1");
    let cases = report["cases"].as_array().expect("cases");
    assert!(cases.len() >= 40, "{} cases", cases.len());
    let named = [
        "completed",
        "at_rest",
        "inelastic_collapse",
        "no_progress",
        "resource_bound",
        "float_range",
        "wall_time_bound",
        "refused",
    ];
    for case in cases {
        let name = case["case"].as_str().expect("name");
        let outcome = case["outcome"].as_str().expect("outcome");
        assert!(named.contains(&outcome), "{name}: {outcome}");
        assert!(
            case["failures"].as_array().expect("failures").is_empty(),
            "{name}: {:?}",
            case["failures"]
        );
        // Every case is in the printed table too.
        assert!(stdout.contains(name), "{name} missing from the table");
    }
    // Both engines, and the cases the issue names, are in the matrix.
    for wanted in [
        "\"engine\": \"md\"",
        "\"engine\": \"dsmc\"",
        "long cooling to T < 1e-300",
        "contact and grazing",
        "three in a line",
        "tc=1e-3",
    ] {
        assert!(text.contains(wanted), "{wanted} missing from the report");
    }
    // The protected collapse cases run to their end; the unprotected ones of the same scene
    // stop with the typed collapse (the matrix would not test the protection otherwise).
    let outcome_of = |needle: &str| -> Vec<String> {
        cases
            .iter()
            .filter(|c| c["case"].as_str().is_some_and(|n| n.contains(needle)))
            .map(|c| c["outcome"].as_str().unwrap_or("").to_string())
            .collect()
    };
    assert!(outcome_of("tc=1e-3").iter().all(|o| o == "completed"));
    assert!(outcome_of("unprotected")
        .iter()
        .any(|o| o == "inelastic_collapse"));
}
