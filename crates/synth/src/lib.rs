//! Synthetic atlases and patients for meshmatch.
//!
//! - [`femur`]: a hex8 femur designed in code (a swept butterfly O-grid along
//!   the shaft, neck and head, with a greater-trochanter bump), about 3 k
//!   elements by default and any size through [`FemurParams::with_elements`].
//! - [`face`]: a layered soft-tissue "face" of hex8 and wedge6 elements (about
//!   2,900), with node sets `external` (skin) and `internal` (bone side).
//! - [`Deformation`]: known smooth deformations (bend, bulge, twist), rigid
//!   motion and scale, composable and serialisable.
//! - [`sample_patient`]: a patient point cloud on the deformed surface of a
//!   node set, with noise and a missing patch, deterministic from a seed.
//! - [`femur_case`], [`face_case`]: the embedded demo cases.
//!
//! ```
//! use meshmatch_synth::{Deformation, FemurParams, PatientParams, femur, sample_patient};
//!
//! let atlas = femur(&FemurParams::default());
//! assert!(atlas.n_cells() > 2500 && atlas.n_cells() < 3500);
//! let truth = Deformation::chain(vec![
//!     Deformation::Scale { centre: [0.0; 3], factor: 1.1 },
//!     Deformation::Translate { offset: [5.0, 0.0, 0.0] },
//! ]);
//! let params = PatientParams { n_points: 500, ..PatientParams::default() };
//! let patient = sample_patient(&atlas, "surface", &truth, &params).unwrap();
//! assert_eq!(patient.vertices.len(), 500);
//! ```
#![warn(missing_docs)]

mod block;
mod boundary;
mod case;
mod deform;
mod error;
mod face;
mod femur;
mod patient;

pub use block::cube_grid;
pub use boundary::{boundary_faces, faces_in_node_set};
pub use case::{Case, PatientData, face_case, femur_case};
pub use deform::{Deformation, rotation_about};
pub use error::Error;
pub use face::{FaceParams, face};
pub use femur::{FemurParams, femur};
pub use patient::{PatientParams, sample_patient};
