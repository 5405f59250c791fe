//! Catalog of small meshes x every writable format: write, read back, compare.

mod common;

use std::path::Path;

use common::{corner_dets, signed_volume};
use meshmatch_mesh::{CellType, DataArray, Mesh};

/// One valid element of each linear kind, side by side, sharing no nodes.
fn all_linear_kinds() -> Mesh {
    let mut m = Mesh::new(Vec::new());
    let add = |m: &mut Mesh, kind: CellType, pts: &[[f64; 3]], x0: f64, mat: i32| {
        let base = m.points.len();
        m.points.extend(pts.iter().map(|p| [p[0] + x0, p[1] + 0.25 * x0, p[2] - 0.5]));
        let nodes: Vec<usize> = (base..base + pts.len()).collect();
        m.push_cell_with_material(kind, &nodes, mat);
    };
    add(
        &mut m,
        CellType::Tet4,
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        0.0,
        1,
    );
    add(
        &mut m,
        CellType::Pyramid5,
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, 0.7]],
        2.0,
        2,
    );
    // VTK wedge (as VTK 9 computes it): bottom 0-1-2 counter-clockwise seen from the top 3-4-5.
    add(
        &mut m,
        CellType::Wedge6,
        &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.1],
            [1.0, 0.0, 1.0],
            [0.0, 1.0, 1.0],
        ],
        4.0,
        3,
    );
    add(
        &mut m,
        CellType::Hex8,
        &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 1.0, 1.2],
            [0.0, 1.0, 1.0],
        ],
        6.0,
        4,
    );
    m
}

fn assert_positive(mesh: &Mesh, what: &str) {
    for i in 0..mesh.n_cells() {
        let v = signed_volume(mesh, i);
        assert!(v > 0.0, "{what}: cell {i} ({}) has volume {v}", mesh.cell_type(i));
        let dets = corner_dets(mesh, i);
        assert!(
            dets.iter().all(|&d| d > 0.0),
            "{what}: cell {i} ({}) corner dets {dets:?}",
            mesh.cell_type(i)
        );
    }
}

fn roundtrip(mesh: &Mesh, path: &Path) -> Mesh {
    let warnings =
        meshmatch_io::write_mesh(mesh, path).unwrap_or_else(|e| panic!("write {}: {e}", path.display()));
    let back = meshmatch_io::read_mesh(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    let _ = warnings;
    back
}

#[test]
fn catalog_is_positive() {
    assert_positive(&all_linear_kinds(), "catalog");
}

#[test]
fn legacy_vtk_keeps_everything() {
    let dir = tempfile::tempdir().unwrap();
    let mut mesh = all_linear_kinds();
    mesh.node_sets.insert("base with space".into(), vec![0, 1, 2]);
    mesh.element_sets.insert("solid".into(), vec![1, 3]);
    mesh.node_ids = Some((0..mesh.n_points() as u64).map(|i| 10 + 3 * i).collect());
    mesh.element_ids = Some(vec![5, 6, 7, 9]);
    mesh.unit = Some(meshmatch_mesh::Unit::Metre);
    mesh.point_data.push(DataArray::f64(
        "temperature",
        1,
        (0..mesh.n_points()).map(|i| i as f64 / 3.0).collect(),
    ));
    mesh.cell_data.push(DataArray::i64("layer", 2, vec![1, 2, 3, 4, 5, 6, 7, 8]));
    let back = roundtrip(&mesh, &dir.path().join("m.vtk"));
    assert_eq!(back, mesh);
}

#[test]
fn ansys_pair_round_trips_every_linear_kind() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = all_linear_kinds();
    let path = dir.path().join("m.elem");
    let warnings = meshmatch_io::write_mesh(&mesh, &path).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let (back, read_warnings) = meshmatch_io::read_mesh_with_warnings(&dir.path().join("m.node")).unwrap();
    assert!(read_warnings.is_empty(), "{read_warnings:?}");
    assert_eq!(back.points, mesh.points);
    assert_eq!(back.cell_types, mesh.cell_types);
    assert_eq!(back.connectivity, mesh.connectivity);
    assert_eq!(back.materials, mesh.materials);
    assert_positive(&back, "ansys");
}

