//! Building the engine's world from a case that read: materials and shapes resolved to ids, the
//! pair table, bodies from explicit particles and particle files, walls, the time step from the
//! Rayleigh times, and the fully resolved case as TOML.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use repose_dem::body::{
    MassModel, PaperClass, PelletChain, PelletError, principal_frame, solid_cylinder,
    union_of_spheres,
};
use repose_dem::contact::{
    ContactModel, Normal, Rolling, RollingLever, RollingNormalForce, RollingOmega, Tangential,
};
use repose_dem::factory::{Factory, FactoryError, Insertion, ShapeChoice};
use repose_dem::ids::{MaterialId, ShapeId};
use repose_dem::material::{Interaction, Material, PairTable};
use repose_dem::region::Region;
use repose_dem::resting::Resting;
use repose_dem::shape::Shape;
use repose_dem::sink::{Sink, SinkRule};
use repose_dem::stepper::{Simulation, StepSettings};
use repose_dem::timestep::rayleigh_time;
use repose_dem::walls::{Cone, Cylinder, Disk, Plane, Side, WallGeometry, WallRotation};
use repose_dem::world::{BodyState, ContactMass, Removal, Wall, World};

use crate::csv::{CsvSphere, read_particle_file_fingerprinted};
use crate::document::{index, join};
use crate::errors::{CaseError, ErrorKind};
use crate::experiment::{ExpandInputs, Experiment};
use crate::files::InputFile;
use crate::problems::{Problems, num};
use crate::read::Partial;
use crate::schema::{
    Base, CaseFile, Contact, ContactMassChoice, CylinderBase, DEFAULT_BORDER_HEIGHT, MixSpec,
    PelletMassChoice, PelletSpec, RegionSpec, RollingChoice, RollingLeverChoice,
    RollingNormalForceChoice, RollingOmegaChoice, ShapeSpec, SideChoice, TangentialChoice,
    TimeStep, WallSpec,
};
use crate::units::{Length, si3};

/// Steps between NaN and wall-removal checks.
pub const CHECK_EVERY: u64 = 100;
/// Default neighbour skin as a fraction of the smallest sphere diameter [-].
pub const SKIN_FRACTION_OF_DIAMETER: f64 = 0.1;
/// Neighbour skin when there are no spheres at all [m].
pub const SKIN_WITHOUT_SPHERES: f64 = 1e-3;
/// A time step above this fraction of the smallest Rayleigh time draws a warning (the upper end
/// of EDEM's usual 10–40 %) [-].
pub const TIME_STEP_WARNING_FRACTION: f64 = 0.4;
/// A time step above this fraction of the smallest Rayleigh time is refused [-].
pub const TIME_STEP_LIMIT_FRACTION: f64 = 1.0;
/// Default EPSD rolling damping ratio η_r (Ai et al. 2011) [-].
pub const DEFAULT_ROLLING_DAMPING: f64 = 0.3;
/// Overlapping particle pairs reported one by one before the rest are counted.
const MAX_OVERLAP_REPORTS: usize = 20;

/// The overlap at the start, as a fraction of the sphere's radius, above which a particle is
/// warned about (up to `max_overlap_fraction`, above which it is refused: the run would stop at
/// its first step) [-]. A sphere resting on a plate under its weight overlaps it by well under a
/// percent of its radius for the stiffness a case uses; an overlap of more starts it with stored
/// elastic energy that throws it off.
pub const WARN_OVERLAP_FRACTION: f64 = 0.01;

/// The run's overlap limit, `simulation.max_overlap_fraction` (its default when it is not read).
fn overlap_limit(p: &Partial) -> f64 {
    p.simulation
        .as_ref()
        .map_or(crate::schema::DEFAULT_MAX_OVERLAP_FRACTION, |s| {
            s.max_overlap_fraction
        })
}

/// The Rayleigh time of the smallest sphere of one particle material.
#[derive(Clone, Debug, PartialEq)]
pub struct RayleighTime {
    /// Material name.
    pub material: String,
    /// Material id in the world.
    pub material_id: MaterialId,
    /// Radius of its smallest sphere [m].
    pub radius: f64,
    /// Rayleigh time of that sphere [s].
    pub time: f64,
}

/// `[output] states`, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct StatesOutput {
    /// Interval between rows [s].
    pub every: f64,
    /// File, relative to the output folder.
    pub file: PathBuf,
}

/// `[output] vtk`, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct VtkOutput {
    /// Interval between frames [s].
    pub every: f64,
    /// Folder, relative to the output folder.
    pub folder: PathBuf,
}

/// What to write during the run.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct OutputSettings {
    /// The states CSV, if asked for.
    pub states: Option<StatesOutput>,
    /// The VTK series, if asked for.
    pub vtk: Option<VtkOutput>,
    /// Simulated time between checkpoints, if asked for [s].
    pub checkpoint_every: Option<f64>,
}

/// A case ready to run: the world, the settings of the time loop and what to write.
#[derive(Clone, Debug)]
pub struct Case {
    /// The case name (the case file's stem).
    pub name: String,
    /// The folder that relative paths of the case file are read from.
    pub base_dir: PathBuf,
    /// The world at t = 0: materials, pair table, shapes, bodies (explicit particles first, in
    /// file order, then the particle files' rows) and walls.
    pub world: World,
    /// Time step [s], neighbour skin [m], overlap limit and check interval.
    pub settings: StepSettings,
    /// Simulated time to run [s].
    pub duration: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// The `time_step_fraction` of the case (used when the step is `"auto"`) [-].
    pub time_step_fraction: f64,
    /// Whether the step was chosen automatically.
    pub time_step_auto: bool,
    /// Rayleigh time of the smallest sphere of each particle material, in material order.
    pub rayleigh_times: Vec<RayleighTime>,
    /// The smallest of [`Self::rayleigh_times`] [s].
    pub min_rayleigh_time: f64,
    /// The time step as a fraction of [`Self::min_rayleigh_time`] [-].
    pub time_step_rayleigh_fraction: f64,
    /// Particle factories, checked against [`Self::world`] (and, for all-at-once insertion,
    /// planned) with `Factory::prepare`: those of `[[factories]]` in file order, then an
    /// experiment's. Give them to the stepper (`Simulation::factories`).
    pub factories: Vec<Factory>,
    /// The name of each of [`Self::factories`].
    pub factory_names: Vec<String>,
    /// The bodies each of [`Self::factories`] can insert within [`Self::duration`] (at most its
    /// count; what the stores reserve room for).
    pub factory_insertable: Vec<usize>,
    /// The memory the run needs, with every body the factories can insert; the case was refused
    /// if it exceeded the memory available ([`crate::memory`]).
    pub memory: crate::memory::Estimate,
    /// Particle sinks: those of `[[sinks]]` in file order, then an experiment's. Give them to the
    /// stepper (`Simulation::sinks`).
    pub sinks: Vec<Sink>,
    /// The name of each of [`Self::sinks`].
    pub sink_names: Vec<String>,
    /// The experiment preset, resolved, when the case has one. Its walls, factory and sink are
    /// in [`Self::world`], [`Self::factories`] and [`Self::sinks`].
    pub experiment: Option<Experiment>,
    /// What to write.
    pub output: OutputSettings,
    /// Warnings: things that run, but probably not as meant. One line each.
    pub warnings: Vec<String>,
    /// The files the case read besides the case file (meshes, particle files), by their paths
    /// as written in it, with what each held when read.
    pub inputs: BTreeMap<String, InputFile>,
    /// The case with every default filled in, all values SI, paths as read.
    pub resolved: CaseFile,
    /// [`Self::resolved`] as TOML, with a header giving the derived time step.
    pub resolved_toml: String,
}

