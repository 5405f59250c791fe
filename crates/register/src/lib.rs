//! Registration for meshmatch: T = RT∘W∘S fitted by Levenberg–Marquardt.
#![warn(missing_docs)]
// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

mod align;
mod error;
mod global;
mod global_fit;
pub mod levenberg_marquardt;
mod octree;
mod register;
mod spline;
mod spline_fit;
mod terms;
mod transform;
mod vec3;

pub use align::umeyama;
pub use error::Error;
pub use global::{Affine, Quadratic, Rigid, Similarity};
pub use levenberg_marquardt::{LmOptions, StopReason};
pub use octree::Octree;
pub use register::{Init, MatchTerm, Options, Registration, Robust, Stage, StageReport, register};
pub use spline::OctreeSpline;
pub use transform::{Composite, Transform, apply_to_mesh};