#[test]
fn ansys_wedge_in_ansys_winding_reads_positive() {
    // A prism as a degenerate brick, IJK counter-clockwise seen from MNO (ANSYS's convention),
    // together with a hex so that the file is not uniformly mirrored.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("w.node"),
        "       1 0.0 0.0 0.0\n       2 1.0 0.0 0.0\n       3 0.0 1.0 0.0\n       4 0.0 0.0 1.0\n       5 1.0 0.0 1.0\n       6 0.0 1.0 1.0\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("w.elem"),
        "     1     2     3     3     4     5     6     6     1     1     1     0     0     1\n",
    )
    .unwrap();
    let mesh = meshmatch_io::read_mesh(&dir.path().join("w.elem")).unwrap();
    assert_eq!(mesh.cell_types, vec![CellType::Wedge6]);
    assert_positive(&mesh, "ansys wedge");
}

#[test]
fn tetgen_round_trips_tets_with_regions() {
    let dir = tempfile::tempdir().unwrap();
    let mut mesh =
        Mesh::new(vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]]);
    mesh.push_cell_with_material(CellType::Tet4, &[0, 1, 2, 3], 2);
    mesh.push_cell_with_material(CellType::Tet4, &[1, 2, 3, 4], 5);
    let path = dir.path().join("t.ele");
    assert!(meshmatch_io::write_mesh(&mesh, &path).unwrap().is_empty());
    let back = meshmatch_io::read_mesh(&dir.path().join("t.node")).unwrap();
    assert_eq!(back.points, mesh.points);
    assert_eq!(back.connectivity, mesh.connectivity);
    assert_eq!(back.materials, vec![2, 5]);
}

#[test]
fn gmsh_every_version_and_encoding_keeps_everything() {
    let dir = tempfile::tempdir().unwrap();
    let mut mesh = common::catalog::mesh_of(CellType::ALL);
    mesh.node_sets.insert("tips".into(), vec![3, 7]);
    mesh.element_sets.insert("linear".into(), vec![0, 1, 2, 3]);
    mesh.element_sets.insert("quadratic".into(), vec![4, 5, 6]);
    mesh.node_ids = Some((0..mesh.n_points() as u64).map(|i| 100 + 2 * i).collect());
    mesh.element_ids = Some(vec![9, 8, 7, 6, 5, 4, 3]);
    mesh.point_data.push(DataArray::f64("u", 3, (0..3 * mesh.n_points()).map(|i| i as f64 * 0.1).collect()));
    for (fmt, name) in [
        (meshmatch_io::MeshFormat::Gmsh41, "a41.msh"),
        (meshmatch_io::MeshFormat::Gmsh41Binary, "b41.msh"),
        (meshmatch_io::MeshFormat::Gmsh22, "a22.msh"),
        (meshmatch_io::MeshFormat::Gmsh22Binary, "b22.msh"),
    ] {
        let path = dir.path().join(name);
        let w = meshmatch_io::write_mesh_as(&mesh, &path, fmt).unwrap();
        assert!(w.is_empty(), "{name}: {w:?}");
        let back = meshmatch_io::read_mesh(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(back, mesh, "{name}");
        assert_positive(&back, name);
    }
    // 4.1: each material is a physical group, so every volume entity has a physical tag
    // (meshio reads all-or-none) and the material tag comes first.
    let text = std::fs::read_to_string(dir.path().join("a41.msh")).unwrap();
    assert!(text.contains("3 3 \"material_1\"\n") && text.contains("3 9 \"material_7\"\n"), "{text}");
    let entities = &text[text.find("$Entities").unwrap()..text.find("$EndEntities").unwrap()];
    let rows: Vec<Vec<&str>> = entities.lines().skip(2).map(|l| l.split_whitespace().collect()).collect();
    assert_eq!(rows.len(), 7, "one entity per (material, sets)");
    for (i, r) in rows.iter().enumerate() {
        let sets = if i < 4 { "1" } else { "2" };
        assert_eq!(r[7..], ["2", &(i + 3).to_string(), sets, "0"], "entity {}", i + 1);
    }
}