impl Case {
    /// Moves the world, the factories and the sinks into a [`Simulation`] ready to step, leaving
    /// an empty world behind (the rest of the case — name, seed, outputs, experiment — stays for
    /// the summary). The factories were prepared when the case was built, so this fails only if
    /// the world was changed since.
    pub fn take_simulation(&mut self) -> Result<Simulation, FactoryError> {
        let mut sim = Simulation::new(std::mem::take(&mut self.world), self.settings);
        for factory in std::mem::take(&mut self.factories) {
            sim.add_factory_until(factory, self.duration)?;
        }
        sim.sinks = std::mem::take(&mut self.sinks);
        Ok(sim)
    }
}

/// The contact model of `[contact]`.
pub fn contact_model(c: &Contact) -> ContactModel {
    ContactModel {
        normal: Normal::Hertz,
        tangential: match c.tangential {
            TangentialChoice::MindlinNoSlip => Tangential::MindlinNoSlip,
            TangentialChoice::MindlinDeresiewicz => Tangential::MindlinDeresiewicz {
                damping: c.tangential_damping,
            },
        },
        rolling: match c.rolling {
            RollingChoice::ConstantTorque => Rolling::ConstantTorque,
            RollingChoice::Epsd => Rolling::Epsd {
                damping_ratio: c.rolling_damping.unwrap_or(DEFAULT_ROLLING_DAMPING),
            },
            RollingChoice::None => Rolling::None,
        },
        rolling_omega: match c.rolling_omega {
            RollingOmegaChoice::Own => RollingOmega::Own,
            RollingOmegaChoice::Relative => RollingOmega::Relative,
        },
        rolling_lever: match c.rolling_lever {
            RollingLeverChoice::ContactDistance => RollingLever::ContactDistance,
            RollingLeverChoice::SphereRadius => RollingLever::SphereRadius,
            RollingLeverChoice::EffectiveRadius => RollingLever::EffectiveRadius,
        },
        rolling_normal_force: match c.rolling_normal_force {
            RollingNormalForceChoice::Total => RollingNormalForce::Total,
            RollingNormalForceChoice::Elastic => RollingNormalForce::Elastic,
        },
        attractive_damping: c.attractive_damping,
    }
}

/// The engine shape of a shape definition: one sphere is [`Shape::sphere`] (its centre is the
/// centre of mass, wherever the user put it); several are the union of spheres with its mass
/// properties and principal frame; a pellet is its chain with the mass properties of its mass
/// model.
pub fn build_shape(name: &str, spec: &ShapeSpec) -> Result<Shape, String> {
    let spheres = match spec {
        ShapeSpec::Spheres(spheres) => spheres,
        ShapeSpec::Pellet(p) => {
            return build_pellet(name, p)
                .map(|(shape, _)| shape)
                .map_err(|(_, e)| e.to_string());
        }
    };
    let spheres: Vec<(DVec3, f64)> = spheres
        .iter()
        .map(|s| (DVec3::new(s[0].si(), s[1].si(), s[2].si()), s[3].si()))
        .collect();
    if let [(_, r)] = spheres.as_slice() {
        return Ok(Shape::sphere(name, *r));
    }
    let props = union_of_spheres(&spheres).map_err(|e| e.to_string())?;
    let frame = principal_frame(&props.inertia);
    if !(props.volume > 0.0 && props.volume.is_finite() && frame.moments.is_finite()) {
        return Err("the mass properties of its spheres are not finite".to_string());
    }
    Ok(Shape::from_mass_properties(
        name,
        &spheres,
        props.volume,
        props.centre,
        frame.rotation,
        frame.moments,
    ))
}

/// The chain of a pellet and its shape; on failure, the key of the pellet table that is at fault
/// and why.
pub fn build_pellet(
    name: &str,
    p: &PelletSpec,
) -> Result<(Shape, PelletChain), (&'static str, PelletError)> {
    let n = usize::try_from(p.spheres).unwrap_or(usize::MAX);
    let d = p.sphere_diameter.si();
    let pellet_diameter = p.pellet_diameter_si();
    let model = p.mass_model();
    let cylinder_of = |chain: &PelletChain| -> Result<_, PelletError> {
        Ok(match model {
            PelletMassChoice::Union => chain.mass_properties()?,
            PelletMassChoice::Cylinder => solid_cylinder(pellet_diameter, chain.length())?,
        })
    };
    let (chain, props) = if let Some(l) = p.length {
        let chain = PelletChain::with_length(n, d, l.si()).map_err(|e| ("length", e))?;
        (chain, cylinder_of(&chain).map_err(|e| ("mass", e))?)
    } else if let Some(v) = p.volume {
        let chain = PelletChain::with_volume(n, d, v.si()).map_err(|e| ("volume", e))?;
        (chain, cylinder_of(&chain).map_err(|e| ("mass", e))?)
    } else if let Some(v) = p.class_volume {
        let class = PaperClass::length_matched(n, d, pellet_diameter, v.si())
            .map_err(|e| ("class_volume", e))?;
        let model = match model {
            PelletMassChoice::Union => MassModel::SphereUnion,
            PelletMassChoice::Cylinder => MassModel::SolidCylinder,
        };
        (class.chain, *class.mass_properties(model))
    } else {
        return Err(("length", PelletError::InvalidLength { length: f64::NAN }));
    };
    Ok((
        Shape::with_mass_properties(name, &chain.sphere_centres(), &props),
        chain,
    ))
}

/// The engine region of a region table.
pub fn region(r: &RegionSpec) -> Region {
    match r {
        RegionSpec::Cylinder(c) => Region::Cylinder {
            base_centre: si3(&c.base_centre),
            axis: dvec(c.axis),
            radius: c.radius.si(),
            length: c.length.si(),
        },
        RegionSpec::Box(b) => Region::Box {
            min: si3(&b.min),
            max: si3(&b.max),
        },
    }
}

/// The shape choices of a mix, when every name in it resolves.
fn shape_choices(
    mix: &[MixSpec],
    shape_id: &BTreeMap<&str, ShapeId>,
    material_id: &BTreeMap<&str, MaterialId>,
) -> Option<Vec<ShapeChoice>> {
    mix.iter()
        .map(|m| {
            Some(ShapeChoice {
                shape: *shape_id.get(m.shape.as_str())?,
                material: *material_id.get(m.material.as_str())?,
                fraction: m.fraction.unwrap_or(1.0),
                mass_override: None,
            })
        })
        .collect()
}

/// The number-weighted mean volume of the bodies of `mix` (each shape's volume for its mass)
/// [m³]; NaN when a name does not resolve (reported elsewhere).
fn mean_body_volume(mix: &[MixSpec], shapes: &[Shape], shape_id: &BTreeMap<&str, ShapeId>) -> f64 {
    let (mut weighted, mut total) = (0.0, 0.0);
    for m in mix {
        let Some(&id) = shape_id.get(m.shape.as_str()) else {
            return f64::NAN;
        };
        let f = m.fraction.unwrap_or(1.0);
        weighted += f * shapes[id.0 as usize].volume;
        total += f;
    }
    weighted / total
}

/// A factory made from its spec but not yet checked against the world (that may take long: an
/// all-at-once insertion plans every body), with the key and name it is reported under.
pub(crate) struct NewFactory {
    pub(crate) key: String,
    pub(crate) name: String,
    pub(crate) factory: Factory,
}

