//! The virtual rheometer: the steady flow curve τ(γ̇) of the DEM material, measured in a plane
//! shear cell, and its Bingham and Herschel–Bulkley constants.
//!
//! **Cell.** A layer of elements between two rough plates, periodic in x (flow) and y
//! (vorticity), plates normal to z (gradient). The layer starts as the apparatus fills do: a
//! jittered FCC lattice at the paper's void ratio. Its lowest and highest lattice layers are
//! the plates: kinematic elements (`World::set_kinematic`) that move as one body and do not
//! rotate, so the material meets a rough wall of its own elements through its own contact law
//! (a smooth wall would let the next layer roll on it and slip). Gravity is off; the top plate
//! is pressure-controlled (a servo moves it normal to itself so that the material presses it
//! with `Cell::pressure`, default 100 Pa, the weight of the few-millimetre layer the tests end
//! with), so the layer may dilate as it flows, as the
//! mortar in the tests, which has a free surface, does. At constant volume the FCC fill,
//! compacted to contact (solid fraction 0.71), cannot shear without dilating and its stress is
//! set by the contact stiffness, not by f_s (measured: 10–40 kPa).
//!
//! **Protocol.** 0.15 s of compaction under the servo; a pre-shear of `Cell::preshear` strain
//! at the first rate with every element drawn toward the affine profile (without it the
//! flow localises in one band next to a plate, leaving the rest of the filling's lattice
//! intact and stronger; measured); then the top plate slides at V = γ̇ H for each nominal rate
//! γ̇ in turn, highest first (a descending flow curve, as rheometers run it for yield-stress
//! fluids). Each rate lasts `Cell::strain` units of strain; its second half (`Cell::average`)
//! is averaged.
//!
//! **What is measured.** The shear stress is the tangential force the elements exert on the
//! plates per unit area, the mean of the top and bottom plates (equal in steady flow: momentum
//! balance), each the sum of the contact forces on the plate's elements; its scatter is the standard deviation of the samples and its standard error the
//! scatter of five block means. The shear rate the material actually sees is the slope of the
//! mean velocity profile v_x(z) over the central 60 % of the gap (the rate next to the plates
//! differs when an element layer slips or rolls there); the fits use this bulk rate and the
//! report gives the nominal rate and the slip fraction beside it.
//!
//! The contact law, its readings and the element–element effects (rolling resistance, surface
//! tension, plastic viscosity) come from the scenario, exactly as an apparatus run uses them.
//! Apparatus-level effects (plate slip, mould adhesion, thixotropic rest) do not apply.

pub mod fit;

use crate::apparatus::filling::{Rng, MIN_JITTER};
use crate::math::{Real, Vector};
use crate::model::world::{Aabb, ModelError, StabilityLimits, World, WorldParams};
use crate::scenario::ScenarioConfig;
use serde::{Deserialize, Serialize};

/// Geometry and protocol of the shear cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// FCC cubes along x, y and z (default 8 × 8 × 7: ≈ 1,800 elements, 59 × 59 × 56 mm).
    pub cubes: [u32; 3],
    /// Strain per rate \[-\] (default 2).
    pub strain: Real,
    /// Fraction of each rate's strain that is averaged (the end of it) \[-\] (default 0.5).
    pub average: Real,
    /// Normal stress the servo holds on the top plate \[Pa\] (default 100 Pa: the weight of a
    /// 4 mm layer, the thickness of the spreading mortar at the end of the tests; the DEM
    /// material is granular and its stress grows with the pressure, `docs/rheology.md`).
    pub pressure: Option<Real>,
    /// Velocity-profile slabs across the gap (default 10).
    pub slabs: usize,
    /// Strain of the homogenising pre-shear at the first rate \[-\] (default 2; 0 = none).
    pub preshear: Real,
}

impl Default for Cell {
    fn default() -> Self {
        Self {
            cubes: [8, 8, 7],
            strain: 2.0,
            average: 0.5,
            pressure: None,
            slabs: 10,
            preshear: 2.0,
        }
    }
}

/// Default normal stress on the plates \[Pa\].
pub const DEFAULT_PRESSURE: Real = 100.0;

/// Rates of the default flow curve \[1/s\], highest first. Above ≈ 20 1/s the 5 mm elements
/// at 100 Pa are in the inertial regime (I = γ̇ d / √(p/ρ) > 0.6 at 20 1/s, 1.5 at 50 1/s):
/// a dilated granular gas, not a paste (`docs/rheology.md`).
pub const DEFAULT_RATES: [Real; 5] = [20.0, 10.0, 5.0, 2.0, 1.0];

