//! `penumbra::scene::vs2` and `penumbra import`: View2D `.vs2` files as scenes. The inputs in
//! `scenes/vs2/` were written for these tests; the truths are View2D's record rules (from
//! its manual and reader), the file's own vertices, and closed forms (crossed strings).

use crate::support::cli;

use penumbra::scene::vs2::{self as import, convert, parse_vs2, ImportError};
use penumbra::scene::{parse, LineError, Scene};
use penumbra::{DVec2, Segment};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const F: &str = "in.vs2";

fn vs2_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/vs2")
        .join(name)
}

fn temp_dir(test: &str) -> PathBuf {
    cli::temp_dir("penumbra-import", test)
}

fn imported(name: &str) -> (String, Scene) {
    let bytes = std::fs::read(vs2_path(name)).unwrap();
    convert(&bytes, name).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The segment of the surface named `name`.
fn seg_of(scene: &Scene, name: &str) -> Segment {
    let f = scene
        .surfaces
        .iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no surface {name}"));
    scene.segments[f.segment].seg
}

fn index_of(scene: &Scene, name: &str) -> usize {
    scene.surfaces.iter().position(|f| f.name == name).unwrap()
}

/// Crossed strings between two segments that see each other unobstructed:
/// F(1→2) = (|a1 b2| + |b1 a2| − |a1 a2| − |b1 b2|) / (2 |S1|), with the strings paired
/// so that the "crossed" ones join opposite ends of the facing fronts.
fn crossed_strings(s1: &Segment, s2: &Segment) -> f64 {
    let d = |p: DVec2, q: DVec2| (p - q).length();
    let crossed = d(s1.a, s2.a) + d(s1.b, s2.b);
    let uncrossed = d(s1.a, s2.b) + d(s1.b, s2.a);
    (crossed - uncrossed) / (2.0 * s1.length())
}

// ---- conversion -------------------------------------------------------------------------

#[test]
fn box_enclosure_converts_to_surfaces_and_an_occluder() {
    let (text, s) = imported("box.vs2");
    assert!(text.starts_with("#penumbra-scene 2\n"), "{text}");
    assert!(s.enclosure);
    assert_eq!(s.segments.len(), 5);
    let names: Vec<&str> = s.surfaces.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["floor", "right", "ceiling", "left"]);
    // Emissivity e is reflectance 1 − e; View2D's clamp turns 1.0 into 0.999.
    let r: Vec<f64> = s.surfaces.iter().map(|f| f.reflectance).collect();
    assert_eq!(r, [1.0 - 0.9, 1.0 - 0.5, 1.0 - 0.8, 1.0 - 0.999]);
    assert!(text.contains("emissivity 1.0 clamped to 0.999"), "{text}");
    // The vertices, in the record's order (v1 → v2: front on the left, as in penumbra).
    assert_eq!(
        seg_of(&s, "floor"),
        Segment::from_coords(0.0, 0.0, 1.0, 0.0)
    );
    assert_eq!(seg_of(&s, "left"), Segment::from_coords(0.0, 1.0, 0.0, 0.0));
    // The O record is a plain opaque occluder, after the surfaces.
    assert_eq!(
        s.segments[4].seg,
        Segment::from_coords(0.25, 0.5, 0.75, 0.5)
    );
    assert_eq!(s.segments[4].t, 0.0);
    assert!(s.surfaces.iter().all(|f| f.segment < 4));
    // The title is kept as a comment; what follows `End of data` is not read.
    assert!(text.contains("# title: Unit box: four walls"), "{text}");
    assert!(!text.contains("ignored"), "{text}");
}

#[test]
fn room_subsurfaces_split_their_base_and_combined_surfaces_point_back() {
    let (text, s) = imported("room.vs2");
    let vs2 = parse_vs2(&std::fs::read(vs2_path("room.vs2")).unwrap(), F).unwrap();
    assert!(s.enclosure && vs2.enclosure);
    assert_eq!(vs2.surfaces.len(), 10);
    // The floor (0,0)-(4,0) has subsurfaces rug [1, 2] and grate [3, 3.5]: the base
    // keeps [0, 1], [2, 3] and [3.5, 4], its pieces combined into it.
    assert_eq!(
        seg_of(&s, "floor"),
        Segment::from_coords(0.0, 0.0, 1.0, 0.0)
    );
    assert_eq!(
        seg_of(&s, "floor~2"),
        Segment::from_coords(2.0, 0.0, 3.0, 0.0)
    );
    assert_eq!(
        seg_of(&s, "floor~3"),
        Segment::from_coords(3.5, 0.0, 4.0, 0.0)
    );
    let floor = index_of(&s, "floor");
    for piece in ["floor~2", "floor~3"] {
        assert_eq!(s.surfaces[index_of(&s, piece)].combine, Some(floor));
    }
    assert_eq!(s.surfaces[floor].combine, None);
    // Subsurfaces stay surfaces; cmb becomes combine= (the grate into the rug).
    assert_eq!(seg_of(&s, "rug"), Segment::from_coords(1.0, 0.0, 2.0, 0.0));
    assert_eq!(
        s.surfaces[index_of(&s, "grate")].combine,
        Some(index_of(&s, "rug"))
    );
    // `5.D-1` is a Fortran real.
    assert_eq!(s.surfaces[index_of(&s, "grate")].reflectance, 0.5);
    // The floor's pieces and subsurfaces tile the View2D floor exactly.
    let total: f64 = ["floor", "floor~2", "floor~3", "rug", "grate"]
        .iter()
        .map(|n| seg_of(&s, n).length())
        .sum();
    assert_eq!(total, 4.0);
    // A repeated name gets its surface number; it was combined into the first `right`.
    let r6 = index_of(&s, "right@6");
    assert_eq!(s.surfaces[r6].combine, Some(index_of(&s, "right")));
    assert!(text.contains("renamed 'right@6'"), "{text}");
    // Every S surface is a surface on its own vertices (bases on their pieces), every O
    // surface an occluder; nothing else is in the scene.
    assert_eq!(s.surfaces.len(), 8 + 2);
    assert_eq!(s.segments.len(), 8 + 2 + 2);
    for v in vs2.surfaces.iter().filter(|v| v.base == 0 && v.number != 1) {
        let want = Segment::new(v.v1, v.v2);
        let found = s.segments.iter().filter(|g| g.seg == want).count();
        assert_eq!(found, 1, "surface {} ({want:?})", v.number);
    }
    let surface_segments: Vec<usize> = s.surfaces.iter().map(|f| f.segment).collect();
    assert_eq!(surface_segments, (0..10).collect::<Vec<_>>());
}

