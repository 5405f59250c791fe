//! VTK XML: vtkio-encoded files round trip; ParaView's raw appended encoding reads.

mod common;

use std::io::Write;

use meshmatch_mesh::{CellType, DataArray};

#[test]
fn vtu_round_trips_everything_it_can_hold() {
    let dir = tempfile::tempdir().unwrap();
    let mut mesh = common::catalog::mesh_of(CellType::ALL);
    mesh.node_sets.insert("tips".into(), vec![3, 7]);
    mesh.element_sets.insert("quadratic".into(), vec![4, 5, 6]);
    mesh.node_ids = Some((0..mesh.n_points() as u64).map(|i| 100 + 2 * i).collect());
    mesh.point_data.push(DataArray::f64("u", 3, (0..3 * mesh.n_points()).map(|i| i as f64 * 0.1).collect()));
    mesh.cell_data.push(DataArray::i64("big", 1, vec![1 << 40, 2, 3, 4, 5, 6, 7]));
    let path = dir.path().join("m.vtu");
    assert!(meshmatch_io::write_mesh(&mesh, &path).unwrap().is_empty());
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("vtkZLibDataCompressor") && text.contains("format=\"binary\""), "{}", &text[..300]);
    // VTK's own id type; meshio turns UInt64 connectivity into float64.
    for name in ["connectivity", "offsets"] {
        assert!(text.contains(&format!("type=\"Int64\" Name=\"{name}\"")), "{name}");
    }
    assert_eq!(meshmatch_io::read_mesh(&path).unwrap(), mesh);
}

/// One hex8 with a cell array, in ParaView's raw appended layout.
fn raw_appended(zlib: bool) -> Vec<u8> {
    let pts: Vec<f64> =
        vec![0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0., 0., 0., 1., 1., 0., 1., 1., 1., 1., 0., 1., 1.];
    let arrays: Vec<Vec<u8>> = vec![
        pts.iter().flat_map(|x| x.to_le_bytes()).collect(),
        (0i64..8).flat_map(|x| x.to_le_bytes()).collect(),
        8i64.to_le_bytes().to_vec(),
        vec![12u8],
        7i32.to_le_bytes().to_vec(),
    ];
    let mut blob = Vec::new();
    let mut offsets = Vec::new();
    for a in &arrays {
        offsets.push(blob.len());
        if zlib {
            let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
            e.write_all(a).unwrap();
            let c = e.finish().unwrap();
            for h in [1u64, a.len() as u64, a.len() as u64, c.len() as u64] {
                blob.extend(h.to_le_bytes());
            }
            blob.extend(c);
        } else {
            blob.extend((a.len() as u64).to_le_bytes());
            blob.extend(a);
        }
    }
    let comp = if zlib { " compressor=\"vtkZLibDataCompressor\"" } else { "" };
    let head = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\"{comp}>\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"8\" NumberOfCells=\"1\">\n<CellData>\n<DataArray type=\"Int32\" Name=\"material\" format=\"appended\" offset=\"{}\"/>\n</CellData>\n<Points>\n<DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"appended\" offset=\"{}\"/>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\"{}\"/>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\"{}\"/>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"appended\" offset=\"{}\"/>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_",
        offsets[4], offsets[0], offsets[1], offsets[2], offsets[3]
    );
    let mut f = head.into_bytes();
    f.extend(blob);
    f.extend(b"\n</AppendedData>\n</VTKFile>\n");
    f
}