/// Makes a factory from its spec; problems are reported at `key`.
fn new_factory(
    key: &str,
    name: &str,
    spec: repose_dem::factory::FactorySpec,
    out: &mut Problems<'_, '_>,
) -> Option<NewFactory> {
    match Factory::new(spec) {
        Ok(factory) => Some(NewFactory {
            key: key.to_string(),
            name: name.to_string(),
            factory,
        }),
        Err(e) => {
            report_factory_error(key, name, e, out);
            None
        }
    }
}

/// Checks a factory against the world (and plans an all-at-once insertion).
fn prepare_factory(new: NewFactory, world: &World, out: &mut Problems<'_, '_>) -> Option<Factory> {
    let NewFactory {
        key,
        name,
        mut factory,
    } = new;
    match factory.prepare(world) {
        Ok(()) => Some(factory),
        Err(e) => {
            report_factory_error(&key, &name, e, out);
            None
        }
    }
}

/// Prepares the lifting cylinder's fill: all at once when the case gives no `rate` and the
/// cylinder takes every particle at once; when it does not (random placement stops near a solid
/// fraction of 0.3, a poured bed reaches 0.6), they are poured in at the rate that makes as many
/// as fitted at once in the time one takes to fall the cylinder's height, `√(2H/g)`, so that
/// each lot is on the bed before the next one comes (the rest wait for room). The rate chosen
/// goes into `c.rate`.
fn prepare_cylinder_fill(
    new: NewFactory,
    c: &mut crate::experiment::LiftingCylinder,
    world: &World,
    out: &mut Problems<'_, '_>,
) -> Option<Factory> {
    let NewFactory {
        key,
        name,
        mut factory,
    } = new;
    match factory.prepare(world) {
        Ok(()) => Some(factory),
        Err(FactoryError::RegionTooSmall { fitted, .. })
            if c.rate.is_none() && fitted > 0 && world.gravity.length() > 0.0 =>
        {
            let fall = (2.0 * c.cylinder_height / world.gravity.length()).sqrt();
            let rate = (fitted as f64 / fall).ceil();
            let mut spec = factory.spec().clone();
            spec.insertion = Insertion::Rate {
                per_second: rate,
                start: 0.0,
            };
            c.rate = Some(rate);
            prepare_factory(new_factory(&key, &name, spec, out)?, world, out)
        }
        Err(e) => {
            report_factory_error(&key, &name, e, out);
            None
        }
    }
}

/// Reports a factory's error at `key`: a `[[factories]]` entry's in its own keys, an
/// experiment's (`key` its section) in the preset's.
fn report_factory_error(key: &str, name: &str, error: FactoryError, out: &mut Problems<'_, '_>) {
    if key.starts_with("experiment.") {
        report_preset_factory_error(key, name, error, out);
        return;
    }
    match error {
        FactoryError::RegionTooSmall {
            requested,
            fitted,
            attempts,
        } => {
            out.error(
                ErrorKind::OutOfRange,
                join(key, "count"),
                format!(
                    "factory `{name}`: its region holds only {fitted} of the {requested} particles \
                     asked for at once (each tried {attempts} times at random)"
                ),
                Some(format!(
                    "lower count to at most {fitted}, make the region larger, or insert at a \
                     rate instead of at once (rate = \"2000 /s\" in place of at), so that the \
                     particles fall out of the region before the next ones come"
                )),
            );
        }
        e @ FactoryError::ShapeDoesNotFit { .. } => {
            out.error(
                ErrorKind::OutOfRange,
                join(key, "region"),
                format!("factory `{name}`: {e}"),
                None,
            );
        }
        e => {
            out.error(
                ErrorKind::InvalidValue,
                key.to_string(),
                format!("factory `{name}`: {e}"),
                None,
            );
        }
    }
}

/// A preset's factory error, in the preset's keys (`count`, `mix`, `rate`), not the factory's
/// (`region`, `at`) that its section does not have.
fn report_preset_factory_error(
    key: &str,
    name: &str,
    error: FactoryError,
    out: &mut Problems<'_, '_>,
) {
    let test = key.trim_start_matches("experiment.");
    match error {
        FactoryError::RegionTooSmall {
            requested, fitted, ..
        } => out.error(
            ErrorKind::OutOfRange,
            join(key, "count"),
            format!(
                "the {test} test cannot place its {requested} particles: only {fitted} fit \
                 where it makes them"
            ),
            Some(format!(
                "lower count to at most {fitted}, or give {key}.rate to pour them in"
            )),
        ),
        FactoryError::ShapeDoesNotFit { shape, size, .. } => out.error(
            ErrorKind::OutOfRange,
            join(key, "mix"),
            format!(
                "shape '{shape}' ({} m across) fits nowhere in the space where the {test} test \
                 makes its particles",
                num(size)
            ),
            Some("make the apparatus larger, or the shape smaller".to_string()),
        ),
        e => out.error(
            ErrorKind::InvalidValue,
            key.to_string(),
            format!("the {test} test's particles (factory `{name}`): {e}"),
            None,
        ),
    }
}

fn material_in_range(m: &Material) -> bool {
    m.density > 0.0
        && m.density.is_finite()
        && m.young_modulus > 0.0
        && m.young_modulus.is_finite()
        && m.poisson_ratio > -1.0
        && m.poisson_ratio < 0.5
}

/// A placed explicit particle, for the overlap check and the world.
struct Placed {
    particle: usize,
    shape: ShapeId,
    material: MaterialId,
    state: BodyState,
}

