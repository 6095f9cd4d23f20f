//! Fuzz test of the scene-config loader: [`parse_scene`] must return `Ok` or `Err` for any text,
//! never panic, and every error must name the file; for an `Ok` scene every accessor the
//! runners use must not panic either.
//!
//! Mutational: each case takes a file of the corpus (the good and bad fixtures of
//! `tests/configs/` and the files of `tests/fuzz/corpus/`, which set every key of the format
//! to extreme values) and applies a few mutations: bit flips, deletions, duplications, byte
//! insertions, lines spliced in from other corpus files, numbers replaced by extreme values
//! (0, -1, 1e308, 1e-320, nan, inf, 2^64, huge strings, ...), line deletions and truncation.
//!
//! Bounded and reproducible: a fixed seed and [`DEFAULT_CASES`] cases by default (measured:
//! 14 s of CPU, 19 s wall, in release on a shared 2-core machine); `HAFF_FUZZ_CASES=<n>` runs
//! more, `HAFF_FUZZ_SEED=<u64>` another sequence. A failure is shrunk to a small input and
//! printed with the seed.

use std::cell::Cell;
use std::path::{Path, PathBuf};

use haff_io::config::{parse_scene, ConfigError, SceneBody};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

/// Cases run by default (see the module docs for the time it takes).
const DEFAULT_CASES: u32 = 500_000;

/// Seed of the default sequence.
const DEFAULT_SEED: u64 = 20_000_876;

/// The name the fuzzed texts are parsed under; every error message must contain it.
const FILE_NAME: &str = "fuzz_case.toml";

