//! The paper's test set-ups built as walls plus a packed fill (DESIGN §4).
//!
//! [`build`] turns a validated scenario into a [`World`] with its walls and its initial
//! elements, and an [`Apparatus`] that knows which wall plays which role (mould, plate, gate,
//! funnel faces) for the procedure and the metrics. Filling follows the paper: elements on a
//! body-centred lattice at the paper's void ratio, jittered from a seed, settled under gravity
//! in the closed mould, then levelled at the rim (see `crate::sim`).

pub mod filling;

pub use filling::{bcc_spacing, fcc_fill, fill_to_count, Rng};

use crate::math::{Real, Vector};
use crate::model::{auto_dt, Aabb, ModelError, Shape, StabilityLimits, Wall, World, WorldParams};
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
    let (domain, height_hint) = match &cfg.apparatus {
        ApparatusConfig::Cone(c) => {
            let s = c.plate_size / 2.0;
            (
                Aabb {
                    min: Vector::new(qmin.max(-s), qmin.max(-s), -0.05),
                    max: Vector::new(s, s, c.height + 0.5),
                },
                c.height,
            )
        }
        ApparatusConfig::Funnel(f) => {
            let top = f.outlet_length + f.taper_height;
            let sx = f.top_width / 2.0 + 0.05;
            let sy = f.depth / 2.0 + 0.05;
            (
                Aabb {
                    min: Vector::new(qmin.max(-sx), qmin.max(-sy), -0.15),
                    max: Vector::new(sx, sy, top + 0.2),
                },
                top,
            )
        }
        ApparatusConfig::Block(b) => {
            let s = b.plate_size / 2.0;
            (
                Aabb {
                    min: Vector::new(-s, -s, -0.05),
                    max: Vector::new(s, s, b.base_height + b.counts[2] as Real * b.spacing + 0.5),
                },
                0.0,
            )
        }
    };
    let _ = height_hint;
    let params = WorldParams {
        material,
        gravity: Vector::new(0.0, 0.0, -cfg.numerics.gravity),
        dt,
        skin: cfg.numerics.skin_ratio * r,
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
    let sym = |walls: &mut Vec<Wall>| {
        if quarter {
            walls.push(wall(
                "symmetry_x",
                half_space(Vector::zeros(), Vector::x()),
                None,
                None,
                true,
                &proto,
            ));
            walls.push(wall(
                "symmetry_y",
                half_space(Vector::zeros(), Vector::y()),
                None,
                None,
                true,
                &proto,
            ));
        }
    };
    let spacing = bcc_spacing(r, cfg.material.void_ratio);
    let seed = cfg.procedure.seed;
    let mut rng = Rng::new(seed);
    let v_el = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let solid = 1.0 - cfg.material.void_ratio;
    // Per quarter, so that a full model holds exactly four mirrored quarter fills.
    let target_count = |vol: Real, quarter: bool| {
        let q = (vol / 4.0 * solid / v_el).round() as usize;
        if quarter {
            q
        } else {
            4 * q
        }
    };
    let (kind, centres, nominal_volume) = match &cfg.apparatus {
        ApparatusConfig::Cone(c) => {
            walls.push(wall(
                "plate",
                half_space(Vector::zeros(), Vector::z()),
                c.plate_f_s,
                c.plate_h,
                false,
                &proto,
            ));
            let (r0, r1) = (c.bottom_diameter / 2.0, c.top_diameter / 2.0);
            walls.push(wall(
                "mould",
                Shape::Frustum {
                    base: Vector::zeros(),
                    radius_bottom: r0,
                    radius_top: r1,
                    height: c.height,
                },
                c.mould_f_s,
                c.mould_h,
                false,
                &proto,
            ));
            sym(&mut walls);
            let h = c.height;
            // Overfill by two lattice layers; levelling strikes off what stands above the rim.
            let top = h + 2.0 * spacing;
            let inside = |p: &Vector| {
                let rho = (p.x * p.x + p.y * p.y).sqrt();
                let zc = p.z.min(h);
                let rad = r0 + (r1 - r0) * zc / h;
                // Clearance measured perpendicular to the (possibly inclined) wall.
                let cos = h / ((r1 - r0).powi(2) + h * h).sqrt();
                (rad - rho) * cos >= 1.01 * r && p.z >= 1.01 * r && p.z <= top
            };
            let ext = r0.max(r1);
            let vol = std::f64::consts::PI * h / 3.0 * (r0 * r0 + r0 * r1 + r1 * r1);
            let target = target_count(vol, quarter);
            let (pts, _) = filling::fill_to_count(
                r,
                target,
                h,
                Vector::new(ext, ext, top),
                quarter,
                seed,
                &inside,
            );
            (
                Kind::Cone {
                    mould: 1,
                    plate: 0,
                    height: h,
                },
                pts,
                vol,
            )
        }
        ApparatusConfig::Funnel(f) => {
            let (wo, wt, d) = (f.outlet_width / 2.0, f.top_width / 2.0, f.depth / 2.0);
            let (l, top) = (f.outlet_length, f.outlet_length + f.taper_height);
            let m = 4.0 * r; // margin beyond the symmetry planes and outer edges
            let face = |y: Real, xl: Real| Shape::Union {
                parts: vec![
                    quad(
                        Vector::new(xl * wo, y, 0.0),
                        Vector::new(wo, y, 0.0),
                        Vector::new(wo, y, l),
                        Vector::new(xl * wo, y, l),
                    ),
                    quad(
                        Vector::new(xl * wo, y, l),
                        Vector::new(wo, y, l),
                        Vector::new(wt, y, top),
                        Vector::new(xl * wt, y, top),
                    ),
                ],
            };
            let side = |s: Real, y0: Real| Shape::Union {
                parts: vec![
                    quad(
                        Vector::new(s * wo, y0, 0.0),
                        Vector::new(s * wo, d + m, 0.0),
                        Vector::new(s * wo, d + m, l),
                        Vector::new(s * wo, y0, l),
                    ),
                    quad(
                        Vector::new(s * wo, y0, l),
                        Vector::new(s * wo, d + m, l),
                        Vector::new(s * wt, d + m, top),
                        Vector::new(s * wt, y0, top),
                    ),
                ],
            };
            let (wf, wh) = (f.wall_f_s, f.wall_h);
            let mut gates = Vec::new();
            let mut travel = Vec::new();
            if quarter {
                // The front face reaches past the symmetry plane x = 0 (xl = −m/wo).
                walls.push(wall("front", face(d, -m / wo), wf, wh, false, &proto));
                walls.push(wall("right", side(1.0, -m), wf, wh, false, &proto));
                walls.push(wall(
                    "gate",
                    quad(
                        Vector::new(-m, -m, 0.0),
                        Vector::new(wo + m, -m, 0.0),
                        Vector::new(wo + m, d + m, 0.0),
                        Vector::new(-m, d + m, 0.0),
                    ),
                    wf,
                    wh,
                    false,
                    &proto,
                ));
                gates.push(2);
                travel.push(wo + m);
                sym(&mut walls);
            } else {
                walls.push(wall("front", face(d, -1.0), wf, wh, false, &proto));
                walls.push(wall("back", face(-d, -1.0), wf, wh, false, &proto));
                walls.push(wall("right", side(1.0, -d - m), wf, wh, false, &proto));
                walls.push(wall("left", side(-1.0, -d - m), wf, wh, false, &proto));
                for (k, s) in [(0usize, 1.0), (1, -1.0)] {
                    let _ = k;
                    walls.push(wall(
                        if s > 0.0 { "gate_right" } else { "gate_left" },
                        quad(
                            Vector::new(0.0, -d - m, 0.0),
                            Vector::new(s * (wo + m), -d - m, 0.0),
                            Vector::new(s * (wo + m), d + m, 0.0),
                            Vector::new(0.0, d + m, 0.0),
                        ),
                        wf,
                        wh,
                        false,
                        &proto,
                    ));
                    gates.push(walls.len() - 1);
                    travel.push(s * (wo + m));
                }
            }
            let tan = (wt - wo) / f.taper_height;
            let cos = 1.0 / (1.0 + tan * tan).sqrt();
            let fill_top = top + 2.0 * spacing;
            let inside = |p: &Vector| {
                let hw = if p.z < l {
                    wo
                } else {
                    wo + (wt - wo) * ((p.z - l) / f.taper_height).min(1.0)
                };
                let c = if p.z < l { 1.0 } else { cos };
                let side_ok =
                    (hw - p.x.abs()) * c >= 1.01 * r && (p.z >= l || wo - p.x.abs() >= 1.01 * r);
                side_ok && d - p.y.abs() >= 1.01 * r && p.z >= 1.01 * r && p.z <= fill_top
            };
            let vol = (2.0 * wo * l + (wo + wt) * f.taper_height) * 2.0 * d;
            let target = target_count(vol, quarter);
            let (pts, _) = filling::fill_to_count(
                r,
                target,
                top,
                Vector::new(wt, d, fill_top),
                quarter,
                seed,
                &inside,
            );
            (
                Kind::Funnel {
                    gates,
                    gate_travel: travel,
                    gate_speed: f.gate_speed,
                    top,
                },
                pts,
                vol,
            )
        }
        ApparatusConfig::Block(b) => {
            walls.push(wall(
                "plate",
                half_space(Vector::zeros(), Vector::z()),
                None,
                None,
                false,
                &proto,
            ));
            let mut pts = Vec::new();
            let [nx, ny, nz] = b.counts;
            let off = |n: u32| -(n as Real - 1.0) * b.spacing / 2.0;
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        let mut p = Vector::new(
                            off(nx) + i as Real * b.spacing,
                            off(ny) + j as Real * b.spacing,
                            b.base_height + k as Real * b.spacing,
                        );
                        for c in 0..3 {
                            p[c] += b.jitter * (2.0 * rng.uniform() - 1.0);
                        }
                        pts.push(p);
                    }
                }
            }
            let vol = (nx * ny * nz) as Real * b.spacing.powi(3);
            (Kind::Block { plate: 0 }, pts, vol)
        }
    };
    // Unmodelled effects on the walls (off: factor 1): wall slip on every wall but the mould
    // and the symmetry planes, adhesion on the mould (`crate::effects`).
    let e = &cfg.effects;
    let mould = match &kind {
        Kind::Cone { mould, .. } => Some(*mould),
        _ => None,
    };
    for (k, w) in walls.iter_mut().enumerate() {
        if w.symmetry {
            continue;
        }
        if Some(k) == mould {
            w.f_s_factor = crate::effects::mould_adhesion::factor(e.mould_adhesion);
        } else {
            w.f_s_factor = crate::effects::plate_slip::factor(e.plate_slip);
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