/// Builds the case from what read; every problem goes into `out`. Returns the case when there was
/// none.
pub(crate) fn build(
    p: &Partial,
    base_dir: &Path,
    name: &str,
    out: &mut Problems<'_, '_>,
) -> Option<Case> {
    // Materials, in name order.
    if p.materials.len() > u16::MAX as usize {
        out.error(
            ErrorKind::OutOfRange,
            "materials",
            format!(
                "{} materials are more than the {} allowed",
                p.materials.len(),
                u16::MAX
            ),
            None,
        );
        return None;
    }
    let materials: Vec<Material> = p
        .materials
        .iter()
        .map(|(n, m)| Material {
            name: n.clone(),
            density: m.density.si(),
            young_modulus: m.youngs_modulus.si(),
            poisson_ratio: m.poisson_ratio,
        })
        .collect();
    let material_id: BTreeMap<&str, MaterialId> = p
        .materials
        .keys()
        .enumerate()
        .map(|(i, n)| (n.as_str(), MaterialId(i as u16)))
        .collect();

    // Shapes defined in the file, then one sphere shape per distinct radius of the particle files.
    let mut shapes: Vec<Shape> = Vec::new();
    let mut shape_id: BTreeMap<&str, ShapeId> = BTreeMap::new();
    let mut pellet_notes: Vec<String> = Vec::new();
    for (n, spec) in &p.shapes {
        let spheres = match spec {
            ShapeSpec::Spheres(spheres) => spheres,
            ShapeSpec::Pellet(pellet) => {
                let key = join(&join("shapes", n), "pellet");
                let reported = out
                    .errors
                    .iter()
                    .any(|e| e.key == key || e.key.starts_with(&format!("{key}.")));
                if reported {
                    continue;
                }
                match build_pellet(n, pellet) {
                    Ok((shape, chain)) => {
                        pellet_notes.push(format!(
                            "# shape `{n}`: {} sphere(s) of {} m, {} m apart; {} m long, union \
                             volume {} m^3, mass volume {} m^3",
                            chain.spheres,
                            num(chain.sphere_diameter),
                            num(chain.spacing),
                            num(chain.length()),
                            chain.volume().map(num).unwrap_or_else(|_| "?".into()),
                            num(shape.volume)
                        ));
                        shape_id.insert(n, ShapeId(shapes.len() as u32));
                        shapes.push(shape);
                    }
                    Err((at, e)) => out.error(
                        ErrorKind::Shape,
                        join(&key, at),
                        format!("pellet `{n}`: {e}"),
                        Some(match e {
                            PelletError::VolumeOutOfReach { .. } => {
                                "change the number of spheres or their diameter, or give \
                                 class_volume (the chain then gets the real pellet's length and, \
                                 with mass = \"cylinder\", its mass)"
                                    .to_string()
                            }
                            _ => "change the number of spheres or their diameter".to_string(),
                        }),
                    ),
                }
                continue;
            }
        };
        let radii_ok = spheres.iter().all(|s| s[3].si() > 0.0);
        if spheres.is_empty() || !radii_ok {
            continue; // already reported
        }
        match build_shape(n, spec) {
            Ok(s) => {
                shape_id.insert(n, ShapeId(shapes.len() as u32));
                shapes.push(s);
            }
            Err(e) => out.error(
                ErrorKind::Shape,
                join(&join("shapes", n), "spheres"),
                format!("cannot compute the mass properties of shape `{n}`: {e}"),
                None,
            ),
        }
    }
    let mut csv_particles: Vec<(MaterialId, CsvSphere)> = Vec::new();
    // The key and file of each of `csv_particles`, for messages.
    let mut csv_sources: Vec<(String, String)> = Vec::new();
    let mut resolved_files = Vec::new();
    // The files read besides the case file, by their paths as written.
    let mut input_files: BTreeMap<String, InputFile> = BTreeMap::new();
    for (i, f) in &p.particle_files {
        let key = join(&index("particle_files", *i), "file");
        let path = base_dir.join(&f.file);
        resolved_files.push(path.display().to_string());
        match read_particle_file_fingerprinted(&path, &key) {
            Ok((spheres, fingerprint)) => {
                input_files
                    .entry(f.file.clone())
                    .or_insert_with(|| InputFile {
                        key: key.clone(),
                        path: path.clone(),
                        fingerprint,
                    });
                if let Some(&m) = material_id.get(f.material.as_str()) {
                    csv_sources.extend(std::iter::repeat_n(
                        (key.clone(), path.display().to_string()),
                        spheres.len(),
                    ));
                    csv_particles.extend(spheres.into_iter().map(|s| (m, s)));
                }
            }
            Err(errors) => {
                for mut e in errors {
                    if e.kind == ErrorKind::Io {
                        // Locate a file that cannot be read at its key in the case file.
                        let at = out.doc.error(ErrorKind::Io, key.clone(), "");
                        e.file = at.file;
                        e.location = at.location;
                    }
                    out.errors.push(e);
                }
            }
        }
    }
    let mut csv_shape: BTreeMap<u64, ShapeId> = BTreeMap::new();
    for (_, s) in &csv_particles {
        csv_shape.entry(s.radius.to_bits()).or_insert_with(|| {
            let id = ShapeId(shapes.len() as u32);
            shapes.push(Shape::sphere(format!("sphere r={} m", s.radius), s.radius));
            id
        });
    }

    // Explicit particles.
    let mut placed: Vec<Placed> = Vec::new();
    for (i, particle) in &p.particles {
        let (Some(&shape), Some(&material)) = (
            shape_id.get(particle.shape.as_str()),
            material_id.get(particle.material.as_str()),
        ) else {
            continue;
        };
        let [w, x, y, z] = particle.orientation;
        let q = DQuat::from_xyzw(x, y, z, w);
        if !(q.length_squared() > 0.0 && q.length_squared().is_finite()) {
            continue;
        }
        placed.push(Placed {
            particle: *i,
            shape,
            material,
            state: BodyState {
                position: si3(&particle.position),
                velocity: si3(&particle.velocity),
                omega: si3(&particle.angular_velocity),
                orientation: q.normalize(),
            },
        });
    }
    check_overlaps(&placed, &shapes, overlap_limit(p), out);

    // Rayleigh times of the smallest sphere of each particle material.
    let mut smallest: BTreeMap<MaterialId, f64> = BTreeMap::new();
    let mut note = |m: MaterialId, r: f64| {
        let e = smallest.entry(m).or_insert(r);
        *e = e.min(r);
    };
    for pl in &placed {
        note(pl.material, shapes[pl.shape.0 as usize].min_radius());
    }
    for (m, s) in &csv_particles {
        note(*m, s.radius);
    }
    // The shapes that factories (and an experiment) will insert.
    let chosen = p.experiment.as_ref().and_then(|e| e.chosen());
    let mixes = p
        .factories
        .iter()
        .map(|(_, f)| f.mix.as_slice())
        .chain(chosen.map(|c| c.mix()));
    for mix in mixes {
        for m in mix {
            if let (Some(&s), Some(&mat)) = (
                shape_id.get(m.shape.as_str()),
                material_id.get(m.material.as_str()),
            ) {
                note(mat, shapes[s.0 as usize].min_radius());
            }
        }
    }
    let mut rayleigh_times: Vec<RayleighTime> = Vec::new();
    for (&m, &r) in &smallest {
        let material = &materials[m.0 as usize];
        if material_in_range(material) {
            rayleigh_times.push(RayleighTime {
                material: material.name.clone(),
                material_id: m,
                radius: r,
                time: rayleigh_time(material, r),
            });
        }
    }
    let min_rayleigh = rayleigh_times
        .iter()
        .min_by(|a, b| a.time.total_cmp(&b.time))
        .cloned();

    let time_step = p
        .simulation
        .as_ref()
        .and_then(|s| choose_time_step(s, min_rayleigh.as_ref(), p, out));

    // Walls.
    let mut walls: Vec<Wall> = Vec::new();
    let mut resolved_meshes: BTreeMap<usize, String> = BTreeMap::new();
    for (i, w) in &p.walls {
        let prefix = index("walls", *i);
        let reported = out
            .errors
            .iter()
            .any(|e| e.key == prefix || e.key.starts_with(&format!("{prefix}.")));
        if reported || w.geometry_keys().len() != 1 {
            continue;
        }
        if let Some(m) = &w.mesh {
            resolved_meshes.insert(*i, base_dir.join(&m.file).display().to_string());
        }
        let Some(geometry) = wall_geometry(*i, w, base_dir, &mut input_files, out) else {
            continue;
        };
        let Some(&material) = material_id.get(w.material.as_str()) else {
            continue;
        };
        let rotation = match &w.rotation {
            None => None,
            Some(r) => {
                match WallRotation::new(&geometry, si3(&r.centre), dvec(r.axis), r.speed.si()) {
                    Ok(r) => Some(r),
                    Err(e) => {
                        out.error(
                            ErrorKind::OutOfRange,
                            join(&prefix, "rotation"),
                            format!("wall `{}`: {e}", w.name),
                            Some(
                                "write `rotation = { axis = [0, 0, 1], centre = [0, 0, 0], \
                                 speed = \"30 rpm\" }` with a non-zero axis"
                                    .to_string(),
                            ),
                        );
                        continue;
                    }
                }
            }
        };
        walls.push(Wall {
            name: w.name.clone(),
            material,
            geometry,
            velocity: si3(&w.velocity),
            displacement: DVec3::ZERO,
            rotation,
            angle: 0.0,
            removal: match (&w.remove_at, &w.remove_when_at_rest) {
                (Some(t), _) => Some(Removal::AtTime(t.si())),
                (None, Some(r)) => Some(Removal::AtRest {
                    kinetic_energy_per_mass: r.kinetic_energy_per_mass.si(),
                    after: r.after.si(),
                }),
                (None, None) => None,
            },
            active: true,
            removed_at: None,
        });
    }

    // The experiment's walls, after the user's.
    let mut experiment: Option<Experiment> = None;
    if let Some(c) = chosen
        && let Some(&material) = material_id.get(c.wall_material())
        && out.errors.is_empty()
    {
        let inputs = ExpandInputs {
            wall_material: material,
            end_wall_material: c
                .end_wall_material()
                .and_then(|m| material_id.get(m).copied()),
            mean_body_volume: mean_body_volume(c.mix(), &shapes, &shape_id),
            largest_radius: c
                .mix()
                .iter()
                .filter_map(|m| shape_id.get(m.shape.as_str()))
                .flat_map(|id| shapes[id.0 as usize].spheres.iter().map(|(_, r)| *r))
                .fold(0.0, f64::max),
            gravity: p
                .simulation
                .as_ref()
                .map_or(DVec3::new(0.0, 0.0, -9.81), |s| si3(&s.gravity)),
        };
        match c.expand(&inputs, walls.len()) {
            Ok((resolved, more)) => {
                walls.extend(more);
                resolved.check_capacity(c.key(), inputs.mean_body_volume, out);
                experiment = Some(resolved);
            }
            Err(e) => out.error(
                ErrorKind::WallGeometry,
                c.key(),
                format!(
                    "the {} geometry cannot be built: {e}",
                    c.key().trim_start_matches("experiment.")
                ),
                None,
            ),
        }
    }

    if out.errors.is_empty() {
        let limit = overlap_limit(p);
        check_wall_overlaps(
            &placed,
            &shapes,
            &csv_particles,
            &csv_sources,
            &walls,
            limit,
            out,
        );
    }
    if !out.errors.is_empty() {
        return None;
    }
    let file = p.complete()?;
    let time_step = time_step?;
    let duration = file.simulation.duration.si();
    if time_step > duration {
        let (how, hint) = if file.simulation.time_step == TimeStep::Auto {
            (
                format!(
                    "time_step = \"auto\" gives {} s ({} x the smallest Rayleigh time {} s)",
                    num(time_step),
                    num(file.simulation.time_step_fraction),
                    num(min_rayleigh.as_ref().map_or(f64::NAN, |m| m.time))
                ),
                "a Rayleigh time this long means a material far softer than any real one: \
                 check youngs_modulus and density, or make duration longer than the step",
            )
        } else {
            (
                format!("time_step = {} s", num(time_step)),
                "give a time step shorter than the duration (time_step = \"auto\" takes a \
                 fraction of the Rayleigh time), or a longer duration",
            )
        };
        out.error(
            ErrorKind::TimeStep,
            "simulation.time_step",
            format!(
                "{how} is longer than duration = {} s: the run would be one step past its end",
                num(duration)
            ),
            Some(hint.to_string()),
        );
        return None;
    }

    // The pair table.
    let contact = &file.contact;
    let mut pairs = PairTable::new(materials.len());
    for it in &file.interactions {
        let (Some(&a), Some(&b)) = (
            material_id.get(it.materials[0].as_str()),
            material_id.get(it.materials[1].as_str()),
        ) else {
            continue;
        };
        pairs.set(
            a,
            b,
            &materials[a.0 as usize],
            &materials[b.0 as usize],
            &Interaction {
                restitution: it.restitution,
                sliding_friction: it.sliding_friction,
                rolling_friction: it.rolling_friction,
            },
            contact.attractive_damping,
        );
    }

    // Skin: given, or 0.1 × the smallest sphere diameter of the particles.
    let smallest_radius = smallest.values().copied().fold(f64::INFINITY, f64::min);
    let skin = match file.simulation.skin {
        Some(s) => s.si(),
        None if smallest_radius.is_finite() => SKIN_FRACTION_OF_DIAMETER * 2.0 * smallest_radius,
        None => SKIN_WITHOUT_SPHERES,
    };

    let mut world = World::new(
        materials,
        pairs,
        shapes,
        contact_model(contact),
        si3(&file.simulation.gravity),
    );
    // Read in add_body: set before any body is added.
    world.contact_mass = match contact.contact_mass {
        ContactMassChoice::Body => ContactMass::Body,
        ContactMassChoice::SphereShare => ContactMass::SphereShare,
    };
    for pl in &placed {
        world.add_body(pl.shape, pl.material, pl.state, None);
    }
    for (m, s) in &csv_particles {
        let Some(&shape) = csv_shape.get(&s.radius.to_bits()) else {
            continue;
        };
        world.add_body(
            shape,
            *m,
            BodyState {
                position: s.position,
                velocity: s.velocity,
                omega: s.angular_velocity,
                orientation: DQuat::IDENTITY,
            },
            None,
        );
    }
    world.walls = walls;

    // Factories, checked against the world with its bodies and walls; then sinks.
    let seed = file.simulation.seed;
    let mut made: Vec<NewFactory> = Vec::new();
    for (i, f) in &p.factories {
        let key = index("factories", *i);
        let Some(choices) = shape_choices(&f.mix, &shape_id, &material_id) else {
            continue;
        };
        let insertion = match (f.rate, f.at) {
            (Some(rate), _) => Insertion::Rate {
                per_second: rate.si(),
                start: f.start.map(|t| t.si()).unwrap_or(0.0),
            },
            (None, Some(at)) => Insertion::AllAtOnce { at: at.si() },
            (None, None) => continue,
        };
        let count = usize::try_from(f.count).unwrap_or(usize::MAX);
        let mut spec =
            repose_dem::factory::FactorySpec::new(region(&f.region), choices, count, insertion);
        spec.velocity = si3(&f.velocity);
        spec.avoid_walls = f.avoid_walls;
        spec.seed = seed;
        spec.stream = made.len() as u64;
        if let Some(factory) = new_factory(&key, &f.name, spec, out) {
            made.push(factory);
        }
    }
    let mut sinks: Vec<Sink> = Vec::new();
    let mut sink_names: Vec<String> = Vec::new();
    for (i, s) in &p.sinks {
        let key = index("sinks", *i);
        let rule = if let Some(b) = &s.below {
            SinkRule::BelowPlane {
                point: si3(&b.point),
                normal: dvec(b.normal),
            }
        } else if let Some(r) = &s.outside {
            SinkRule::Outside(region(r))
        } else if let Some(r) = &s.inside {
            SinkRule::Inside(region(r))
        } else {
            continue;
        };
        match Sink::new(rule) {
            Ok(sink) => {
                sinks.push(sink);
                sink_names.push(s.name.clone());
            }
            Err(e) => out.error(
                ErrorKind::InvalidValue,
                key,
                format!("sink `{}`: {e}", s.name),
                None,
            ),
        }
    }
    if let (Some(c), Some(e)) = (chosen, experiment.as_mut()) {
        let key = c.key();
        let request = e.factory_request();
        let factory = made.len();
        if let Some(choices) = shape_choices(c.mix(), &shape_id, &material_id) {
            let mut spec = repose_dem::factory::FactorySpec::new(
                request.region,
                choices,
                request.count,
                request.insertion,
            );
            spec.avoid_walls = true;
            spec.seed = seed;
            spec.stream = made.len() as u64;
            if let Some(factory) = new_factory(key, request.name, spec, out) {
                made.push(factory);
            }
        }
        let (sink_name, sink_z) = e.sink_request();
        e.place(factory, sinks.len());
        match Sink::below_height(sink_z) {
            Ok(sink) => {
                sinks.push(sink);
                sink_names.push(sink_name.to_string());
            }
            Err(err) => out.error(ErrorKind::InvalidValue, key, err.to_string(), None),
        }
    }
    if !out.errors.is_empty() {
        return None;
    }

    // What the factories can insert within the duration, and the memory of it all, before they
    // are prepared: planning 10⁹ bodies at once would take all the memory and hang.
    let insertable: Vec<usize> = made
        .iter()
        .map(|m| m.factory.insertable_by(duration))
        .collect();
    let memory = crate::memory::estimate(&world, &made, &insertable);
    crate::memory::check(
        &memory,
        &made,
        &insertable,
        duration,
        &p.particle_files,
        out,
    );
    if !out.errors.is_empty() {
        return None;
    }
    let mut factories: Vec<Factory> = Vec::new();
    let mut factory_names: Vec<String> = Vec::new();
    let lifting = experiment.as_mut().and_then(|e| match e {
        Experiment::LiftingCylinder(c) => Some(c),
        _ => None,
    });
    let mut fill = lifting.map(|c| (c.factory, c));
    for (i, m) in made.into_iter().enumerate() {
        let name = m.name.clone();
        let prepared = match fill.as_mut() {
            Some((at, c)) if *at == i => prepare_cylinder_fill(m, c, &world, out),
            _ => prepare_factory(m, &world, out),
        };
        if let Some(factory) = prepared {
            factories.push(factory);
            factory_names.push(name);
        }
    }
    if !out.errors.is_empty() {
        return None;
    }

    // The resolved case.
    let mut resolved = file.clone();
    for shape in resolved.shapes.values_mut() {
        if let ShapeSpec::Pellet(pellet) = shape {
            pellet.mass = Some(pellet.mass_model());
            if pellet.uses_pellet_diameter() {
                pellet.pellet_diameter = Some(Length::new(pellet.pellet_diameter_si()));
            }
        }
    }
    let fill_fractions = |mix: &mut Vec<MixSpec>| {
        if let [single] = mix.as_mut_slice() {
            single.fraction.get_or_insert(1.0);
        }
    };
    for f in &mut resolved.factories {
        if f.rate.is_some() {
            f.start.get_or_insert(crate::units::Time::new(0.0));
        }
        fill_fractions(&mut f.mix);
    }
    if let Some(f) = resolved
        .experiment
        .as_mut()
        .and_then(|e| e.funnel_repose.as_mut())
    {
        if f.base == Base::PelletBed {
            f.border_height
                .get_or_insert(Length::new(DEFAULT_BORDER_HEIGHT));
        }
        fill_fractions(&mut f.mix);
    }
    if let Some(d) = resolved
        .experiment
        .as_mut()
        .and_then(|e| e.rotating_drum.as_mut())
    {
        if d.count.is_none() {
            d.fill_fraction
                .get_or_insert(crate::experiment::rotating_drum::DEFAULT_FILL_FRACTION);
        }
        d.end_wall_material
            .get_or_insert_with(|| d.wall_material.clone());
        fill_fractions(&mut d.mix);
    }
    if let Some(c) = resolved
        .experiment
        .as_mut()
        .and_then(|e| e.lifting_cylinder.as_mut())
    {
        let (height, plate, lift) = (
            c.cylinder_height_si(),
            c.plate_radius_si(),
            c.lift_time_limit_si(),
        );
        c.cylinder_height.get_or_insert(Length::new(height));
        if c.base == CylinderBase::Plate {
            c.plate_radius.get_or_insert(Length::new(plate));
        }
        c.lift_time_limit
            .get_or_insert(crate::units::Time::new(lift));
        // The rate the build chose for a fill that does not fit at once.
        if let Some(rate) = experiment
            .as_ref()
            .and_then(Experiment::lifting_cylinder)
            .and_then(|e| e.rate)
        {
            c.rate.get_or_insert(crate::units::Rate::new(rate));
        }
        fill_fractions(&mut c.mix);
    }
    if let Some(e) = resolved.experiment.as_mut() {
        if let Some(h) = e.hopper_discharge.as_mut() {
            fill_fractions(&mut h.mix);
        }
        if let Some(b) = e.bulk_density.as_mut() {
            b.pour_diameter
                .get_or_insert(Length::new(0.5 * b.container_diameter.si()));
            fill_fractions(&mut b.mix);
        }
    }
    resolved.simulation.skin = Some(Length::new(skin));
    if resolved.contact.rolling == RollingChoice::Epsd && resolved.contact.rolling_damping.is_none()
    {
        resolved.contact.rolling_damping = Some(DEFAULT_ROLLING_DAMPING);
    }
    for (f, path) in resolved.particle_files.iter_mut().zip(resolved_files) {
        f.file = path;
    }
    for (i, w) in resolved.walls.iter_mut().enumerate() {
        if let (Some(m), Some(path)) = (w.mesh.as_mut(), resolved_meshes.get(&i)) {
            m.file = path.clone();
        }
    }
    let min = min_rayleigh.as_ref();
    let fraction = min.map(|m| time_step / m.time).unwrap_or(f64::NAN);
    let mut header = format!(
        "# repose case `{name}`, fully resolved: every default filled in, every value in SI units\n\
         # (m, kg, s, Pa, rad/s), file paths as read.\n"
    );
    match min {
        Some(m) => header.push_str(&format!(
            "# time step {} s = {} x the smallest Rayleigh time {} s (material `{}`, radius {} m)\n",
            num(time_step),
            num(fraction),
            num(m.time),
            m.material,
            num(m.radius)
        )),
        None => header.push_str(&format!("# time step {} s\n", num(time_step))),
    }
    for note in &pellet_notes {
        header.push_str(note);
        header.push('\n');
    }
    let body = match toml::to_string(&resolved) {
        Ok(t) => t,
        Err(e) => {
            out.error(
                ErrorKind::InvalidValue,
                "",
                format!("the resolved case cannot be written as TOML: {e}"),
                None,
            );
            return None;
        }
    };
    let output = OutputSettings {
        states: file.output.states.as_ref().map(|s| StatesOutput {
            every: s.every.si(),
            file: PathBuf::from(&s.file),
        }),
        vtk: file.output.vtk.as_ref().map(|v| VtkOutput {
            every: v.every.si(),
            folder: PathBuf::from(&v.folder),
        }),
        checkpoint_every: file.output.checkpoint.as_ref().map(|c| c.every.si()),
    };
    Some(Case {
        name: name.to_string(),
        base_dir: base_dir.to_path_buf(),
        world,
        settings: StepSettings {
            time_step,
            skin,
            max_overlap_fraction: file.simulation.max_overlap_fraction,
            check_every: CHECK_EVERY,
            sort_every: file.simulation.sort_every,
            resting: file.simulation.resting.map(|r| {
                let wake = r.wake_speed.map(|w| w.si());
                Resting::new(r.speed.si(), r.after.si(), wake, time_step)
            }),
        },
        duration: file.simulation.duration.si(),
        seed: file.simulation.seed,
        time_step_fraction: file.simulation.time_step_fraction,
        time_step_auto: file.simulation.time_step == TimeStep::Auto,
        min_rayleigh_time: min.map(|m| m.time).unwrap_or(f64::NAN),
        time_step_rayleigh_fraction: fraction,
        rayleigh_times,
        factories,
        factory_names,
        factory_insertable: insertable,
        memory,
        sinks,
        sink_names,
        experiment,
        output,
        warnings: Vec::new(),
        inputs: input_files,
        resolved,
        resolved_toml: format!("{header}\n{body}"),
    })
}