/// Values that replace numbers and values: the edges of every numeric type the format uses,
/// non-finite floats, wrong types, and a long string.
fn extreme_values() -> Vec<String> {
    let mut values: Vec<String> = [
        "0",
        "-0",
        "-0.0",
        "-1",
        "1",
        "2",
        "1e308",
        "-1e308",
        "1e400",
        "1e-320",
        "5e-324",
        "1e-300",
        "nan",
        "-nan",
        "+nan",
        "inf",
        "-inf",
        "+inf",
        "4294967295",
        "4294967296",
        "9223372036854775807",
        "-9223372036854775808",
        "18446744073709551615",
        "18446744073709551616",
        "100000001",
        "268435457",
        "1.0000000000000002",
        "0.9999999999999999",
        "0.70001",
        "2.5",
        "0x7fffffffffffffff",
        "1_000_000",
        "true",
        "\"x\"",
        "\"\"",
        "'literal'",
        "[]",
        "[nan, inf]",
        "[0, 1]",
        "[0.7, 0.70001]",
        "[[1]]",
        "{}",
        "{ time = 1e-320 }",
        "1979-05-27T07:32:00Z",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    values.push(format!("\"{}\"", "a".repeat(10_000)));
    values.push(format!("[{}]", vec!["0.5"; 2_000].join(", ")));
    values
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The corpus: every `.toml` file of the fixture and corpus folders, as bytes.
fn corpus() -> Vec<Vec<u8>> {
    let mut files = Vec::new();
    for dir in [
        "tests/configs/good",
        "tests/configs/bad",
        "tests/fuzz/corpus",
    ] {
        let dir = repo_root().join(dir);
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        paths.sort();
        files.extend(
            paths
                .iter()
                .map(|p| std::fs::read(p).expect("read corpus file")),
        );
    }
    assert!(files.len() >= 20, "corpus too small: {} files", files.len());
    files
}

/// One change to a text.
#[derive(Clone, Debug)]
enum Mutation {
    FlipBit {
        at: Index,
        bit: u8,
    },
    Delete {
        at: Index,
        len: usize,
    },
    Duplicate {
        at: Index,
        len: usize,
    },
    InsertByte {
        at: Index,
        byte: u8,
    },
    SpliceLine {
        file: Index,
        line: Index,
        at_line: Index,
    },
    DeleteLine {
        line: Index,
    },
    ReplaceNumber {
        which: Index,
        value: Index,
    },
    ReplaceValue {
        line: Index,
        value: Index,
    },
    Truncate {
        at: Index,
    },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    // Weighted towards changes that keep the TOML readable, so that most cases reach the
    // validator and the accessors rather than stopping in the TOML parser.
    prop_oneof![
        1 => (any::<Index>(), 0u8..8).prop_map(|(at, bit)| Mutation::FlipBit { at, bit }),
        1 => (any::<Index>(), 1usize..48).prop_map(|(at, len)| Mutation::Delete { at, len }),
        1 => (any::<Index>(), 1usize..48).prop_map(|(at, len)| Mutation::Duplicate { at, len }),
        1 => (any::<Index>(), any::<u8>()).prop_map(|(at, byte)| Mutation::InsertByte { at, byte }),
        3 => (any::<Index>(), any::<Index>(), any::<Index>())
            .prop_map(|(file, line, at_line)| Mutation::SpliceLine { file, line, at_line }),
        2 => any::<Index>().prop_map(|line| Mutation::DeleteLine { line }),
        6 => (any::<Index>(), any::<Index>())
            .prop_map(|(which, value)| Mutation::ReplaceNumber { which, value }),
        4 => (any::<Index>(), any::<Index>())
            .prop_map(|(line, value)| Mutation::ReplaceValue { line, value }),
        1 => any::<Index>().prop_map(|at| Mutation::Truncate { at }),
    ]
}

/// Byte ranges of the number-like tokens of `text`: a digit (optionally after a sign) and the
/// digits, dots, underscores, signs and exponent letters that follow.
fn number_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let starts = text[i].is_ascii_digit()
            || (matches!(text[i], b'-' | b'+')
                && text.get(i + 1).is_some_and(|c| c.is_ascii_digit()));
        let after_word = i > 0 && (text[i - 1].is_ascii_alphanumeric() || text[i - 1] == b'_');
        if starts && !after_word {
            let mut j = i + 1;
            while j < text.len()
                && (text[j].is_ascii_digit() || matches!(text[j], b'.' | b'_' | b'e' | b'E'))
                || (j < text.len()
                    && matches!(text[j], b'-' | b'+')
                    && matches!(text[j - 1], b'e' | b'E'))
            {
                j += 1;
            }
            spans.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    spans
}

/// Line ranges of `text` (each including its newline).
fn line_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut start = 0;
    for (i, &b) in text.iter().enumerate() {
        if b == b'\n' {
            spans.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < text.len() {
        spans.push((start, text.len()));
    }
    spans
}

fn apply(text: &mut Vec<u8>, m: &Mutation, corpus: &[Vec<u8>], values: &[String]) {
    // Positions index into the text as it is now (0..=len for insertions).
    let pos = |at: &Index, len: usize| if len == 0 { 0 } else { at.index(len + 1) };
    match m {
        Mutation::FlipBit { at, bit } => {
            if !text.is_empty() {
                let i = at.index(text.len());
                text[i] ^= 1 << bit;
            }
        }
        Mutation::Delete { at, len } => {
            let start = pos(at, text.len()).min(text.len());
            let end = (start + len).min(text.len());
            text.drain(start..end);
        }
        Mutation::Duplicate { at, len } => {
            let start = pos(at, text.len()).min(text.len());
            let end = (start + len).min(text.len());
            let copy = text[start..end].to_vec();
            text.splice(end..end, copy);
        }
        Mutation::InsertByte { at, byte } => {
            let i = pos(at, text.len()).min(text.len());
            text.insert(i, *byte);
        }
        Mutation::SpliceLine {
            file,
            line,
            at_line,
        } => {
            let source = &corpus[file.index(corpus.len())];
            let lines = line_spans(source);
            if lines.is_empty() {
                return;
            }
            let (a, b) = lines[line.index(lines.len())];
            let mut inserted = source[a..b].to_vec();
            if inserted.last() != Some(&b'\n') {
                inserted.push(b'\n');
            }
            let targets = line_spans(text);
            let at = if targets.is_empty() {
                0
            } else {
                targets[at_line.index(targets.len())].0
            };
            text.splice(at..at, inserted);
        }
        Mutation::DeleteLine { line } => {
            let lines = line_spans(text);
            if !lines.is_empty() {
                let (a, b) = lines[line.index(lines.len())];
                text.drain(a..b);
            }
        }
        Mutation::ReplaceNumber { which, value } => {
            let spans = number_spans(text);
            if !spans.is_empty() {
                let (a, b) = spans[which.index(spans.len())];
                let v = values[value.index(values.len())].as_bytes().to_vec();
                text.splice(a..b, v);
            }
        }
        Mutation::ReplaceValue { line, value } => {
            // `key = value` lines: the whole value (a table, array or string) is replaced.
            let lines = line_spans(text);
            let candidates: Vec<(usize, usize)> = lines
                .into_iter()
                .filter_map(|(a, b)| {
                    let eq = text[a..b].iter().position(|&c| c == b'=')?;
                    Some((a + eq + 1, b))
                })
                .collect();
            if !candidates.is_empty() {
                let (a, b) = candidates[line.index(candidates.len())];
                let end = if text[b - 1] == b'\n' { b - 1 } else { b };
                let mut v = b" ".to_vec();
                v.extend_from_slice(values[value.index(values.len())].as_bytes());
                text.splice(a..end, v);
            }
        }
        Mutation::Truncate { at } => {
            let i = pos(at, text.len()).min(text.len());
            text.truncate(i);
        }
    }
}

/// What happened to one input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Verdict {
    Valid,
    Invalid,
    Parse,
    Read,
}

/// Parses `text` and exercises what the runners call on an `Ok` scene; an error must name the
/// file. Returns what happened (a panic fails the case).
fn check_one(text: &str) -> Result<Verdict, TestCaseError> {
    let path = Path::new(FILE_NAME);
    match parse_scene(path, text) {
        Ok(scene) => {
            let dir = scene.output_dir(None);
            prop_assert!(!dir.as_os_str().is_empty(), "empty output dir");
            let _ = scene.output_dir(Some(Path::new("elsewhere")));
            let _ = scene.kind().name();
            let _ = scene.output.author_name();
            match &scene.body {
                SceneBody::Md(md) => {
                    let _ = md.sampling_grid();
                    let _ = md.dim.box_side(md.n_particles, md.packing_fraction, 1.0);
                }
                SceneBody::Dsmc(dsmc) => {
                    let _ = dsmc.sampling_grid();
                    let step = dsmc.scheme_time_step();
                    prop_assert!(
                        step.is_none_or(|s| s > 0.0 && s <= 1.0),
                        "time step {step:?}"
                    );
                }
            }
            prop_assert_eq!(&scene.source_text, text);
            Ok(Verdict::Valid)
        }
        Err(err) => {
            let message = err.to_string();
            prop_assert!(
                message.contains(FILE_NAME),
                "the error does not name the file: {message}"
            );
            Ok(match err {
                ConfigError::Invalid { violations, .. } => {
                    prop_assert!(!violations.is_empty());
                    for v in &violations {
                        prop_assert!(!v.key.is_empty() && !v.allowed.is_empty(), "{v:?}");
                    }
                    Verdict::Invalid
                }
                ConfigError::Parse {
                    ref key,
                    ref message,
                    ..
                } => {
                    let reason = message.split(" (line ").next().unwrap_or("");
                    prop_assert!(
                        !key.is_empty() && !reason.trim().is_empty(),
                        "a parse error without a key or a reason: {message:?}"
                    );
                    Verdict::Parse
                }
                ConfigError::Read { .. } | ConfigError::TooLarge { .. } => Verdict::Read,
            })
        }
    }
}

fn env_number<T: std::str::FromStr>(name: &str) -> Option<T> {
    let text = std::env::var(name).ok()?;
    Some(
        text.trim()
            .parse()
            .unwrap_or_else(|_| panic!("{name}={text:?} is not a valid number")),
    )
}

#[test]
fn the_config_loader_never_panics_on_mutated_configs() {
    let cases: u32 = env_number("HAFF_FUZZ_CASES").unwrap_or(DEFAULT_CASES);
    let seed: u64 = env_number("HAFF_FUZZ_SEED").unwrap_or(DEFAULT_SEED);
    let corpus = corpus();
    let values = extreme_values();
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 4096,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &seed_bytes),
    );
    let counts = [Cell::new(0u32), Cell::new(0), Cell::new(0), Cell::new(0)];
    let started = std::time::Instant::now();
    let strategy = (any::<Index>(), prop::collection::vec(mutation(), 1..4));
    let result = runner.run(&strategy, |(file, mutations)| {
        let mut text = corpus[file.index(corpus.len())].clone();
        for m in &mutations {
            apply(&mut text, m, &corpus, &values);
        }
        let text = String::from_utf8_lossy(&text);
        let verdict = check_one(&text)?;
        let slot = &counts[verdict as usize];
        slot.set(slot.get() + 1);
        Ok(())
    });
    if let Err(e) = result {
        panic!("the config loader failed on a mutated config (seed {seed}): {e}");
    }
    let [valid, invalid, parse, read] = counts.map(|c| c.get());
    eprintln!(
        "config fuzz: {cases} cases (seed {seed}) in {:.1} s: {valid} valid, {invalid} invalid \
         values, {parse} parse errors, {read} read errors",
        started.elapsed().as_secs_f64()
    );
    // The mutations must reach past the TOML parser into validation and the accessors, or the
    // test would only fuzz the parser.
    let total = f64::from(valid + invalid + parse + read);
    assert!(
        f64::from(valid) >= 0.02 * total,
        "too few valid scenes: {valid} of {total}"
    );
    assert!(
        f64::from(invalid) >= 0.05 * total,
        "too few scenes reach validation: {invalid} of {total}"
    );
}

/// Every file of the corpus itself, unmutated: the fixtures behave as their folder says.
#[test]
fn the_corpus_files_parse_or_fail_cleanly() {
    for text in corpus() {
        let text = String::from_utf8_lossy(&text);
        check_one(&text).unwrap_or_else(|e| panic!("{e}:\n{text}"));
    }
}

#[test]
fn number_spans_find_signed_and_exponent_numbers() {
    let text = b"a = -1.5e-3\nb2 = [7, +8]\nx_9 = 0x1f";
    let spans: Vec<&[u8]> = number_spans(text)
        .into_iter()
        .map(|(a, b)| &text[a..b])
        .collect();
    assert_eq!(
        spans,
        vec![&b"-1.5e-3"[..], &b"7"[..], &b"+8"[..], &b"0"[..]]
    );
}
