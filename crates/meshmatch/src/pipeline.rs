//! The pipeline: read → units → fields → register → apply T → regularise →
//! certify → write, with a [`Report`].
//!
//! Everything runs in millimetres; the output is converted to the patient's
//! unit at the end, so that it overlays the patient's images.

use std::path::{Path, PathBuf};
use std::time::Instant;

use meshmatch_field::{DistanceField, OctreeMap, OctreeParams, PointField, SurfaceField};
use meshmatch_mesh::certify::{CertifyParams, Validity};
use meshmatch_mesh::quality::{ElementQuality, mesh_quality};
use meshmatch_mesh::{DataArray, Mesh, Surface, Unit};
use meshmatch_register::{Composite, Init, MatchTerm, Transform, register};

use crate::report::{
    AtlasInput, DistanceStats, MatchDistance, MatchInput, OctreeReport, Output, QualityStats,
    RegularizationStats, Report,
};
use crate::topology::{boundary_faces, face_nodes, faces_within, triangles};
use crate::{Error, Settings};

/// Fewest patient points a match may have.
pub const MIN_PATIENT_POINTS: usize = 10;

/// Plausible size range of an anatomical atlas or patient, in mm (bounding-box diagonal).
pub const SIZE_RANGE_MM: (f64, f64) = (5.0, 3000.0);

/// Stage names reported to a [`Progress`] and used as timing keys.
pub const STAGES: [&str; 7] = ["read", "field", "register", "apply", "regularize", "certify", "write"];

/// Receives stage events, for progress bars; every method has a no-op default.
pub trait Progress {
    /// A stage starts.
    fn begin(&mut self, _stage: &str) {}
    /// A stage (or a registration sub-stage) finished, with a one-line summary.
    fn end(&mut self, _stage: &str, _summary: &str) {}
}

/// A [`Progress`] that ignores everything.
pub struct NoProgress;

impl Progress for NoProgress {}

/// One match term as given by the user: an atlas node set (or all boundary
/// nodes) against one patient file.
#[derive(Clone, Debug, PartialEq)]
pub struct MatchSpec {
    /// Atlas node set; `None` matches every boundary node.
    pub set: Option<String>,
    /// Patient surface, point set or volume image.
    pub patient: PathBuf,
    /// Weight of the term.
    pub weight: f64,
}

/// How the atlas is first placed in the patient's frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum InitChoice {
    /// From the identity.
    None,
    /// Centroids and principal axes (the default without landmarks).
    #[default]
    Pca,
    /// Umeyama similarity from landmarks (the default with landmarks).
    Landmarks,
}

impl InitChoice {
    /// The choice for a name ("none", "pca", "landmarks").
    pub fn from_name(s: &str) -> Option<InitChoice> {
        match s {
            "none" => Some(InitChoice::None),
            "pca" => Some(InitChoice::Pca),
            "landmarks" => Some(InitChoice::Landmarks),
            _ => None,
        }
    }

    /// Its name.
    pub const fn name(self) -> &'static str {
        match self {
            InitChoice::None => "none",
            InitChoice::Pca => "pca",
            InitChoice::Landmarks => "landmarks",
        }
    }
}

/// Everything `meshmatch run` needs, as files.
#[derive(Clone, Debug)]
pub struct Options {
    /// Atlas volume mesh.
    pub atlas: PathBuf,
    /// Unit of the atlas when the file does not say (default mm).
    pub atlas_units: Option<Unit>,
    /// Match terms.
    pub matches: Vec<MatchSpec>,
    /// Unit of the patient files (default mm); the output is in this unit.
    pub patient_units: Option<Unit>,
    /// How to segment a patient volume image (iso value or label).
    pub image: Option<meshmatch_image::SurfaceParams>,
    /// Atlas and patient landmark CSVs (x,y,z per line, same order).
    pub landmarks: Option<(PathBuf, PathBuf)>,
    /// Initial alignment; default: landmarks when given, else pca.
    pub init: Option<InitChoice>,
    /// Output mesh; the format follows the extension.
    pub output: PathBuf,
    /// Where to save the fitted T as JSON.
    pub transform: Option<PathBuf>,
    /// Where to save the report JSON.
    pub report: Option<PathBuf>,
    /// Write the mesh even when some elements cannot be made valid.
    pub allow_invalid: bool,
    /// Registration and regularisation settings.
    pub settings: Settings,
}

