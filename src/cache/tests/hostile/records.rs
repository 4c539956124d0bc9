//! Hostile root, node, segment and table records, the hash, and the accessors.

use super::*;

// ---- the root and the records ----

/// C-ROOT: the root spans every segment at depth 0.
#[test]
fn bad_root() {
    let b = medium();
    let e = open_err(&edit_node(&b, 0, |n| n.depth = 1));
    assert!(
        matches!(e, CacheError::BadRoot { field: "depth", .. }),
        "{e}"
    );
    let e = open_err(&edit_node(&b, 0, |n| n.seg_count -= 1));
    assert!(
        matches!(
            e,
            CacheError::BadRoot {
                field: "seg_count",
                ..
            }
        ),
        "{e}"
    );
    let e = open_err(&edit_node(&b, 0, |n| n.seg_start = 1));
    assert!(
        matches!(
            e,
            CacheError::SegmentRange { .. } | CacheError::BadRoot { .. }
        ),
        "{e}"
    );
    // The root's own indices are followed by open.
    let e = open_err(&edit_node(&b, 0, |n| n.first_child = 0));
    assert!(matches!(e, CacheError::ChildRange { node: 0, .. }), "{e}");
}

/// C-NODE-CHILDREN: children after the node and inside the node table; a leaf's first_child is 0.
#[test]
fn child_range_outside() {
    let b = medium();
    for (node, first, count) in [
        (1, 19, 4),
        (1, 1, 4),
        (2, 0, 4),
        (3, u32::MAX, 2),
        (4, 20, u32::MAX),
    ] {
        let bad = edit_node(&b, node, |n| {
            n.first_child = first;
            n.child_count = count;
        });
        let c = Cache::from_bytes(&bad).unwrap();
        let e = c.node(node).unwrap_err();
        assert!(
            matches!(e, CacheError::ChildRange { node: n, .. } if n == node as u64),
            "{e}"
        );
        let e = c.verify().unwrap_err();
        assert!(matches!(e, CacheError::ChildRange { .. }), "{e}");
        assert!(c.to_baked().is_err());
    }
    let e = verify_err(&edit_node(&b, 7, |n| n.first_child = 9));
    assert!(
        matches!(
            e,
            CacheError::ChildRange {
                node: 7,
                first_child: 9,
                child_count: 0,
                ..
            }
        ),
        "{e}"
    );
}

/// C-NODE-SEGMENTS: segment ranges inside the segment table.
#[test]
fn seg_range_outside() {
    let b = medium();
    for (start, count) in [(31, 2), (32, 1), (u32::MAX, u32::MAX), (0, 33)] {
        let bad = edit_node(&b, 6, |n| {
            n.seg_start = start;
            n.seg_count = count;
        });
        let c = Cache::from_bytes(&bad).unwrap();
        let e = c.node(6).unwrap_err();
        assert!(
            matches!(
                e,
                CacheError::SegmentRange {
                    node: 6,
                    segment_count: 32,
                    ..
                }
            ),
            "{e}"
        );
        assert!(matches!(
            c.verify().unwrap_err(),
            CacheError::SegmentRange { .. }
        ));
    }
}

/// C-NODE-ROW, C-ROWS: table rows: below table_rows for internal nodes, u32::MAX for leaves.
#[test]
fn table_row_outside() {
    let b = medium();
    for (node, row) in [(1, 5), (1, u32::MAX), (2, 1000), (5, 0), (20, 3)] {
        let bad = edit_node(&b, node, |n| n.table_row = row);
        let c = Cache::from_bytes(&bad).unwrap();
        let e = c.node(node).unwrap_err();
        assert!(
            matches!(e, CacheError::TableRow { node: n, table_row, .. } if n == node as u64 && table_row == row),
            "{e}"
        );
        assert!(matches!(
            c.verify().unwrap_err(),
            CacheError::TableRow { .. }
        ));
    }
    // Rows used twice (and so one unused).
    let e = verify_err(&edit_node(&b, 2, |n| n.table_row = 1));
    assert!(matches!(e, CacheError::TableRowUse { row: 1, .. }), "{e}");
}

/// C-NODE-BOX: boxes finite with min <= max.
#[test]
fn bad_boxes() {
    let b = medium();
    for (i, f) in [(0usize, f64::NAN), (3, f64::INFINITY), (7, -1e300)] {
        let bad = edit_node(&b, i, |n| n.max[1] = f);
        match Cache::from_bytes(&bad) {
            Ok(c) => {
                assert!(matches!(c.node(i).unwrap_err(), CacheError::BadBox { .. }));
                assert!(matches!(c.verify().unwrap_err(), CacheError::BadBox { .. }));
            }
            Err(e) => assert!(
                i == 0 && matches!(e, CacheError::BadBox { node: 0, .. }),
                "{e}"
            ),
        }
    }
}

