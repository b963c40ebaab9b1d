//! Experiment presets: a few physical parameters in the case file that the build expands into
//! walls, a factory and a sink (the apparatus), and the resolved parameters, all SI, that the lab
//! crate (`repose_lab::experiment`) runs the experiment's phases by, measures and reports.
//!
//! One file per experiment holds its apparatus: [`funnel`] (`[experiment.funnel_repose]`),
//! [`lifting_cylinder`] (`[experiment.lifting_cylinder]`), [`hopper`]
//! (`[experiment.hopper_discharge]`), [`bulk_density`] (`[experiment.bulk_density]`).
//! This module is the case side of the seam: [`Chosen`] is the experiment a case file names (its
//! schema section), [`Experiment`] the resolved one. A new experiment adds a schema section
//! (`schema.rs`, `validate.rs`), a file here with its expansion, and one arm to each `match`
//! below; the lab adds one file with its phases, measurement, summary and picture.
//!
//! The apparatus is expanded here, not in the lab, because the world is built and checked here
//! (wall overlaps, the memory estimate with the experiment's factory, wall names referred to by
//! `[[measurements]]`), and this crate must not pull in the lab's plotting.

pub mod bulk_density;
pub(crate) mod checks;
pub mod funnel;
pub mod hopper;
pub mod lifting_cylinder;
pub mod rotating_drum;

pub use bulk_density::{BULK_FACTORY, BULK_SINK, BulkDensity, BulkDensitySpec};
pub use funnel::*;
pub use hopper::{HOPPER_FACTORY, HOPPER_SINK, HopperDischarge, HopperDischargeSpec};
pub use lifting_cylinder::*;
use rotating_drum::expand_drum;
pub use rotating_drum::{
    BACK_WALL, BELOW_DRUM_SINK, DRUM_FACTORY, FRONT_WALL, RotatingDrum, SHELL_WALL, drum_wall_names,
};

use repose_dem::factory::Insertion;
use repose_dem::region::Region;
use repose_dem::walls::GeometryError;
use repose_dem::world::Wall;

use crate::schema::{
    ExperimentSpec, FunnelReposeSpec, LiftingCylinderSpec, MixSpec, RestSpec, RotatingDrumSpec,
};

/// When the particles count as at rest: both conditions hold at a check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RestCriterion {
    /// The particles' total kinetic energy (translation and rotation) over their total mass,
    /// `World::kinetic_energy() / World::total_mass()` as for a wall's `Removal::AtRest`, is
    /// below this [J/kg].
    pub kinetic_energy_per_mass: f64,
    /// No particle's centre of mass moves faster than this [m/s].
    pub max_speed: f64,
    /// Simulated time between two checks [s].
    pub check_every: f64,
}

impl RestCriterion {
    /// The criterion of a `rest = { ... }` table, in SI units.
    pub fn of(spec: &RestSpec) -> Self {
        Self {
            kinetic_energy_per_mass: spec.kinetic_energy_per_mass.si(),
            max_speed: spec.max_speed.si(),
            check_every: spec.check_every.si(),
        }
    }
}

/// An experiment, resolved: every value in SI units, and where its walls, factory and sink are
/// in the built case.
#[derive(Clone, Debug, PartialEq)]
pub enum Experiment {
    /// `[experiment.funnel_repose]`.
    FunnelRepose(FunnelRepose),
    /// `[experiment.lifting_cylinder]`.
    LiftingCylinder(LiftingCylinder),
    /// `[experiment.rotating_drum]`.
    RotatingDrum(RotatingDrum),
    /// `[experiment.hopper_discharge]`.
    HopperDischarge(HopperDischarge),
    /// `[experiment.bulk_density]`.
    BulkDensity(BulkDensity),
}

/// What an experiment's factory is to make: the build turns it into a `Factory` of the
/// experiment's `mix`.
#[derive(Clone, Debug, PartialEq)]
pub struct FactoryRequest {
    /// Name of the factory (in `Case::factory_names`).
    pub name: &'static str,
    /// Where the bodies are made.
    pub region: Region,
    /// Bodies to make [-].
    pub count: usize,
    /// When.
    pub insertion: Insertion,
}