/// One patient data set, in memory and in mm.
#[derive(Clone, Debug)]
pub struct Patient {
    /// Atlas node set; `None` matches every boundary node.
    pub set: Option<String>,
    /// The patient surface or point set in mm.
    pub surface: Surface,
    /// Weight of the term.
    pub weight: f64,
    /// Where it came from (for messages and the report).
    pub source: String,
}

/// Atlas landmarks and the matching patient landmarks, in mm.
pub type LandmarkPair = (Vec<[f64; 3]>, Vec<[f64; 3]>);

/// The in-memory job: an atlas and patients, all in mm.
#[derive(Clone, Debug)]
pub struct Job {
    /// The atlas in mm.
    pub atlas: Mesh,
    /// Where the atlas came from.
    pub atlas_source: String,
    /// Unit the atlas file was in.
    pub atlas_unit: Unit,
    /// The patient data in mm.
    pub patients: Vec<Patient>,
    /// Unit the patient files are in; the output is converted to it.
    pub patient_unit: Unit,
    /// Atlas and patient landmarks in mm.
    pub landmarks: Option<LandmarkPair>,
    /// Initial alignment.
    pub init: InitChoice,
    /// Keep going (with the best positions reached) when validity cannot be reached.
    pub allow_invalid: bool,
    /// Settings.
    pub settings: Settings,
}

/// What a run produced.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The patient mesh in the patient's unit, with its diagnostic arrays.
    pub mesh: Mesh,
    /// The fitted T (atlas mm to patient mm).
    pub transform: Composite,
    /// The report.
    pub report: Report,
    /// Per-element quality right after T was applied (before regularisation).
    pub quality_after_matching: Vec<ElementQuality>,
    /// Per-element quality of the output.
    pub quality: Vec<ElementQuality>,
    /// Distance to the patient of every matched surface node in the output (patient unit).
    pub surface_distances: Vec<f64>,
}

impl Outcome {
    /// Whether every element of the output is certified valid.
    pub fn is_valid(&self) -> bool {
        self.report.output.valid
    }
}

/// Runs the whole pipeline on files and writes the outputs.
///
/// Nothing is written when an error is returned.
pub fn run(opts: &Options, progress: &mut dyn Progress) -> Result<Outcome, Error> {
    let t0 = Instant::now();
    progress.begin("read");
    let job = read_job(opts)?;
    let read_s = t0.elapsed().as_secs_f64();
    progress.end("read", &format!("{} nodes, {} elements", job.atlas.n_points(), job.atlas.n_cells()));
    let mut outcome = match_atlas(&job, progress)?;
    outcome.report.timings.insert("read".into(), read_s);
    outcome.report.inputs.atlas.path = opts.atlas.display().to_string();
    write_outputs(&mut outcome, opts, progress)?;
    outcome.report.timings.insert("total".into(), t0.elapsed().as_secs_f64());
    if let Some(path) = &opts.report {
        write_json(path, &outcome.report)?;
    }
    Ok(outcome)
}

/// Writes the mesh and the transform of an outcome (the report is written by [`run`]).
fn write_outputs(outcome: &mut Outcome, opts: &Options, progress: &mut dyn Progress) -> Result<(), Error> {
    let t = Instant::now();
    progress.begin("write");
    let warnings = meshmatch_io::write_mesh(&outcome.mesh, &opts.output)?;
    outcome.report.warnings.extend(warnings.iter().map(|w| w.to_string()));
    outcome.report.output.path = opts.output.display().to_string();
    if let Some(path) = &opts.transform {
        write_json(path, &Transform::Composite(outcome.transform.clone()))?;
    }
    outcome.report.timings.insert("write".into(), t.elapsed().as_secs_f64());
    progress.end("write", &opts.output.display().to_string());
    Ok(())
}

