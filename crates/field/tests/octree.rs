//! The octree map against the exact field it was built from.

mod common;

use common::*;
use meshmatch_field::{DistanceField, Error, OctreeMap, OctreeParams, SurfaceField};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Random points: half within `band` of a sphere of radius `r` about `c`, half anywhere in `cube`.
fn queries(n: usize, c: [f64; 3], r: f64, band: f64, cube: [[f64; 3]; 2], seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            if i % 2 == 0 {
                let v: [f64; 3] =
                    [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
                let l = dot(v, v).sqrt().max(1e-9);
                let rr = r + rng.random_range(-band..band);
                [c[0] + rr * v[0] / l, c[1] + rr * v[1] / l, c[2] + rr * v[2] / l]
            } else {
                [0, 1, 2].map(|k| rng.random_range(cube[0][k]..cube[1][k]))
            }
        })
        .collect()
}

/// Largest error over the allowed tolerance, over all queries.
fn check(map: &OctreeMap, exact: &dyn DistanceField, xs: &[[f64; 3]], params: &OctreeParams) -> (f64, f64) {
    let approx = map.query_vec(xs);
    let truth = exact.query_vec(xs);
    let mut worst_ratio = 0.0f64;
    let mut worst_near = 0.0f64;
    for ((a, t), x) in approx.iter().zip(&truth).zip(xs) {
        let err = (a.distance - t.distance).abs();
        let tol = params.tolerance(t.distance.abs());
        worst_ratio = worst_ratio.max(err / tol);
        if t.distance.abs() <= params.band {
            worst_near = worst_near.max(err);
        }
        assert!(
            err <= tol,
            "at {x:?}: map {} exact {} (error {err}, tolerance {tol})",
            a.distance,
            t.distance
        );
    }
    (worst_ratio, worst_near)
}

#[test]
fn sphere_map_is_within_eps_at_100k_random_points() {
    let c = [3.0, -2.0, 1.0];
    let exact = SurfaceField::new(&sphere(c, 12.0, 30, 60)).unwrap();
    let params = OctreeParams { eps: 0.05, padding: 6.0, ..OctreeParams::default() };
    let map = OctreeMap::build(&exact, &params).unwrap();
    let stats = map.stats();
    assert_eq!(stats.unresolved, 0, "{stats:?}");
    assert!(stats.leaves > 1000 && stats.bytes < 50 << 20, "{stats:?}");
    let xs = queries(100_000, c, 12.0, params.band, map.cube(), 1);
    let (ratio, near) = check(&map, &exact, &xs, &params);
    eprintln!(
        "sphere: {stats:?}; worst error/tolerance {ratio:.3}, worst error within the band {near:.4} mm"
    );

    // Gradients are unit and close to the exact ones outside, where the exact gradient of a convex
    // polyhedron is continuous; inside it jumps from face to face, so compare with the radial direction.
    let mut compared = 0;
    for x in xs.iter().step_by(2).take(4000) {
        let (a, t) = (map.query(*x), exact.query(*x));
        assert!((dot(a.gradient, a.gradient) - 1.0).abs() < 1e-9);
        if t.distance > 0.0 && t.distance <= params.band {
            assert!(dot(a.gradient, t.gradient) > 0.99, "{x:?}: {a:?} vs {t:?}");
            // The closest point x - d g inherits the gradient's angular error times d.
            assert!(dist(a.closest, t.closest) < 0.05 + 0.15 * t.distance, "{x:?}: {a:?} vs {t:?}");
            compared += 1;
        } else if t.distance < 0.0 && t.distance > -params.band {
            let r = sub(*x, c);
            assert!(dot(a.gradient, r) / dot(r, r).sqrt() > 0.98, "{x:?}: {a:?}");
        }
    }
    assert!(compared > 1000);
    // Outside the cube the map still points at the object.
    let far = map.query([c[0] + 500.0, c[1], c[2]]);
    assert!((far.distance - 488.0).abs() < 0.1, "{far:?}");
    assert!((far.gradient[0] - 1.0).abs() < 1e-3, "{far:?}");
}

#[test]
fn cube_with_sharp_edges_is_within_tolerance() {
    let mut s = cube();
    s.vertices.iter_mut().for_each(|v| *v = v.map(|x| 20.0 * x));
    let exact = SurfaceField::new(&s).unwrap();
    let params = OctreeParams { eps: 0.2, padding: 5.0, band: 3.0, ..OctreeParams::default() };
    let map = OctreeMap::build(&exact, &params).unwrap();
    let xs = queries(20_000, [10.0; 3], 12.0, 4.0, map.cube(), 2);
    let (ratio, _) = check(&map, &exact, &xs, &params);
    eprintln!("cube: {:?}; worst error/tolerance {ratio:.3}", map.stats());
}

#[test]
fn build_is_identical_at_any_thread_count() {
    let exact = SurfaceField::new(&sphere([0.0; 3], 10.0, 20, 40)).unwrap();
    let params = OctreeParams { eps: 0.2, padding: 3.0, ..OctreeParams::default() };
    let xs = queries(5000, [0.0; 3], 10.0, 5.0, [[-13.0; 3], [13.0; 3]], 3);
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let map = OctreeMap::build(&exact, &params).unwrap();
            (map.stats(), map.query_vec(&xs))
        })
    };
    let one = run(1);
    assert_eq!(run(2), one);
    assert_eq!(run(3), one);
}

#[test]
fn batch_equals_single_queries_bit_for_bit() {
    let exact = SurfaceField::new(&sphere([0.0; 3], 10.0, 20, 40)).unwrap();
    let params = OctreeParams { eps: 0.1, padding: 3.0, ..OctreeParams::default() };
    let map = OctreeMap::build(&exact, &params).unwrap();
    // Inside and far outside the cube, a non-finite point, and a length that is no multiple of a group.
    let mut xs = queries(5003, [0.0; 3], 10.0, 5.0, [[-40.0; 3], [40.0; 3]], 4);
    xs[17] = [f64::NAN, 0.0, 0.0];
    xs[18] = [0.0, f64::INFINITY, 0.0];
    let bits = |h: &meshmatch_field::Hit| {
        let v = [
            h.distance,
            h.closest[0],
            h.closest[1],
            h.closest[2],
            h.gradient[0],
            h.gradient[1],
            h.gradient[2],
        ];
        (v.map(f64::to_bits), h.index)
    };
    let batch = map.query_vec(&xs);
    let outside = xs.iter().filter(|x| x.iter().any(|c| c.abs() > 13.0)).count();
    assert!(outside > 1000, "{outside} points outside the cube");
    for (x, b) in xs.iter().zip(&batch) {
        assert_eq!(bits(b), bits(&map.query(*x)), "at {x:?}");
    }
    assert!(batch[17].distance.is_nan() && batch[18].distance.is_nan());
}

#[test]
fn bad_parameters_are_rejected() {
    let exact = SurfaceField::new(&cube()).unwrap();
    let bad = OctreeParams { eps: 0.0, ..OctreeParams::default() };
    assert!(matches!(OctreeMap::build(&exact, &bad), Err(Error::Parameter { name: "eps", .. })));
    let bad = OctreeParams { padding: f64::NAN, ..OctreeParams::default() };
    assert!(matches!(OctreeMap::build(&exact, &bad), Err(Error::Parameter { name: "padding", .. })));
    let err = OctreeMap::build_in(&exact, [[0.0; 3], [f64::INFINITY, 1.0, 1.0]], &OctreeParams::default());
    assert!(matches!(err, Err(Error::NonFinite { .. })));
}
