//! Every equation citation in the repository resolves in `docs/physics.md`.
//!
//! Scans `crates/`, `scripts/`, `tests/`, `configs/`, `docs/` and `README.md` (every UTF-8 text
//! file; binary files such as the PNG figures are skipped) for
//!
//! - equation citations: `E` followed by one space and a number or `A` and a number, e.g.
//!   `(E 36)`, `(E 9, E 14)`, `(E A5 with B = v f_M, E A3)`, ranges `(E 41)-(E 44)`,
//!   `(E 41–42)`, `(E 36-40)` (every equation of a range must resolve). Not citations: `E`
//!   inside a word (`IEEE 754`), without the space (the Python variables `E4`, `E6`), or after
//!   a word ending in a full stop (the journal `Phys. Rev. E 54`);
//! - section references `physics.md, SECTION` (the section optionally quoted): SECTION must begin
//!   with a heading of `docs/physics.md`, or with a heading's text before its equation range
//!   (`Reduced variables` for `Reduced variables (E 35)–(E 40)`), followed by a non-word character;
//!
//! and fails, naming `file:line`, when an equation has no tag `**(E n)**` in `docs/physics.md`
//! or a section has no heading. It also checks that `docs/physics.md` exists, that each tag is
//! defined once, that no file refers to `shared/physics.md` (a document outside the repository)
//! and that files outside `docs/` name the document by its path `docs/physics.md`. The scanner
//! is tested on planted strings, good and bad, so that the test can fail.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// An equation label: `Some('A')` for the appendix, and its number.
type Label = (bool, u32);

fn label_text((appendix, n): Label) -> String {
    if appendix {
        format!("(E A{n})")
    } else {
        format!("(E {n})")
    }
}

/// What a text cites.
#[derive(Debug, Default, PartialEq)]
struct Found {
    /// (line, equation)
    equations: Vec<(usize, Label)>,
    /// (line, the text after `physics.md, `)
    sections: Vec<(usize, String)>,
    /// (line, what is wrong) found while scanning (bad path, bad range).
    problems: Vec<(usize, String)>,
}