/// Writes a value as pretty JSON, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(value).map_err(|e| Error::Option(format!("JSON: {e}")))? + "\n";
    let tmp = path.with_extension("json.tmp");
    let io = |e: std::io::Error| Error::Option(format!("{}: {e}", path.display()));
    std::fs::write(&tmp, text).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Reads the atlas, patients and landmarks of `opts` and converts them to mm.
pub fn read_job(opts: &Options) -> Result<Job, Error> {
    if opts.matches.is_empty() {
        return Err(Error::Option("no patient data: give --patient FILE or --match SET=FILE".into()));
    }
    let mut atlas = meshmatch_io::read_mesh(&opts.atlas)?;
    let atlas_unit = match (atlas.unit, opts.atlas_units) {
        (_, Some(u)) => u,
        (Some(u), None) => u,
        (None, None) => Unit::Millimetre,
    };
    atlas.unit = Some(atlas_unit);
    meshmatch_io::convert_units(&mut atlas, Unit::Millimetre);
    check_size(&opts.atlas, "atlas", &atlas.points, atlas_unit, "--atlas-units")?;
    // A match set that is not in the atlas but names a file is a list of node numbers.
    for set in opts.matches.iter().filter_map(|m| m.set.as_deref()) {
        if !atlas.node_sets.contains_key(set) && Path::new(set).is_file() {
            let labels = meshmatch_io::read_node_labels(Path::new(set))?;
            meshmatch_io::insert_node_set(&mut atlas, set, &labels)?;
        }
    }
    let patient_unit = opts.patient_units.unwrap_or(Unit::Millimetre);
    let k = patient_unit.in_mm();
    let mut patients = Vec::new();
    for m in &opts.matches {
        if !(m.weight > 0.0 && m.weight.is_finite()) {
            return Err(Error::Option(format!("{}: weight {} is not > 0", m.patient.display(), m.weight)));
        }
        let mut surface = read_patient(&m.patient, opts.image.as_ref())?;
        scale_points(&mut surface.vertices, k);
        if surface.vertices.len() < MIN_PATIENT_POINTS {
            return Err(Error::TooFewPoints {
                path: m.patient.clone(),
                found: surface.vertices.len(),
                needed: MIN_PATIENT_POINTS,
            });
        }
        check_size(&m.patient, "patient", &surface.vertices, patient_unit, "--patient-units")?;
        patients.push(Patient {
            set: m.set.clone(),
            surface,
            weight: m.weight,
            source: m.patient.display().to_string(),
        });
    }
    let landmarks = match &opts.landmarks {
        Some((a, p)) => {
            let mut la = meshmatch_io::read_landmarks(a)?;
            let mut lp = meshmatch_io::read_landmarks(p)?;
            if la.len() != lp.len() || la.len() < 3 {
                return Err(Error::Option(format!(
                    "landmarks: {} has {} and {} has {} points; both need the same number, at least 3",
                    a.display(),
                    la.len(),
                    p.display(),
                    lp.len()
                )));
            }
            scale_points(&mut la, atlas_unit.in_mm());
            scale_points(&mut lp, k);
            Some((la, lp))
        }
        None => None,
    };
    let init = opts.init.unwrap_or(if landmarks.is_some() { InitChoice::Landmarks } else { InitChoice::Pca });
    if init == InitChoice::Landmarks && landmarks.is_none() {
        return Err(Error::Option("--init landmarks needs --landmarks ATLAS.csv PATIENT.csv".into()));
    }
    Ok(Job {
        atlas,
        atlas_source: opts.atlas.display().to_string(),
        atlas_unit,
        patients,
        patient_unit,
        landmarks,
        init,
        allow_invalid: opts.allow_invalid,
        settings: opts.settings.clone(),
    })
}

