//! The paper's test set-ups built as walls plus a packed fill (DESIGN §4).
//!
//! [`build`] turns a validated scenario into a [`World`] with its walls and its initial
//! elements, and an [`Apparatus`] that knows which wall plays which role (mould, plate, gate,
//! funnel faces) for the procedure and the metrics. Filling follows the paper: elements on a
//! body-centred lattice at the paper's void ratio, jittered from a seed, settled under gravity
//! in the closed mould, then levelled at the rim (see `crate::sim`).

pub mod block;
pub mod cone;
pub mod filling;
pub mod funnel;

pub use filling::{bcc_spacing, fcc_fill, fill_to_count, Rng};

/// Which walls a wall modifier of the effect library acts on (never the symmetry planes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WallSet {
    /// The cone's mould (none in the funnel and the block).
    Mould,
    /// Every wall but the mould: the plate, the funnel's walls and gate, the block's box.
    AllButMould,
}

/// An effect that scales the shear strength (slider and joint) of some walls: the factor on
/// their f_s for the effect's value. Declared in the effect's file
/// (`crate::effects::Effect::wall`); `build` applies every one that is on.
#[derive(Clone, Copy, Debug)]
pub struct WallModifier {
    /// The walls it acts on.
    pub on: WallSet,
    /// The factor on their f_s for the effect's value (1 when off).
    pub factor: fn(Real) -> Real,
}

use crate::math::{Real, Vector};
use crate::model::{auto_dt, ModelError, Shape, StabilityLimits, Wall, World, WorldParams};
use crate::scenario::{ApparatusConfig, ScenarioConfig, Symmetry};

/// Which wall plays which role.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Kind {
    /// Mould on a plate: lifted at release.
    Cone {
        /// Index of the mould wall.
        mould: usize,
        /// Index of the plate.
        plate: usize,
        /// Mould height \[m\]; the fill is levelled here.
        height: Real,
    },
    /// V-funnel: the gate slides open at release.
    Funnel {
        /// Gate walls (one in a quarter model, two halves in the full model).
        gates: Vec<usize>,
        /// Travel of each gate half for a full opening \[m\]; its sign is the direction along x.
        gate_travel: Vec<Real>,
        /// Gate speed \[m/s\].
        gate_speed: Real,
        /// Height of the funnel top \[m\]; the fill is levelled here.
        top: Real,
    },
    /// A free block on a plate: released at once.
    Block {
        /// Index of the plate.
        plate: usize,
    },
}

impl Kind {
    /// The apparatus in a word: `cone`, `funnel` or `block`.
    pub fn name(&self) -> &'static str {
        match self {
            Kind::Cone { .. } => "cone",
            Kind::Funnel { .. } => "funnel",
            Kind::Block { .. } => "block",
        }
    }
}

/// A built apparatus: the world and the roles of its walls.
#[derive(Clone, Debug)]
pub struct Apparatus {
    /// The world with walls and the initial fill.
    pub world: World,
    /// Wall roles.
    pub kind: Kind,
    /// Quarter-symmetry model (metrics fill one quadrant).
    pub quarter: bool,
    /// Nominal volume of the filled apparatus \[m³\] (the whole apparatus, not the quarter).
    pub nominal_volume: Real,
}

/// What every apparatus's builder needs.
pub(crate) struct Ctx<'a> {
    /// Element radius \[m\].
    pub r: Real,
    /// Quarter-symmetry model.
    pub quarter: bool,
    /// Lattice spacing of the fill \[m\] ([`bcc_spacing`]).
    pub spacing: Real,
    /// The fill's seed.
    pub seed: u64,
    /// Solid fraction of the fill, 1 − void ratio.
    pub solid: Real,
    /// A world without walls or elements: the contact parameters walls start from.
    pub proto: &'a World,
}