/// The time step of `[simulation]`, checked against the smallest Rayleigh time.
fn choose_time_step(
    s: &crate::schema::Simulation,
    min: Option<&RayleighTime>,
    p: &Partial,
    out: &mut Problems<'_, '_>,
) -> Option<f64> {
    let Some(min) = min else {
        return match s.time_step {
            TimeStep::Fixed(dt) => Some(dt.si()),
            TimeStep::Auto => {
                // With broken particles or materials, the reason is reported elsewhere.
                if !p.broken_items && p.broken_materials.is_empty() && out.errors.is_empty() {
                    out.error(
                        ErrorKind::TimeStep,
                        "simulation.time_step",
                        "time_step = \"auto\" takes a fraction of the Rayleigh time of the \
                         smallest particle, but the case has no particles",
                        Some("give time_step in seconds".to_string()),
                    );
                }
                None
            }
        };
    };
    let describe = format!(
        "the Rayleigh time {} s of the smallest `{}` sphere (radius {} m)",
        num(min.time),
        min.material,
        num(min.radius)
    );
    match s.time_step {
        TimeStep::Fixed(dt) => {
            let dt = dt.si();
            if dt.is_nan() || dt <= 0.0 {
                return None; // reported as out of range
            }
            let f = dt / min.time;
            if f > TIME_STEP_LIMIT_FRACTION {
                out.error(
                    ErrorKind::TimeStep,
                    "simulation.time_step",
                    format!(
                        "time_step = {} s is above the stability limit: it is {} x {describe}",
                        num(dt),
                        num(f)
                    ),
                    Some(format!(
                        "use time_step = \"auto\" ({} x the Rayleigh time = {} s), or at most {} s",
                        num(s.time_step_fraction),
                        num(s.time_step_fraction * min.time),
                        num(TIME_STEP_WARNING_FRACTION * min.time)
                    )),
                );
                return None;
            }
            if f > TIME_STEP_WARNING_FRACTION {
                out.warn(
                    "simulation.time_step",
                    format!(
                        "time_step = {} s is {} x {describe}, above the usual 0.1 to 0.4",
                        num(dt),
                        num(f)
                    ),
                    Some(
                        "the run may be inaccurate or unstable; consider time_step = \"auto\""
                            .to_string(),
                    ),
                );
            }
            Some(dt)
        }
        TimeStep::Auto => {
            let f = s.time_step_fraction;
            if !(f > 0.0 && f <= 1.0) {
                return None; // reported as out of range
            }
            if f > TIME_STEP_WARNING_FRACTION {
                out.warn(
                    "simulation.time_step_fraction",
                    format!(
                        "time_step_fraction = {} is above the usual 0.1 to 0.4 of {describe}",
                        num(f)
                    ),
                    Some("the run may be inaccurate or unstable".to_string()),
                );
            }
            Some(f * min.time)
        }
    }
}