#[test]
fn import_round_trips_through_scene_text() {
    for name in ["box.vs2", "room.vs2"] {
        let (text, a) = imported(name);
        // The canonical writer's text of the imported scene reads back the same.
        let b = parse(a.to_text().as_bytes(), "canonical").unwrap();
        assert_eq!(a.segments, b.segments, "{name}");
        assert_eq!(a.surfaces, b.surfaces, "{name}");
        assert_eq!(a.enclosure, b.enclosure, "{name}");
        // And the converter's own text is what the scene's hash is of.
        assert_eq!(a.hash, *blake3::hash(text.as_bytes()).as_bytes(), "{name}");
        // Same bytes in, same bytes out.
        assert_eq!(imported(name).0, text, "{name}");
    }
}

#[test]
fn imported_surfaces_have_crossed_strings_form_factors() {
    // In the room, the floor's first piece [0, 1] and the left wall (0,2)-(0,0) share a
    // corner and nothing stands between them: F = (1 + 2 − √5) / 2.
    let (_, s) = imported("room.vs2");
    let (floor, left) = (seg_of(&s, "floor"), seg_of(&s, "left"));
    let f = penumbra::visibility::form_factor(&floor, &left, &s.segments).unwrap();
    let want = (3.0 - 5f64.sqrt()) / 2.0;
    assert!((f - want).abs() < 1e-12, "{f} vs {want}");
    assert!((crossed_strings(&floor, &left) - want).abs() < 1e-15);
    // Reciprocity: |floor| F(floor→left) = |left| F(left→floor).
    let back = penumbra::visibility::form_factor(&left, &floor, &s.segments).unwrap();
    assert!((back * 2.0 - f).abs() < 1e-12, "{back}");
    // The rug [1, 2] to the window (4, .5)-(4, 1.5): the screen at x = 3, y ∈ [.6, 1.2]
    // cuts some of the lines between them (the table top is below them all), so the
    // occluded value is strictly between 0 and crossed strings, and without occluders
    // it is crossed strings.
    let (rug, window) = (seg_of(&s, "rug"), seg_of(&s, "window"));
    let open = crossed_strings(&rug, &window);
    let f = penumbra::visibility::form_factor(&rug, &window, &s.segments).unwrap();
    assert!(f > 0.0 && f < open, "{f} vs unoccluded {open}");
    let free = penumbra::visibility::form_factor(&rug, &window, &[]).unwrap();
    assert!((free - open).abs() < 1e-12, "{free} vs {open}");
}