/// One measured point of the flow curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Nominal rate V / H \[1/s\].
    pub rate_nominal: Real,
    /// Bulk rate: slope of the velocity profile in the central 60 % of the gap \[1/s\].
    pub rate_bulk: Real,
    /// 1 − bulk / nominal: the share of the plate speed lost next to the plates \[-\].
    pub slip: Real,
    /// Mean shear stress over the averaging window \[Pa\].
    pub tau_pa: Real,
    /// Standard deviation of the stress samples \[Pa\].
    pub tau_std_pa: Real,
    /// Standard error of the mean from five block means \[Pa\].
    pub tau_se_pa: Real,
    /// Mean normal stress on the plates \[Pa\] (the servo holds it near the set pressure).
    pub normal_stress_pa: Real,
    /// Mean plate separation (centre to centre) \[m\]: the layer dilates as it flows.
    pub gap_m: Real,
    /// The viscous term's share of τ if the flow were affine at the bulk rate, from the
    /// contacts present: c_v γ̇ (2r)² Σ n_z² (1 − n_x²) / V \[Pa\] (the closed form the
    /// viscous-law test checks the measured slope against).
    pub tau_affine_viscous_pa: Real,
    /// Contacts per free element at the end of the rate \[-\].
    pub coordination: Real,
    /// Mean velocity profile: (z at the slab centre \[m\], v_x \[m/s\]).
    pub profile: Vec<(Real, Real)>,
    /// Steps of this rate.
    pub steps: u64,
    /// Wall-clock time of this rate \[s\].
    pub wall_s: f64,
}

/// What the cell was.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellInfo {
    /// Elements.
    pub elements: usize,
    /// Periodic lengths \[m\].
    pub lx_m: Real,
    /// See `lx_m`.
    pub ly_m: Real,
    /// Plate separation (centre to centre) after compaction, before shearing \[m\].
    pub gap_m: Real,
    /// Solid fraction of the compacted layer before shearing \[-\].
    pub solid_fraction: Real,
    /// Normal stress set before shearing \[Pa\].
    pub set_pressure_pa: Real,
    /// Time step \[s\].
    pub dt_s: Real,
}

/// The material as the cell ran it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaterialInfo {
    /// Shear strength f_s \[Pa\].
    pub f_s_pa: Real,
    /// Damping coefficient h \[-\].
    pub h: Real,
    /// Target plastic viscosity of the viscous term \[Pa·s\] (0 = off).
    pub plastic_viscosity_pa_s: Real,
    /// Shear-dashpot reading.
    pub shear_dashpot: crate::model::ShearDashpot,
    /// Stiffness reading.
    pub stiffness: crate::model::StiffnessReading,
}

/// A measured flow curve and its fits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlowCurve {
    /// Bingham yield stress τ0 \[Pa\] (None when there are fewer than two flowing points).
    pub tau0_pa: Option<Real>,
    /// Bingham plastic viscosity η_p \[Pa·s\].
    pub eta_p_pa_s: Option<Real>,
    /// The Bingham fit with its uncertainties.
    pub bingham: Option<fit::Bingham>,
    /// The Herschel–Bulkley fit.
    pub herschel_bulkley: Option<fit::HerschelBulkley>,
    /// The measured points, in the order run.
    pub points: Vec<Point>,
    /// The material.
    pub material: MaterialInfo,
    /// The cell.
    pub cell: CellInfo,
    /// The seed of the lattice jitter.
    pub seed: u64,
    /// Steps of the whole measurement (preparation included).
    pub steps: u64,
    /// Wall-clock time of the whole measurement \[s\].
    pub wall_s: f64,
}