fn read_patient(path: &Path, image: Option<&meshmatch_image::SurfaceParams>) -> Result<Surface, Error> {
    if meshmatch_image::is_volume_path(path) {
        let params = image.ok_or_else(|| {
            Error::Option(format!(
                "{} is a volume image: give --iso VALUE or --label N to segment it",
                path.display()
            ))
        })?;
        let img = |source| Error::Image { path: path.to_path_buf(), source };
        let vol = meshmatch_image::read_volume(path).map_err(img)?;
        return meshmatch_image::extract_surface(&vol, params).map_err(img);
    }
    Ok(meshmatch_io::read_surface(path)?)
}

fn scale_points(points: &mut [[f64; 3]], k: f64) {
    if k != 1.0 {
        for p in points {
            for c in p {
                *c *= k;
            }
        }
    }
}

fn check_size(path: &Path, what: &str, points_mm: &[[f64; 3]], unit: Unit, flag: &str) -> Result<(), Error> {
    let d = meshmatch_mesh::bounding_box_diagonal(points_mm);
    let (lo, hi) = SIZE_RANGE_MM;
    if d.is_finite() && (lo..=hi).contains(&d) {
        return Ok(());
    }
    let hint = match unit {
        Unit::Millimetre if d < lo => format!("is it in metres? give {flag} m"),
        Unit::Metre if d > hi => format!("is it in millimetres? give {flag} mm"),
        _ => "check the file and its unit".to_string(),
    };
    Err(Error::Units(format!(
        "{}: the {what} is {:.4} {} across (bounding-box diagonal {d:.4} mm), outside the {lo}–{hi} mm of any body part; {hint}",
        path.display(),
        d / unit.in_mm(),
        unit.symbol(),
    )))
}

/// One match term resolved against the atlas.
struct Term {
    name: String,
    nodes: Vec<usize>,
    faces: Vec<Vec<usize>>,
    /// The exact field, for reports and the output's distances.
    field: Box<dyn DistanceField>,
    /// The octree map the registration queries instead, when asked.
    octree: Option<OctreeMap>,
}

impl Term {
    /// The field the registration queries.
    fn fit_field(&self) -> &dyn DistanceField {
        match &self.octree {
            Some(o) => o,
            None => self.field.as_ref(),
        }
    }
}

/// The octree map of `field` as the settings ask for (`None` for `kind = "exact"`); `spacing` is
/// a point cloud's median spacing when the smallest cell is left to default to it.
fn octree_map(
    field: &dyn DistanceField,
    spacing: Option<f64>,
    settings: &crate::settings::Field,
) -> Result<Option<(OctreeMap, OctreeReport)>, Error> {
    match settings.kind.as_str() {
        "exact" => return Ok(None),
        "octree" => {}
        other => return Err(Error::Option(format!("field.kind '{other}' (use exact or octree)"))),
    }
    if !(settings.octree_eps > 0.0 && settings.octree_eps.is_finite()) {
        return Err(Error::Option(format!("field.octree_eps {} (must be > 0 mm)", settings.octree_eps)));
    }
    let defaults = OctreeParams::default();
    let (min_cell, eps) = match (settings.octree_min_cell, spacing) {
        (Some(c), _) => (c, settings.octree_eps),
        // Interpolation over cells of a point cloud's spacing cannot be closer than about half of
        // it (a cusp at every point): asking more would refine every cell near the data to `min_cell`.
        (None, Some(h)) => {
            let c = h.max(defaults.min_cell);
            (c, settings.octree_eps.max(0.5 * c))
        }
        (None, None) => (defaults.min_cell, settings.octree_eps),
    };
    let params = OctreeParams { eps, min_cell, ..defaults };
    let t = Instant::now();
    let map = OctreeMap::build(field, &params)
        .map_err(|e| Error::Option(format!("field.kind = octree: building the octree map: {e}")))?;
    let s = map.stats();
    let report = OctreeReport {
        eps: params.eps,
        min_cell,
        leaves: s.leaves,
        depth: s.depth,
        unresolved: s.unresolved,
        exact_queries: s.exact_queries,
        bytes: s.bytes,
        seconds: t.elapsed().as_secs_f64(),
    };
    Ok(Some((map, report)))
}