#[test]
fn penumbra_ff_on_an_imported_scene_equals_crossed_strings() {
    let dir = temp_dir("ff");
    let out = dir.join("room.scene");
    run_ok(&[
        "import".as_ref(),
        vs2_path("room.vs2").as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    let ff = run_ok(&[
        "ff".as_ref(),
        out.as_os_str(),
        "--s1".as_ref(),
        "0,0,1,0".as_ref(),
        "--s2".as_ref(),
        "0,2,0,0".as_ref(),
        "--json".as_ref(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&ff.stdout).unwrap();
    let f = v["form_factor"].as_f64().unwrap();
    let want = crossed_strings(
        &Segment::from_coords(0.0, 0.0, 1.0, 0.0),
        &Segment::from_coords(0.0, 2.0, 0.0, 0.0),
    );
    assert!((f - want).abs() < 1e-12, "{f} vs {want}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- refusals ---------------------------------------------------------------------------

const HEAD: &str = "C 1 0 1e-4 8 0 0\nV 1 0 0\nV 2 1 0\nV 3 1 1\nV 4 0 1\n";

/// `(line, column, message)` of the refusal of `text`.
fn refused(text: impl AsRef<[u8]>) -> (usize, usize, String, ImportError) {
    match parse_vs2(text.as_ref(), F) {
        Ok(v) => panic!(
            "{:?} accepted: {v:?}",
            String::from_utf8_lossy(text.as_ref())
        ),
        Err(e) => {
            let m = e.to_string();
            assert!(!m.contains('\n'), "{m}");
            let rest = m.strip_prefix("in.vs2:").unwrap_or_else(|| panic!("{m}"));
            let mut it = rest.splitn(3, ':');
            let line = it.next().unwrap().parse().unwrap();
            let column = it.next().unwrap().parse().unwrap();
            (line, column, m, e)
        }
    }
}

#[test]
fn refusals_are_located() {
    let cases: Vec<(String, usize, usize, &str)> = vec![
        (format!("{HEAD}Q 1 2\n"), 6, 1, "unknown record type 'Q'"),
        (
            format!("{HEAD}X 1 0 0 1\n"),
            6,
            1,
            "X record (coordinate transformation) is not supported",
        ),
        (
            format!("G 3\n{HEAD}"),
            1,
            3,
            "3D geometry cannot be converted",
        ),
        (format!("G 5\n{HEAD}"), 1, 3, "the geometry must be 2"),
        (
            format!("{HEAD}S 1 1 2 0 0 0 0.9\n"),
            6,
            18,
            "S record needs 8 fields: n v1 v2 obs bas cmb emit name, found 7",
        ),
        (
            format!("{HEAD}S 1 1 2 0 0 0 0.9 a b\n"),
            6,
            21,
            "unexpected field 'b'",
        ),
        (
            "C 1 0 1e-4 8 0 0\nV 1 0 0 0\n".into(),
            2,
            9,
            "V record: unexpected field '0'",
        ),
        (
            "C 1 0 1e-4 8 0 0\nV 1 a 0\n".into(),
            2,
            5,
            "V record, field x: 'a' is not a number",
        ),
        (
            "C 1 0 1e-4 8 0 0\nV 1 0 1e200\n".into(),
            2,
            7,
            "field y: 1e200 is outside ±1e150",
        ),
        (
            "C 1 0 1e-4 8 0 0\nV 1 1e999 0\n".into(),
            2,
            5,
            "field x: 1e999 is outside",
        ),
        (
            "C 1 0 1e-4 8 0 0\nV 2 0 0\n".into(),
            2,
            3,
            "V record number 2 out of sequence (expected 1)",
        ),
        (
            format!("{HEAD}S 2 1 2 0 0 0 0.9 a\n"),
            6,
            3,
            "S record number 2 out of sequence (expected 1)",
        ),
        (
            format!("{HEAD}S 1.0 1 2 0 0 0 0.9 a\n"),
            6,
            3,
            "field n: '1.0' is not an integer",
        ),
        (
            format!("{HEAD}S 1 1 9 0 0 0 0.9 a\n"),
            6,
            7,
            "v2 = 9: no vertex 9 before this record (4 defined so far)",
        ),
        (
            format!("{HEAD}S 1 0 2 0 0 0 0.9 a\n"),
            6,
            5,
            "v1 = 0: no vertex 0",
        ),
        (
            format!("{HEAD}S 1 1 1 0 0 0 0.9 a\n"),
            6,
            7,
            "surface 1 has zero length",
        ),
        (
            format!("{HEAD}O 1 1 2\nS 2 2 3 0 0 0 0.9 a\n"),
            7,
            1,
            "S record after an O record (line 6)",
        ),
        (
            format!("{HEAD}S 1 1 2 1 0 0 0.9 a\n"),
            6,
            9,
            "obs = 1: must be 0 or the number of an O surface (the file has none)",
        ),
        (
            format!("{HEAD}S 1 1 2 0 1 0 0.9 a\n"),
            6,
            11,
            "bas = 1: a subsurface must come after its base",
        ),
        (
            format!("{HEAD}S 1 1 2 0 0 0 0.9 a\nS 2 2 3 0 0 0 0.9 b\nS 3 1 2 0 1 0 0.9 c\n"),
            8,
            11,
            "(surface 2 is between)",
        ),
        (
            format!("{HEAD}S 1 1 2 0 0 2 0.9 a\nS 2 2 3 0 0 0 0.9 b\n"),
            6,
            13,
            "cmb = 2: must combine into an earlier S surface: there is none before surface 1",
        ),
        (
            format!("{HEAD}S 1 1 2 0 0 0 0.9 a\nS 2 2 3 0 0 1 0.9 b\nS 3 3 4 0 0 2 0.9 c\n"),
            8,
            13,
            "no chains: combine into 1",
        ),
        (
            format!("{HEAD}S 1 1 2 0 0 0 0.9 a=b\n"),
            6,
            19,
            "'=' and '#' cannot be",
        ),
        (
            format!("{HEAD}S 1 1 2 0 0 0 0.9 a#b\n"),
            6,
            19,
            "'=' and '#' cannot be",
        ),
        (
            format!("{HEAD}S 1 1 2 0 0 0 ten a\n"),
            6,
            15,
            "field emit: 'ten' is not a number",
        ),
        (
            format!("{HEAD}C 1 0 1e-4 8 0 0\n"),
            6,
            1,
            "second C record (the first is on line 1)",
        ),
        (
            "V 1 0 0\nV 2 1 0\nS 1 1 2 0 0 0 0.9 a\nEnd\n".into(),
            4,
            1,
            "no C (run control) record",
        ),
        (
            "C 1 0 1e-4 8 0\nV 1 0 0\nV 2 1 0\nO 1 1 2\n".into(),
            1,
            3,
            "encl = 1 but the file has no S",
        ),
        ("C 0 0 1e-4 8 0\nV 1 0 0\n".into(), 1, 1, "no S or O record"),
        ("C 0 0 1e-4\n".into(), 1, 11, "C record needs 5 or 6 fields"),
        (
            "C 0 0 x 8 0\n".into(),
            1,
            7,
            "field eps: 'x' is not a number",
        ),
    ];
    for (text, line, column, what) in cases {
        let (l, c, m, _) = refused(&text);
        assert_eq!((l, c), (line, column), "{text:?}: {m}");
        assert!(m.contains(what), "{text:?}: expected {what:?} in {m}");
    }
}

#[test]
fn subsurfaces_must_lie_on_their_base_inside_it_without_overlap() {
    // Base 1: (0,0) → (4,0). Extra vertices for the subsurfaces.
    let head =
        "C 0 0 1e-4 8 0 0\nV 1 0 0\nV 2 4 0\nV 3 1 0\nV 4 2 0\nV 5 1.5 0\nV 6 1 .1\nV 7 5 0\n\
                S 1 1 2 0 0 0 0.9 base\n";
    let cases = [
        (
            "S 2 3 6 0 1 0 0.9 off\n",
            "does not lie on the line of its base",
        ),
        ("S 2 4 3 0 1 0 0.9 back\n", "runs the other way"),
        ("S 2 4 7 0 1 0 0.9 long\n", "reaches beyond the ends"),
        (
            "S 2 3 4 0 1 0 0.9 a\nS 3 5 2 0 1 0 0.9 b\n",
            "overlaps another subsurface",
        ),
        ("S 2 1 2 0 1 0 0.9 all\n", "cover their base entirely"),
    ];
    for (tail, what) in cases {
        let (line, column, m, e) = refused(format!("{head}{tail}"));
        assert!(matches!(e, ImportError::Subsurface { base: 1, .. }), "{m}");
        assert!(m.contains(what), "{tail:?}: {m}");
        assert_eq!(line, 9 + tail.matches('\n').count(), "{m}");
        assert_eq!(column, 5, "{m}");
    }
    // A subsurface at one end leaves one piece, no empty one.
    let s = convert(format!("{head}S 2 1 3 0 1 0 0.5 end\n").as_bytes(), F)
        .unwrap()
        .1;
    assert_eq!(s.segments.len(), 2);
    assert_eq!(seg_of(&s, "base"), Segment::from_coords(1.0, 0.0, 4.0, 0.0));
}

#[test]
fn utf8_cr_and_line_length() {
    let (l, c, m, e) = refused(b"C 0 0 1e-4 8 0\nT caf\xe9\n".as_slice());
    assert!(
        matches!(
            e,
            ImportError::Line(LineError::InvalidUtf8 {
                offset: 20,
                byte: 0xe9,
                ..
            })
        ),
        "{m}"
    );
    assert_eq!((l, c), (2, 6));
    let (l, c, m, _) = refused(b"C 0 0 1e-4 8 0\rV 1 0 0\n".as_slice());
    assert_eq!((l, c), (1, 15), "{m}");
    assert!(m.contains("carriage return"), "{m}");
    let (l, c, m, _) = refused(format!("! {}\n", "x".repeat(5000)));
    assert_eq!((l, c), (1, 1));
    assert!(m.contains("more than the limit of 4096 bytes"), "{m}");
    // After `End of data` (or `*`) nothing is read, not even for UTF-8; CRLF is fine.
    let ok = b"C 0 0 1e-4 8 0\r\nV 1 0 0\r\nV 2 1 0\r\nO 1 1 2\r\n*\r\n\xff\xfe garbage\n";
    assert_eq!(convert(ok, F).unwrap().1.segments.len(), 1);
}

#[test]
fn renamed_repeat_that_is_still_taken_is_refused() {
    let text = format!("{HEAD}S 1 1 2 0 0 0 0.9 a\nS 2 2 3 0 0 0 0.9 a@3\nS 3 3 4 0 0 0 0.9 a\n");
    let vs2 = parse_vs2(text.as_bytes(), F).unwrap();
    let e = import::to_scene_text(&vs2, F).unwrap_err();
    assert!(matches!(e, ImportError::BadName { .. }), "{e:?}");
    assert!(e.to_string().starts_with("in.vs2:8:"), "{e}");
}

#[test]
fn comments_case_and_inline_comments() {
    let text = "! comment\n/ also a comment\nt  title here\nc 0 0 1e-4 8 0 0   ! control\n\
                g 2\nvertex 1 0 0\nv 2 1 0\nsurf 1 1 2 0 0 0 .5 a ! the floor\nend of data\n";
    let (out, s) = convert(text.as_bytes(), F).unwrap();
    assert_eq!(s.surfaces.len(), 1);
    assert!(!s.enclosure);
    assert!(out.contains("# title: title here"), "{out}");
}

// ---- load_any ---------------------------------------------------------------------------

#[test]
fn load_any_reads_both_kinds_by_extension_or_content() {
    let dir = temp_dir("load-any");
    let vs2 = std::fs::read(vs2_path("box.vs2")).unwrap();
    let (text, want) = convert(&vs2, "x").unwrap();
    let by_ext = Scene::load(vs2_path("box.vs2")).unwrap();
    assert_eq!(
        (&by_ext.segments, &by_ext.surfaces),
        (&want.segments, &want.surfaces)
    );
    // Loading the .vs2 and the scene `penumbra import` writes give the same scene.
    let scene_file = dir.join("box.scene");
    std::fs::write(&scene_file, &text).unwrap();
    let from_scene = Scene::load(&scene_file).unwrap();
    assert_eq!(from_scene.hash, by_ext.hash);
    assert_eq!(from_scene.surfaces, by_ext.surfaces);
    // Other extensions (or none): by content.
    for (name, bytes) in [("box.dat", vs2.as_slice()), ("box", vs2.as_slice())] {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        assert_eq!(Scene::load(&p).unwrap().hash, by_ext.hash, "{name}");
    }
    for (name, bytes) in [
        ("plain.txt", "# comment\n0 0 1 0\n"),
        ("v2.txt", "#penumbra-scene 2\nenclosure=1\n0 0 1 0 name=a\n"),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        let s = Scene::load(&p).unwrap();
        assert_eq!(s.hash, *blake3::hash(bytes.as_bytes()).as_bytes(), "{name}");
    }
    assert!(import::looks_like_vs2(b"\xEF\xBB\xBF! c\nT x\n"));
    assert!(!import::looks_like_vs2(b"  # c\n\n-1 0 1 0\n"));
    // Errors keep their location and kind.
    let bad = dir.join("bad.vs2");
    std::fs::write(&bad, "C 0 0 1e-4 8 0\nG 3\n").unwrap();
    let e = Scene::load(&bad).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}:2:3: ", bad.display())), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- the command line ---------------------------------------------------------------------

fn run(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(args)
        .output()
        .expect("run penumbra")
}

fn run_ok(args: &[&std::ffi::OsStr]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// One `error:` line that starts with `want`, non-zero exit; returns stderr.
fn cli_refused(args: &[&std::ffi::OsStr], want: &str) -> String {
    let out = run(args);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        !out.status.success() && out.status.code() == Some(1),
        "{args:?}: {:?}",
        out.status
    );
    assert_eq!(stderr.matches('\n').count(), 1, "{stderr:?}");
    assert!(
        stderr.starts_with(&format!("error: {want}")),
        "expected {want:?}: {stderr:?}"
    );
    assert!(out.stdout.is_empty(), "{args:?}");
    stderr
}

#[test]
fn cli_writes_stdout_or_the_output_file() {
    let dir = temp_dir("cli-ok");
    let input = vs2_path("room.vs2");
    let stdout = run_ok(&["import".as_ref(), input.as_os_str()]).stdout;
    let out = dir.join("sub/room.scene");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    std::fs::write(&out, "old content").unwrap();
    let o = run_ok(&[
        "import".as_ref(),
        input.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.stdout.is_empty());
    assert!(String::from_utf8_lossy(&o.stderr).contains("10 surfaces, enclosure"));
    assert_eq!(std::fs::read(&out).unwrap(), stdout);
    assert_eq!(stdout, imported("room.vs2").0.into_bytes());
    // The atomic write leaves no temporary file behind.
    let names: Vec<_> = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("room.scene")]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_errors_missing_directory_same_file_bad_utf8_and_located() {
    let dir = temp_dir("cli-errors");
    let missing = dir.join("no-such.vs2");
    let e = cli_refused(
        &["import".as_ref(), missing.as_os_str()],
        &missing.display().to_string(),
    );
    assert!(e.contains("No such file"), "{e}");
    let e = cli_refused(
        &["import".as_ref(), dir.as_os_str()],
        &format!("{}: ", dir.display()),
    );
    assert!(e.contains("is a directory"), "{e}");

    let input = dir.join("box.vs2");
    std::fs::copy(vs2_path("box.vs2"), &input).unwrap();
    let before = std::fs::read(&input).unwrap();
    let same = dir.join(".").join("box.vs2");
    let e = cli_refused(
        &[
            "import".as_ref(),
            input.as_os_str(),
            "-o".as_ref(),
            same.as_os_str(),
        ],
        &same.display().to_string(),
    );
    assert!(e.contains("the output is the input file"), "{e}");
    #[cfg(unix)]
    {
        let hard = dir.join("link.scene");
        std::fs::hard_link(&input, &hard).unwrap();
        let soft = dir.join("symlink.scene");
        std::os::unix::fs::symlink(&input, &soft).unwrap();
        for link in [hard, soft] {
            let e = cli_refused(
                &[
                    "import".as_ref(),
                    input.as_os_str(),
                    "-o".as_ref(),
                    link.as_os_str(),
                ],
                &link.display().to_string(),
            );
            assert!(e.contains("the output is the input file"), "{e}");
        }
    }
    assert_eq!(
        std::fs::read(&input).unwrap(),
        before,
        "the input is untouched"
    );

    let bad = dir.join("bad.vs2");
    std::fs::write(&bad, b"T ok\nT caf\xe9\n").unwrap();
    let e = cli_refused(
        &["import".as_ref(), bad.as_os_str()],
        &format!("{}:2:6: ", bad.display()),
    );
    assert!(
        e.contains("invalid UTF-8 at byte offset 10 (byte 0xe9)"),
        "{e}"
    );

    // An output that is a directory is refused by the write, and left alone.
    let out_dir = dir.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let e = cli_refused(
        &[
            "import".as_ref(),
            input.as_os_str(),
            "-o".as_ref(),
            out_dir.as_os_str(),
        ],
        &out_dir.display().to_string(),
    );
    assert!(e.contains("is a directory"), "{e}");
    assert_eq!(std::fs::read_dir(&out_dir).unwrap().count(), 0);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");

    // A refused conversion does not create or change the output.
    let g3 = dir.join("g3.vs2");
    std::fs::write(&g3, "G 3\n").unwrap();
    let out = dir.join("g3.scene");
    cli_refused(
        &[
            "import".as_ref(),
            g3.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        &format!("{}:1:3: G 3: 3D geometry", g3.display()),
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- never a panic, never a converter bug -------------------------------------------------

use proptest::prelude::*;

/// View2D-like text: records with small numbers, so that random files reach the
/// reference and subsurface checks instead of failing on the first word.
fn vs2_like() -> impl Strategy<Value = String> {
    let word = prop_oneof![
        Just("S"),
        Just("O"),
        Just("V"),
        Just("C"),
        Just("G"),
        Just("T"),
        Just("E"),
        Just("!"),
        Just("0"),
        Just("1"),
        Just("2"),
        Just("3"),
        Just("4"),
        Just("5"),
        Just(".5"),
        Just("1.D0"),
        Just("-1"),
        Just("0.9"),
        Just("a"),
        Just("b"),
        Just("a=b"),
        Just("\n"),
        Just("\n"),
        Just("\r"),
        Just("é"),
    ];
    let line = prop::collection::vec(word, 0..10).prop_map(|w| w.join(" "));
    prop::collection::vec(line, 0..24).prop_map(|l| format!("C 1 0 1e-4 8 0 0\n{}", l.join("\n")))
}

/// A valid file: a convex polygon listed counter-clockwise, its edges as surfaces
/// (some with a subsurface over their middle half, some combined into surface 1), plus
/// obstructions inside. Returns the text and its number of S and O records.
fn valid_vs2() -> impl Strategy<Value = (String, usize)> {
    (
        3usize..9,
        prop::collection::vec((any::<bool>(), any::<bool>()), 9),
        0usize..4,
    )
        .prop_map(|(n, flags, obstructions)| {
            // Points of the right half of the unit circle by the rational
            // parametrisation (no trigonometry), then (-1, 0) to close it.
            let mut corners: Vec<(f64, f64)> = (0..n)
                .map(|k| {
                    let u = -1.0 + 2.0 * (k as f64 + 0.5) / n as f64;
                    ((1.0 - u * u) / (1.0 + u * u), 2.0 * u / (1.0 + u * u))
                })
                .collect();
            corners.push((-1.0, 0.0));
            let m = corners.len();
            let mut vertices = corners.clone();
            let mut records = String::new();
            let mut ns = 0;
            for (k, &(split, combine)) in flags.iter().take(m).enumerate() {
                ns += 1;
                let cmb = usize::from(combine && k > 0);
                records.push_str(&format!(
                    "S {ns} {} {} 0 0 {cmb} 0.8 e{k}\n",
                    k + 1,
                    (k + 1) % m + 1
                ));
                if split {
                    let (p, q) = (corners[k], corners[(k + 1) % m]);
                    let at = |f: f64| (p.0 + (q.0 - p.0) * f, p.1 + (q.1 - p.1) * f);
                    vertices.push(at(0.25));
                    vertices.push(at(0.75));
                    let base = ns;
                    ns += 1;
                    let v = vertices.len();
                    records.push_str(&format!("S {ns} {} {v} 0 {base} 0 0.5 sub{k}\n", v - 1));
                }
            }
            for k in 0..obstructions {
                let f = 0.1 * (k as f64 + 1.0);
                vertices.push((-f, -0.05));
                vertices.push((f, 0.05));
                ns += 1;
                let v = vertices.len();
                records.push_str(&format!("O {ns} {} {v}\n", v - 1));
            }
            let mut t = String::from("T random polygon\nC 1 0 1e-4 8 0 0\nG 2\n");
            for (i, (x, y)) in vertices.iter().enumerate() {
                t.push_str(&format!("V {} {x:?} {y:?}\n", i + 1));
            }
            t.push_str(&records);
            t.push_str("End of data\n");
            (t, ns)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, rng_seed: proptest::test_runner::RngSeed::Fixed(0x0F52_2026), ..ProptestConfig::default() })]

    #[test]
    fn import_never_panics_and_never_writes_a_refused_scene(text in vs2_like()) {
        match convert(text.as_bytes(), F) {
            Ok((out, s)) => {
                prop_assert!(!s.segments.is_empty());
                let again = parse(out.as_bytes(), F).map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert_eq!(again.surfaces, s.surfaces);
            }
            Err(e) => {
                let m = e.to_string();
                prop_assert!(!matches!(e, ImportError::Scene(_)), "converter bug: {}", m);
                prop_assert!(m.starts_with("in.vs2:") && !m.contains('\n'), "{}", m);
            }
        }
    }

    #[test]
    fn valid_polygons_convert_with_their_pieces_tiling_each_edge((text, n_records) in valid_vs2()) {
        let vs2 = parse_vs2(text.as_bytes(), F).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(vs2.surfaces.len(), n_records);
        let (_, s) = convert(text.as_bytes(), F).map_err(|e| TestCaseError::fail(e.to_string()))?;
        // Each edge (a base and its subsurface) is tiled by the segments that lie on it.
        for v in vs2.surfaces.iter().filter(|v| !v.obstruction && v.base == 0) {
            let d = v.v2 - v.v1;
            let on: f64 = s.segments.iter().filter(|g| {
                let off = |p: DVec2| penumbra::geometry::cross(d, p - v.v1).abs() / d.length_squared();
                let t = |p: DVec2| (p - v.v1).dot(d) / d.length_squared();
                off(g.seg.a) < 1e-9 && off(g.seg.b) < 1e-9
                    && t(g.seg.a) > -1e-9 && t(g.seg.b) < 1.0 + 1e-9 && t(g.seg.b) > t(g.seg.a)
            }).map(|g| g.seg.length()).sum();
            prop_assert!((on - d.length()).abs() < 1e-12 * d.length().max(1.0), "edge {}: {} vs {}", v.number, on, d.length());
        }
        // A subsurface over the middle half leaves two pieces of its base.
        for v in vs2.surfaces.iter().filter(|v| v.base != 0) {
            let base = &vs2.surfaces[v.base - 1].name;
            let piece = s.surfaces.iter().find(|f| f.name == format!("{base}~2"));
            prop_assert!(piece.is_some(), "no second piece of {}", base);
        }
        // Round trip through the canonical writer.
        let b = parse(s.to_text().as_bytes(), F).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(&b.segments, &s.segments);
        prop_assert_eq!(&b.surfaces, &s.surfaces);
    }
}

#[test]
fn pieces_of_a_combined_base_combine_into_its_target_not_into_it() {
    // Surface 2 (base, combined into 1) has a subsurface in its middle: its second
    // piece combines into surface 1 directly, since combining into 2 would be a chain.
    let text = "C 0 0 1e-4 8 0 0\nV 1 0 0\nV 2 1 0\nV 3 2 0\nV 4 5 0\nV 5 3 0\nV 6 4 0\n\
                S 1 1 2 0 0 0 0.9 a\nS 2 2 4 0 0 1 0.9 b\nS 3 5 6 0 2 0 0.9 c\n";
    let (_, s) = convert(text.as_bytes(), F).unwrap();
    let names: Vec<(&str, Option<usize>)> = s
        .surfaces
        .iter()
        .map(|f| (f.name.as_str(), f.combine))
        .collect();
    assert_eq!(
        names,
        [("a", None), ("b", Some(0)), ("b~2", Some(0)), ("c", None)]
    );
    assert_eq!(seg_of(&s, "b"), Segment::from_coords(1.0, 0.0, 3.0, 0.0));
    assert_eq!(seg_of(&s, "b~2"), Segment::from_coords(4.0, 0.0, 5.0, 0.0));
    assert_eq!(seg_of(&s, "c"), Segment::from_coords(3.0, 0.0, 4.0, 0.0));
}

#[test]
fn a_hand_made_vs2_with_a_bad_cmb_is_an_error_not_a_panic() {
    let text = format!("{HEAD}S 1 1 2 0 0 0 0.9 a\nS 2 2 3 0 0 0 0.9 b\n");
    let mut vs2 = parse_vs2(text.as_bytes(), F).unwrap();
    for bad in [2, 7] {
        vs2.surfaces[1].combine = bad;
        let e = import::to_scene_text(&vs2, F).unwrap_err();
        assert!(
            matches!(e, ImportError::BadReference { field: "cmb", .. }),
            "{e:?}"
        );
        assert!(e.to_string().starts_with("in.vs2:7:5: "), "{e}");
    }
}

// ---- what the import is for: the view-factor matrix of a View2D enclosure -----------------

#[test]
fn penumbra_matrix_on_an_imported_enclosure_matches_pair_form_factors() {
    let dir = temp_dir("matrix");
    let out = dir.join("room.scene");
    run_ok(&[
        "import".as_ref(),
        vs2_path("room.vs2").as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    let m = run_ok(&[
        "matrix".as_ref(),
        out.as_os_str(),
        "--exact".as_ref(),
        "--json".as_ref(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&m.stdout).unwrap();
    let names: Vec<&str> = v["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    // Combined surfaces are reported once: the floor with its two pieces, the rug with
    // the grate, the right wall with its top part.
    assert_eq!(
        names,
        ["floor", "rug", "right", "window", "ceiling", "left"]
    );
    let lengths: Vec<f64> = v["lengths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(lengths, [2.5, 1.5, 1.0, 1.0, 4.0, 2.0]);
    let f = |i: usize, j: usize| v["F"][i][j].as_f64().unwrap();
    // The truth, pair by pair from the library's exact form factor on the scene's own
    // segments: from a union, the length-weighted mean of its parts' rows; to a union,
    // the sum over its parts.
    let (_, s) = imported("room.vs2");
    let parts = |name: &str| -> Vec<Segment> {
        let k = index_of(&s, name);
        s.surfaces
            .iter()
            .enumerate()
            .filter(|(i, g)| *i == k || g.combine == Some(k))
            .map(|(_, g)| s.segments[g.segment].seg)
            .collect()
    };
    for (i, a) in names.iter().enumerate() {
        for (j, b) in names.iter().enumerate() {
            let (pa, pb) = (parts(a), parts(b));
            let total: f64 = pa.iter().map(|p| p.length()).sum();
            let want: f64 = pa
                .iter()
                .map(|p| {
                    p.length()
                        * pb.iter()
                            .map(|q| penumbra::visibility::form_factor(p, q, &s.segments).unwrap())
                            .sum::<f64>()
                })
                .sum::<f64>()
                / total;
            assert!(
                (f(i, j) - want).abs() < 1e-9,
                "F({a} → {b}) = {} vs {want}",
                f(i, j)
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn subsurfaces_follow_their_base_as_one_run() {
    // Base 1 on (0,0)-(4,0) with three subsurfaces: in a run after it they are fine, in
    // any order along the base; a surface between them breaks the run (View2D's rule).
    let head =
        "C 0 0 1e-4 8 0 0\nV 1 0 0\nV 2 4 0\nV 3 1 0\nV 4 2 0\nV 5 3 0\nV 6 3.5 0\nV 7 0 1\n\
                S 1 1 2 0 0 0 0.9 base\n";
    let run = "S 2 5 6 0 1 0 0.5 c\nS 3 1 3 0 1 0 0.5 a\nS 4 3 4 0 1 0 0.5 b\n";
    let (_, s) = convert(format!("{head}{run}").as_bytes(), F).unwrap();
    let pieces: Vec<Segment> = ["base", "base~2"].iter().map(|n| seg_of(&s, n)).collect();
    assert_eq!(
        pieces,
        [
            Segment::from_coords(2.0, 0.0, 3.0, 0.0),
            Segment::from_coords(3.5, 0.0, 4.0, 0.0)
        ]
    );
    let broken =
        "S 2 5 6 0 1 0 0.5 c\nS 3 1 3 0 1 0 0.5 a\nS 4 2 7 0 0 0 0.5 other\nS 5 3 4 0 1 0 0.5 b\n";
    let (line, column, m, _) = refused(format!("{head}{broken}"));
    assert_eq!((line, column), (13, 11), "{m}");
    assert!(m.contains("(surface 4 is between)"), "{m}");
}

#[test]
fn an_obstruction_on_a_surface_segment_is_dropped_so_the_face_still_sees() {
    // View2D gives a two-sided plate as two S faces with `obs` naming an O record on the
    // same vertices. Kept, that O segment would hide the face that runs its way (the
    // regression this pins: plate-west's whole row of F was 0, the box's rows summed to
    // 0.92 instead of 1).
    let (text, s) = imported("plate.vs2");
    assert!(
        text.contains("O 7 dropped: it is the segment of S 5"),
        "{text}"
    );
    assert_eq!((s.segments.len(), s.surfaces.len()), (6, 6));
    let dir = temp_dir("plate");
    let out = dir.join("plate.scene");
    std::fs::write(&out, &text).unwrap();
    let m = run_ok(&[
        "matrix".as_ref(),
        out.as_os_str(),
        "--exact".as_ref(),
        "--json".as_ref(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&m.stdout).unwrap();
    // A closed box with nothing else inside: every row sums to 1.
    for (i, r) in v["row_sums"].as_array().unwrap().iter().enumerate() {
        assert!((r.as_f64().unwrap() - 1.0).abs() < 1e-9, "row {i}: {r}");
    }
    // The west face sees the left wall unobstructed: crossed strings.
    let names: Vec<&str> = v["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    let (w, l) = (
        names.iter().position(|n| *n == "plate-west").unwrap(),
        names.iter().position(|n| *n == "left").unwrap(),
    );
    let want = crossed_strings(&seg_of(&s, "plate-west"), &seg_of(&s, "left"));
    let f = v["F"][w][l].as_f64().unwrap();
    assert!((f - want).abs() < 1e-9, "{f} vs {want}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- truncated files, endless inputs, nested subsurfaces --------------------------

#[test]
fn truncated_vs2_cut_mid_record_is_refused_where_it_ends() {
    // A complete file, then the same file cut in the middle of a record at every byte of
    // its last two records: each cut is refused at the point where the file ends (View2D
    // itself runs such a file with made-up values for what is missing).
    let full = format!("{HEAD}S 1 1 2 0 0 0 0.90 floor\nS 2 2 3 0 0 0 0.90 right\nEnd of data\n");
    assert!(convert(full.as_bytes(), F).is_ok());
    let records_end = full.find("End of data").unwrap();
    let last_two = full[..records_end - 1].rfind("\nS 1").unwrap() + 1;
    for cut in last_two + 1..records_end - 1 {
        let text = &full[..cut];
        if text.ends_with('\n') {
            continue;
        }
        let (line, column, m, e) = refused(text);
        let last = text.rsplit('\n').next().unwrap();
        assert!(matches!(e, ImportError::Truncated { .. }), "{m}");
        assert_eq!(
            (line, column),
            (text.matches('\n').count() + 1, last.chars().count() + 1),
            "{m}"
        );
        assert!(m.contains("no `End of data` record"), "{m}");
        assert!(m.contains("truncated"), "{m}");
    }
    // Cut inside `End of data` itself: `E`, `En`, ... is the end record (View2D reads
    // only its first letter), so that file is whole.
    assert!(convert(&full.as_bytes()[..records_end + 1], F).is_ok());
}

#[test]
fn vs2_without_end_of_data_is_read_to_its_end_as_view2d_does_and_says_so() {
    // View2D reads a file without `End of data` to its end (its reader stops at EOF);
    // so does the import, when the file ends at a line ending, and the scene text notes it.
    let text = format!("{HEAD}S 1 1 2 0 0 0 0.9 floor\n");
    let (out, s) = convert(text.as_bytes(), F).unwrap();
    assert_eq!(s.surfaces.len(), 1);
    assert!(out.contains("# note: no `End of data` record"), "{out}");
    let (out, _) = convert(format!("{text}End of data\n").as_bytes(), F).unwrap();
    assert!(!out.contains("End of data` record"), "{out}");
}

#[test]
fn endless_input_dev_zero_is_refused_at_once_not_read_to_4_gib() {
    let zero = Path::new("/dev/zero");
    if !zero.exists() {
        return;
    }
    for e in [
        Scene::load(zero).unwrap_err(),
        import::convert_file(zero).unwrap_err(),
    ] {
        let m = e.to_string();
        assert!(
            m.starts_with("/dev/zero:1:1: line is longer than the limit of 4096 bytes"),
            "{m}"
        );
        assert!(m.contains("not a regular file"), "{m}");
    }
}

#[cfg(unix)]
#[test]
fn a_small_scene_through_a_fifo_still_loads() {
    let dir = temp_dir("fifo");
    for (name, text) in [
        (
            "in.fifo",
            format!("{HEAD}S 1 1 2 0 0 0 0.9 floor\nEnd of data\n"),
        ),
        ("scene.fifo", "0 0 1 0\n".to_string()),
    ] {
        let fifo = dir.join(name);
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let (path, bytes) = (fifo.clone(), text.clone().into_bytes());
        let writer = std::thread::spawn(move || std::fs::write(path, bytes).unwrap());
        let s = Scene::load(&fifo).unwrap();
        writer.join().unwrap();
        assert_eq!(s.segments.len(), 1, "{name}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// View2D 3.5's printed view factors for its test files (`view2d IN.vs2 OUT.txt`, the
/// rows of OUT.txt), with the surface lengths of its second line.
const VIEW2D_TEST9_LENGTHS: [f64; 10] = [2., 2., 1., 2., 1., 2., 2., 1., 2., 1.];
const VIEW2D_TEST9: &str = "\
0.000000 0.000000 0.000000 0.191435 0.060258 0.199074 0.200633 0.096908 0.191435 0.060258
0.000000 0.000000 0.000000 0.118907 0.080935 0.200633 0.259186 0.140498 0.118907 0.080935
0.000000 0.000000 0.000000 0.106913 0.074543 0.193816 0.280996 0.162278 0.106913 0.074543
0.191435 0.118907 0.053456 0.000000 0.000000 0.191435 0.118907 0.053456 0.178840 0.093563
0.120515 0.161869 0.074543 0.000000 0.000000 0.120515 0.161869 0.074543 0.187126 0.099020
0.199074 0.200633 0.096908 0.191435 0.060258 0.000000 0.000000 0.000000 0.191435 0.060258
0.200633 0.259186 0.140498 0.118907 0.080935 0.000000 0.000000 0.000000 0.118907 0.080935
0.193816 0.280996 0.162278 0.106913 0.074543 0.000000 0.000000 0.000000 0.106913 0.074543
0.191435 0.118907 0.053456 0.178840 0.093563 0.191435 0.118907 0.053456 0.000000 0.000000
0.120515 0.161869 0.074543 0.187126 0.099020 0.120515 0.161869 0.074543 0.000000 0.000000";
const VIEW2D_TEST11_LENGTHS: [f64; 13] = [3., 2., 1., 2., 2., 3., 2., 4., 1., 1., 3., 1., 1.];
const VIEW2D_TEST11: &str = "\
0.000000 0.000000 0.000000 0.000000 0.132149 0.117376 0.116233 0.265924 0.069668 0.065087 0.160865 0.028345 0.044353
0.000000 0.000000 0.000000 0.000000 0.043297 0.091698 0.115544 0.306624 0.063853 0.093563 0.155799 0.048687 0.080935
0.000000 0.000000 0.000000 0.000000 0.042527 0.087882 0.115440 0.314832 0.063193 0.099020 0.147951 0.054613 0.074543
0.000000 0.000000 0.000000 0.000000 0.099224 0.217792 0.117725 0.296242 0.096291 0.055539 0.066488 0.031422 0.019276
0.198224 0.043297 0.021263 0.099224 0.000000 0.000000 0.167260 0.134518 0.038967 0.021263 0.163898 0.056043 0.056043
0.117376 0.061132 0.029294 0.145195 0.000000 0.000000 0.066714 0.190599 0.066391 0.029294 0.173988 0.060008 0.060008
0.174349 0.115544 0.057720 0.117725 0.167260 0.100071 0.000000 0.000000 0.000000 0.000000 0.195175 0.050809 0.021347
0.199443 0.153312 0.078708 0.148121 0.067259 0.142949 0.000000 0.000000 0.000000 0.000000 0.115806 0.052422 0.041981
0.209003 0.127707 0.063193 0.192582 0.077934 0.199173 0.000000 0.000000 0.000000 0.000000 0.073596 0.022176 0.034637
0.195261 0.187126 0.099020 0.111078 0.042527 0.087882 0.000000 0.000000 0.000000 0.000000 0.147951 0.074543 0.054613
0.160865 0.103866 0.049317 0.044325 0.109265 0.173988 0.130117 0.154407 0.024532 0.049317 0.000000 0.000000 0.000000
0.085035 0.097374 0.054613 0.062844 0.112086 0.180025 0.101617 0.209687 0.022176 0.074543 0.000000 0.000000 0.000000
0.133060 0.161869 0.074543 0.038552 0.112086 0.180025 0.042694 0.167922 0.034637 0.054613 0.000000 0.000000 0.000000";

/// `penumbra matrix --exact --json` of the import of `name`: names, lengths, F.
fn exact_matrix_of_import(name: &str) -> (Vec<String>, Vec<f64>, Vec<Vec<f64>>) {
    let dir = temp_dir(name);
    let out = dir.join("imported.scene");
    run_ok(&[
        "import".as_ref(),
        vs2_path(name).as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    let m = run_ok(&[
        "matrix".as_ref(),
        out.as_os_str(),
        "--exact".as_ref(),
        "--json".as_ref(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&m.stdout).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let floats = |x: &serde_json::Value| -> Vec<f64> {
        x.as_array()
            .unwrap()
            .iter()
            .map(|y| y.as_f64().unwrap())
            .collect()
    };
    let names = v["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    let f = v["F"].as_array().unwrap().iter().map(floats).collect();
    (names, floats(&v["lengths"]), f)
}

/// Penumbra's exact F of an imported View2D test file against View2D's printed rows.
/// Both files have integer vertices (exact in View2D's 32-bit floats) and no
/// obstruction, so View2D's values are its closed-form (unobstructed) view factors and
/// its adaptive error does not enter; what is left is its 6-decimal print (5e-7) and
/// its single-precision lengths and subtractions in `Separate` (about 1e-7 relative).
/// Tolerance: 1.5e-6.
fn matches_view2d(name: &str, lengths: &[f64], rows: &str) {
    let (names, got_lengths, f) = exact_matrix_of_import(name);
    let want: Vec<String> = (1..=lengths.len())
        .map(|k| format!("surface_{k}"))
        .collect();
    assert_eq!(names, want, "{name}");
    assert_eq!(got_lengths, lengths, "{name}");
    let mut worst = 0.0f64;
    for (i, row) in rows.lines().enumerate() {
        for (j, x) in row.split_whitespace().enumerate() {
            let v2d: f64 = x.parse().unwrap();
            let d = (f[i][j] - v2d).abs();
            worst = worst.max(d);
            assert!(
                d < 1.5e-6,
                "{name}: F({}, {}) = {} vs View2D {v2d}",
                i + 1,
                j + 1,
                f[i][j]
            );
        }
    }
    eprintln!("{name}: largest |penumbra - View2D| = {worst:.1e}");
}

#[test]
fn nested_subsurfaces_of_view2d_test9_are_supported_and_match_view2d() {
    // Surface 1 holds 2 which holds 3 (and so on around the box): each surface is its
    // segment without its direct subsurfaces, as View2D's Separate makes it.
    let (_, s) = imported("test9.vs2");
    let pieces: Vec<Segment> = [
        "surface_1",
        "surface_1~2",
        "surface_2",
        "surface_2~2",
        "surface_3",
    ]
    .iter()
    .map(|n| seg_of(&s, n))
    .collect();
    assert_eq!(
        pieces,
        [
            Segment::from_coords(0., 0., 1., 0.),
            Segment::from_coords(4., 0., 5., 0.),
            Segment::from_coords(1., 0., 2., 0.),
            Segment::from_coords(3., 0., 4., 0.),
            Segment::from_coords(2., 0., 3., 0.),
        ]
    );
    matches_view2d("test9.vs2", &VIEW2D_TEST9_LENGTHS, VIEW2D_TEST9);
}

#[test]
fn nested_subsurfaces_of_view2d_test11_are_supported_and_match_view2d() {
    // Test 11 puts a second subsurface (4) of base 1 after a nested one (3, of 2): View2D
    // allows any subsurfaces between a subsurface and its base.
    matches_view2d("test11.vs2", &VIEW2D_TEST11_LENGTHS, VIEW2D_TEST11);
}

#[test]
fn a_plain_surface_between_a_subsurface_and_its_base_is_still_refused_with_nesting() {
    let text = format!(
        "{HEAD}V 5 .25 0\nV 6 .75 0\nV 7 .4 0\nV 8 .6 0\n\
         S 1 1 2 0 0 0 0.9 a\nS 2 5 6 0 1 0 0.9 b\nS 3 7 8 0 2 0 0.9 c\nS 4 2 3 0 0 0 0.9 d\nS 5 7 8 0 2 0 0.9 e\n"
    );
    let (line, column, m, _) = refused(text);
    assert_eq!((line, column), (14, 11), "{m}");
    assert!(m.contains("(surface 4 is between)"), "{m}");
}

/// Regression: `encl = 5` (a typo for View2D's 0 or 1 flag) was read as 1, a closed
/// enclosure; it is refused at the field, and 0 and 1 still read as they did.
#[test]
fn encl_5_is_refused_at_its_field_not_read_as_1() {
    let body = "V 1 0 0\nV 2 1 0\nV 3 1 1\nV 4 0 1\nS 1 1 2 0 0 0 0.9 a\nS 2 2 3 0 0 0 0.9 b\n\
                S 3 3 4 0 0 0 0.9 c\nS 4 4 1 0 0 0 0.9 d\nEnd of data\n";
    for (encl, closed) in [("0", false), ("1", true)] {
        let text = format!("C {encl} 0 1e-4 8 0\n{body}");
        let (_, s) = convert(text.as_bytes(), "e.vs2").unwrap();
        assert_eq!(s.enclosure, closed, "encl = {encl}");
    }
    for encl in ["5", "-1", "2"] {
        let text = format!("C {encl} 0 1e-4 8 0\n{body}");
        let e = convert(text.as_bytes(), "e.vs2").unwrap_err().to_string();
        assert_eq!(
            e,
            format!("e.vs2:1:3: C record, field encl: {encl} is outside 0 or 1 (1: the surfaces close an enclosure)"),
        );
    }
}
