//! The exact fields against brute force, signs, gradients and bad input.

mod common;

use common::*;
use meshmatch_field::{DistanceField, Error, PointField, PointMetric, SurfaceField};
use meshmatch_mesh::Surface;
use proptest::prelude::*;
use std::sync::OnceLock;

fn coord() -> impl Strategy<Value = f64> {
    -10.0f64..10.0
}

fn point() -> impl Strategy<Value = [f64; 3]> {
    [coord(), coord(), coord()]
}

/// Random triangle soups, with some degenerate triangles (coincident or collinear vertices).
fn soup() -> impl Strategy<Value = Surface> {
    (
        prop::collection::vec(point(), 3..40),
        prop::collection::vec((0usize..1000, 0usize..1000, 0usize..1000, 0u8..6), 1..40),
    )
        .prop_map(|(mut vertices, tris)| {
            let n = vertices.len();
            let mut triangles = Vec::new();
            for (a, b, c, kind) in tris {
                let (a, b, c) = (a % n, b % n, c % n);
                match kind {
                    // Collinear: a new vertex on segment a–b.
                    0 => {
                        let (p, q) = (vertices[a], vertices[b]);
                        vertices.push([
                            0.3 * p[0] + 0.7 * q[0],
                            0.3 * p[1] + 0.7 * q[1],
                            0.3 * p[2] + 0.7 * q[2],
                        ]);
                        triangles.push([a, b, vertices.len() - 1]);
                    }
                    // Repeated index.
                    1 => triangles.push([a, a, b]),
                    _ => triangles.push([a, b, c]),
                }
            }
            Surface { vertices, triangles, normals: None }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn point_field_matches_brute_force(
        mut points in prop::collection::vec(point(), 1..200),
        dup in 0usize..200,
        queries in prop::collection::vec(point(), 1..50),
    ) {
        // Duplicate a point so ties occur.
        let d = points[dup % points.len()];
        points.push(d);
        let field = PointField::new(points.clone()).unwrap();
        let mut queries = queries;
        queries.push(d);
        queries.push([1e6, -1e6, 3e5]);
        for q in queries {
            let hit = field.query(q);
            let want = nearest_point_distance(q, &points);
            prop_assert!((hit.distance - want).abs() <= 1e-12, "{} vs {}", hit.distance, want);
            prop_assert!((dist(q, points[hit.index]) - want).abs() <= 1e-12);
            prop_assert_eq!(hit.closest, points[hit.index]);
            if hit.distance > 0.0 {
                let g = hit.gradient;
                prop_assert!((dot(g, g) - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn surface_field_matches_brute_force(s in soup(), queries in prop::collection::vec(point(), 1..40)) {
        let field = SurfaceField::new(&s).unwrap();
        let mut queries = queries;
        // Queries exactly on vertices, on edge midpoints, and far away.
        for t in s.triangles.iter().take(5) {
            let (a, b) = (s.vertices[t[0]], s.vertices[t[1]]);
            queries.push(a);
            queries.push([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])]);
        }
        queries.push([1e5, 2e5, -3e5]);
        for q in queries {
            let hit = field.query(q);
            let want = surface_distance(q, &s);
            let scale = 1.0 + want;
            prop_assert!((hit.distance.abs() - want).abs() <= 1e-12 * scale, "{:?}: {} vs {}", q, hit.distance, want);
            prop_assert!((dist(q, hit.closest) - want).abs() <= 1e-12 * scale);
            // The reported triangle holds the closest point.
            let t = s.triangles[hit.index];
            let on = triangle_distance(hit.closest, s.vertices[t[0]], s.vertices[t[1]], s.vertices[t[2]]);
            prop_assert!(on <= 1e-12 * scale, "closest point is {on} off its triangle");
            // The accelerated search and the crate's own brute force agree bit for bit on the distance.
            let (d2, _, _) = field.brute_force(q);
            prop_assert_eq!(hit.distance.abs(), d2.sqrt());
            // Starting from any triangle (or none) gives the same hit, bit for bit.
            for hint in [0, hit.index, s.triangles.len() - 1, usize::MAX] {
                prop_assert_eq!(field.query_near(q, hint), hit);
            }
        }
    }

    #[test]
    fn sphere_sign_and_distance(q in point()) {
        // A fine sphere of radius 5: |distance - (|q| - 5)| is bounded by the chord sag.
        static SPHERE: OnceLock<(Surface, SurfaceField)> = OnceLock::new();
        let (s, field) = SPHERE.get_or_init(|| {
            let s = sphere([0.0; 3], 5.0, 48, 96);
            let field = SurfaceField::new(&s).unwrap();
            (s, field)
        });
        prop_assert!(field.is_signed());
        let hit = field.query(q);
        let r = dot(q, q).sqrt();
        prop_assert!((hit.distance - (r - 5.0)).abs() < 0.03, "r {r}: {}", hit.distance);
        if (r - 5.0).abs() > 0.05 {
            prop_assert_eq!(hit.distance < 0.0, r < 5.0);
            // The gradient points away from the centre, inside and outside.
            prop_assert!(dot(hit.gradient, q) / r > 0.99);
        }
        prop_assert!((surface_distance(q, s) - hit.distance.abs()).abs() < 1e-12);
    }
}

#[test]
fn cube_signed_distances() {
    let field = SurfaceField::new(&cube()).unwrap();
    assert!(field.is_signed());
    let cases = [
        ([0.5, 0.5, 0.5], -0.5),
        ([0.5, 0.5, 0.1], -0.1),
        ([2.0, 0.5, 0.5], 1.0),
        ([-1.0, -1.0, -1.0], 3f64.sqrt()),
        ([-1.0, -1.0, 0.5], 2f64.sqrt()),
        ([1.0, 1.0, 1.0], 0.0),
        ([0.5, 0.0, 0.0], 0.0),
        ([0.9, 0.95, 0.5], -0.05),
    ];
    for (q, want) in cases {
        let hit = field.query(q);
        assert!((hit.distance - want).abs() < 1e-15, "{q:?}: {} vs {want}", hit.distance);
    }
    // Gradient at a corner region points along the diagonal; inside it points to the nearest face.
    let g = field.query([-1.0, -1.0, -1.0]).gradient;
    let s = -1.0 / 3f64.sqrt();
    assert!(g.iter().all(|&c| (c - s).abs() < 1e-15), "{g:?}");
    assert_eq!(field.query([0.5, 0.5, 0.1]).gradient, [0.0, 0.0, -1.0]);
    // On a vertex the gradient is the (outward) pseudonormal.
    let g = field.query([1.0, 1.0, 1.0]).gradient;
    assert!(g.iter().all(|&c| (c - 1.0 / 3f64.sqrt()).abs() < 1e-12), "{g:?}");
}

#[test]
fn gradient_matches_finite_differences() {
    let field = SurfaceField::new(&sphere([1.0, 2.0, 3.0], 4.0, 20, 40)).unwrap();
    let h = 1e-6;
    for q in [[7.0, 2.5, 3.1], [1.5, 2.2, 3.3], [-4.0, -4.0, 9.0]] {
        let g = field.query(q).gradient;
        for k in 0..3 {
            let (mut a, mut b) = (q, q);
            a[k] += h;
            b[k] -= h;
            let fd = (field.query(a).distance - field.query(b).distance) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-6, "{q:?} axis {k}: {fd} vs {}", g[k]);
        }
    }
}

#[test]
fn open_or_inconsistent_surfaces_are_unsigned() {
    let mut open = cube();
    open.triangles.truncate(10);
    let field = SurfaceField::new(&open).unwrap();
    assert!(!field.is_signed());
    assert_eq!(field.query([0.5, 0.5, 0.5]).distance, 0.5);
    let mut flipped = cube();
    flipped.triangles[3].swap(0, 1);
    assert!(!SurfaceField::new(&flipped).unwrap().is_signed());
    // The all-inward cube is closed and oriented: inside is then "outside".
    let mut inward = cube();
    inward.triangles.iter_mut().for_each(|t| t.swap(0, 1));
    let field = SurfaceField::new(&inward).unwrap();
    assert!(field.is_signed());
    assert_eq!(field.query([0.5, 0.5, 0.5]).distance, 0.5);
    assert_eq!(field.query([2.0, 0.5, 0.5]).distance, -1.0);
}

#[test]
fn degenerate_triangles_only() {
    // Collinear triangle and a triangle with three equal vertices.
    let s = Surface {
        vertices: vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 0.0, 0.0], [5.0, 5.0, 5.0]],
        triangles: vec![[0, 1, 2], [3, 3, 3]],
        normals: None,
    };
    let field = SurfaceField::new(&s).unwrap();
    assert_eq!(field.n_degenerate(), 2);
    let hit = field.query([1.5, 3.0, -4.0]);
    assert_eq!((hit.distance, hit.closest, hit.index), (5.0, [1.5, 0.0, 0.0], 0));
    let hit = field.query([5.0, 5.0, 7.0]);
    assert_eq!((hit.distance, hit.closest, hit.index), (2.0, [5.0, 5.0, 5.0], 1));
    assert_eq!(field.query([-3.0, 4.0, 0.0]).distance, 5.0);
}

#[test]
fn bad_input_gives_clear_errors() {
    assert_eq!(PointField::new(vec![]).unwrap_err(), Error::Empty("no points"));
    let err = PointField::new(vec![[0.0; 3], [1.0, f64::NAN, 0.0]]).unwrap_err();
    assert!(matches!(err, Error::NonFinite { what: "point", index: 1, .. }), "{err}");
    assert_eq!(err.to_string(), "point 1: coordinate [1.0, NaN, 0.0] is not finite");
    let err = PointField::new(vec![[f64::INFINITY, 0.0, 0.0]]).unwrap_err();
    assert!(matches!(err, Error::NonFinite { index: 0, .. }));

    let mut s = cube();
    s.triangles[7] = [0, 1, 8];
    let err = SurfaceField::new(&s).unwrap_err();
    assert_eq!(err, Error::TriangleIndex { triangle: 7, vertex: 8, n_vertices: 8 });
    assert_eq!(err.to_string(), "triangle 7: vertex index 8 is out of range (the surface has 8 vertices)");
    let mut s = cube();
    s.vertices[5][2] = f64::NAN;
    assert!(matches!(SurfaceField::new(&s).unwrap_err(), Error::NonFinite { what: "vertex", index: 5, .. }));
    let s = Surface::from_points(vec![[0.0; 3]]);
    assert!(matches!(SurfaceField::new(&s).unwrap_err(), Error::Empty(_)));

    let err = PointField::with_normals(vec![[0.0; 3]; 2], vec![[0.0, 0.0, 1.0]]).unwrap_err();
    assert_eq!(err, Error::Length { what: "normals", expected: 2, found: 1 });
    let err = PointField::with_normals(vec![[0.0; 3]; 2], vec![[0.0, 0.0, 1.0], [0.0; 3]]).unwrap_err();
    assert_eq!(err, Error::ZeroNormal { index: 1 });
    assert!(matches!(PointField::with_estimated_normals(vec![[0.0; 3]; 5], 2), Err(Error::Parameter { .. })));
}

#[test]
fn point_to_plane() {
    // A grid in the plane z = 1 with normals +z.
    let mut points = Vec::new();
    for i in 0..11 {
        for j in 0..11 {
            points.push([i as f64, j as f64, 1.0]);
        }
    }
    let normals = vec![[0.0, 0.0, 2.0]; points.len()];
    let field = PointField::with_normals(points.clone(), normals).unwrap();
    assert_eq!(field.metric(), PointMetric::Plane);
    let hit = field.query([3.2, 4.4, 3.0]);
    assert_eq!((hit.distance, hit.gradient, hit.index), (2.0, [0.0, 0.0, 1.0], 3 * 11 + 4));
    assert!(dist(hit.closest, [3.2, 4.4, 1.0]) < 1e-15);
    assert_eq!(field.query([3.2, 4.4, -1.0]).distance, -2.0);

    // Estimated normals: unsigned, gradient pointing away from the plane.
    let field = PointField::with_estimated_normals(points.clone(), 8).unwrap();
    for n in field.normals().unwrap() {
        assert!((n[2].abs() - 1.0).abs() < 1e-12, "{n:?}");
    }
    let hit = field.query([3.2, 4.4, -1.0]);
    assert!((hit.distance - 2.0).abs() < 1e-12);
    assert!((hit.gradient[2] + 1.0).abs() < 1e-12);

    let mut field = field;
    field.set_metric(PointMetric::Point);
    assert!((field.query([3.0, 4.0, 3.0]).distance - 2.0).abs() < 1e-15);
}

#[test]
fn batch_equals_single_queries_at_any_thread_count() {
    let s = sphere([0.0; 3], 10.0, 30, 60);
    let field = SurfaceField::new(&s).unwrap();
    let xs: Vec<[f64; 3]> = (0..5000)
        .map(|i| {
            let t = i as f64 * 0.37;
            [15.0 * t.sin(), 12.0 * (1.3 * t).cos(), 9.0 * (0.7 * t).sin()]
        })
        .collect();
    let single: Vec<_> = xs.iter().map(|&x| field.query(x)).collect();
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let batch = pool.install(|| field.query_vec(&xs));
        assert_eq!(batch, single, "{threads} threads");
        // From hints (none, far, out of range, then the hits themselves) the same hits, and the
        // hints become their indices.
        let mut hints: Vec<usize> = (0..xs.len()).map(|i| [usize::MAX, 7 * i, 0][i % 3]).collect();
        for _ in 0..2 {
            let mut out = vec![meshmatch_field::Hit::default(); xs.len()];
            pool.install(|| field.query_batch_near(&xs, &mut hints, &mut out));
            assert_eq!(out, single, "{threads} threads, from hints");
            assert!(hints.iter().zip(&single).all(|(h, s)| *h == s.index));
        }
    }
}

#[test]
fn surface_statistics_of_concentric_spheres() {
    use meshmatch_field::stats::{one_way, surface_distance, surface_to_surface};
    // Two spheres sharing their vertex directions: every vertex of one is 1 mm from the other's
    // vertex, and about 1 mm (less the chord sag) from its triangles.
    let a = sphere([0.0; 3], 10.0, 30, 60);
    let b = sphere([0.0; 3], 11.0, 30, 60);
    let two = surface_to_surface(&a, &b).unwrap();
    assert_eq!((two.a_to_b.count, two.b_to_a.count), (a.vertices.len(), b.vertices.len()));
    for w in [two.a_to_b, two.b_to_a] {
        assert!(w.mean <= w.rms && w.rms <= w.max && w.p95 <= w.max, "{w:?}");
        assert!(w.max <= 1.0 + 1e-12 && w.mean > 0.95, "{w:?}");
    }
    assert_eq!(two.hausdorff, two.a_to_b.max.max(two.b_to_a.max));
    // Points of A against B as a bare point set: exactly 1 mm at every vertex.
    let points = Surface::from_points(b.vertices.clone());
    let two = surface_to_surface(&a, &points).unwrap();
    assert!((two.a_to_b.max - 1.0).abs() < 1e-12 && (two.a_to_b.mean - 1.0).abs() < 1e-12);

    // Known values: distances 1..=100 give mean 50.5, RMS sqrt(3383.5), p95 95, max 100.
    let mut d: Vec<f64> = (1..=100).rev().map(f64::from).collect();
    let w = one_way(&mut d);
    assert_eq!((w.mean, w.p95, w.max, w.count), (50.5, 95.0, 100.0, 100));
    assert!((w.rms - 3383.5f64.sqrt()).abs() < 1e-12);
    // Non-finite points are skipped; nothing left gives zeros.
    let field = PointField::new(vec![[0.0; 3]]).unwrap();
    let w = surface_distance(&[[f64::NAN, 0.0, 0.0], [3.0, 4.0, 0.0]], &field);
    assert_eq!((w.count, w.max), (1, 5.0));
    assert_eq!(surface_distance(&[], &field).count, 0);
    assert!(surface_to_surface(&a, &Surface::default()).is_err());
}

#[test]
fn non_finite_queries_give_nan_without_panicking() {
    use meshmatch_field::{OctreeMap, OctreeParams};
    let s = sphere([0.0; 3], 5.0, 8, 16);
    let points = PointField::new(s.vertices.clone()).unwrap();
    let surface = SurfaceField::new(&s).unwrap();
    let map = OctreeMap::build(&surface, &OctreeParams { eps: 0.5, padding: 1.0, ..OctreeParams::default() })
        .unwrap();
    let bad = [[f64::NAN, 0.0, 0.0], [0.0, f64::INFINITY, 0.0], [0.0, 0.0, f64::NEG_INFINITY]];
    let fields: [(&dyn DistanceField, usize); 3] =
        [(&points, s.vertices.len()), (&surface, s.triangles.len()), (&map, s.triangles.len())];
    for (field, n) in fields {
        for x in bad {
            let hit = field.query(x);
            assert!(hit.distance.is_nan(), "{x:?}: {hit:?}");
            assert!(hit.index < n, "{x:?}: {hit:?}");
        }
        let batch = field.query_vec(&[[f64::NAN; 3], [1.0, 2.0, 3.0]]);
        assert!(batch[0].distance.is_nan() && batch[1].distance.is_finite());
    }
}

#[test]
fn huge_and_tiny_coordinates_match_brute_force() {
    // The search bounds distances in f32: far queries, huge surfaces and tiny triangles must still
    // give exactly the brute-force answer.
    for scale in [1e-20, 1e-6, 1.0, 1e6, 1e20, 1e35] {
        let mut s = sphere([0.3, -0.2, 0.1], 1.0, 12, 24);
        s.vertices.iter_mut().for_each(|v| *v = v.map(|x| scale * x));
        let field = SurfaceField::new(&s).unwrap();
        for q in
            [[0.0, 0.0, 0.0], [1.2, 0.1, -0.3], [1e3, -2e3, 5e2], [3e30, 1.0, -1.0], [-1e300, 0.0, 1e300]]
        {
            let q = q.map(|x| x * scale.min(1.0));
            let hit = field.query(q);
            let (d2, c, t) = field.brute_force(q);
            assert_eq!(
                (hit.distance.abs(), hit.closest, hit.index),
                (d2.sqrt(), c, t),
                "scale {scale}, {q:?}"
            );
        }
    }
}

#[test]
fn ties_at_shared_vertices_and_edges_match_brute_force() {
    // Queries whose closest point is a vertex or an edge shared by several triangles: all of them
    // tie (bit-exact vertices) or nearly so, and the lowest index must win in a batch (sorted, warm
    // started) as in the brute-force loop; the plane bounds must never skip a tying triangle.
    let s = blob([0.0; 3], 10.0, 0.1, 24, 46);
    let field = SurfaceField::new(&s).unwrap();
    let mut queries = Vec::new();
    for (i, v) in s.vertices.iter().enumerate() {
        let l = dot(*v, *v).sqrt();
        for f in [1.0, 1.05, 0.97, 1.3] {
            queries.push(v.map(|c| c * f));
        }
        // Midpoints of an edge from this vertex, pushed outward a little.
        let t = s.triangles[i % s.triangles.len()];
        let (a, b) = (s.vertices[t[0]], s.vertices[t[1]]);
        let m = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0];
        queries.push(m.map(|c| c * (1.0 + 0.01 / l)));
        queries.push(m);
    }
    assert!(queries.len() > 4096, "the batch must be long enough to be sorted");
    let hits = field.query_vec(&queries);
    let mut vertex_ties = 0;
    for (q, hit) in queries.iter().zip(&hits) {
        let (d2, c, t) = field.brute_force(*q);
        assert_eq!((hit.distance.abs(), hit.closest, hit.index), (d2.sqrt(), c, t), "{q:?}");
        assert_eq!(*hit, field.query(*q));
        if s.vertices.contains(&c) {
            vertex_ties += 1;
        }
    }
    assert!(vertex_ties > 1000, "{vertex_ties}");
}
