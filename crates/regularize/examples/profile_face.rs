//! Regularises the face-size generated case once (for callgrind and timing).

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::Instant;

use meshmatch_regularize::{Params, Strategy, regularize};

fn main() {
    let strategy = std::env::args().nth(1).and_then(|s| Strategy::from_name(&s)).unwrap_or_default();
    let mesh = support::face_size_case();
    let t = Instant::now();
    let params = Params { strategy, ..Params::default() };
    match regularize(&mesh, &params) {
        Ok(out) => println!("{strategy}: {:.3} s, {:?}", t.elapsed().as_secs_f64(), out.report),
        Err(e) => println!("{strategy}: {:.3} s, {e}", t.elapsed().as_secs_f64()),
    }
}
