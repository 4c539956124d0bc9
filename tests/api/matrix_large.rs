//! Large matrices: the sparse Matrix Market output read back against the dense NumPy
//! output, and the up-front refusal of a matrix too large to hold dense.

use crate::support::enclosure;

use enclosure::{box_walls, random_segments};
use penumbra::enclosure::matrix::{self, Matrix, MatrixError, MatrixOptions, MAX_SURFACES};
use penumbra::enclosure::output::{Format, Mtx, Npy};
use penumbra::{DVec2, Segment};
use std::process::Command;

/// A small reader of Matrix Market `coordinate real general` text, as scipy's
/// `mmread` reads it: the banner, `%` comments, `rows cols nnz`, then 1-based entries.
/// Returns the dense row-major matrix, its size and the comment lines.
fn read_mtx(bytes: &[u8]) -> (usize, Vec<f64>, Vec<String>) {
    let text = std::str::from_utf8(bytes).expect("ASCII");
    assert!(text.is_ascii());
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("%%MatrixMarket matrix coordinate real general")
    );
    let mut comments = Vec::new();
    let size = loop {
        let l = lines.next().expect("size line");
        if let Some(c) = l.strip_prefix('%') {
            comments.push(c.to_string());
        } else {
            break l;
        }
    };
    let dims: Vec<usize> = size.split(' ').map(|x| x.parse().unwrap()).collect();
    let (r, c, nnz) = (dims[0], dims[1], dims[2]);
    assert_eq!(r, c);
    let mut dense = vec![0.0; r * c];
    let mut last = (0, 0);
    let mut n = 0;
    for l in lines {
        let f: Vec<&str> = l.split(' ').collect();
        assert_eq!(f.len(), 3, "{l}");
        let (i, j): (usize, usize) = (f[0].parse().unwrap(), f[1].parse().unwrap());
        assert!((1..=r).contains(&i) && (1..=c).contains(&j));
        // Row by row, by column within a row, each entry once.
        assert!((i, j) > last, "{l} after {last:?}");
        last = (i, j);
        let x: f64 = f[2].parse().unwrap();
        assert!(x != 0.0, "{l}: zeros are not written");
        dense[(i - 1) * c + (j - 1)] = x;
        n += 1;
    }
    assert_eq!(n, nnz);
    (r, dense, comments)
}