/// Refuses explicit particles that overlap each other at the start by more than `limit` × the
/// smaller sphere's radius (the overlap that would stop the run at its first step), and warns
/// above [`WARN_OVERLAP_FRACTION`] of it; touching and a resting overlap are fine.
fn check_overlaps(placed: &[Placed], shapes: &[Shape], limit: f64, out: &mut Problems<'_, '_>) {
    // Every component sphere in world coordinates: (placed index, centre, radius).
    let mut spheres: Vec<(usize, DVec3, f64)> = Vec::new();
    for (k, pl) in placed.iter().enumerate() {
        let shape = &shapes[pl.shape.0 as usize];
        let q = (pl.state.orientation * shape.user_frame).normalize();
        for &(offset, r) in &shape.spheres {
            spheres.push((k, pl.state.position + q * offset, r));
        }
    }
    if spheres.iter().any(|s| !s.1.is_finite()) {
        return;
    }
    spheres.sort_by(|a, b| (a.1.x - a.2).total_cmp(&(b.1.x - b.2)));
    // The deepest overlap of each pair of particles, relative to the smaller radius:
    // (overlap, smaller radius, distance of the centres).
    let mut found: BTreeMap<(usize, usize), (f64, f64, f64)> = BTreeMap::new();
    for (a, &(ka, ca, ra)) in spheres.iter().enumerate() {
        let reach = ca.x + ra;
        for &(kb, cb, rb) in &spheres[a + 1..] {
            if cb.x - rb >= reach {
                break;
            }
            if ka == kb {
                continue;
            }
            let d = ca.distance(cb);
            let overlap = ra + rb - d;
            if overlap > WARN_OVERLAP_FRACTION * ra.min(rb) {
                let (i, j) = (
                    placed[ka].particle.min(placed[kb].particle),
                    placed[ka].particle.max(placed[kb].particle),
                );
                let r = ra.min(rb);
                let deepest = found.entry((i, j)).or_insert((overlap, r, d));
                if overlap / r > deepest.0 / deepest.1 {
                    *deepest = (overlap, r, d);
                }
            }
        }
    }
    let reports: Vec<(usize, usize, f64, f64, f64)> = found
        .into_iter()
        .map(|((i, j), (overlap, r, d))| (i, j, overlap, r, d))
        .collect();
    let (refused, warned): (Vec<_>, Vec<_>) = reports
        .into_iter()
        .partition(|&(_, _, overlap, r, _)| overlap > limit * r);
    let says = |(i, j, overlap, r, d): (usize, usize, f64, f64, f64)| {
        format!(
            "particles[{i}] and particles[{j}] overlap by {} m at the start ({}% of the smaller sphere radius {} m; centres {} m apart)",
            num(overlap),
            num((100.0 * overlap / r * 10.0).round() / 10.0),
            num(r),
            num(d)
        )
    };
    for &pair in refused.iter().take(MAX_OVERLAP_REPORTS) {
        out.error(
            ErrorKind::Overlap,
            join(&index("particles", pair.1), "position"),
            format!(
                "{}, more than max_overlap_fraction = {}: the run would stop at its first step",
                says(pair),
                num(limit)
            ),
            Some(
                "move them apart: particles may touch, or overlap as they rest on each other, \
                 but not by max_overlap_fraction at the start"
                    .to_string(),
            ),
        );
    }
    for &pair in warned.iter().take(MAX_OVERLAP_REPORTS) {
        out.warn(
            join(&index("particles", pair.1), "position"),
            format!(
                "{}, more than {}% of it: the overlap's stored energy pushes them apart at the \
                 first steps",
                says(pair),
                num(100.0 * WARN_OVERLAP_FRACTION)
            ),
            None,
        );
    }
    if refused.len() > MAX_OVERLAP_REPORTS {
        out.error(
            ErrorKind::Overlap,
            "particles",
            format!(
                "{} more pairs of particles overlap (only the first {MAX_OVERLAP_REPORTS} are listed)",
                refused.len() - MAX_OVERLAP_REPORTS
            ),
            None,
        );
    }
}