/// Why a measurement could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RheometerError {
    /// An option is out of range; the message names it and its value.
    #[error("{0}")]
    Option(String),
    /// The scenario's values are refused.
    #[error(transparent)]
    Config(#[from] crate::scenario::ConfigError),
    /// The DEM run failed.
    #[error("shear cell: {0}")]
    Model(#[from] ModelError),
}

/// Check the rates and the cell options.
pub fn check(rates: &[Real], cell: &Cell) -> Result<(), RheometerError> {
    let bad = |m: String| Err(RheometerError::Option(m));
    if rates.is_empty() {
        return bad("--rates: at least one shear rate is needed".into());
    }
    for &r in rates {
        if !(r.is_finite() && r > 0.0 && r <= 1e4) {
            return bad(format!(
                "--rates: every shear rate must be in (0, 1e4] 1/s, got {r}"
            ));
        }
    }
    if cell.cubes.iter().any(|&c| !(3..=64).contains(&c)) {
        return bad(format!(
            "cell.cubes must each be in [3, 64] (periodic cells need three neighbour cells), got {:?}",
            cell.cubes
        ));
    }
    if !(cell.strain.is_finite() && cell.strain > 0.0 && cell.strain <= 100.0) {
        return bad(format!("--strain must be in (0, 100], got {}", cell.strain));
    }
    if !(cell.average.is_finite() && cell.average > 0.0 && cell.average <= 1.0) {
        return bad(format!(
            "cell.average must be in (0, 1], got {}",
            cell.average
        ));
    }
    if let Some(p) = cell.pressure {
        if !(p.is_finite() && p > 0.0) {
            return bad(format!(
                "--pressure must be a positive stress in Pa, got {p}"
            ));
        }
    }
    if !(4..=200).contains(&cell.slabs) {
        return bad(format!(
            "cell.slabs must be in [4, 200], got {}",
            cell.slabs
        ));
    }
    Ok(())
}

/// Measure the flow curve of the scenario's material at `rates` (in the order given).
/// `progress` is called after each rate with the point just measured.
///
/// The cell is stepped on a worker of the current rayon pool (`model::on_pool`), so a call
/// from outside any pool does not hand each pass of each step to a worker.
pub fn measure(
    cfg: &ScenarioConfig,
    rates: &[Real],
    cell: &Cell,
    progress: &mut (dyn FnMut(&Point) + Send),
) -> Result<FlowCurve, RheometerError> {
    crate::model::on_pool(|| measure_here(cfg, rates, cell, progress))
}

fn measure_here(
    cfg: &ScenarioConfig,
    rates: &[Real],
    cell: &Cell,
    progress: &mut (dyn FnMut(&Point) + Send),
) -> Result<FlowCurve, RheometerError> {
    check(rates, cell)?;
    cfg.validate()?;
    let started = std::time::Instant::now();
    let material = cfg.material_params();
    let r = material.radius;
    let dt = cfg
        .numerics
        .dt
        .unwrap_or_else(|| crate::model::auto_dt(&material, cfg.numerics.dt_safety));
    let phi = 1.0 - cfg.material.void_ratio;
    let vp = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    // FCC: four sites per cube of edge a; neighbours a/√2 apart, never closer than touching.
    let a = (4.0 * vp / phi)
        .cbrt()
        .max(2.0 * r * std::f64::consts::SQRT_2 * (1.0 + 1e-3));
    let nn = a / std::f64::consts::SQRT_2;
    let [cx, cy, cz] = cell.cubes;
    let (lx, ly) = (cx as Real * a, cy as Real * a);
    let jitter = (0.28 * (nn - 2.0 * r)).max(MIN_JITTER * r);
    let mut rng = Rng::new(cfg.procedure.seed);
    let basis = [
        (0.0, 0.0, 0.0),
        (0.5, 0.5, 0.0),
        (0.5, 0.0, 0.5),
        (0.0, 0.5, 0.5),
    ];
    // Sites by half-layer (z spacing a/2): the lowest and the highest are the plates, added
    // first so that their ids are 0..plates (World::set_kinematic).
    let layers = 2 * cz as usize;
    let mut by_layer: Vec<Vec<Vector>> = vec![Vec::new(); layers];
    for k in 0..cz {
        for j in 0..cy {
            for i in 0..cx {
                for b in basis {
                    let layer = 2 * k as usize + (2.0 * b.2) as usize;
                    let mut p = Vector::new(
                        (i as Real + b.0 + 0.25) * a,
                        (j as Real + b.1 + 0.25) * a,
                        r + layer as Real * 0.5 * a,
                    );
                    let plate = layer == 0 || layer == layers - 1;
                    for q in 0..3 {
                        let d = jitter * (2.0 * rng.uniform() - 1.0);
                        if q < 2 || !plate {
                            p[q] += d;
                        }
                    }
                    by_layer[layer].push(p);
                }
            }
        }
    }
    let nb = by_layer[0].len();
    let nt = by_layer[layers - 1].len();
    let z_bottom = r;
    let z_top0 = r + (layers - 1) as Real * 0.5 * a;
    let mut sites = Vec::with_capacity(4 * (cx * cy * cz) as usize);
    sites.extend_from_slice(&by_layer[0]);
    sites.extend_from_slice(&by_layer[layers - 1]);
    for l in &by_layer[1..layers - 1] {
        sites.extend_from_slice(l);
    }
    let params = WorldParams {
        material: material.clone(),
        gravity: Vector::zeros(),
        dt,
        skin: cfg.numerics.skin_ratio * r,
        watch: cfg.numerics.watch_ratio * r,
        limits: StabilityLimits {
            max_overlap_ratio: cfg.numerics.max_overlap_ratio,
            max_speed: cfg.numerics.max_speed,
        },
        domain: Aabb {
            min: Vector::new(0.0, 0.0, -4.0 * r),
            max: Vector::new(lx, ly, z_top0 + 8.0 * r),
        },
        periodic: true,
    };
    let mut world = World::new(params, Vec::new())?;
    world.add_elements(&sites);
    let plates = (nb + nt) as u32;
    world.set_kinematic(plates);
    let area = lx * ly;
    let n = world.len();
    let pressure = cell.pressure.unwrap_or(DEFAULT_PRESSURE);
    let is_top = |id: u32| id >= nb as u32 && id < plates;
    let set_top = |world: &mut World, v: Vector| {
        let (bodies, ids) = world.bodies_and_ids_mut();
        for (b, &id) in bodies.iter_mut().zip(ids) {
            if is_top(id) {
                b.vel = v;
            }
        }
    };
    // Force of the material on the bottom and the top plate [N].
    let plate_forces = |world: &World| {
        let (mut fb, mut ft) = (Vector::zeros(), Vector::zeros());
        for (l, &id) in world.loads().iter().zip(world.ids()) {
            if id < nb as u32 {
                fb += l.force;
            } else if id < plates {
                ft += l.force;
            }
        }
        (fb, ft)
    };
    let top_z = |world: &World| {
        let (mut z, mut k) = (0.0, 0);
        for (b, &id) in world.bodies().iter().zip(world.ids()) {
            if is_top(id) {
                z += b.pos.z;
                k += 1;
            }
        }
        z / k.max(1) as Real
    };

    // The top plate is pressure-controlled: after every step it moves normal to itself at
    // v_z = v_ref · clamp((σ̄ − p) / p, −1, 1), up when the material presses harder than p,
    // down when less (and at full speed when it has lost contact), with σ̄ the plate's normal
    // stress smoothed over 2 ms and v_ref = 0.02 m/s + 5 % of the plate's sliding speed
    // (a dilating flow needs the plate to follow it). A stiffness-based servo (v ∝ Δσ / k)
    // could not bring the plate back to a layer that had dilated into a loose, contactless
    // state: measured, the plate stayed detached at τ ≈ 0.
    let smoothed = std::cell::Cell::new(0.0);
    let relax = (dt / 0.002).min(1.0);
    let servo = |world: &mut World, vx: Real| -> (Vector, Vector) {
        let (fb, ft) = plate_forces(world);
        let sigma = 0.5 * (ft.z - fb.z) / area;
        let sm = smoothed.get() + (sigma - smoothed.get()) * relax;
        smoothed.set(sm);
        let v_ref = 0.02 + 0.05 * vx.abs();
        let vz = v_ref * ((sm - pressure) / pressure).clamp(-1.0, 1.0);
        set_top(world, Vector::new(vx, 0.0, vz));
        (fb, ft)
    };
    // Compaction: 0.15 s under the servo (the apparatus's settling time), gap not yet sheared.
    let settle = (0.15 / dt).ceil() as u64;
    for _ in 0..settle {
        world.step()?;
        servo(&mut world, 0.0);
    }
    let gap0 = top_z(&world) - z_bottom;
    let solid_fraction = (n as Real - 0.5 * plates as Real) * vp / (area * gap0);

    // Pre-shear: `Cell::preshear` units of strain at the first rate with every free element
    // drawn toward the affine profile v_x = γ̇ (z − z_bottom) (relaxation time 2 ms), so the
    // whole layer, not one band of it, leaves the filling's lattice before anything is
    // measured. Nothing of it is averaged.
    if cell.preshear > 0.0 {
        let rate = rates[0];
        let steps = ((cell.preshear / rate) / dt).ceil() as u64;
        let pull = (dt / 0.002).min(1.0);
        for k in 0..steps {
            let gap = top_z(&world) - z_bottom;
            servo(&mut world, rate * gap);
            world.step()?;
            if k + 1 < steps {
                let (bodies, ids) = world.bodies_and_ids_mut();
                for (b, &id) in bodies.iter_mut().zip(ids) {
                    if id >= plates {
                        let target = Vector::new(rate * (b.pos.z - z_bottom), 0.0, 0.0);
                        b.vel += (target - b.vel) * pull;
                    }
                }
            }
        }
    }

    let mut points = Vec::with_capacity(rates.len());
    for &rate in rates {
        let t0 = std::time::Instant::now();
        let steps0 = world.steps;
        let total = ((cell.strain / rate) / dt).ceil().max(10.0) as u64;
        let averaged = ((total as Real * cell.average).ceil() as u64).clamp(5, total);
        let every = (averaged / 200).max(1);
        let mut tau = Vec::new();
        let mut normal = 0.0;
        let mut prof_sum = vec![0.0; cell.slabs];
        let mut prof_n = vec![0usize; cell.slabs];
        let mut gap = top_z(&world) - z_bottom;
        let mut gap_sum = 0.0;
        let mut fabric = 0.0;
        for k in 0..total {
            let (fb, ft) = servo(&mut world, rate * gap);
            world.step()?;
            if k % 16 == 0 {
                gap = top_z(&world) - z_bottom;
            }
            if k >= total - averaged && (k - (total - averaged)) % every == 0 {
                gap_sum += gap;
                tau.push(0.5 * (fb.x - ft.x) / area);
                fabric += fabric_sums(&world, plates).1;
                normal += 0.5 * (-fb.z + ft.z) / area;
                for (b, &id) in world.bodies().iter().zip(world.ids()) {
                    if id < plates {
                        continue;
                    }
                    let sl = (((b.pos.z - z_bottom) / gap) * cell.slabs as Real).floor();
                    let sl = (sl.max(0.0) as usize).min(cell.slabs - 1);
                    prof_sum[sl] += b.vel.x;
                    prof_n[sl] += 1;
                }
            }
        }
        let m = tau.len() as Real;
        let mean = tau.iter().sum::<Real>() / m;
        let std =
            (tau.iter().map(|t| (t - mean).powi(2)).sum::<Real>() / (m - 1.0).max(1.0)).sqrt();
        let nb = 5.min(tau.len());
        let per = tau.len() / nb;
        let blocks: Vec<Real> = (0..nb)
            .map(|b| tau[b * per..(b + 1) * per].iter().sum::<Real>() / per as Real)
            .collect();
        let bm = blocks.iter().sum::<Real>() / nb as Real;
        let se = if nb > 1 {
            (blocks.iter().map(|x| (x - bm).powi(2)).sum::<Real>()
                / ((nb - 1) as Real * nb as Real))
                .sqrt()
        } else {
            std
        };
        let gap = gap_sum / m;

        let profile: Vec<(Real, Real)> = (0..cell.slabs)
            .map(|k| {
                let z = (k as Real + 0.5) / cell.slabs as Real * gap;
                let vx = if prof_n[k] > 0 {
                    prof_sum[k] / prof_n[k] as Real
                } else {
                    0.0
                };
                (z, vx)
            })
            .collect();
        let central: Vec<&(Real, Real)> = profile
            .iter()
            .filter(|(z, _)| *z > 0.2 * gap && *z < 0.8 * gap)
            .collect();
        let zs: Vec<Real> = central.iter().map(|p| p.0).collect();
        let vs: Vec<Real> = central.iter().map(|p| p.1).collect();
        let zm = zs.iter().sum::<Real>() / zs.len() as Real;
        let vm = vs.iter().sum::<Real>() / vs.len() as Real;
        let num: Real = zs.iter().zip(&vs).map(|(z, v)| (z - zm) * (v - vm)).sum();
        let den: Real = zs.iter().map(|z| (z - zm).powi(2)).sum();
        let rate_bulk = num / den;
        // The viscous term's stress if the flow were affine at the bulk rate, from the
        // contacts actually present: c_v γ̇ (2r)² Σ n_z² (1 − n_x²) / V.
        let tau_affine_viscous =
            world.contact_params().c_v * rate_bulk * (2.0 * r).powi(2) * (fabric / m)
                / (area * gap);
        let p = Point {
            rate_nominal: rate,
            rate_bulk,
            slip: 1.0 - rate_bulk / rate,
            tau_pa: mean,
            tau_std_pa: std,
            tau_se_pa: se,
            normal_stress_pa: normal / m,
            gap_m: gap,
            tau_affine_viscous_pa: tau_affine_viscous,
            coordination: 2.0 * fabric_sums(&world, plates).0 as Real
                / (n as Real - plates as Real),
            profile,
            steps: world.steps - steps0,
            wall_s: t0.elapsed().as_secs_f64(),
        };
        progress(&p);
        points.push(p);
    }
    let flowing: Vec<&Point> = points.iter().filter(|p| p.rate_bulk > 0.0).collect();
    let x: Vec<Real> = flowing.iter().map(|p| p.rate_bulk).collect();
    let y: Vec<Real> = flowing.iter().map(|p| p.tau_pa).collect();
    let e: Vec<Real> = flowing.iter().map(|p| p.tau_se_pa).collect();
    let bingham = fit::bingham(&x, &y, &e);
    let herschel_bulkley = fit::herschel_bulkley(&x, &y, &e);
    Ok(FlowCurve {
        tau0_pa: bingham.as_ref().map(|b| b.tau0_pa),
        eta_p_pa_s: bingham.as_ref().map(|b| b.eta_p_pa_s),
        bingham,
        herschel_bulkley,
        points,
        material: MaterialInfo {
            f_s_pa: material.f_s,
            h: material.h,
            plastic_viscosity_pa_s: material.plastic_viscosity,
            shear_dashpot: material.shear_dashpot,
            stiffness: material.stiffness,
        },
        cell: CellInfo {
            elements: n,
            lx_m: lx,
            ly_m: ly,
            gap_m: gap0,
            solid_fraction,
            set_pressure_pa: pressure,
            dt_s: dt,
        },
        seed: cfg.procedure.seed,
        steps: world.steps,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// Touching pairs with at least one free element, as (count, Σ n_z² (1 − n_x²)).
fn fabric_sums(world: &World, plates: u32) -> (usize, Real) {
    let two_r2 = (2.0 * world.radius).powi(2);
    let (mut count, mut sum) = (0, 0.0);
    for i in 0..world.bodies.len() {
        let bi = &world.bodies[i];
        for pr in &world.pairs[world.row_start[i] as usize..world.row_start[i + 1] as usize] {
            let j = pr.j as usize;
            if world.ids[i] < plates && world.ids[j] < plates {
                continue;
            }
            let d = crate::model::world::nearest_image(world.bodies[j].pos - bi.pos, &world.period);
            let d2 = d.norm_squared();
            if d2 < two_r2 {
                let nz2 = d.z * d.z / d2;
                let nx2 = d.x * d.x / d2;
                sum += nz2 * (1.0 - nx2);
                count += 1;
            }
        }
    }
    (count, sum)
}

/// The flow curve as a chart: measured points (bulk rate) and the two fits.
pub fn chart(curve: &FlowCurve, title: &str) -> crate::report::svg::Chart {
    use crate::report::svg::{Chart, Series};
    let pts: Vec<(f64, f64)> = curve
        .points
        .iter()
        .map(|p| (p.rate_bulk, p.tau_pa))
        .collect();
    let top = pts.iter().fold(0.0f64, |m, p| m.max(p.0)).max(1.0);
    let grid: Vec<f64> = (0..=100).map(|k| top * k as f64 / 100.0).collect();
    let mut series = vec![Series {
        label: "measured (bulk rate)".into(),
        points: pts,
        markers: true,
    }];
    series.push(Series {
        label: "nominal rate V/H".into(),
        points: curve
            .points
            .iter()
            .map(|p| (p.rate_nominal, p.tau_pa))
            .collect(),
        markers: true,
    });
    if let Some(b) = &curve.bingham {
        series.push(Series {
            label: format!("Bingham: {:.1} Pa + {:.2} Pa s", b.tau0_pa, b.eta_p_pa_s),
            points: grid
                .iter()
                .map(|&x| (x, b.tau0_pa + b.eta_p_pa_s * x))
                .collect(),
            markers: false,
        });
    }
    if let Some(h) = &curve.herschel_bulkley {
        series.push(Series {
            label: format!(
                "Herschel-Bulkley: {:.1} Pa + {:.2} rate^{:.2}",
                h.tau0_pa, h.k_pa_sn, h.n
            ),
            points: grid
                .iter()
                .map(|&x| (x, h.tau0_pa + h.k_pa_sn * x.powf(h.n)))
                .collect(),
            markers: false,
        });
    }
    Chart {
        title: title.to_string(),
        x_label: "shear rate [1/s]".into(),
        y_label: "shear stress [Pa]".into(),
        series,
        boxes: Vec::new(),
        y_from_zero: true,
    }
}
