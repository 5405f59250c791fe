//! The `DistanceField` trait and its query result `Hit`.

use rayon::prelude::*;

/// The answer to one distance query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance to the target: signed (negative inside) where the target is a closed, oriented surface, else >= 0.
    pub distance: f64,
    /// Closest point on the target.
    pub closest: [f64; 3],
    /// Unit gradient of `distance` at the query point (zero where it is undefined and no normal is known).
    pub gradient: [f64; 3],
    /// Index of the closest target point or triangle.
    pub index: usize,
}

/// Number of queries one rayon task handles at least; fixed, so results never depend on the thread count.
const BATCH_CHUNK: usize = 256;
/// Batches at least this long are queried in Morton order (see [`query_batch_sorted`]).
const SORT_MIN: usize = 4096;

/// A distance to a patient point set or surface, queried at any point of space.
pub trait DistanceField: Sync {
    /// Distance, closest point, gradient and target index at `x`; never allocates (NaN distance at a non-finite `x`).
    fn query(&self, x: [f64; 3]) -> Hit;

    /// The same hit as `query`, possibly found faster given the `index` of a hit at a nearby point.
    fn query_near(&self, x: [f64; 3], hint: usize) -> Hit {
        let _ = hint;
        self.query(x)
    }

    /// Queries every point of `xs` into `out` in parallel; bit-identical at any thread count.
    ///
    /// # Panics
    /// If `xs` and `out` differ in length (a programming error, not bad input).
    fn query_batch(&self, xs: &[[f64; 3]], out: &mut [Hit]) {
        assert_eq!(xs.len(), out.len(), "query_batch: {} points but {} output slots", xs.len(), out.len());
        out.par_chunks_mut(BATCH_CHUNK).zip(xs.par_chunks(BATCH_CHUNK)).for_each(|(out, xs)| {
            for (o, &x) in out.iter_mut().zip(xs) {
                *o = self.query(x);
            }
        });
    }

    /// Queries every point of `xs` into `out` as [`DistanceField::query_batch`] does, where the
    /// field can use them starting each query from `hints[i]` (the index of a hit at a nearby
    /// point), then sets `hints` to the hits' indices. The default ignores the hints.
    ///
    /// # Panics
    /// If `xs`, `hints` and `out` differ in length (a programming error, not bad input).
    fn query_batch_near(&self, xs: &[[f64; 3]], hints: &mut [usize], out: &mut [Hit]) {
        assert_eq!(xs.len(), hints.len(), "query_batch_near: {} points but {} hints", xs.len(), hints.len());
        self.query_batch(xs, out);
        for (h, o) in hints.iter_mut().zip(out.iter()) {
            *h = o.index;
        }
    }

    /// Axis-aligned bounding box [min, max] of the target, when known.
    fn bounds(&self) -> Option<[[f64; 3]; 2]> {
        None
    }

    /// Queries every point of `xs` in parallel into a new vector.
    fn query_vec(&self, xs: &[[f64; 3]]) -> Vec<Hit> {
        let mut out = vec![Hit::default(); xs.len()];
        self.query_batch(xs, &mut out);
        out
    }
}

impl Default for Hit {
    fn default() -> Self {
        Hit { distance: f64::INFINITY, closest: [f64::NAN; 3], gradient: [0.0; 3], index: usize::MAX }
    }
}

