//! The JIS mortar flow cone and the pipe cones: a frustum mould on a plate, filled, levelled
//! at the rim and lifted at release; the test is free once the rim is above the mortar on the
//! plate, and the mould is taken away once its rim is above every element.

use super::{half_space, wall, Ctx, Kind};
use crate::math::{Real, Vector};
use crate::model::{Aabb, Shape, Wall, World};
use crate::scenario::ConeConfig;

/// The simulation box: the plate's square, from 5 cm below it to 0.5 m above the mould.
pub(super) fn domain(c: &ConeConfig, qmin: Real) -> Aabb {
    let s = c.plate_size / 2.0;
    Aabb {
        min: Vector::new(qmin.max(-s), qmin.max(-s), -0.05),
        max: Vector::new(s, s, c.height + 0.5),
    }
}

/// The plate (wall 0), the mould (wall 1), the symmetry planes of a quarter model, and the
/// fill: the mould's volume at the paper's packing, overfilled by two lattice layers.
pub(super) fn build(c: &ConeConfig, ctx: &Ctx, walls: &mut Vec<Wall>) -> (Kind, Vec<Vector>, Real) {
    let r = ctx.r;
    walls.push(wall(
        "plate",
        half_space(Vector::zeros(), Vector::z()),
        c.plate_f_s,
        c.plate_h,
        false,
        ctx.proto,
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
        ctx.proto,
    ));
    ctx.symmetry_walls(walls);
    let h = c.height;
    // Overfill by two lattice layers; levelling strikes off what stands above the rim.
    let top = h + 2.0 * ctx.spacing;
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
    let target = ctx.target_count(vol);
    let (pts, _) = super::filling::fill_to_count(
        r,
        target,
        h,
        Vector::new(ext, ext, top),
        ctx.quarter,
        ctx.seed,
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

/// The mould rises at `lift_speed` \[m/s\] (from release on, and whenever the speed is changed
/// during the lift).
pub fn lift(world: &mut World, mould: usize, lift_speed: Real) {
    world.set_wall_velocity(mould, Vector::new(0.0, 0.0, lift_speed));
}

/// While the mould rises: once its bottom rim is above every element (checked every 50th
/// step) it stops and is taken away. True when it was taken away now.
pub fn take_away_when_clear(world: &mut World, mould: usize) -> bool {
    let bottom = world.walls()[mould].offset.z;
    if world.steps % 50 == 0 {
        let top = world.bodies().iter().map(|b| b.pos.z).fold(0.0, Real::max);
        if rim_above(world, bottom, top) {
            world.set_wall_velocity(mould, Vector::zeros());
            world.set_wall_active(mould, false);
            return true;
        }
    }
    false
}

/// The test is free before the mould is taken away once its rim is 2 r above the mortar on
/// the plate: the elements of `body`, the largest connected cluster (the one the spread is
/// measured over). What else lies higher is mortar stuck to the mould's wall or hanging from
/// it, which rides away with the mould as it does in the lab; the mould keeps rising and is
/// taken away once it clears that too. Without this, a few elements held on the wall by the
/// cohesive slider keep a test whose spread is at rest from ever flowing, up to its time limit.
pub fn clear_of_mortar(world: &World, mould: usize, body: &[bool]) -> bool {
    let bottom = world.walls()[mould].offset.z;
    let top = world
        .bodies()
        .iter()
        .zip(body)
        .filter(|(_, &b)| b)
        .map(|(b, _)| b.pos.z)
        .fold(Real::NEG_INFINITY, Real::max);
    top.is_finite() && rim_above(world, bottom, top)
}

/// The mould's rim at `bottom` clears mortar whose highest element centre is at `top`: the
/// one clearance both the freeing and the taking away use.
fn rim_above(world: &World, bottom: Real, top: Real) -> bool {
    bottom > top + 2.0 * world.radius()
}