/// Refuses particles that start overlapping a wall (or behind a one-sided one) by more than
/// `limit` × their radius, the overlap that would stop the run at its first step, and warns
/// above [`WARN_OVERLAP_FRACTION`] of it (an explicit particle for itself, the rows of a particle
/// file, often a settled bed pressed a little into its floor, in one warning per file); a
/// particle placed at its resting overlap on a plate is fine.
fn check_wall_overlaps(
    placed: &[Placed],
    shapes: &[Shape],
    csv: &[(MaterialId, CsvSphere)],
    csv_sources: &[(String, String)],
    walls: &[Wall],
    limit: f64,
    out: &mut Problems<'_, '_>,
) {
    let mut features = Vec::new();
    // The deepest overlap of a sphere with a wall: (overlap, wall).
    let mut deepest = |centre: DVec3, radius: f64| -> Option<(f64, usize)> {
        let mut found: Option<(f64, usize)> = None;
        if !(centre.is_finite() && radius.is_finite()) {
            return None;
        }
        for (w, wall) in walls.iter().enumerate() {
            features.clear();
            wall.geometry.near_features(centre, radius, &mut features);
            for &f in &features {
                if let Some(t) = wall.geometry.touch(f, centre, radius)
                    && found.is_none_or(|(o, _)| t.overlap > o)
                {
                    found = Some((t.overlap, w));
                }
            }
        }
        found
    };
    let mut reported = 0usize;
    let mut more = 0usize;
    let mut report = |out: &mut Problems<'_, '_>, error: crate::errors::CaseError| {
        if reported < MAX_OVERLAP_REPORTS {
            out.errors.push(error);
            reported += 1;
        } else {
            more += 1;
        }
    };
    let describe = |overlap: f64, radius: f64, wall: usize| {
        format!(
            "overlaps wall `{}` by {} m at the start ({}% of its sphere radius {} m)",
            walls[wall].name,
            num(overlap),
            num((100.0 * overlap / radius * 10.0).round() / 10.0),
            num(radius)
        )
    };
    for pl in placed {
        let shape = &shapes[pl.shape.0 as usize];
        let q = (pl.state.orientation * shape.user_frame).normalize();
        let worst = shape
            .spheres
            .iter()
            .filter_map(|&(offset, r)| {
                deepest(pl.state.position + q * offset, r).map(|(o, w)| (o, w, r))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0));
        let Some((overlap, wall, r)) = worst else {
            continue;
        };
        let key = join(&index("particles", pl.particle), "position");
        let says = format!("particles[{}] {}", pl.particle, describe(overlap, r, wall));
        if overlap > limit * r {
            let message = format!(
                "{says}, more than max_overlap_fraction = {}: the run would stop at its first \
                 step",
                num(limit)
            );
            let mut e = out.doc.error(ErrorKind::Overlap, key, message);
            e.hint = Some(
                "move it clear of the wall: a particle may touch a wall, or overlap it as it \
                 rests on it, but not by max_overlap_fraction at the start"
                    .to_string(),
            );
            report(out, e);
        } else if overlap > WARN_OVERLAP_FRACTION * r {
            out.warn(
                key,
                format!(
                    "{says}, more than {}% of it: the overlap's stored energy pushes it off the \
                     wall at the first steps",
                    num(100.0 * WARN_OVERLAP_FRACTION)
                ),
                None,
            );
        }
    }
    // Rows over the warning's overlap, for one warning per file: (rows, the deepest row's
    // line and message).
    let mut pressed: BTreeMap<&str, (usize, f64, String)> = BTreeMap::new();
    for ((_, sphere), (key, file)) in csv.iter().zip(csv_sources) {
        let Some((overlap, wall)) = deepest(sphere.position, sphere.radius) else {
            continue;
        };
        if overlap <= limit * sphere.radius && overlap > WARN_OVERLAP_FRACTION * sphere.radius {
            let rows = pressed
                .entry(key.as_str())
                .or_insert((0, 0.0, String::new()));
            rows.0 += 1;
            if overlap / sphere.radius > rows.1 {
                rows.1 = overlap / sphere.radius;
                rows.2 = format!(
                    "{file}:{}: the particle of this row {}",
                    sphere.line,
                    describe(overlap, sphere.radius, wall)
                );
            }
        }
        if overlap > limit * sphere.radius {
            let e = crate::errors::CaseError {
                kind: ErrorKind::Overlap,
                file: file.clone(),
                location: Some(crate::errors::Location {
                    line: sphere.line,
                    column: None,
                }),
                key: key.clone(),
                message: format!(
                    "the particle of this row {}, more than max_overlap_fraction = {} of it: the \
                     run would stop at its first step",
                    describe(overlap, sphere.radius, wall),
                    num(limit)
                ),
                hint: Some("move the wall, or the particles clear of it".to_string()),
            };
            report(out, e);
        }
    }
    for (key, (rows, _, deepest)) in pressed {
        out.warn(
            key,
            format!(
                "{rows} row(s) overlap a wall by more than {}% of their radius at the start \
                 (the deepest, {deepest}): the overlap's stored energy pushes them off the wall \
                 at the first steps",
                num(100.0 * WARN_OVERLAP_FRACTION)
            ),
            None,
        );
    }
    if more > 0 {
        out.error(
            ErrorKind::Overlap,
            "walls",
            format!(
                "{more} more particles overlap a wall at the start (only the first \
                 {MAX_OVERLAP_REPORTS} are listed)"
            ),
            None,
        );
    }
}

