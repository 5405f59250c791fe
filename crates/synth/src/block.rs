//! Structured grids of cubes: the nodes and each cube's eight corners in hex8 order.

/// Nodes of an `n[0] × n[1] × n[2]` grid of cubes of edge `h` (mm) from the origin, x fastest,
/// and the corners of each cube in hex8 (VTK) order, cubes x fastest.
pub fn cube_grid(n: [usize; 3], h: f64) -> (Vec<[f64; 3]>, Vec<[usize; 8]>) {
    let [nx, ny, nz] = n;
    let id = |i: usize, j: usize, k: usize| (k * (ny + 1) + j) * (nx + 1) + i;
    let mut points = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                points.push([i as f64 * h, j as f64 * h, k as f64 * h]);
            }
        }
    }
    let mut cubes = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                cubes.push([
                    id(i, j, k),
                    id(i + 1, j, k),
                    id(i + 1, j + 1, k),
                    id(i, j + 1, k),
                    id(i, j, k + 1),
                    id(i + 1, j, k + 1),
                    id(i + 1, j + 1, k + 1),
                    id(i, j + 1, k + 1),
                ]);
            }
        }
    }
    (points, cubes)
}

#[cfg(test)]
mod tests {
    use super::cube_grid;

    #[test]
    fn a_two_by_one_by_one_grid_has_twelve_nodes_and_positive_cubes() {
        let (p, c) = cube_grid([2, 1, 1], 0.5);
        assert_eq!(p.len(), 12);
        assert_eq!(c, vec![[0, 1, 4, 3, 6, 7, 10, 9], [1, 2, 5, 4, 7, 8, 11, 10]]);
        assert_eq!(p[11], [1.0, 0.5, 0.5]);
    }
}
