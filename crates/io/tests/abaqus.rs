//! Abaqus decks: modelled keywords, verbatim blocks, includes, sets, sections.

mod common;

use common::catalog;
use meshmatch_mesh::CellType;

const DECK: &str = "\
*HEADING
 a test deck
** a comment
  ** a comment with leading blanks
*NODE, NSET=ALLN
1, 0.0, 0.0, 0.0
2, 1.0, 0.0, 0.0
3, 1.0, 1.0, 0.0
4, 0.0, 1.0, 0.0
5, 0.0, 0.0, 1.0
6, 1.0, 0.0, 1.0
7, 1.0, 1.0, 1.0
8, 0.0, 1.0, 1.0
*INCLUDE, INPUT=more_nodes.inp
*ELEMENT, TYPE=C3D8R, ELSET=BLOCK
10, 1, 2, 3, 4, 5, 6, 7, 8
*ELEMENT, TYPE=C3D6, ELSET=ROOF
11, 5, 6, 8, 9, 10, 11
** the roof wedge above
*NSET, NSET=BASE, GENERATE
1, 4, 1
*NSET, NSET=TOP
5, 6, 7, 8, 9, BASE
*ELSET, ELSET=EVERYTHING
BLOCK, 11
*SOLID SECTION, ELSET=BLOCK, MATERIAL=STEEL
,
*SOLID SECTION, ELSET=ROOF, MATERIAL=RUBBER
*MATERIAL, NAME=STEEL
*ELASTIC
210000.0, 0.3
*MATERIAL, NAME=RUBBER
*ELASTIC
1.0, 0.49
** STEP
*STEP
*STATIC
*BOUNDARY
BASE, 1, 3
*END STEP
";

fn write_deck(dir: &std::path::Path) -> std::path::PathBuf {
    std::fs::write(
        dir.join("more_nodes.inp"),
        "** included\n9, 0.0, 0.0, 2.0\n 10, 1.0, 0.0, 2.0\n11, 0.0, 1.0, 2.0\n",
    )
    .unwrap();
    let p = dir.join("deck.inp");
    std::fs::write(&p, DECK).unwrap();
    p
}

#[test]
fn deck_reads_modelled_keywords() {
    let dir = tempfile::tempdir().unwrap();
    let (mesh, _) = meshmatch_io::read_mesh_with_warnings(&write_deck(dir.path())).unwrap();
    assert_eq!(mesh.n_points(), 11);
    assert_eq!(mesh.cell_types, vec![CellType::Hex8, CellType::Wedge6]);
    assert_eq!(mesh.element_ids, Some(vec![10, 11]));
    assert_eq!(mesh.cell(1), &[4, 5, 7, 8, 9, 10]);
    assert_eq!(mesh.node_sets["BASE"], vec![0, 1, 2, 3]);
    assert_eq!(mesh.node_sets["TOP"], (0..9).collect::<Vec<_>>());
    // The included data lines continue the *NODE block.
    assert_eq!(mesh.node_sets["ALLN"], (0..11).collect::<Vec<_>>());
    assert_eq!(mesh.element_sets["EVERYTHING"], vec![0, 1]);
    assert_eq!(mesh.materials, vec![1, 2]);
    let texts: Vec<&str> = mesh
        .verbatim
        .iter()
        .filter(|v| v.format == "abaqus" || v.format.starts_with("abaqus:after "))
        .map(|v| v.text.as_str())
        .collect();
    // Comments before modelled blocks are kept too, anchored after the block before them.
    assert!(texts.contains(&"** included\n") && texts.contains(&"** the roof wedge above\n"), "{texts:?}");
    assert!(
        texts[0].starts_with("*HEADING\n a test deck\n** a comment\n  ** a comment with leading blanks\n"),
        "{texts:?}"
    );
    assert!(texts.iter().any(|t| t.contains("*ELASTIC\n210000.0, 0.3")));
    assert!(texts.iter().any(|t| t.contains("1.0, 0.49\n** STEP\n*STEP\n*STATIC\n")), "{texts:?}");
}

#[test]
fn deck_round_trips_with_verbatim_blocks_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = meshmatch_io::read_mesh(&write_deck(dir.path())).unwrap();
    let out = dir.path().join("out.inp");
    let w = meshmatch_io::write_mesh(&mesh, &out).unwrap();
    assert!(w.is_empty(), "{w:?}");
    let back = meshmatch_io::read_mesh(&out).unwrap();
    assert_eq!(back, mesh);
    let text = std::fs::read_to_string(&out).unwrap();
    let pos = |s: &str| text.find(s).unwrap_or_else(|| panic!("'{s}' missing from\n{text}"));
    assert!(pos("*HEADING") < pos("*NODE"));
    assert!(pos("*ELEMENT, TYPE=C3D8R") < pos("*SOLID SECTION, ELSET=BLOCK, MATERIAL=STEEL"));
    assert!(pos("*SOLID SECTION, ELSET=BLOCK") < pos("*MATERIAL, NAME=STEEL"));
    assert!(pos("*MATERIAL, NAME=RUBBER") < pos("*STEP") && pos("*BOUNDARY\nBASE, 1, 3") < pos("*END STEP"));
}

