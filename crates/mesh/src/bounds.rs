//! Axis-aligned bounding boxes of point lists.

/// Smallest and largest coordinate on each axis (infinite bounds for no points).
pub fn bounding_box(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

/// Length of the bounding box's diagonal (infinite for no points).
pub fn bounding_box_diagonal(points: &[[f64; 3]]) -> f64 {
    let (lo, hi) = bounding_box(points);
    ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_and_diagonal_of_a_few_points() {
        let (lo, hi) = bounding_box(&[[1.0, -2.0, 3.0], [4.0, 2.0, -1.0], [2.0, 0.0, 0.0]]);
        assert_eq!((lo, hi), ([1.0, -2.0, -1.0], [4.0, 2.0, 3.0]));
        assert_eq!(bounding_box_diagonal(&[[0.0; 3], [2.0, 3.0, 6.0]]), 7.0);
        assert!(bounding_box_diagonal(&[]).is_infinite());
    }
}
