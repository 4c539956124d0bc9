//! The repository stands on its own: the code cites its design document,
//! `docs/design.md`, by section, and every section it cites exists (a renumbering that
//! forgets a citation fails here); nothing points outside the repository.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// What the code and docs of the repository are made of.
const SCANNED: [&str; 10] = [
    "src",
    "tests",
    "benches",
    "examples",
    "studies",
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

// ---- Imports run one way (docs/design.md §10) ---------------------------------------

/// The rooms of §10's table from the ground floor up: each row's first cell names one
/// or more `src/` paths (`src/geometry.rs` is room `geometry`, `src/scene/` is `scene`),
/// which share the row's rank.
fn room_ranks(design: &str) -> BTreeMap<String, usize> {
    let start = design.find("\n## 10.").expect("§10 exists");
    let section = &design[start + 1..];
    let end = section[1..].find("\n## ").map_or(section.len(), |e| e + 1);
    let mut ranks = BTreeMap::new();
    for line in section[..end].lines() {
        let Some(cell) = line
            .strip_prefix("| `src/")
            .map(|_| line.split('|').nth(1).unwrap_or(""))
        else {
            continue;
        };
        let rank = ranks.values().max().map_or(0, |r| r + 1);
        for (k, part) in cell.split('`').enumerate() {
            if k % 2 == 1 {
                let name = part
                    .strip_prefix("src/")
                    .unwrap_or(part)
                    .trim_end_matches('/')
                    .trim_end_matches(".rs");
                ranks.insert(name.to_string(), rank);
            }
        }
    }
    ranks
}

/// The character at `i`, or NUL past the end.
fn at(c: &[char], i: usize) -> char {
    c.get(i).copied().unwrap_or('\0')
}

/// `code` with comments removed and the contents of string and character literals
/// emptied, so that what remains is only what the compiler reads as paths.
fn code_only(code: &str) -> String {
    let c: Vec<char> = code.chars().collect();
    let mut out = String::with_capacity(code.len());
    let mut i = 0;
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    while i < c.len() {
        if c[i] == '/' && at(&c, i + 1) == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if c[i] == '/' && at(&c, i + 1) == '*' {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && at(&c, i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && at(&c, i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && (at(&c, i + 1) == '"' || at(&c, i + 1) == '#')
            && !(i > 0 && ident(c[i - 1]))
        {
            let mut hashes = 0;
            while at(&c, i + 1 + hashes) == '#' {
                hashes += 1;
            }
            if at(&c, i + 1 + hashes) != '"' {
                out.push(c[i]);
                i += 1;
                continue;
            }
            i += 2 + hashes;
            let close: String = std::iter::once('"')
                .chain("#".repeat(hashes).chars())
                .collect();
            while i < c.len() && !c[i..].iter().collect::<String>().starts_with(&close) {
                i += 1;
            }
            i += close.len();
            out.push_str("\"\"");
        } else if c[i] == '"' {
            i += 1;
            while i < c.len() && c[i] != '"' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if c[i] == '\'' && (at(&c, i + 1) == '\\' || at(&c, i + 2) == '\'') {
            // A character literal ('x', '\n', '\u{7f}'), not a lifetime.
            i += 1;
            while i < c.len() && c[i] != '\'' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("' '");
        } else {
            if c[i] == '\n' || !c[i].is_whitespace() || !out.ends_with(' ') {
                out.push(c[i]);
            }
            i += 1;
        }
    }
    out
}

/// Every path that starts with `crate::` or `super::` in `code` (a `use` tree's groups
/// flattened: `use crate::{a::B, c}` gives `crate::a::B` and `crate::c`).
fn crate_paths(code: &str) -> Vec<Vec<String>> {
    let tokens: Vec<String> = {
        let mut t = Vec::new();
        let mut word = String::new();
        let chars: Vec<char> = code.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let ch = chars[i];
            if ch.is_alphanumeric() || ch == '_' {
                word.push(ch);
            } else {
                if !word.is_empty() {
                    t.push(std::mem::take(&mut word));
                }
                if ch == ':' && chars.get(i + 1) == Some(&':') {
                    t.push("::".into());
                    i += 1;
                } else if !ch.is_whitespace() {
                    t.push(ch.to_string());
                }
            }
            i += 1;
        }
        if !word.is_empty() {
            t.push(word);
        }
        t
    };
    // A use tree at `tokens[i..]` under `prefix`: its paths, and where it ends.
    fn tree(t: &[String], mut i: usize, prefix: &[String], out: &mut Vec<Vec<String>>) -> usize {
        let mut path = prefix.to_vec();
        loop {
            match t.get(i).map(String::as_str) {
                Some("{") => {
                    i += 1;
                    while t.get(i).is_some_and(|s| s != "}") {
                        i = tree(t, i, &path, out);
                        if t.get(i).is_some_and(|s| s == ",") {
                            i += 1;
                        }
                    }
                    return i + 1;
                }
                Some(w) if w.chars().all(|c| c.is_alphanumeric() || c == '_') => {
                    path.push(w.to_string());
                    i += 1;
                    if t.get(i).is_some_and(|s| s == "::") {
                        i += 1;
                        continue;
                    }
                    break;
                }
                _ => break,
            }
        }
        if t.get(i).is_some_and(|s| s == "as") {
            i += 2;
        }
        out.push(path);
        i
    }
    let mut out = Vec::new();
    let mut i = 0;
    while i < tokens.len() {
        let starts = (tokens[i] == "crate" || tokens[i] == "super")
            && tokens.get(i + 1).is_some_and(|s| s == "::")
            && !(i > 0 && tokens[i - 1] == "::");
        if starts {
            i = tree(&tokens, i, &[], &mut out);
        } else {
            i += 1;
        }
    }
    out
}

/// The code files of `src/` (tests left out: `tests.rs`, `*_tests.rs`, `tests/`
/// folders, and inline `#[cfg(test)] mod` blocks), each with its module path
/// (`src/scene/vs2/convert.rs` is `scene::vs2::convert`) and its code.
fn src_modules() -> Vec<(String, Vec<String>, String)> {
    let mut out = Vec::new();
    for (path, text) in files() {
        let Some(rel) = path
            .strip_prefix("src/")
            .and_then(|p| p.strip_suffix(".rs"))
        else {
            continue;
        };
        let parts: Vec<&str> = rel.split('/').collect();
        let last = parts[parts.len() - 1];
        if parts.contains(&"tests") || last.ends_with("_tests") {
            continue;
        }
        let mut module: Vec<String> = parts.iter().map(|s| s.to_string()).collect();
        if last == "mod" || (parts.len() == 1 && (last == "lib" || last == "main")) {
            module.pop();
        }
        let mut code = code_only(&text);
        // Inline test modules: cut each `#[cfg(test)] mod NAME { ... }` block.
        while let Some(at) = code
            .find("#[cfg(test)]\nmod ")
            .or_else(|| code.find("#[cfg(test)] mod "))
        {
            let Some(open) = code[at..].find(['{', ';']).map(|k| at + k) else {
                break;
            };
            if code.as_bytes()[open] == b';' {
                code.replace_range(at..open + 1, "");
                continue;
            }
            let mut depth = 0usize;
            let mut end = code.len();
            for (k, ch) in code[open..].char_indices() {
                match ch {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            end = open + k + 1;
                            break;
                        }
                    }
                    _ => {}
                }
            }
            code.replace_range(at..end, "");
        }
        out.push((path, module, code));
    }
    out
}

/// The file that defines module `module` (`[]` is `src/lib.rs`), if there is one.
fn module_file(module: &[String]) -> Option<String> {
    if module.is_empty() {
        return Some("src/lib.rs".into());
    }
    let base = format!("src/{}", module.join("/"));
    [format!("{base}.rs"), format!("{base}/mod.rs")]
        .into_iter()
        .find(|p| Path::new(ROOT).join(p).is_file())
}

/// Every arrow `file -> file` and `room -> room` that a `crate::` or `super::` path of
/// `src/` draws. A path's target file is the deepest module file it names; its room is
/// the first module under the crate root, or `lib` for a name the root re-exports.
#[allow(clippy::type_complexity)]
fn import_arrows() -> (
    BTreeSet<(String, String)>,
    BTreeMap<(String, String), String>,
) {
    let mut files = BTreeSet::new();
    let mut rooms = BTreeMap::new();
    for (path, module, code) in src_modules() {
        let room = module.first().cloned().unwrap_or_else(|| {
            Path::new(&path)
                .file_stem()
                .unwrap()
                .to_string_lossy()
                .into()
        });
        for p in crate_paths(&code) {
            let mut abs: Vec<String> = Vec::new();
            let mut rest = p.as_slice();
            if rest[0] == "super" {
                abs = module.clone();
                while rest.first().is_some_and(|s| s == "super") {
                    abs.pop();
                    rest = &rest[1..];
                }
            } else {
                rest = &rest[1..];
            }
            abs.extend(rest.iter().cloned());
            let mut target = "src/lib.rs".to_string();
            for k in 1..=abs.len() {
                match module_file(&abs[..k]) {
                    Some(f) => target = f,
                    None => break,
                }
            }
            if target != path {
                files.insert((path.clone(), target.clone()));
            }
            let to = if target == "src/lib.rs" {
                "lib".to_string()
            } else {
                abs[0].clone()
            };
            if to != room {
                rooms
                    .entry((room.clone(), to))
                    .or_insert_with(|| format!("{path}: {}", p.join("::")));
            }
        }
    }
    (files, rooms)
}

/// A circle of `arrows`, if they hold one.
fn find_circle(arrows: &BTreeSet<(String, String)>) -> Option<Vec<String>> {
    let mut next: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (a, b) in arrows {
        next.entry(a).or_default().push(b);
    }
    // 0 unseen, 1 on the current path, 2 done.
    fn visit<'a>(
        n: &'a str,
        next: &BTreeMap<&'a str, Vec<&'a str>>,
        state: &mut BTreeMap<&'a str, u8>,
        path: &mut Vec<&'a str>,
    ) -> Option<Vec<String>> {
        state.insert(n, 1);
        path.push(n);
        for &m in next.get(n).into_iter().flatten() {
            match state.get(m).copied().unwrap_or(0) {
                1 => {
                    let from = path.iter().position(|&p| p == m).unwrap();
                    return Some(path[from..].iter().map(|s| s.to_string()).collect());
                }
                0 => {
                    if let Some(c) = visit(m, next, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n, 2);
        None
    }
    let mut state = BTreeMap::new();
    let nodes: Vec<&str> = next.keys().copied().collect();
    for n in nodes {
        if state.get(n).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, &next, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn imports_run_one_way_in_the_order_of_where_is_what() {
    let design = std::fs::read_to_string(Path::new(ROOT).join("docs/design.md")).unwrap();
    let ranks = room_ranks(&design);
    let (files, rooms) = import_arrows();
    assert!(files.len() > 100, "too few arrows read: {}", files.len());
    let mut unplaced = BTreeSet::new();
    let mut back = Vec::new();
    for ((from, to), at) in &rooms {
        match (ranks.get(from), ranks.get(to)) {
            (Some(a), Some(b)) if b > a => back.push(format!("{from} -> {to} ({at})")),
            (Some(_), Some(_)) => {}
            _ => {
                unplaced.insert(if ranks.contains_key(from) { to } else { from });
            }
        }
    }
    assert!(
        unplaced.is_empty(),
        "rooms of src/ missing from the table of docs/design.md §10: {unplaced:?}"
    );
    assert!(
        back.len() <= 2,
        "imports running back up the order of docs/design.md §10: {back:#?}"
    );
    // The measure, for `cargo test design_doc -- --nocapture`.
    println!(
        "{} arrows between files, {} between rooms, {} back up: {back:?}",
        files.len(),
        rooms.len(),
        back.len()
    );
    let room_arrows: BTreeSet<(String, String)> = rooms.keys().cloned().collect();
    assert_eq!(find_circle(&room_arrows), None, "a circle of rooms");
    assert_eq!(find_circle(&files), None, "a circle of files");
}

#[test]
fn the_import_reader_sees_groups_super_and_comments() {
    let code = code_only(
        "use crate::{bake::table::{NO_ROW, TAU_BAR}, cache};\n\
         // use crate::query;\n\
         let s = \"crate::figures\"; let c = '{';\n\
         fn f<'a>(x: &'a str) { super::super::pieces::candidate_pairs(x) }",
    );
    let paths: Vec<String> = crate_paths(&code).iter().map(|p| p.join("::")).collect();
    assert_eq!(
        paths,
        [
            "crate::bake::table::NO_ROW",
            "crate::bake::table::TAU_BAR",
            "crate::cache",
            "super::super::pieces::candidate_pairs"
        ]
    );
    let mut arrows = BTreeSet::new();
    arrows.insert(("a".to_string(), "b".to_string()));
    assert_eq!(find_circle(&arrows), None);
    arrows.insert(("b".to_string(), "a".to_string()));
    assert_eq!(
        find_circle(&arrows),
        Some(vec!["a".to_string(), "b".to_string()])
    );
}

/// `text` names a tracker's issue by number (the word, a space, a digit), or a tracker's closing write-up by its usual two-word name.
fn tracker_reference(line: &str) -> bool {
    let lower = line.to_lowercase();
    let by_number = lower.match_indices(concat!("iss", "ue ")).any(|(i, m)| {
        lower[i + m.len()..]
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_digit())
    });
    let the_report = lower
        .match_indices(concat!("the rep", "ort"))
        .any(|(i, m)| !lower[i + m.len()..].starts_with(|c: char| c.is_alphabetic()));
    by_number || the_report
}

#[test]
fn code_names_design_sections_not_tracker_issues() {
    // The repository stands alone: a comment cites docs/design.md's section, never an
    // issue of a tracker a reader of a clone cannot see.
    let code = [
        "src/",
        "examples/",
        "studies/",
        "benches/",
        "scripts/",
        "formats/",
        "tests/",
        "docs/",
    ];
    let mut found = Vec::new();
    for (path, text) in files() {
        if !code.iter().any(|c| path.starts_with(c)) && path != "README.md" {
            continue;
        }
        for (i, line) in text.lines().enumerate() {
            if tracker_reference(line) {
                found.push(format!("{path}:{}: {}", i + 1, line.trim()));
            }
        }
    }
    assert!(found.is_empty(), "tracker references: {found:#?}");
    assert!(tracker_reference(concat!("(iss", "ue 13)")));
    assert!(tracker_reference(concat!("Iss", "ue 16, item 3")));
    assert!(!tracker_reference("an issue of rounding"));
    assert!(!tracker_reference("with the reported error estimate"));
}
