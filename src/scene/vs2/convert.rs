//! A View2D file as the text of a version 2 scene (the mapping is in the module docs
//! of [`super`]), and the entry points that read, convert and write.

use super::bases::{split_bases, Pieces};
use super::error::ImportError;
use super::model::{Vs2, Vs2Surface};
use super::parse::parse_vs2;
use super::record::clamp_emissivity;
use crate::geometry::DVec2;
use crate::scene::{self, quote, LoadError, Location, Scene, MAX_FILE_BYTES, MAX_LINE_BYTES};
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;
use std::path::Path;

/// The names of the scene's surfaces: every radiating surface's, made unique, and the
/// names of the other pieces of split bases.
struct Names {
    /// Penumbra's name of each radiating surface, in order.
    surfaces: Vec<String>,
    /// For each radiating surface, the names of its pieces after the first.
    pieces: Vec<Vec<String>>,
}

/// Unique names: a repeat gets `@N` (its View2D number), with a note saying so; a
/// piece of a split base is `BASE~2`, `BASE~3`, ...
fn names(
    radiating: &[&Vs2Surface],
    pieces: &[Pieces],
    notes: &mut Vec<String>,
    file: &str,
) -> Result<Names, ImportError> {
    let mut taken = HashSet::new();
    let mut surfaces = Vec::with_capacity(radiating.len());
    for s in radiating {
        let name = if taken.contains(&s.name) {
            let renamed = format!("{}@{}", s.name, s.number);
            notes.push(format!(
                "surface {}: name '{}' repeats an earlier one: renamed '{renamed}'",
                s.number, s.name
            ));
            renamed
        } else {
            s.name.clone()
        };
        if !taken.insert(name.clone()) {
            return Err(ImportError::BadName {
                at: Location::new(file, s.line, 1),
                text: quote(&name),
                why: "a repeated name renamed with its surface number is still taken: rename a surface",
            });
        }
        surfaces.push(name);
    }
    let mut piece_names = Vec::new();
    for (k, p) in pieces.iter().enumerate() {
        let mut v = Vec::new();
        for j in 1..p.len() {
            let name = format!("{}~{}", surfaces[k], j + 1);
            if !taken.insert(name.clone()) {
                return Err(ImportError::BadName {
                    at: Location::new(file, radiating[k].line, 1),
                    text: quote(&name),
                    why: "the name for a piece of this split base is taken by another surface: rename it",
                });
            }
            v.push(name);
        }
        piece_names.push(v);
    }
    Ok(Names {
        surfaces,
        pieces: piece_names,
    })
}

/// The comments that open the scene text: where it comes from and how it maps.
fn header(s: &mut String, vs2: &Vs2, radiating: &[&Vs2Surface], pieces: &[Pieces]) {
    s.push_str(scene::write::VERSION_LINE);
    s.push('\n');
    s.push_str("# Converted from a View2D (.vs2) file by `penumbra import`.\n");
    if !vs2.title.is_empty() {
        // Control characters escaped (a comment may not hold a CR), cut to stay far
        // below the scene format's line cap.
        let title: String = vs2
            .title
            .chars()
            .flat_map(|c| {
                let esc: Vec<char> = if c.is_control() {
                    c.escape_unicode().collect()
                } else {
                    vec![c]
                };
                esc
            })
            .take(200)
            .collect();
        let _ = writeln!(s, "# title: {title}");
    }
    let n_rad = radiating.len();
    let _ = writeln!(
        s,
        "# {} vertices; {n_rad} radiating surfaces (S), {} obstructions (O); encl = {}.",
        vs2.vertices.len(),
        vs2.surfaces.len() - n_rad,
        u8::from(vs2.enclosure)
    );
    s.push_str(
        "# S records are surfaces (name=, emissivity= clamped to [0.001, 0.999] as View2D does,\n",
    );
    s.push_str(
        "# combine= for cmb); O records are opaque occluders; each line ends with its record.\n",
    );
    if pieces.iter().any(|p| p.len() > 1) || radiating.iter().any(|r| r.base != 0) {
        s.push_str(
            "# A base with subsurfaces (bas) is split around them: its other pieces are named\n",
        );
        s.push_str("# BASE~2, BASE~3, ... and combined into it, so its view factors exclude the subsurfaces.\n");
    }
    if radiating.iter().any(|r| r.obs != 0) {
        s.push_str("# obs is not needed: every penumbra surface occludes the others.\n");
    }
}

/// The `O` records dropped, by number, with a note for each. An O record on exactly
/// the segment of an S record (View2D's way of giving a surface's obstruction, `obs`)
/// is dropped: the surface already occludes, and an occluder lying on a surface changes
/// nothing (formats/scene.md, S-ONSURFACE), so the scene is simpler without it.
fn dropped_obstructions(
    vs2: &Vs2,
    radiating: &[&Vs2Surface],
    notes: &mut Vec<String>,
) -> HashSet<usize> {
    let key = |a: DVec2, b: DVec2| {
        let (p, q) = (
            (a.x.to_bits(), a.y.to_bits()),
            (b.x.to_bits(), b.y.to_bits()),
        );
        if p <= q {
            (p, q)
        } else {
            (q, p)
        }
    };
    let mut on_surface = HashMap::new();
    for r in radiating {
        on_surface.entry(key(r.v1, r.v2)).or_insert(r.number);
    }
    let mut dropped = HashSet::new();
    for o in vs2.surfaces.iter().filter(|s| s.obstruction) {
        if let Some(n) = on_surface.get(&key(o.v1, o.v2)) {
            notes.push(format!(
                "O {} dropped: it is the segment of S {n}, which occludes already",
                o.number
            ));
            dropped.insert(o.number);
        }
    }
    dropped
}