fn side(s: SideChoice) -> Side {
    match s {
        SideChoice::Inner => Side::Inner,
        SideChoice::Outer => Side::Outer,
        SideChoice::Both => Side::Both,
    }
}

fn dvec(v: [f64; 3]) -> DVec3 {
    DVec3::from_array(v)
}

/// The geometry of a wall with exactly one geometry key.
/// A mesh file read is added to `inputs`.
fn wall_geometry(
    i: usize,
    w: &WallSpec,
    base_dir: &Path,
    inputs: &mut BTreeMap<String, InputFile>,
    out: &mut Problems<'_, '_>,
) -> Option<WallGeometry> {
    let key = index("walls", i);
    let (what, result) = if let Some(g) = &w.plane {
        (
            "plane",
            Plane::new(si3(&g.point), dvec(g.normal)).map(WallGeometry::Plane),
        )
    } else if let Some(g) = &w.disk {
        (
            "disk",
            Disk::new(si3(&g.centre), dvec(g.normal), g.radius.si()).map(WallGeometry::Disk),
        )
    } else if let Some(g) = &w.cylinder {
        (
            "cylinder",
            Cylinder::new(
                si3(&g.base_centre),
                dvec(g.axis),
                g.radius.si(),
                g.length.si(),
                side(g.side),
            )
            .map(WallGeometry::Cylinder),
        )
    } else if let Some(g) = &w.cone {
        (
            "cone",
            Cone::new(
                si3(&g.base_centre),
                dvec(g.axis),
                g.radius_bottom.si(),
                g.radius_top.si(),
                g.length.si(),
                side(g.side),
            )
            .map(WallGeometry::Cone),
        )
    } else if let Some(g) = &w.mesh {
        let path = base_dir.join(&g.file);
        return match crate::stl::load_stl_fingerprinted(&path, g.scale) {
            Ok((mesh, fingerprint)) => {
                inputs.entry(g.file.clone()).or_insert_with(|| InputFile {
                    key: join(&join(&key, "mesh"), "file"),
                    path: path.clone(),
                    fingerprint,
                });
                Some(WallGeometry::Mesh(mesh))
            }
            Err(e) => {
                let mut err = out.doc.error(
                    ErrorKind::MeshFile,
                    join(&join(&key, "mesh"), "file"),
                    e.to_string(),
                );
                err.hint = Some("`file` is a path relative to the case file's folder".into());
                out.errors.push(err);
                None
            }
        };
    } else {
        return None;
    };
    match result {
        Ok(g) => Some(g),
        Err(e) => {
            let e: CaseError = out.doc.error(
                ErrorKind::WallGeometry,
                join(&key, what),
                format!("wall `{}`: {e}", w.name),
            );
            out.errors.push(e);
            None
        }
    }
}