/// Queries `xs` in Morton (Z-curve) order of the points, so that consecutive queries of a task
/// touch the same part of a search tree and find it in cache; each result is stored at its own
/// index, so the output equals the unsorted one bit for bit. Allocates the permutation only.
pub(crate) fn query_batch_sorted<F: DistanceField + ?Sized>(field: &F, xs: &[[f64; 3]], out: &mut [Hit]) {
    assert_eq!(xs.len(), out.len(), "query_batch: {} points but {} output slots", xs.len(), out.len());
    let finite = xs.iter().all(|x| x.iter().all(|c| c.is_finite()));
    if xs.len() < SORT_MIN || xs.len() > u32::MAX as usize || !finite {
        out.par_chunks_mut(BATCH_CHUNK).zip(xs.par_chunks(BATCH_CHUNK)).for_each(|(out, xs)| {
            for (o, &x) in out.iter_mut().zip(xs) {
                *o = field.query(x);
            }
        });
        return;
    }
    let [lo, hi] = crate::vec3::bounds(xs);
    let scale: [f64; 3] = std::array::from_fn(|k| {
        let e = hi[k] - lo[k];
        if e > 0.0 { 1023.999 / e } else { 0.0 }
    });
    let keys: Vec<u64> = xs
        .par_iter()
        .with_min_len(BATCH_CHUNK)
        .enumerate()
        .map(|(i, x)| {
            let q: [u32; 3] = std::array::from_fn(|k| ((x[k] - lo[k]) * scale[k]) as u32);
            let code = SPREAD[q[0] as usize & 1023]
                | SPREAD[q[1] as usize & 1023] << 1
                | SPREAD[q[2] as usize & 1023] << 2;
            u64::from(code) << 32 | i as u64
        })
        .collect();
    let order = radix_sort_codes(keys);
    // Each task writes its hits straight to their own indices: `order` is a permutation, so no two
    // tasks (and no two iterations) write the same slot, and the scatter runs on every thread.
    let slots = Slots(out.as_mut_ptr());
    order.par_chunks(BATCH_CHUNK).for_each(|order| {
        let slots = &slots;
        // Neighbours in Morton order are close: each query starts from the previous one's target.
        let mut hint = usize::MAX;
        for &key in order {
            let i = key as u32;
            let h = field.query_near(xs[i as usize], hint);
            hint = h.index;
            // SAFETY: `i < out.len()` (it indexes `xs`, of the same length), and each `i` occurs
            // once in `order`, so this is the only write to that slot while `out` is borrowed here.
            unsafe { slots.0.add(i as usize).write(h) };
        }
    });
}

/// Bits of a Morton code (10 per axis) sorted per pass of [`radix_sort_codes`].
const RADIX_BITS: u32 = 10;

/// Sorts keys `code << 32 | index` (30-bit Morton codes), given in ascending index order, by code
/// and then index: three stable counting passes of 10 bits over the code, so equal codes keep their
/// (ascending) index order and the result is the same as a full comparison sort of the keys. About 15
/// instructions per key, against ~600 for a comparison sort of 100 k keys.
fn radix_sort_codes(mut keys: Vec<u64>) -> Vec<u64> {
    let mut other = vec![0u64; keys.len()];
    for pass in 0..3 {
        let shift = 32 + pass * RADIX_BITS;
        let digit = |k: u64| ((k >> shift) & ((1 << RADIX_BITS) - 1)) as usize;
        let mut start = [0usize; 1 << RADIX_BITS];
        for &k in &keys {
            start[digit(k)] += 1;
        }
        let mut sum = 0;
        for s in start.iter_mut() {
            (*s, sum) = (sum, sum + *s);
        }
        for &k in &keys {
            let d = digit(k);
            other[start[d]] = k;
            start[d] += 1;
        }
        std::mem::swap(&mut keys, &mut other);
    }
    keys
}

/// The output slots of a sorted batch, written from several threads at distinct indices.
struct Slots(*mut Hit);
// SAFETY: the pointer is only used for writes at distinct indices (see `query_batch_sorted`).
unsafe impl Sync for Slots {}

/// `spread` of every 10-bit value (4 KB, one load per axis of a Morton code).
static SPREAD: [u32; 1024] = {
    let mut t = [0u32; 1024];
    let mut v = 0;
    while v < 1024 {
        t[v] = spread(v as u32);
        v += 1;
    }
    t
};

/// Spreads the low 10 bits of `v` to every third bit (Morton code of one axis).
const fn spread(v: u32) -> u32 {
    let mut v = v & 0x3ff;
    v = (v | v << 16) & 0x030000ff;
    v = (v | v << 8) & 0x0300f00f;
    v = (v | v << 4) & 0x030c30c3;
    (v | v << 2) & 0x09249249
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radix_sort_equals_comparison_sort() {
        // Scrambled codes with many repeats and all 30 bits used, indices ascending as in a batch.
        let keys: Vec<u64> = (0..5000u64)
            .map(|i| {
                let code = (i * 2_654_435_761) % 977 * 1_098_577 % (1 << 30);
                code << 32 | i
            })
            .collect();
        let mut want = keys.clone();
        want.sort_unstable();
        let got = radix_sort_codes(keys);
        assert_eq!(got, want);
        assert!(got.windows(2).any(|w| w[0] >> 32 == w[1] >> 32), "the test needs repeated codes");
    }
}