/// Median distance from a point of `field` to its nearest other point, over at most 2,000 samples (mm).
fn median_spacing(field: &PointField) -> f64 {
    let points = field.points();
    let step = points.len().div_ceil(2000).max(1);
    let mut d: Vec<f64> = points
        .iter()
        .step_by(step)
        .filter_map(|&p| {
            let near = field.nearest_n(p, 3);
            near.iter()
                .map(|&j| (0..3).map(|k| (p[k] - points[j][k]).powi(2)).sum::<f64>().sqrt())
                .find(|&d| d > 0.0)
        })
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    *d.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Runs everything but the file IO on an in-memory job.
pub fn match_atlas(job: &Job, progress: &mut dyn Progress) -> Result<Outcome, Error> {
    let atlas = &job.atlas;
    atlas.validate().map_err(|source| Error::Mesh { path: job.atlas_source.clone().into(), source })?;
    let mut report = Report::default();
    let boundary = boundary_faces(atlas)
        .map_err(|source| Error::Mesh { path: job.atlas_source.clone().into(), source })?;
    let boundary_nodes = face_nodes(&boundary);
    report.inputs.atlas = AtlasInput {
        path: job.atlas_source.clone(),
        units: job.atlas_unit.symbol().into(),
        nodes: atlas.n_points(),
        elements: atlas.n_cells(),
        element_kinds: atlas.cell_types.iter().fold(Default::default(), |mut m, k| {
            *m.entry(k.name().to_string()).or_insert(0) += 1;
            m
        }),
        boundary_nodes: boundary_nodes.len(),
        size_mm: meshmatch_mesh::bounding_box_diagonal(&atlas.points),
    };
    report.inputs.init = job.init.name().into();
    report.inputs.landmarks = job.landmarks.as_ref().map(|(a, _)| a.len());

    // Fields, one per match term.
    let t = Instant::now();
    progress.begin("field");
    let mut terms = Vec::new();
    for p in &job.patients {
        let (name, nodes) = match &p.set {
            None => ("boundary".to_string(), boundary_nodes.clone()),
            Some(s) => {
                let nodes = atlas.node_sets.get(s).ok_or_else(|| Error::UnknownSet {
                    set: s.clone(),
                    available: if atlas.node_sets.is_empty() {
                        "no node sets".into()
                    } else {
                        atlas.node_sets.keys().cloned().collect::<Vec<_>>().join(", ")
                    },
                })?;
                (s.clone(), nodes.clone())
            }
        };
        if nodes.is_empty() {
            return Err(Error::EmptyMatch { what: name });
        }
        let field_err = |source| Error::Field { what: name.clone(), source };
        let settings = &job.settings.field;
        let (field, spacing): (Box<dyn DistanceField>, Option<f64>) = if p.surface.triangles.is_empty() {
            let points = p.surface.vertices.clone();
            let cloud = match settings.point_metric.as_str() {
                "plane" => PointField::with_estimated_normals(points, settings.normal_neighbours),
                "point" => PointField::new(points),
                other => {
                    return Err(Error::Option(format!("field.point_metric '{other}' (use plane or point)")));
                }
            }
            .map_err(field_err)?;
            let spacing = (settings.kind == "octree" && settings.octree_min_cell.is_none())
                .then(|| median_spacing(&cloud));
            (Box::new(cloud), spacing)
        } else {
            (Box::new(SurfaceField::new(&p.surface).map_err(field_err)?), None)
        };
        let (octree, octree_report) = octree_map(field.as_ref(), spacing, settings)?.unzip();
        report.inputs.matches.push(MatchInput {
            set: name.clone(),
            patient: p.source.clone(),
            units: job.patient_unit.symbol().into(),
            points: p.surface.vertices.len(),
            triangles: p.surface.triangles.len(),
            atlas_nodes: nodes.len(),
            weight: p.weight,
            octree: octree_report,
        });
        let faces = faces_within(&boundary, &nodes);
        terms.push(Term { name, nodes, faces, field, octree });
    }
    report.timings.insert("field".into(), t.elapsed().as_secs_f64());
    progress.end("field", &format!("{} term(s)", terms.len()));

    // Registration.
    let t = Instant::now();
    progress.begin("register");
    let mut opts = job.settings.registration.clone();
    opts.init = match job.init {
        InitChoice::None => Init::None,
        InitChoice::Pca => Init::PrincipalAxes,
        InitChoice::Landmarks => {
            let (a, p) = job.landmarks.clone().unwrap_or_default();
            Init::Landmarks { atlas: a, patient: p }
        }
    };
    let match_terms: Vec<MatchTerm<'_>> = terms
        .iter()
        .zip(&job.patients)
        .map(|(t, p)| MatchTerm {
            nodes: t.nodes.clone(),
            field: t.fit_field(),
            patient_points: &p.surface.vertices,
            weight: p.weight,
            sigma: None,
        })
        .collect();
    // The fold penalty acts at sample points inside the elements (centroids and corner-tet centroids).
    opts.fold_samples = meshmatch_register::fold_samples(atlas);
    let registration = register(&atlas.points, &match_terms, &opts)?;
    for s in &registration.stages {
        progress.end(
            &format!("register:{}", s.name),
            &format!("{} it, rms {:.3} mm, max {:.3} mm", s.iterations, s.rms, s.max),
        );
    }
    report.registration = registration.stages.clone();
    report.timings.insert("register".into(), t.elapsed().as_secs_f64());
    let rms = registration.stages.last().map_or(f64::NAN, |s| s.rms);
    progress.end("register", &format!("{} stages, rms {rms:.3} mm", registration.stages.len()));

    // Apply T.
    let t = Instant::now();
    progress.begin("apply");
    let transform = Transform::Composite(registration.transform.clone());
    let matched_points = transform.apply_all(&atlas.points);
    report.timings.insert("apply".into(), t.elapsed().as_secs_f64());
    progress.end("apply", &format!("{} nodes", matched_points.len()));
    let k_out = 1.0 / job.patient_unit.in_mm();
    report.surface_distance.units = job.patient_unit.symbol().into();
    let after_registration: Vec<(MatchDistance, Vec<f64>)> =
        terms.iter().zip(&job.patients).map(|(t, p)| term_distance(t, p, &matched_points, k_out)).collect();
    report.surface_distance.after_registration = after_registration.iter().map(|(m, _)| m.clone()).collect();

    // Quality right after matching.
    let t = Instant::now();
    let certify = CertifyParams::default();
    let q_matched = mesh_quality(atlas, &matched_points, &certify)
        .map_err(|source| Error::Mesh { path: job.atlas_source.clone().into(), source })?;
    let mut certify_s = t.elapsed().as_secs_f64();

    // Regularise.
    let t = Instant::now();
    progress.begin("regularize");
    let params = job.settings.regularization.params()?;
    let (points, failed) = if job.settings.regularization.enabled {
        let mut matched = atlas.clone();
        matched.points = matched_points.clone();
        let (points, reg_report, failed) =
            // The quality of the matched mesh is already known: the regulariser need not scan it again.
            match meshmatch_regularize::regularize_with_quality(
                &matched,
                Some(&atlas.points),
                Some(&q_matched),
                &params,
            ) {
                Ok(r) => (r.points, r.report, Vec::new()),
                Err(meshmatch_regularize::Error::NotValid { elements, partial, .. }) => {
                    if !job.allow_invalid {
                        return Err(Error::NotValid { elements });
                    }
                    (partial.points, partial.report, elements)
                }
                Err(e) => return Err(Error::Regularize(e)),
            };
        report.regularization = Some(RegularizationStats {
            strategy: reg_report.strategy.name().into(),
            irregular_before: reg_report.irregular_before,
            irregular_after: reg_report.irregular_after,
            invalid_before: reg_report.invalid_before,
            invalid_after: reg_report.invalid_after,
            iterations: reg_report.iterations,
            solver_iterations: reg_report.solver_iterations,
            nodes_moved: reg_report.nodes_moved,
            max_move: reg_report.max_move * k_out,
            surface_nodes_moved: reg_report.surface_nodes_moved,
            max_surface_move: reg_report.max_surface_move * k_out,
            surface_radius: reg_report.surface_radius * k_out,
        });
        progress.end(
            "regularize",
            &format!(
                "{} → {} irregular, {} → {} not certified",
                reg_report.irregular_before,
                reg_report.irregular_after,
                reg_report.invalid_before,
                reg_report.invalid_after
            ),
        );
        (points, failed)
    } else {
        progress.end("regularize", "skipped");
        (matched_points.clone(), Vec::new())
    };
    report.timings.insert("regularize".into(), t.elapsed().as_secs_f64());

    // Certify the result.
    let t = Instant::now();
    progress.begin("certify");
    let q_out = mesh_quality(atlas, &points, &certify)
        .map_err(|source| Error::Mesh { path: job.atlas_source.clone().into(), source })?;
    let invalid: Vec<usize> =
        q_out.iter().enumerate().filter(|(_, q)| q.certified != Validity::Valid).map(|(i, _)| i).collect();
    if !invalid.is_empty() && !job.allow_invalid {
        return Err(Error::NotValid { elements: invalid });
    }
    debug_assert!(failed.is_empty() || !invalid.is_empty() || job.allow_invalid);
    certify_s += t.elapsed().as_secs_f64();
    report.timings.insert("certify".into(), certify_s);
    report.quality.after_matching = quality_stats(&q_matched, k_out);
    report.quality.output = quality_stats(&q_out, k_out);
    progress.end("certify", &format!("{} element(s) not certified valid", invalid.len()));

    // A term whose nodes the regulariser left in place (its faces are among them) has the same
    // distances both ways as after registration: only the others are measured again.
    let after_regularization: Vec<(MatchDistance, Vec<f64>)> = terms
        .iter()
        .zip(&job.patients)
        .zip(after_registration)
        .map(|((t, p), before)| {
            if t.nodes.iter().all(|&n| points[n] == matched_points[n]) {
                before
            } else {
                term_distance(t, p, &points, k_out)
            }
        })
        .collect();
    report.surface_distance.after_regularization =
        after_regularization.iter().map(|(m, _)| m.clone()).collect();

    // The output mesh with its diagnostics, in the patient's unit.
    let mut mesh = atlas.clone();
    let mut displacement = Vec::with_capacity(3 * points.len());
    for (a, b) in atlas.points.iter().zip(&points) {
        displacement.extend((0..3).map(|k| (b[k] - a[k]) * k_out));
    }
    mesh.points = points.iter().map(|p| p.map(|c| c * k_out)).collect();
    mesh.unit = Some(job.patient_unit);
    mesh.set_point_array(DataArray::f64("displacement", 3, displacement));
    let mut distance = vec![-1.0; points.len()];
    let mut surface_distances = Vec::new();
    for (t, (_, forward)) in terms.iter().zip(&after_regularization) {
        for (&n, &d) in t.nodes.iter().zip(forward) {
            distance[n] = d;
            surface_distances.push(d);
        }
    }
    mesh.set_point_array(DataArray::f64("distance_to_patient", 1, distance));
    let k3 = k_out.powi(3);
    mesh.set_cell_array(DataArray::f64(
        "scaled_jacobian",
        1,
        q_out.iter().map(|q| q.scaled_jacobian).collect(),
    ));
    mesh.set_cell_array(DataArray::f64(
        "min_corner_detj",
        1,
        q_out.iter().map(|q| q.min_corner_det_j * k3).collect(),
    ));
    mesh.set_cell_array(DataArray::i64(
        "irregular_after_matching",
        1,
        q_matched.iter().map(|q| q.is_irregular() as i64).collect(),
    ));
    mesh.set_cell_array(DataArray::i64(
        "certified_valid",
        1,
        q_out.iter().map(|q| (q.certified == Validity::Valid) as i64).collect(),
    ));
    report.output = Output {
        path: String::new(),
        units: job.patient_unit.symbol().into(),
        valid: invalid.is_empty(),
        invalid_elements: invalid,
    };
    let transform = registration.transform;
    Ok(Outcome {
        mesh,
        transform,
        report,
        quality_after_matching: q_matched,
        quality: q_out,
        surface_distances,
    })
}

/// Distance statistics of one term, both ways, for node positions `points` (mm), and the
/// atlas-to-patient distance of each of its nodes (output unit, in the term's node order).
fn term_distance(
    term: &Term,
    patient: &Patient,
    points: &[[f64; 3]],
    k_out: f64,
) -> (MatchDistance, Vec<f64>) {
    let xs: Vec<[f64; 3]> = term.nodes.iter().map(|&n| points[n]).collect();
    let forward: Vec<f64> = term.field.query_vec(&xs).iter().map(|h| h.distance.abs() * k_out).collect();
    let tris = triangles(&term.faces);
    let backward: Vec<f64> = if tris.is_empty() {
        match PointField::new(xs) {
            Ok(f) => {
                f.query_vec(&patient.surface.vertices).iter().map(|h| h.distance.abs() * k_out).collect()
            }
            Err(_) => Vec::new(),
        }
    } else {
        let surface = Surface { vertices: points.to_vec(), triangles: tris, normals: None };
        match SurfaceField::new(&surface) {
            Ok(f) => {
                f.query_vec(&patient.surface.vertices).iter().map(|h| h.distance.abs() * k_out).collect()
            }
            Err(_) => Vec::new(),
        }
    };
    let stats = MatchDistance {
        set: term.name.clone(),
        atlas_to_patient: distance_stats(&forward),
        patient_to_atlas: distance_stats(&backward),
    };
    (stats, forward)
}

/// Mean, RMS, 95th percentile and max of some distances.
pub fn distance_stats(d: &[f64]) -> DistanceStats {
    let v: Vec<f64> = d.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return DistanceStats::default();
    }
    let n = v.len() as f64;
    let mut sorted = v.clone();
    sorted.sort_by(f64::total_cmp);
    let p95 = sorted[((0.95 * (n - 1.0)).round() as usize).min(sorted.len() - 1)];
    DistanceStats {
        count: v.len(),
        mean: v.iter().sum::<f64>() / n,
        rms: (v.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        p95,
        max: sorted[sorted.len() - 1],
    }
}

fn quality_stats(q: &[ElementQuality], k_out: f64) -> QualityStats {
    let sj: Vec<f64> = q.iter().map(|e| e.scaled_jacobian).collect();
    let finite: Vec<f64> = sj.iter().copied().filter(|x| x.is_finite()).collect();
    QualityStats {
        elements: q.len(),
        irregular: q.iter().filter(|e| e.is_irregular()).count(),
        not_certified: q.iter().filter(|e| e.certified != Validity::Valid).count(),
        min_scaled_jacobian: finite.iter().copied().fold(f64::INFINITY, f64::min),
        mean_scaled_jacobian: finite.iter().sum::<f64>() / finite.len().max(1) as f64,
        below_0_2: sj.iter().filter(|&&s| s.is_nan() || s < 0.2).count(),
        min_corner_det_j: q.iter().map(|e| e.min_corner_det_j).fold(f64::INFINITY, f64::min) * k_out.powi(3),
    }
}