/// The shortest decimal that parses back to `x`.
fn number(x: f64) -> String {
    format!("{x:?}")
}

/// The lines of radiating surface `k` (one per piece).
fn surface_lines(
    s: &mut String,
    k: usize,
    r: &Vs2Surface,
    pieces: &Pieces,
    names: &Names,
    file: &str,
) -> Result<(), ImportError> {
    let e = clamp_emissivity(r.emissivity);
    // A surface combined into a base whose first piece keeps the base's name: the
    // name stays valid. Pieces combine into the base, or into its own target (no
    // chains).
    let combine = match r.combine {
        0 => None,
        c => match names.surfaces.get(c - 1) {
            Some(n) if c < r.number => Some(n.clone()),
            // Only a hand-made `Vs2` gets here: `parse_vs2` checked the reference.
            _ => {
                return Err(ImportError::BadReference {
                    at: Location::new(file, r.line, r.column),
                    field: "cmb",
                    n: c as i64,
                    why: "not an earlier S surface".into(),
                })
            }
        },
    };
    for (j, (a, b)) in pieces.iter().enumerate() {
        let name = if j == 0 {
            &names.surfaces[k]
        } else {
            &names.pieces[k][j - 1]
        };
        let _ = write!(
            s,
            "{} {} {} {} name={name} emissivity={}",
            number(a.x),
            number(a.y),
            number(b.x),
            number(b.y),
            number(e)
        );
        let target = if j == 0 {
            combine.clone()
        } else {
            Some(combine.clone().unwrap_or_else(|| names.surfaces[k].clone()))
        };
        if let Some(t) = target {
            let _ = write!(s, " combine={t}");
        }
        if pieces.len() > 1 {
            let _ = writeln!(
                s,
                "  # S {} (piece {} of {})",
                r.number,
                j + 1,
                pieces.len()
            );
        } else {
            let _ = writeln!(s, "  # S {}", r.number);
        }
    }
    Ok(())
}

/// The version 2 scene text of a View2D file (see the module docs for the mapping).
pub fn to_scene_text(vs2: &Vs2, file: &str) -> Result<String, ImportError> {
    let pieces = split_bases(vs2, file)?;
    let radiating: Vec<&Vs2Surface> = vs2.surfaces.iter().filter(|s| !s.obstruction).collect();
    let mut notes = Vec::new();
    let names = names(&radiating, &pieces, &mut notes, file)?;
    let mut s = String::new();
    header(&mut s, vs2, &radiating, &pieces);
    for r in &radiating {
        let c = clamp_emissivity(r.emissivity);
        if c != r.emissivity {
            notes.push(format!(
                "surface {}: emissivity {:?} clamped to {c:?}",
                r.number, r.emissivity
            ));
        }
    }
    if !vs2.end_of_data {
        notes.push("no `End of data` record: the file was read to its end, as View2D does".into());
    }
    let dropped = dropped_obstructions(vs2, &radiating, &mut notes);
    for n in &notes {
        let _ = writeln!(s, "# note: {n}");
    }
    if vs2.enclosure {
        s.push_str("enclosure=1\n");
    }
    for (k, r) in radiating.iter().enumerate() {
        surface_lines(&mut s, k, r, &pieces[k], &names, file)?;
    }
    for o in vs2
        .surfaces
        .iter()
        .filter(|s| s.obstruction && !dropped.contains(&s.number))
    {
        let _ = writeln!(
            s,
            "{} {} {} {}  # O {}",
            number(o.v1.x),
            number(o.v1.y),
            number(o.v2.x),
            number(o.v2.y),
            o.number
        );
    }
    Ok(s)
}

/// Convert View2D bytes to scene text, and check that the scene reader accepts it.
pub fn convert(bytes: &[u8], file: &str) -> Result<(String, Scene), ImportError> {
    let vs2 = parse_vs2(bytes, file)?;
    let text = to_scene_text(&vs2, file)?;
    let scene = scene::parse(text.as_bytes(), file)?;
    Ok((text, scene))
}

/// Read a whole input file (refusing directories and files beyond the scene cap).
pub(crate) fn read_input(path: &Path) -> Result<Vec<u8>, LoadError> {
    scene::lines::read_capped::<ImportError>(path, MAX_FILE_BYTES, MAX_LINE_BYTES, true)
}

/// Read a View2D file and convert it: the scene text and the scene it parses to.
pub fn convert_file(path: &Path) -> Result<(String, Scene), LoadError> {
    let bytes = read_input(path)?;
    Ok(convert(&bytes, &path.display().to_string())?)
}

/// `true` if the bytes look like a View2D file rather than a scene: the first word of
/// the first line that is neither blank nor a `#` comment starts with a letter, `!` or
/// `/`, and holds no `=` (a scene's directive line, `enclosure=1`, does).
pub fn looks_like_vs2(bytes: &[u8]) -> bool {
    let body = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    for line in body.split(|&b| b == b'\n') {
        let line = String::from_utf8_lossy(line);
        let Some(first) = line.split([' ', '\t', '\r']).find(|w| !w.is_empty()) else {
            continue;
        };
        if first.starts_with('#') {
            continue;
        }
        let c = first.chars().next().unwrap_or(' ');
        return (c.is_ascii_alphabetic() || c == '!' || c == '/') && !first.contains('=');
    }
    false
}