#[test]
fn every_kind_round_trips_with_generated_sections() {
    let dir = tempfile::tempdir().unwrap();
    let mut mesh = catalog::mesh_of(CellType::ALL);
    mesh.node_sets.insert("a set with spaces".into(), vec![0, 5]);
    mesh.element_sets.insert("quadratic".into(), vec![4, 5, 6]);
    mesh.unit = Some(meshmatch_mesh::Unit::Metre);
    let out = dir.path().join("all.inp");
    let w = meshmatch_io::write_mesh(&mesh, &out).unwrap();
    assert_eq!(w.len(), 7, "one warning per material without *MATERIAL: {w:?}");
    let back = meshmatch_io::read_mesh(&out).unwrap();
    assert_eq!(back.points, mesh.points);
    assert_eq!(back.cell_types, mesh.cell_types);
    assert_eq!(back.connectivity, mesh.connectivity);
    assert_eq!(back.materials, mesh.materials);
    assert_eq!(back.node_sets, mesh.node_sets);
    assert_eq!(back.element_sets, mesh.element_sets);
    assert_eq!(back.unit, mesh.unit);
    // A second pass is stable.
    let out2 = dir.path().join("again.inp");
    meshmatch_io::write_mesh(&back, &out2).unwrap();
    assert_eq!(meshmatch_io::read_mesh(&out2).unwrap(), back);
}

#[test]
fn hex20_data_lines_continue() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = catalog::mesh_of(&[CellType::Hex20]);
    let out = dir.path().join("h.inp");
    meshmatch_io::write_mesh(&mesh, &out).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("*ELEMENT, TYPE=C3D20\n1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,\n16, 17, 18, 19, 20\n"), "{text}");
}

#[test]
#[ignore = "full suite: needs ../shared/data"]
fn femur_surface_inp_reads() {
    let s = meshmatch_io::read_surface(&common::shared_data().join("femur-atlas/prox_femur.inp")).unwrap();
    assert_eq!((s.vertices.len(), s.triangles.len()), (4642, 9212));
}

/// Unmodelled blocks between modelled ones, and one (`*STEP`) after a set written earlier
/// than the section before it.
const IN_PLACE: &str = "\
*HEADING
in place
*NODE
1, 0.0, 0.0, 0.0
2, 1.0, 0.0, 0.0
3, 0.0, 1.0, 0.0
4, 0.0, 0.0, 1.0
** nodes done
*MATERIAL, NAME=BONE
*ELASTIC
17000.0, 0.3
*ELEMENT, TYPE=C3D4, ELSET=A
1, 1, 2, 3, 4
*ORIENTATION, NAME=ORI
0., 0., 1., 0., 1., 0.
** the fixed nodes
*NSET, NSET=FIXED
1, 2
*BOUNDARY
FIXED, 1, 3
*NSET, NSET=LOAD
4
*SOLID SECTION, ELSET=A, MATERIAL=BONE, ORIENTATION=ORI
,
*MATERIAL, NAME=OTHER
*NSET, NSET=LATE
3
** history
*STEP
*STATIC
*CLOAD
LOAD, 3, -10.0
*END STEP
";

#[test]
fn unmodelled_blocks_are_written_back_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let deck = dir.path().join("in.inp");
    std::fs::write(&deck, IN_PLACE).unwrap();
    let mesh = meshmatch_io::read_mesh(&deck).unwrap();
    let anchors: Vec<(&str, &str)> = mesh
        .verbatim
        .iter()
        .filter(|v| v.format == "abaqus" || v.format.starts_with("abaqus:after"))
        .map(|v| (v.format.as_str(), v.text.lines().next().unwrap()))
        .collect();
    assert_eq!(
        anchors,
        [
            ("abaqus", "*HEADING"),
            ("abaqus:after node", "** nodes done"),
            ("abaqus:after element", "*ORIENTATION, NAME=ORI"),
            ("abaqus:after nset FIXED", "*BOUNDARY"),
            ("abaqus:after section A", "*MATERIAL, NAME=OTHER"),
            ("abaqus:after nset LATE", "** history"),
        ]
    );
    let out = dir.path().join("out.inp");
    assert!(meshmatch_io::write_mesh(&mesh, &out).unwrap().is_empty());
    let text = std::fs::read_to_string(&out).unwrap();
    let pos = |s: &str| text.find(s).unwrap_or_else(|| panic!("'{s}' missing from\n{text}"));
    let order = [
        "*HEADING\nin place\n",
        "*NODE\n",
        "** nodes done\n*MATERIAL, NAME=BONE\n*ELASTIC\n17000.0, 0.3\n*ELEMENT, TYPE=C3D4\n",
        "*ORIENTATION, NAME=ORI\n0., 0., 1., 0., 1., 0.\n** the fixed nodes\n",
        "*NSET, NSET=FIXED\n1, 2\n*BOUNDARY\nFIXED, 1, 3\n*NSET, NSET=LATE\n",
        "*NSET, NSET=LOAD\n",
        "*ELSET, ELSET=A\n",
        "*SOLID SECTION, ELSET=A, MATERIAL=BONE, ORIENTATION=ORI\n,\n*MATERIAL, NAME=OTHER\n** history\n*STEP\n",
        "*END STEP\n",
    ];
    for w in order.windows(2) {
        assert!(pos(w[0]) < pos(w[1]), "'{}' before '{}' in\n{text}", w[0], w[1]);
    }
    let back = meshmatch_io::read_mesh(&out).unwrap();
    assert_eq!(
        (&back.points, &back.connectivity, &back.node_sets),
        (&mesh.points, &mesh.connectivity, &mesh.node_sets)
    );
    assert_eq!((&back.element_sets, &back.materials), (&mesh.element_sets, &mesh.materials));
    // What we write reads back to the same anchors, so a second pass writes the same text.
    let again = dir.path().join("again.inp");
    meshmatch_io::write_mesh(&back, &again).unwrap();
    assert_eq!(std::fs::read_to_string(&again).unwrap(), text);
}