#[test]
fn paraview_raw_appended_reads_plain_and_zlib() {
    let dir = tempfile::tempdir().unwrap();
    for zlib in [false, true] {
        let path = dir.path().join(format!("raw{zlib}.vtu"));
        std::fs::write(&path, raw_appended(zlib)).unwrap();
        let mesh = meshmatch_io::read_mesh(&path).unwrap_or_else(|e| panic!("zlib={zlib}: {e}"));
        assert_eq!(mesh.cell_types, vec![CellType::Hex8]);
        assert_eq!(mesh.connectivity, (0..8).collect::<Vec<_>>());
        assert_eq!(mesh.points[6], [1.0, 1.0, 1.0]);
        assert_eq!(mesh.materials, vec![7]);
        // Truncated: an error naming a byte offset, not a panic.
        let b = raw_appended(zlib);
        std::fs::write(&path, &b[..b.len() - 40]).unwrap();
        let e = meshmatch_io::read_mesh(&path).unwrap_err().to_string();
        assert!(e.contains("byte") || e.contains("zlib"), "{e}");
    }
}

#[test]
fn vtp_surface_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let s = meshmatch_mesh::Surface {
        vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        triangles: vec![[0, 2, 1], [0, 1, 3]],
        normals: Some(vec![[0.0, 0.0, 1.0]; 4]),
    };
    let path = dir.path().join("s.vtp");
    meshmatch_io::write_surface(&s, &path).unwrap();
    assert_eq!(meshmatch_io::read_surface(&path).unwrap(), s);
}

/// The bytes `write_mesh` puts at `path` when run in a pool of `threads` threads.
fn write_with_threads(mesh: &meshmatch_mesh::Mesh, path: &std::path::Path, threads: usize) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| meshmatch_io::write_mesh(mesh, path)).unwrap();
    std::fs::read(path).unwrap()
}

#[test]
fn vtu_blocks_compress_to_the_same_bytes_at_any_thread_count() {
    // 8,000 hex8: every array spans several 32 KiB zlib blocks.
    let (points, cubes) = meshmatch_synth::cube_grid([20, 20, 20], 1.5);
    let mut mesh = meshmatch_mesh::Mesh::new(points);
    for c in &cubes {
        mesh.push_cell(CellType::Hex8, c);
    }
    mesh.point_data.push(DataArray::f64("x", 1, mesh.points.iter().map(|p| p[0] * p[1]).collect()));
    let dir = tempfile::tempdir().unwrap();
    let write =
        |threads: usize| write_with_threads(&mesh, &dir.path().join(format!("t{threads}.vtu")), threads);
    let one = write(1);
    assert!(one.len() > 100_000, "{} bytes", one.len());
    assert_eq!(write(3), one);
    assert_eq!(meshmatch_io::read_mesh(&dir.path().join("t3.vtu")).unwrap(), mesh);
}

#[test]
fn legacy_vtk_lines_are_the_same_bytes_at_any_thread_count() {
    // 30,000 hex8 (several parallel blocks of lines) with a vector point array and an integer cell array.
    let (points, cubes) = meshmatch_synth::cube_grid([30, 40, 25], 0.7);
    let mut mesh = meshmatch_mesh::Mesh::new(points);
    for c in &cubes {
        mesh.push_cell_with_material(CellType::Hex8, c, 3);
    }
    let u: Vec<f64> = mesh.points.iter().flat_map(|p| [p[0] / 3.0, -p[1], 1e-7 * p[2]]).collect();
    mesh.point_data.push(DataArray::f64("u", 3, u));
    let dir = tempfile::tempdir().unwrap();
    let write = |threads: usize| {
        String::from_utf8(write_with_threads(&mesh, &dir.path().join(format!("t{threads}.vtk")), threads))
            .unwrap()
    };
    let one = write(1);
    // The line of the last node, as a sequential writer prints it.
    let p = mesh.points[mesh.n_points() - 1];
    let first: Vec<String> = mesh.cell(0).iter().map(|n| n.to_string()).collect();
    let last = format!("{:?} {:?} {:?}\nCELLS 30000 270000\n8 {}\n", p[0], p[1], p[2], first.join(" "));
    assert_eq!(first[..4], ["0", "1", "32", "31"]);
    assert!(one.contains(&last), "{}", &one[..200]);
    assert_eq!(write(2), one);
    assert_eq!(meshmatch_io::read_mesh(&dir.path().join("t2.vtk")).unwrap(), mesh);
}