/// C-TREE: the tree: every node reached exactly once from the root, depths, children that
/// tile their parent's segments inside its box.
#[test]
fn tree_shape() {
    let b = medium();
    // Node 2's children are node 1's: nodes 9..13 reached twice.
    let e = verify_err(&edit_node(&b, 2, |n| n.first_child = 5));
    assert!(matches!(e, CacheError::TreeShape { node: 5, .. }), "{e}");
    // Root with 3 children: node 4 and its subtree unreachable, segments not tiled.
    let e = verify_err(&edit_node(&b, 0, |n| n.child_count = 3));
    assert!(matches!(e, CacheError::TreeShape { .. }), "{e}");
    let e = verify_err(&edit_node(&b, 6, |n| n.depth = 3));
    assert!(matches!(e, CacheError::TreeShape { node: 6, .. }), "{e}");
    assert!(e.to_string().contains("depth"), "{e}");
    let e = verify_err(&edit_node(&b, 6, |n| n.seg_start += 1));
    assert!(matches!(e, CacheError::TreeShape { node: 6, .. }), "{e}");
    let e = verify_err(&edit_node(&b, 6, |n| n.max[0] += 100.0));
    assert!(matches!(e, CacheError::TreeShape { node: 6, .. }), "{e}");
    assert!(e.to_string().contains("box"), "{e}");
}

/// C-SEGMENT: segments: a scene's segments (finite, within the scene format's coordinate
/// cap, non-degenerate, t in [0, 1]), inside the leaf's box, scene indices a permutation.
#[test]
fn bad_segments() {
    let b = medium();
    type Edit = fn(&mut SegmentRecord);
    let edits: [(&str, Edit); 8] = [
        ("not finite", |s| s.a[0] = f64::NAN),
        ("not finite", |s| s.b[1] = f64::NEG_INFINITY),
        ("coordinate limit", |s| s.a[0] = 1e200),
        ("zero-length", |s| s.b = s.a),
        ("transmittance", |s| s.t = 1.5),
        ("transmittance", |s| s.t = f64::NAN),
        ("outside its leaf's box", |s| s.a[0] += 1000.0),
        ("out of range", |s| s.scene_index = 32),
    ];
    for (what, f) in edits {
        let e = verify_err(&edit_segment(&b, 9, f));
        assert!(
            matches!(e, CacheError::BadSegment { index: 9, .. }),
            "{what}: {e}"
        );
        assert!(e.to_string().contains(what), "{what}: {e}");
    }
    let dup = Cache::from_bytes(&b)
        .unwrap()
        .segment(3)
        .unwrap()
        .scene_index;
    let e = verify_err(&edit_segment(&b, 20, |s| s.scene_index = dup));
    assert!(
        matches!(e, CacheError::BadSegment { .. }) && e.to_string().contains("used twice"),
        "{e}"
    );
}

/// C-TABLES: table values finite.
#[test]
fn non_finite_tables() {
    let b = medium();
    let (_, h) = header_of(&b);
    // Row 3, kind 2, sample 1 with kinds = 4, n_theta = 2.
    let at = h.sections[2].offset as usize + ((3 * 4 + 2) * 2 + 1) * 4;
    for v in [f32::NAN, f32::INFINITY] {
        let e = verify_err(&edit(&b, |x| {
            x[at..at + 4].copy_from_slice(&v.to_le_bytes())
        }));
        assert!(
            matches!(e, CacheError::NonFiniteTable { row: 3, kind: 2, sample: 1, offset, .. } if offset == at as u64),
            "{e}"
        );
    }
}

/// C-HASH, C-VERIFY: the content hash: any change to the bytes is caught by verify.
#[test]
fn hash_mismatch() {
    let b = medium();
    let (_, h) = header_of(&b);
    let mut v = b.to_vec();
    let at = h.sections[2].offset as usize;
    v[at] ^= 1; // a table value, still finite
    let bad = AlignedBytes::from_slice(&v);
    let c = Cache::from_bytes(&bad).unwrap();
    let e = c.verify().unwrap_err();
    assert!(matches!(e, CacheError::HashMismatch { .. }), "{e}");
    assert!(e.to_string().contains("bytes 24..56"));
    // The stored hash itself damaged.
    let mut v = b.to_vec();
    v[40] ^= 0x10;
    let c = Cache::from_bytes(AlignedBytes::from_slice(&v)).unwrap();
    assert!(matches!(
        c.verify().unwrap_err(),
        CacheError::HashMismatch { .. }
    ));
}

/// Caller-supplied indices beyond the cache.
#[test]
fn accessor_indices_out_of_range() {
    let b = medium();
    let c = Cache::from_bytes(&b).unwrap();
    assert!(matches!(
        c.node(21).unwrap_err(),
        CacheError::IndexOutOfRange {
            what: "node",
            index: 21,
            limit: 21
        }
    ));
    assert!(matches!(
        c.node(usize::MAX).unwrap_err(),
        CacheError::IndexOutOfRange { .. }
    ));
    assert!(matches!(
        c.segment(32).unwrap_err(),
        CacheError::IndexOutOfRange {
            what: "segment",
            ..
        }
    ));
    assert!(matches!(
        c.table(5, 0).unwrap_err(),
        CacheError::IndexOutOfRange {
            what: "table row",
            ..
        }
    ));
    assert!(matches!(
        c.table(0, 4).unwrap_err(),
        CacheError::IndexOutOfRange {
            what: "table kind",
            ..
        }
    ));
    assert_eq!(c.table(4, 3).unwrap().len(), 2);
    let leaf = *c.node(20).unwrap();
    assert!(c.node_table(&leaf, 0).is_err());
    let forged = NodeRecord {
        seg_start: 30,
        seg_count: 5,
        ..leaf
    };
    assert!(matches!(
        c.segments(&forged).unwrap_err(),
        CacheError::IndexOutOfRange { .. }
    ));
}