impl Experiment {
    /// The experiment's key under `[experiment]` (`funnel_repose`).
    pub fn key(&self) -> &'static str {
        match self {
            Experiment::FunnelRepose(_) => "funnel_repose",
            Experiment::LiftingCylinder(_) => "lifting_cylinder",
            Experiment::RotatingDrum(_) => "rotating_drum",
            Experiment::HopperDischarge(_) => "hopper_discharge",
            Experiment::BulkDensity(_) => "bulk_density",
        }
    }

    /// The funnel piling test, if this is it.
    pub fn funnel_repose(&self) -> Option<&FunnelRepose> {
        match self {
            Experiment::FunnelRepose(f) => Some(f),
            _ => None,
        }
    }

    /// The lifting-cylinder test, if this is it.
    pub fn lifting_cylinder(&self) -> Option<&LiftingCylinder> {
        match self {
            Experiment::LiftingCylinder(c) => Some(c),
            _ => None,
        }
    }

    /// The rotating-drum test, if this is it.
    pub fn rotating_drum(&self) -> Option<&RotatingDrum> {
        match self {
            Experiment::RotatingDrum(d) => Some(d),
            _ => None,
        }
    }

    /// The longest the experiment's phases may take together (the sum of their time limits) [s].
    pub fn time_limit(&self) -> f64 {
        match self {
            Experiment::FunnelRepose(f) => {
                f.fill_time_limit + f.discharge_time_limit + f.settle_time_limit
            }
            Experiment::LiftingCylinder(c) => {
                c.fill_time_limit + c.lift_time_limit + c.settle_time_limit
            }
            Experiment::RotatingDrum(d) => d.fill_time_limit + d.warmup + d.measure_for,
            Experiment::HopperDischarge(h) => h.fill_time_limit + h.discharge_time_limit,
            Experiment::BulkDensity(b) => b.time_limit(),
        }
    }

    /// The experiment's factory.
    pub fn factory_request(&self) -> FactoryRequest {
        match self {
            Experiment::FunnelRepose(f) => FactoryRequest {
                name: GENERATOR_FACTORY,
                region: f.generator_region(),
                count: f.count,
                insertion: Insertion::Rate {
                    per_second: f.rate,
                    start: 0.0,
                },
            },
            Experiment::LiftingCylinder(c) => FactoryRequest {
                name: FILL_FACTORY,
                region: c.fill_region(),
                count: c.count,
                insertion: match c.rate {
                    Some(per_second) => Insertion::Rate {
                        per_second,
                        start: 0.0,
                    },
                    None => Insertion::AllAtOnce { at: 0.0 },
                },
            },
            Experiment::HopperDischarge(h) => FactoryRequest {
                name: HOPPER_FACTORY,
                region: h.fill_region(),
                count: h.count,
                insertion: Insertion::Rate {
                    per_second: h.rate,
                    start: 0.0,
                },
            },
            Experiment::BulkDensity(b) => FactoryRequest {
                name: BULK_FACTORY,
                region: b.pour_region(),
                count: b.count,
                insertion: Insertion::Rate {
                    per_second: b.rate,
                    start: 0.0,
                },
            },
            Experiment::RotatingDrum(d) => FactoryRequest {
                name: DRUM_FACTORY,
                region: d.region(),
                count: d.count,
                insertion: Insertion::Rate {
                    per_second: d.fill_rate,
                    start: 0.0,
                },
            },
        }
    }

    /// The experiment's sink: its name and the height below which it deletes bodies [m].
    pub fn sink_request(&self) -> (&'static str, f64) {
        match self {
            Experiment::FunnelRepose(f) => (BELOW_BASE_SINK, f.sink_z),
            Experiment::LiftingCylinder(c) => (CYLINDER_SINK, c.sink_z),
            Experiment::RotatingDrum(d) => (BELOW_DRUM_SINK, d.sink_z),
            Experiment::HopperDischarge(h) => (HOPPER_SINK, h.sink_z),
            Experiment::BulkDensity(b) => (BULK_SINK, b.sink_z),
        }
    }

    /// Records where the build put the experiment's factory and sink (indices in
    /// `Case::factories` and `Case::sinks`).
    pub(crate) fn place(&mut self, factory: usize, sink: usize) {
        match self {
            Experiment::FunnelRepose(f) => {
                f.factory = factory;
                f.sink = sink;
            }
            Experiment::LiftingCylinder(c) => {
                c.factory = factory;
                c.sink = sink;
            }
            Experiment::HopperDischarge(h) => {
                h.factory = factory;
                h.sink = sink;
            }
            Experiment::BulkDensity(b) => {
                b.factory = factory;
                b.sink = sink;
            }
            Experiment::RotatingDrum(d) => {
                d.factory = factory;
                d.sink = sink;
            }
        }
    }
}