fn is_word(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Reads `A?\d+` at the start of `s`: the label and the bytes consumed.
fn read_label(s: &str) -> Option<(Label, usize)> {
    let (appendix, rest, offset) = match s.strip_prefix('A') {
        Some(rest) => (true, rest, 1),
        None => (false, s, 0),
    };
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    if digits.is_empty() {
        return None;
    }
    let end = offset + digits.len();
    // A label ends at a non-word character (`E 36)`, `E 31:`, `E 41–42`), not inside a word.
    if s[end..].chars().next().is_some_and(is_word) {
        return None;
    }
    Some(((appendix, digits.parse().ok()?), end))
}

/// The comment leaders a wrapped reference may continue after.
fn strip_comment_leader(line: &str) -> &str {
    let mut s = line.trim_start();
    for leader in ["///", "//!", "//", "#", "*"] {
        if let Some(rest) = s.strip_prefix(leader) {
            s = rest.trim_start();
            break;
        }
    }
    s
}

/// Scans one file's text. `in_docs`: the file is under `docs/`, where the relative name
/// `physics.md` is the right link.
fn scan(text: &str, in_docs: bool) -> Found {
    let mut found = Found::default();
    let lines: Vec<&str> = text.lines().collect();
    for (index, line) in lines.iter().enumerate() {
        let number = index + 1;
        scan_equations(line, number, &mut found);
        // Where the document is named.
        let bytes = line.as_bytes();
        let mut from = 0;
        while let Some(pos) = line[from..].find("physics.md") {
            let at = from + pos;
            from = at + "physics.md".len();
            let before = &line[..at];
            if before.ends_with("shared/") {
                found.problems.push((
                    number,
                    "refers to shared/physics.md, which is not in the repository: cite docs/physics.md"
                        .into(),
                ));
            } else if !(in_docs
                || before.ends_with("docs/")
                // A Markdown link whose target is the path: `[physics.md](docs/physics.md)`.
                || (before.ends_with('[') && line[from..].starts_with("](docs/physics.md)")))
            {
                found.problems.push((
                    number,
                    "names physics.md without its path: write docs/physics.md".into(),
                ));
            }
            if bytes.get(from) == Some(&b',') {
                // A section name may wrap onto the next line of the comment or paragraph.
                let next = lines.get(index + 1).map_or("", |l| strip_comment_leader(l));
                let joined = format!("{} {next}", line[from + 1..].trim());
                let rest = joined
                    .trim_start()
                    .trim_start_matches(['"', '`', '\'', '*']);
                let is_equation = rest.starts_with("E ") || rest.starts_with("(E ");
                if !is_equation && !rest.is_empty() {
                    found.sections.push((number, rest.to_string()));
                }
            }
        }
    }
    found
}

fn scan_equations(line: &str, number: usize, found: &mut Found) {
    let chars: Vec<(usize, char)> = line.char_indices().collect();
    let mut previous_label: Option<(Label, usize)> = None;
    for (k, &(at, c)) in chars.iter().enumerate() {
        if c != 'E' || !line[at + 1..].starts_with(' ') {
            continue;
        }
        // Not inside a word (IEEE 754), not after an abbreviation (Phys. Rev. E 54).
        if k > 0 && (is_word(chars[k - 1].1) || chars[k - 1].1 == '.') {
            continue;
        }
        let before = line[..at].trim_end();
        if before
            .split_whitespace()
            .last()
            .is_some_and(|w| w.ends_with('.'))
        {
            continue;
        }
        let Some((label, used)) = read_label(&line[at + 2..]) else {
            continue;
        };
        let end = at + 2 + used;
        // `(E n)-(E m)`: a range written with two citations.
        if let Some((start, start_end)) = previous_label {
            let between = &line[start_end..at];
            if matches!(between, ")-(" | ")–(" | ") - (" | ") – (") {
                // The first end was recorded as a citation of its own already.
                push_range(start, label, false, number, found);
                previous_label = Some((label, end));
                continue;
            }
        }
        // `E n–m` / `E n-m`: a range in one citation.
        let rest = &line[end..];
        let dash = rest
            .strip_prefix('–')
            .or_else(|| rest.strip_prefix('-'))
            .map(|r| r.strip_prefix("E ").unwrap_or(r));
        if let Some((last, _)) = dash.and_then(read_label) {
            push_range(label, last, true, number, found);
        } else {
            found.equations.push((number, label));
        }
        previous_label = Some((label, end));
    }
}

/// Records the equations `first..=last` (`with_first`: including `first`).
fn push_range(first: Label, last: Label, with_first: bool, number: usize, found: &mut Found) {
    if first.0 != last.0 || last.1 <= first.1 {
        found.problems.push((
            number,
            format!(
                "range {}-{} is not a range of equations",
                label_text(first),
                label_text(last)
            ),
        ));
        return;
    }
    let from = if with_first { first.1 } else { first.1 + 1 };
    for n in from..=last.1 {
        found.equations.push((number, (first.0, n)));
    }
}

/// The tags and heading names of the physics document.
struct Physics {
    tags: BTreeMap<Label, usize>,
    headings: Vec<String>,
}

fn read_physics(text: &str) -> Physics {
    let mut tags = BTreeMap::new();
    let mut headings = Vec::new();
    for line in text.lines() {
        let mut rest = line;
        while let Some(pos) = rest.find("**(E ") {
            rest = &rest[pos + 5..];
            if let Some((label, used)) = read_label(rest) {
                if rest[used..].starts_with(")**") {
                    *tags.entry(label).or_insert(0) += 1;
                }
            }
        }
        if line.starts_with('#') {
            let heading = line.trim_start_matches('#').trim().to_string();
            if let Some(pos) = heading.find(" (E ") {
                headings.push(heading[..pos].to_string());
            }
            headings.push(heading);
        }
    }
    Physics { tags, headings }
}

/// The unresolved citations of one scanned file, as `label:line: message`.
fn check(label: &str, found: &Found, physics: &Physics) -> Vec<String> {
    let mut errors = Vec::new();
    for (line, problem) in &found.problems {
        errors.push(format!("{label}:{line}: {problem}"));
    }
    for &(line, equation) in &found.equations {
        if !physics.tags.contains_key(&equation) {
            errors.push(format!(
                "{label}:{line}: cites {} but docs/physics.md has no tag **{}**",
                label_text(equation),
                label_text(equation)
            ));
        }
    }
    for (line, section) in &found.sections {
        let resolves = physics.headings.iter().any(|h| {
            section
                .strip_prefix(h.as_str())
                .is_some_and(|rest| !rest.starts_with(is_word))
        });
        if !resolves {
            errors.push(format!(
                "{label}:{line}: refers to section \"{section}\" of docs/physics.md, which has no such heading"
            ));
        }
    }
    errors
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn collect_files(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_file() {
        out.push(path.to_path_buf());
        return;
    }
    let Ok(entries) = std::fs::read_dir(path) else {
        return;
    };
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for entry in entries {
        let name = entry.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with('.') || name == "target" || name == "__pycache__" {
            continue;
        }
        collect_files(&entry, out);
    }
}

#[test]
fn every_citation_resolves_in_docs_physics_md() {
    let root = repo_root();
    let physics_path = root.join("docs/physics.md");
    let physics_text = std::fs::read_to_string(&physics_path).unwrap_or_else(|e| {
        panic!(
            "docs/physics.md must exist ({}): {e}",
            physics_path.display()
        )
    });
    let physics = read_physics(&physics_text);
    let mut errors = Vec::new();
    for (tag, count) in &physics.tags {
        if *count != 1 {
            errors.push(format!(
                "docs/physics.md: tag **{}** defined {count} times (once expected)",
                label_text(*tag)
            ));
        }
    }
    // Every equation of the paper (46 in the text, A1-A9 in the appendix) is stated.
    for label in (1..=46)
        .map(|n| (false, n))
        .chain((1..=9).map(|n| (true, n)))
    {
        if !physics.tags.contains_key(&label) {
            errors.push(format!("docs/physics.md: no tag **{}**", label_text(label)));
        }
    }
    let mut files = Vec::new();
    for top in ["crates", "scripts", "tests", "configs", "docs", "README.md"] {
        collect_files(&root.join(top), &mut files);
    }
    let mut scanned = 0;
    let mut cited = BTreeSet::new();
    let mut sections = 0;
    for file in &files {
        let Ok(bytes) = std::fs::read(file) else {
            continue;
        };
        // Binary files (figures) are not text: skipped.
        let Ok(text) = String::from_utf8(bytes) else {
            continue;
        };
        let relative = file.strip_prefix(&root).unwrap_or(file);
        // This file plants bad citations in its own unit tests.
        if relative == Path::new("tests/doc_citations.rs") {
            continue;
        }
        let label = relative.display().to_string();
        let found = scan(&text, relative.starts_with("docs"));
        cited.extend(found.equations.iter().map(|&(_, e)| e));
        sections += found.sections.len();
        errors.extend(check(&label, &found, &physics));
        scanned += 1;
    }
    eprintln!(
        "{scanned} text files, {} distinct equations cited, {sections} section references",
        cited.len()
    );
    assert!(
        errors.is_empty(),
        "{} unresolved citation(s):\n{}",
        errors.len(),
        errors.join("\n")
    );
    // The scan did see the tree: the code cites dozens of distinct equations and several
    // sections (a broken walk would pass vacuously).
    assert!(scanned > 100, "only {scanned} text files scanned");
    assert!(
        cited.len() >= 30,
        "only {} distinct equations cited",
        cited.len()
    );
    assert!(sections >= 3, "only {sections} section references found");
}

/// The scanner finds the forms the code uses and nothing else.
#[test]
fn scanner_reads_citation_forms_and_ignores_false_matches() {
    let text = "\
/// nu0 (E 35), both (E 9, E 14), ranges (E 41)-(E 44) and (E 41–42), (E A5 with B = v f_M, E A3)
    // print(f\"(E 31: {th:.4})\"), zeta* E 14)
Phys. Rev. E 54, 3664 (1996); IEEE 754; sp.solve([lin(E4), lin(E6)]); `E4` with a3 = 0
/// (docs/physics.md, Notation) and (docs/physics.md,
/// Kurtosis check of (E 11)); docs/physics.md, \"Theory values\": the table
";
    let found = scan(text, false);
    let equations: Vec<(usize, Label)> = found.equations.clone();
    let expected: Vec<(usize, Label)> = vec![
        (1, (false, 35)),
        (1, (false, 9)),
        (1, (false, 14)),
        (1, (false, 41)),
        (1, (false, 42)),
        (1, (false, 43)),
        (1, (false, 44)),
        (1, (false, 41)),
        (1, (false, 42)),
        (1, (true, 5)),
        (1, (true, 3)),
        (2, (false, 31)),
        (2, (false, 14)),
        (5, (false, 11)),
    ];
    assert_eq!(equations, expected);
    let sections: Vec<&str> = found.sections.iter().map(|(_, s)| s.as_str()).collect();
    assert_eq!(sections.len(), 3, "{sections:?}");
    assert!(sections[0].starts_with("Notation) and (docs/physics.md, Kurtosis"));
    assert!(sections[1].starts_with("Kurtosis check of (E 11)); docs/physics.md,"));
    assert!(sections[2].starts_with("Theory values\": the table"));
    // A section name wrapped in the middle is read across the line break.
    let wrapped = scan(
        "(docs/physics.md, Units of\n/// the code) and more\n",
        false,
    );
    assert_eq!(wrapped.sections[0].1, "Units of the code) and more");
    assert!(found.problems.is_empty(), "{:?}", found.problems);
}

/// Planted bad citations fail, each named by its line; good ones pass.
#[test]
fn planted_bad_citations_are_reported() {
    let physics = read_physics(
        "# Physics\n## Notation\n## Reduced variables (E 35)–(E 36)\n**(E 35)** nu0\n**(E 36)** tau\n**(E A6)** nu_D\n",
    );
    assert!(physics.headings.iter().any(|h| h == "Reduced variables"));
    let good = scan(
        "(E 35), (E 35)-(E 36), (E A6)\n(docs/physics.md, Notation)\ndocs/physics.md, Reduced variables, l\n\
         [physics.md](docs/physics.md)\n",
        false,
    );
    assert_eq!(check("good.rs", &good, &physics), Vec::<String>::new());

    let bad_text = "\
fine (E 35)
missing (E 99)
range past the end (E 35–37)
appendix (E A7)
section (docs/physics.md, Notation2)
section (docs/physics.md, Nowhere)
path physics.md, Notation
link [physics.md](elsewhere/docs/physics.md)
old shared/physics.md
";
    let errors = check("planted.rs", &scan(bad_text, false), &physics);
    let expected_lines = [
        "planted.rs:2: cites (E 99)",
        "planted.rs:3: cites (E 37)",
        "planted.rs:4: cites (E A7)",
        "planted.rs:5: refers to section \"Notation2)",
        "planted.rs:6: refers to section \"Nowhere)",
        "planted.rs:7: names physics.md without its path",
        "planted.rs:8: names physics.md without its path",
        "planted.rs:9: refers to shared/physics.md",
    ];
    for expected in expected_lines {
        assert!(
            errors.iter().any(|e| e.starts_with(expected)),
            "no error starting {expected:?} in {errors:#?}"
        );
    }
    assert_eq!(errors.len(), expected_lines.len(), "{errors:#?}");
    // Under docs/ the relative link `physics.md` is right, shared/physics.md still wrong.
    let in_docs = scan("see [physics](physics.md) and shared/physics.md\n", true);
    assert_eq!(in_docs.problems.len(), 1, "{:?}", in_docs.problems);
    // A duplicated tag is counted.
    let twice = read_physics("**(E 9)** a\n**(E 9)** b\n");
    assert_eq!(twice.tags.get(&(false, 9)), Some(&2));
}
