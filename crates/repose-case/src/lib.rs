//! repose-case: case files for repose.
//!
//! A case file is TOML (the contract is docs/case-file.md). This crate reads it through a serde
//! schema with `deny_unknown_fields` everywhere ([`schema`]), accepts physical values as SI numbers
//! or strings with units ([`units`]), validates it — collecting every problem, each with its key
//! path, line and a hint ([`errors`]) — and builds the engine's [`World`](repose_dem::world::World)
//! with its step settings ([`build`]).
//!
//! ```
//! let case = repose_case::parse(
//!     r#"
//!     [simulation]
//!     duration = "1 ms"
//!     [contact]
//!     tangential = "mindlin-no-slip"
//!     rolling = "constant-torque"
//!     [materials.glass]
//!     density = "2800 kg/m^3"
//!     youngs_modulus = "48 GPa"
//!     poisson_ratio = 0.2
//!     [[interactions]]
//!     materials = ["glass", "glass"]
//!     restitution = 0.5
//!     sliding_friction = 0.3
//!     [shapes.ball]
//!     spheres = [[0, 0, 0, "10 mm"]]
//!     [[particles]]
//!     shape = "ball"
//!     material = "glass"
//!     position = [0, 0, 0.1]
//!     "#,
//!     std::path::Path::new("."),
//!     "example",
//! )
//! .unwrap();
//! assert_eq!(case.world.bodies.len(), 1);
//! assert!((case.time_step_rayleigh_fraction - 0.2).abs() < 1e-12);
//! ```

// Physical fields end their docs with the unit in brackets, `[m]`, `[Pa]`, which
// rustdoc would otherwise take for links to items of those names.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod build;
pub mod confined;
pub mod csv;
pub mod errors;
pub mod experiment;
pub mod files;
pub mod measurements;
pub mod memory;
pub mod output_path;
pub mod schema;
pub mod stl;
pub mod units;

mod document;
mod mix;
mod problems;
mod read;
mod validate;

use std::path::Path;

pub use build::{Case, OutputSettings, RayleighTime, StatesOutput, VtkOutput};
pub use errors::{CaseError, CaseErrors, ErrorKind, Location};
pub use experiment::{
    BulkDensity, Experiment, FunnelRepose, HopperDischarge, LiftingCylinder, RestCriterion,
    RotatingDrum,
};
pub use schema::{Base, CylinderBase};

/// Reads, validates and builds the case file at `path`. Relative paths inside it (particle and
/// mesh files) are read from its folder; the case name is the file's stem.
///
/// # Errors
/// Every problem found, including a case file that cannot be read.
pub fn load(path: &Path) -> Result<Case, CaseErrors> {
    load_in(path, None)
}

/// As [`load`], but relative paths inside the case are read from `base_dir` when it is given
/// (a study's patched case, written into the study folder, reads its files from the base case's
/// folder).
///
/// # Errors
/// Every problem found, including a case file that cannot be read.
pub fn load_in(path: &Path, base_dir: Option<&Path>) -> Result<Case, CaseErrors> {
    let label = path.display().to_string();
    let io_error = |message: String, hint: Option<String>| CaseError {
        kind: ErrorKind::Io,
        file: label.clone(),
        location: None,
        key: String::new(),
        message,
        hint,
    };
    let bytes =
        files::read_capped(path, files::MAX_CASE_FILE_BYTES, "a case file").map_err(|e| {
            let hint = e.is_too_large().then(|| {
                "a case file is a few kB of TOML; give many particles in a particle file \
                 ([[particle_files]]) instead"
                    .to_string()
            });
            io_error(format!("cannot read the case file {label}: {e}"), hint)
        })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        io_error(
            format!(
                "the case file {label} is not UTF-8 text (byte {} is not)",
                e.utf8_error().valid_up_to()
            ),
            Some("a case file is TOML: save it as plain UTF-8 text".to_string()),
        )
    })?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "case".into());
    let base_dir = base_dir.unwrap_or(match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    });
    parse_labelled(&text, base_dir, &name, &label)
}

/// Reads, validates and builds a case from its TOML `text`; relative paths inside it are read
/// from `base_dir`, and `name` is the case name (also used to label messages).
///
/// # Errors
/// Every problem found.
pub fn parse(text: &str, base_dir: &Path, name: &str) -> Result<Case, CaseErrors> {
    parse_labelled(text, base_dir, name, name)
}

/// A study or calibration file given as a case: it has `[study]` or `[calibration]` and none of
/// a case's own tables. Said as such, with the command that runs it, instead of as unknown keys.
fn study_file(doc: &document::Document<'_>) -> Option<CaseError> {
    let root = doc.root();
    let has = |k: &str| root.get(k).is_some();
    if [
        "simulation",
        "materials",
        "particles",
        "particle_files",
        "experiment",
    ]
    .iter()
    .any(|k| has(k))
    {
        return None;
    }
    let (key, what) = if has("study") {
        ("study", "a study file (it has [study])")
    } else if has("calibration") {
        ("calibration", "a calibration file (it has [calibration])")
    } else {
        return None;
    };
    let mut e = doc.error(
        ErrorKind::UnknownKey,
        key,
        format!("{} is {what}, not a case file", doc.file()),
    );
    // The commands are not in backquotes: a quoted value over 80 characters is shown as an
    // excerpt, and a command with the file's whole path must stay whole to be copied.
    e.hint = Some(if key == "study" {
        format!(
            "run it with: repose sweep {0} (a sweep), or repose calibrate {0} (its \
             [calibration]); a case file has [simulation], [materials] and particles",
            doc.file()
        )
    } else {
        format!(
            "run it with: repose calibrate {}; a case file has [simulation], [materials] and \
             particles",
            doc.file()
        )
    });
    Some(e)
}

fn parse_labelled(
    text: &str,
    base_dir: &Path,
    name: &str,
    label: &str,
) -> Result<Case, CaseErrors> {
    let doc = document::Document::parse(text, label)?;
    if let Some(error) = study_file(&doc) {
        return Err(CaseErrors {
            errors: vec![error],
        });
    }
    let mut problems = problems::Problems::new(&doc);
    let partial = read::read(&doc, &mut problems.errors);
    validate::check_ranges(&partial, &mut problems);
    validate::check_references(&partial, &mut problems);
    measurements::check(&partial, &mut problems);
    let case = build::build(&partial, base_dir, name, &mut problems);
    if let Some(case) = &case {
        let walls: Vec<&str> = case.world.walls.iter().map(|w| w.name.as_str()).collect();
        measurements::check_walls(&partial, &walls, &mut problems);
    }
    let mut errors = problems.errors;
    match case {
        Some(mut case) if errors.is_empty() => {
            case.warnings = problems.warnings.iter().map(|w| w.to_string()).collect();
            Ok(case)
        }
        _ => {
            // In the order of the file: the case file's problems by line, then the others.
            errors.sort_by_key(|e| {
                (
                    e.file != doc.file(),
                    e.file.clone(),
                    e.location.is_none(),
                    e.location.map(|l| (l.line, l.column)),
                )
            });
            errors.dedup();
            if errors.is_empty() {
                errors.push(CaseError::new(
                    ErrorKind::InvalidValue,
                    "",
                    "the case could not be built",
                ));
            }
            Err(CaseErrors { errors })
        }
    }
}