/// The solid fraction of a poured bed that a preset's closed container is taken to hold at
/// most: a loose packing, between random loose packing of frictional spheres (0.555, Onoda &
/// Liniger 1990) and random close packing (0.64) [-].
pub const LOOSE_PACKING_FRACTION: f64 = 0.6;

impl Experiment {
    /// The container the experiment's particles must all fit in, for the count check: its
    /// volume [m³], the solid fraction it holds at most [-], its name in words, and the keys that
    /// size it. `None` for the tests whose pour overflows by design (the funnel's excess runs out
    /// onto the base, the bulk density's is struck off) and for a drum filled by
    /// `fill_fraction` (which is below 1 by its range).
    fn container(&self) -> Option<(f64, f64, &'static str, &'static str)> {
        use std::f64::consts::PI;
        match self {
            Experiment::LiftingCylinder(c) => Some((
                PI * c.cylinder_radius.powi(2) * c.cylinder_height,
                LOOSE_PACKING_FRACTION,
                "the cylinder",
                "cylinder_diameter or cylinder_height",
            )),
            Experiment::HopperDischarge(h) => {
                let (r, big) = (h.outlet_radius, h.container_radius);
                let cone = PI * h.cylinder_bottom_z / 3.0 * (big * big + big * r + r * r);
                Some((
                    PI * big * big * h.container_height + cone,
                    LOOSE_PACKING_FRACTION,
                    "the hopper",
                    "container_diameter or container_height",
                ))
            }
            Experiment::RotatingDrum(d) if d.fill_fraction.is_none() => Some((
                d.volume(),
                d.loose_packing_fraction,
                "the drum",
                "diameter or length",
            )),
            _ => None,
        }
    }

    /// Refuses a count of particles that its closed container cannot hold at a loose packing,
    /// in the preset's own keys: they would wait in the factory's region for room that never
    /// comes, and the test would run on fewer particles than the case asks for.
    pub(crate) fn check_capacity(
        &self,
        key: &str,
        mean_body_volume: f64,
        out: &mut crate::problems::Problems<'_, '_>,
    ) {
        let Some((volume, packing, what, keys)) = self.container() else {
            return;
        };
        let holds = (packing * volume / mean_body_volume).floor();
        let count = self.factory_request().count;
        if !(holds.is_finite() && count as f64 > holds) {
            return;
        }
        let fraction = count as f64 * mean_body_volume / volume;
        out.error(
            crate::errors::ErrorKind::OutOfRange,
            crate::document::join(key, "count"),
            format!(
                "count = {count} particles do not fit in {what}: their volume is {} of its \
                 {} m³, and a poured bed packs at a solid fraction of about {} at most",
                crate::problems::num(fraction),
                crate::problems::num(volume),
                crate::problems::num(packing)
            ),
            Some(format!(
                "lower count to at most {holds}, or make {what} larger ({keys})"
            )),
        );
    }
}

