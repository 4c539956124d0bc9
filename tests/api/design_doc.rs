//! The repository stands on its own: the code cites its design document,
//! `docs/design.md`, by section, and every section it cites exists (a renumbering that
//! forgets a citation fails here); nothing points outside the repository.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// What the code and docs of the repository are made of.
const SCANNED: [&str; 9] = [
    "src",
    "tests",
    "benches",
    "examples",
    "formats",
    "scripts",
    "docs",
    "README.md",
    "Cargo.toml",
];

fn text_files(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_dir() {
        let mut entries: Vec<_> = std::fs::read_dir(path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .map(|e| e.expect("directory entry").path())
            .collect();
        entries.sort();
        for p in entries {
            text_files(&p, out);
        }
    } else {
        out.push(path.to_path_buf());
    }
}

fn files() -> Vec<(String, String)> {
    let mut paths = Vec::new();
    for s in SCANNED {
        let p = Path::new(ROOT).join(s);
        if p.exists() {
            text_files(&p, &mut paths);
        }
    }
    // Binary files (the golden cache) are skipped: they cite nothing.
    paths
        .into_iter()
        .filter_map(|p| {
            let text = String::from_utf8(std::fs::read(&p).expect("read")).ok()?;
            let rel = p
                .strip_prefix(ROOT)
                .expect("under the root")
                .to_string_lossy()
                .replace('\\', "/");
            Some((rel, text))
        })
        .collect()
}

/// Section numbers of the headings `## N. Title` and `### N.M Title`.
fn sections(design: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in design.lines() {
        let Some(rest) = line
            .strip_prefix("### ")
            .or_else(|| line.strip_prefix("## "))
        else {
            continue;
        };
        let number: String = rest
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == '.')
            .collect();
        let number = number.trim_end_matches('.');
        if !number.is_empty() {
            out.insert(number.to_string());
        }
    }
    out
}

/// The `§N` / `§N.M` numbers cited right after each `docs/design.md`, including lists
/// and ranges (`§4, §5`, `§4–§5`).
fn citations(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let key = "docs/design.md ";
    let mut from = 0;
    while let Some(at) = text[from..].find(key) {
        let mut rest = &text[from + at + key.len()..];
        while let Some(r) = rest.strip_prefix('§') {
            let number: String = r
                .chars()
                .take_while(|c| c.is_ascii_digit() || *c == '.')
                .collect();
            let number = number.trim_end_matches('.').to_string();
            rest = &r[number.len()..];
            // `§N` in prose about the citation style is not a citation.
            if number.is_empty() {
                break;
            }
            out.push(number);
            rest = rest
                .strip_prefix(", ")
                .or_else(|| rest.strip_prefix('–'))
                .unwrap_or("");
        }
        from += at + key.len();
    }
    out
}

#[test]
fn every_cited_section_of_the_design_document_exists() {
    let design = std::fs::read_to_string(Path::new(ROOT).join("docs/design.md"))
        .expect("docs/design.md is in the repository");
    let have = sections(&design);
    assert!(have.contains("0") && have.contains("5.1"), "{have:?}");
    let mut cited = 0;
    let mut broken = Vec::new();
    for (path, text) in files() {
        for n in citations(&text) {
            cited += 1;
            if !have.contains(&n) {
                broken.push(format!("{path}: §{n}"));
            }
        }
    }
    assert!(
        cited >= 20,
        "only {cited} citations found: is the scan broken?"
    );
    assert!(
        broken.is_empty(),
        "citations of sections that docs/design.md does not have: {broken:?} (sections: {have:?})"
    );
}

#[test]
fn nothing_points_outside_the_repository() {
    // Spelled in two halves so that this file does not match itself.
    let outside = [concat!("DESI", "GN.md"), concat!("../", "shared")];
    let mut found = Vec::new();
    for (path, text) in files() {
        for (i, line) in text.lines().enumerate() {
            if outside.iter().any(|o| line.contains(o)) {
                found.push(format!("{path}:{}: {}", i + 1, line.trim()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "references outside the repository: {found:#?}"
    );
}

#[test]
fn the_citation_parser_reads_lists_and_ranges() {
    let t = "see docs/design.md §3, §4 and docs/design.md §3–§5.1; docs/design.md §8.";
    assert_eq!(citations(t), ["3", "4", "3", "5.1", "8"]);
}