impl Ctx<'_> {
    /// The symmetry planes x = 0 and y = 0 of a quarter model (none in a full one).
    pub fn symmetry_walls(&self, walls: &mut Vec<Wall>) {
        if self.quarter {
            for (name, normal) in [("symmetry_x", Vector::x()), ("symmetry_y", Vector::y())] {
                walls.push(wall(
                    name,
                    half_space(Vector::zeros(), normal),
                    None,
                    None,
                    true,
                    self.proto,
                ));
            }
        }
    }

    /// Elements in a fill of volume `vol` \[m³\] (the whole apparatus) at the paper's packing:
    /// counted per quarter, so that a full model holds exactly four mirrored quarter fills.
    pub fn target_count(&self, vol: Real) -> usize {
        let v_el = 4.0 / 3.0 * std::f64::consts::PI * self.r.powi(3);
        let q = (vol / 4.0 * self.solid / v_el).round() as usize;
        if self.quarter {
            q
        } else {
            4 * q
        }
    }
}

fn wall(
    name: &str,
    shape: Shape,
    f_s: Option<Real>,
    h: Option<Real>,
    symmetry: bool,
    proto: &World,
) -> Wall {
    Wall {
        name: name.to_string(),
        shape,
        offset: Vector::zeros(),
        velocity: Vector::zeros(),
        active: true,
        contact: *proto.contact_params(),
        f_s,
        h,
        symmetry,
        f_s_factor: 1.0,
    }
}

fn half_space(point: Vector, normal: Vector) -> Shape {
    Shape::HalfSpace { point, normal }
}

fn quad(a: Vector, b: Vector, c: Vector, d: Vector) -> Shape {
    Shape::Polygon {
        vertices: vec![a, b, c, d],
    }
}

/// Build the apparatus of a validated scenario.
pub fn build(cfg: &ScenarioConfig) -> Result<Apparatus, ModelError> {
    let material = cfg.material_params();
    let r = material.radius;
    let dt = cfg
        .numerics
        .dt
        .unwrap_or_else(|| auto_dt(&material, cfg.numerics.dt_safety));
    let quarter = cfg.symmetry() == Symmetry::Quarter;
    let qmin = if quarter {
        -4.0 * r
    } else {
        Real::NEG_INFINITY
    };
    let domain = match &cfg.apparatus {
        ApparatusConfig::Cone(c) => cone::domain(c, qmin),
        ApparatusConfig::Funnel(f) => funnel::domain(f, qmin),
        ApparatusConfig::Block(b) => block::domain(b),
    };
    let params = WorldParams {
        material,
        gravity: Vector::new(0.0, 0.0, -cfg.numerics.gravity),
        dt,
        skin: cfg.numerics.skin_ratio * r,
        watch: cfg.numerics.watch_ratio * r,
        limits: StabilityLimits {
            max_overlap_ratio: cfg.numerics.max_overlap_ratio,
            max_speed: cfg.numerics.max_speed,
        },
        domain,
        periodic: false,
    };
    // A prototype world gives the contact parameters; walls refresh theirs on construction.
    let proto = World::new(params.clone(), Vec::new())?;
    let mut walls = Vec::new();
    let ctx = Ctx {
        r,
        quarter,
        spacing: bcc_spacing(r, cfg.material.void_ratio),
        seed: cfg.procedure.seed,
        solid: 1.0 - cfg.material.void_ratio,
        proto: &proto,
    };
    let (kind, centres, nominal_volume) = match &cfg.apparatus {
        ApparatusConfig::Cone(c) => cone::build(c, &ctx, &mut walls),
        ApparatusConfig::Funnel(f) => funnel::build(f, &ctx, &mut walls),
        ApparatusConfig::Block(b) => block::build(b, &ctx, &mut walls),
    };
    // The effect library's wall modifiers (off: factor 1), each on its walls: wall slip on
    // every wall but the mould and the symmetry planes, adhesion on the mould.
    let mould = match &kind {
        Kind::Cone { mould, .. } => Some(*mould),
        _ => None,
    };
    for (_, m, v) in crate::effects::on(|e| e.wall, |key| cfg.effects.value(key)) {
        for (k, w) in walls.iter_mut().enumerate() {
            let on = match m.on {
                WallSet::Mould => Some(k) == mould,
                WallSet::AllButMould => Some(k) != mould,
            };
            if on && !w.symmetry {
                w.f_s_factor *= (m.factor)(v);
            }
        }
    }
    let mut world = World::new(params, walls)?;
    world.add_elements(&centres);
    Ok(Apparatus {
        world,
        kind,
        quarter,
        nominal_volume,
    })
}