/// The experiment a case file names: its schema section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Chosen<'a> {
    /// `[experiment.funnel_repose]`.
    FunnelRepose(&'a FunnelReposeSpec),
    /// `[experiment.lifting_cylinder]`.
    LiftingCylinder(&'a LiftingCylinderSpec),
    /// `[experiment.hopper_discharge]`.
    HopperDischarge(&'a HopperDischargeSpec),
    /// `[experiment.bulk_density]`.
    BulkDensity(&'a BulkDensitySpec),
    /// `[experiment.rotating_drum]`.
    RotatingDrum(&'a RotatingDrumSpec),
}

/// What an experiment's expansion may need beyond its section: the materials of its walls, and
/// what the build knows of the bodies of its mix and of gravity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ExpandInputs {
    /// Material of its walls (`wall_material`).
    pub wall_material: repose_dem::ids::MaterialId,
    /// Material of its end walls, when it names one apart (`end_wall_material`).
    pub end_wall_material: Option<repose_dem::ids::MaterialId>,
    /// Number-weighted mean volume of the mix's bodies [m³].
    pub mean_body_volume: f64,
    /// Largest component sphere radius of the mix's shapes [m].
    pub largest_radius: f64,
    /// Gravity [m/s²].
    pub gravity: glam::DVec3,
}

impl ExperimentSpec {
    /// The experiment this section names, if any (validation refuses more than one).
    pub fn chosen(&self) -> Option<Chosen<'_>> {
        let funnel = self.funnel_repose.as_ref().map(Chosen::FunnelRepose);
        funnel
            .or_else(|| self.lifting_cylinder.as_ref().map(Chosen::LiftingCylinder))
            .or_else(|| self.rotating_drum.as_ref().map(Chosen::RotatingDrum))
            .or_else(|| self.hopper_discharge.as_ref().map(Chosen::HopperDischarge))
            .or_else(|| self.bulk_density.as_ref().map(Chosen::BulkDensity))
    }
}

impl<'a> Chosen<'a> {
    /// The key of its section (`experiment.funnel_repose`).
    pub fn key(&self) -> &'static str {
        match self {
            Chosen::FunnelRepose(_) => "experiment.funnel_repose",
            Chosen::LiftingCylinder(_) => "experiment.lifting_cylinder",
            Chosen::RotatingDrum(_) => "experiment.rotating_drum",
            Chosen::HopperDischarge(_) => "experiment.hopper_discharge",
            Chosen::BulkDensity(_) => "experiment.bulk_density",
        }
    }

    /// The particles its factory makes.
    pub fn mix(&self) -> &'a [MixSpec] {
        match self {
            Chosen::FunnelRepose(f) => &f.mix,
            Chosen::LiftingCylinder(c) => &c.mix,
            Chosen::RotatingDrum(d) => &d.mix,
            Chosen::HopperDischarge(h) => &h.mix,
            Chosen::BulkDensity(b) => &b.mix,
        }
    }

    /// The name of the material of its walls.
    pub fn wall_material(&self) -> &'a str {
        match self {
            Chosen::FunnelRepose(f) => &f.wall_material,
            Chosen::LiftingCylinder(c) => &c.wall_material,
            Chosen::HopperDischarge(h) => &h.wall_material,
            Chosen::BulkDensity(b) => &b.wall_material,
            Chosen::RotatingDrum(d) => &d.wall_material,
        }
    }

    /// The name of the material of its end walls, when it names one apart from
    /// [`Self::wall_material`] (the rotating drum's `end_wall_material`).
    pub fn end_wall_material(&self) -> Option<&'a str> {
        match self {
            Chosen::RotatingDrum(d) => d.end_wall_material.as_deref(),
            _ => None,
        }
    }

    /// The wall the particles are said to touch when an interaction with the wall material is
    /// missing (`funnel`).
    pub fn main_wall(&self) -> &'static str {
        match self {
            Chosen::FunnelRepose(_) => FUNNEL_WALL,
            Chosen::LiftingCylinder(_) => CYLINDER_WALL,
            Chosen::RotatingDrum(_) => SHELL_WALL,
            Chosen::HopperDischarge(_) => hopper::HOPPER_CYLINDER_WALL,
            Chosen::BulkDensity(_) => bulk_density::BULK_CYLINDER_WALL,
        }
    }

    /// The names of the walls it makes, in the order they are added.
    pub fn wall_names(&self) -> Vec<&'static str> {
        match self {
            Chosen::FunnelRepose(f) => funnel_wall_names(f),
            Chosen::LiftingCylinder(c) => lifting_cylinder_wall_names(c),
            Chosen::RotatingDrum(_) => drum_wall_names(),
            Chosen::HopperDischarge(h) => hopper::hopper_wall_names(h),
            Chosen::BulkDensity(_) => bulk_density::bulk_density_wall_names(),
        }
    }

    /// The resolved experiment and its walls; the walls go into `world.walls` from index
    /// `first_wall`. Its factory and sink are placed later ([`Experiment::place`]).
    ///
    /// # Errors
    /// A wall geometry that cannot be built (ranges are checked before, so this is not expected).
    pub(crate) fn expand(
        &self,
        inputs: &ExpandInputs,
        first_wall: usize,
    ) -> Result<(Experiment, Vec<Wall>), GeometryError> {
        let wall_material = inputs.wall_material;
        match self {
            Chosen::FunnelRepose(f) => expand_funnel(f, wall_material, first_wall, 0, 0)
                .map(|(e, walls)| (Experiment::FunnelRepose(e), walls)),
            Chosen::LiftingCylinder(c) => expand_lifting_cylinder(c, wall_material, first_wall)
                .map(|(e, walls)| (Experiment::LiftingCylinder(e), walls)),
            Chosen::RotatingDrum(d) => expand_drum(d, inputs, first_wall)
                .map(|(e, walls)| (Experiment::RotatingDrum(e), walls)),
            Chosen::HopperDischarge(h) => hopper::expand_hopper(h, wall_material, first_wall)
                .map(|(e, walls)| (Experiment::HopperDischarge(e), walls)),
            Chosen::BulkDensity(b) => {
                bulk_density::expand_bulk_density(b, wall_material, first_wall)
                    .map(|(e, walls)| (Experiment::BulkDensity(e), walls))
            }
        }
    }
}