fn read_npy(bytes: &[u8]) -> Vec<f64> {
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    bytes[10 + hlen..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn cluttered_box() -> Matrix {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(2.0, 1.0), 40);
    let occ = random_segments(60, DVec2::new(0.2, 0.2), DVec2::new(1.8, 0.8), 0.0, 3);
    matrix::compute(
        &walls,
        &occ,
        &MatrixOptions {
            max_error: Some(1e-4),
            method: matrix::Method::Sampled,
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn mtx_reads_back_to_the_dense_npy_bit_for_bit() {
    let mut m = cluttered_box();
    m.names[3] = "wäll".into();
    let (k, dense, comments) = read_mtx(&Mtx.render(&m));
    assert_eq!(k, m.k());
    let npy = read_npy(&Npy.render(&m));
    assert_eq!(dense.len(), npy.len());
    for (a, b) in dense.iter().zip(&npy) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    // Walls of one side see nothing of each other: the file is sparse.
    let zeros = m.f.iter().filter(|x| **x == 0.0).count();
    assert!(zeros > m.k(), "{zeros}");
    // The comments name the rows, in order, with their lengths; non-ASCII escaped.
    assert!(comments[0].contains("F_ij"));
    for i in 0..k {
        let want = format!(
            " {} {} {:?}",
            i + 1,
            m.names[i].replace('ä', "\\u{e4}"),
            m.lengths[i]
        );
        assert_eq!(comments[i + 1], want);
    }
    // Same matrix, same bytes.
    assert_eq!(Mtx.render(&m), Mtx.render(&m.clone()));
}

#[test]
fn cli_writes_mtx_with_npy_and_csv() {
    let dir = std::env::temp_dir().join(format!("penumbra-mtx-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("box.scene");
    let out = Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(["scene", "enclosure", "--walls", "30", "--n", "50", "-o"])
        .arg(&scene)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (mtx, npy, csv) = (dir.join("F.mtx"), dir.join("F.npy"), dir.join("F.csv"));
    let out = Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .arg("matrix")
        .arg(&scene)
        .args(["--max-error", "1e-3", "--mtx"])
        .arg(&mtx)
        .arg("--npy")
        .arg(&npy)
        .arg("-o")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (k, dense, _) = read_mtx(&std::fs::read(&mtx).unwrap());
    assert_eq!(k, 30);
    let npy = read_npy(&std::fs::read(&npy).unwrap());
    assert_eq!(dense, npy);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The issue: 10^5 surfaces aborted with `memory allocation of 160000000000 bytes
/// failed`. Now refused before anything K × K is allocated, with the figure.
#[test]
fn too_many_surfaces_are_refused_up_front_with_the_memory_they_would_need() {
    let k = 100_000;
    let walls: Vec<(String, Segment)> = (0..k)
        .map(|i| {
            let x = i as f64;
            (format!("w{i}"), Segment::from_coords(x, 0.0, x + 1.0, 0.0))
        })
        .collect();
    let err = matrix::compute(&walls, &[], &MatrixOptions::default()).unwrap_err();
    assert_eq!(
        err,
        MatrixError::TooManySurfaces {
            surfaces: k,
            f_bytes: 8 * (k as u64) * (k as u64),
            working_bytes: matrix::WORKING_BYTES_PER_ENTRY * (k as u64) * (k as u64),
            limit: MAX_SURFACES,
        }
    );
    let msg = err.to_string();
    assert!(msg.contains("80000000000 bytes (80.0 GB)"), "{msg}");
    assert!(msg.contains("16384"), "{msg}");
    // One above the limit is refused the same way.
    let over = &walls[..MAX_SURFACES + 1];
    assert!(matches!(
        matrix::compute(over, &[], &MatrixOptions::default()),
        Err(MatrixError::TooManySurfaces { surfaces, .. }) if surfaces == MAX_SURFACES + 1
    ));
    // The command line: one `error:` line, non-zero exit, nothing written.
    let dir = std::env::temp_dir().join(format!("penumbra-big-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("big.scene");
    let mut text = String::from("#penumbra-scene 2\n");
    for (name, s) in &walls {
        text += &format!("{} 0 {} 0 name={name}\n", s.a.x, s.b.x);
    }
    std::fs::write(&scene, text).unwrap();
    let mtx = dir.join("F.mtx");
    let out = Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .arg("matrix")
        .arg(&scene)
        .arg("--mtx")
        .arg(&mtx)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.starts_with("error: ") && e.contains("80000000000 bytes"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(!mtx.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A union of many surfaces is accumulated as one row: a box whose sides are cut into
/// more than MAX_SURFACES pieces in all, combined side by side, is computed on the
/// sampled path (its arrays are 4 × 4) and gives crossed strings.
#[test]
fn combined_surfaces_beyond_the_limit_are_accumulated_as_unions() {
    let per_side = MAX_SURFACES / 4 + 10;
    let names = ["floor", "right", "ceiling", "left"];
    let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
    let mut text = String::from("#penumbra-scene 2\nenclosure=1\n");
    for s in 0..4 {
        let (p, q) = (corners[s], corners[(s + 1) % 4]);
        let at = |i: usize| {
            if i == per_side {
                q
            } else {
                let t = i as f64 / per_side as f64;
                (p.0 + (q.0 - p.0) * t, p.1 + (q.1 - p.1) * t)
            }
        };
        for i in 0..per_side {
            let (a, b) = (at(i), at(i + 1));
            if i == 0 {
                text += &format!(
                    "{:?} {:?} {:?} {:?} name={}\n",
                    a.0, a.1, b.0, b.1, names[s]
                );
            } else {
                text += &format!(
                    "{:?} {:?} {:?} {:?} name={}{i} combine={}\n",
                    a.0, a.1, b.0, b.1, names[s], names[s]
                );
            }
        }
    }
    let scene = penumbra::scene::parse(text.as_bytes(), "many.scene").unwrap();
    assert!(scene.surfaces.len() > MAX_SURFACES);
    let m = matrix::compute_scene(
        &scene,
        &MatrixOptions {
            max_error: Some(1e-3),
            method: matrix::Method::Sampled,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(m.names, names);
    let (opposite, adjacent) = (2f64.sqrt() - 1.0, 1.0 - 0.5 * 2f64.sqrt());
    for i in 0..4 {
        for j in 0..4 {
            let want = match (i + 4 - j) % 4 {
                0 => 0.0,
                2 => opposite,
                _ => adjacent,
            };
            let e = m.error_estimate[i * 4 + j] + 1e-12;
            assert!(
                (m.get(i, j) - want).abs() <= e,
                "F[{i}][{j}] = {}",
                m.get(i, j)
            );
        }
    }
    // The exact path combines the surfaces' own matrix, so it is held to the limit.
    let exact = MatrixOptions {
        method: matrix::Method::Exact,
        ..Default::default()
    };
    assert!(matches!(
        matrix::compute_scene(&scene, &exact),
        Err(MatrixError::TooManySurfaces { .. })
    ));
}

/// Pairs inside one union count in its diagonal entry: the floor and the right wall of
/// the unit box combined see each other, F_cc = (A_f F_fr + A_r F_rf) / (A_f + A_r).
#[test]
fn a_union_sees_itself_where_its_members_see_each_other() {
    let text =
        "#penumbra-scene 2\nenclosure=1\n0 0 1 0 name=corner\n1 0 1 1 name=right combine=corner\n\
        1 1 0 1 name=ceiling\n0 1 0 0 name=left\n";
    let scene = penumbra::scene::parse(text.as_bytes(), "corner.scene").unwrap();
    let adjacent = 1.0 - 0.5 * 2f64.sqrt();
    for opts in [
        MatrixOptions {
            max_error: Some(1e-6),
            method: matrix::Method::Sampled,
            ..Default::default()
        },
        MatrixOptions {
            method: matrix::Method::Exact,
            ..Default::default()
        },
    ] {
        let m = matrix::compute_scene(&scene, &opts).unwrap();
        assert_eq!(m.names, ["corner", "ceiling", "left"]);
        let e = m.error_estimate[0] + 1e-12;
        assert!((m.get(0, 0) - adjacent).abs() <= e, "{}", m.get(0, 0));
        for i in 0..3 {
            assert!((m.row_sum(i) - 1.0).abs() < 1e-9, "{}", m.row_sum(i));
        }
    }
}
