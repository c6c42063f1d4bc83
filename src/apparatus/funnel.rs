//! The mortar V-funnel: two inclined faces and two sides over an outlet closed by a gate,
//! filled and levelled at the top; at release the gate slides open.

use super::{quad, wall, Ctx, Kind};
use crate::math::{Real, Vector};
use crate::model::{Aabb, Shape, Wall, World};
use crate::scenario::FunnelConfig;

/// The simulation box: the funnel's top opening plus 5 cm, from 15 cm below the outlet (the
/// discharged mortar falls out of it) to 20 cm above the top.
pub(super) fn domain(f: &FunnelConfig, qmin: Real) -> Aabb {
    let top = f.outlet_length + f.taper_height;
    let sx = f.top_width / 2.0 + 0.05;
    let sy = f.depth / 2.0 + 0.05;
    Aabb {
        min: Vector::new(qmin.max(-sx), qmin.max(-sy), -0.15),
        max: Vector::new(sx, sy, top + 0.2),
    }
}

/// The faces, sides and gate (one gate in a quarter model, two halves in the full one), the
/// symmetry planes of a quarter model, and the fill.
pub(super) fn build(
    f: &FunnelConfig,
    ctx: &Ctx,
    walls: &mut Vec<Wall>,
) -> (Kind, Vec<Vector>, Real) {
    let r = ctx.r;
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
    if ctx.quarter {
        // The front face reaches past the symmetry plane x = 0 (xl = −m/wo).
        walls.push(wall("front", face(d, -m / wo), wf, wh, false, ctx.proto));
        walls.push(wall("right", side(1.0, -m), wf, wh, false, ctx.proto));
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
            ctx.proto,
        ));
        gates.push(2);
        travel.push(wo + m);
        ctx.symmetry_walls(walls);
    } else {
        walls.push(wall("front", face(d, -1.0), wf, wh, false, ctx.proto));
        walls.push(wall("back", face(-d, -1.0), wf, wh, false, ctx.proto));
        walls.push(wall("right", side(1.0, -d - m), wf, wh, false, ctx.proto));
        walls.push(wall("left", side(-1.0, -d - m), wf, wh, false, ctx.proto));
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
                ctx.proto,
            ));
            gates.push(walls.len() - 1);
            travel.push(s * (wo + m));
        }
    }
    let tan = (wt - wo) / f.taper_height;
    let cos = 1.0 / (1.0 + tan * tan).sqrt();
    let fill_top = top + 2.0 * ctx.spacing;
    let inside = |p: &Vector| {
        let hw = if p.z < l {
            wo
        } else {
            wo + (wt - wo) * ((p.z - l) / f.taper_height).min(1.0)
        };
        let c = if p.z < l { 1.0 } else { cos };
        let side_ok = (hw - p.x.abs()) * c >= 1.01 * r && (p.z >= l || wo - p.x.abs() >= 1.01 * r);
        side_ok && d - p.y.abs() >= 1.01 * r && p.z >= 1.01 * r && p.z <= fill_top
    };
    let vol = (2.0 * wo * l + (wo + wt) * f.taper_height) * 2.0 * d;
    let target = ctx.target_count(vol);
    let (pts, _) = super::filling::fill_to_count(
        r,
        target,
        top,
        Vector::new(wt, d, fill_top),
        ctx.quarter,
        ctx.seed,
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

/// This step's gate motion: each gate half slides at `gate_speed` \[m/s\] towards
/// `opening` × its travel (0 until release), arriving exactly.
pub fn drive_gates(
    world: &mut World,
    gates: &[usize],
    travel: &[Real],
    gate_speed: Real,
    opening: Real,
) {
    let dt = world.dt();
    for (&g, &travel) in gates.iter().zip(travel) {
        let target = opening * travel;
        let x = world.walls()[g].offset.x;
        let gap = target - x;
        let v = if gap.abs() <= gate_speed * dt {
            gap / dt
        } else {
            gate_speed * gap.signum()
        };
        world.set_wall_velocity(g, Vector::new(v, 0.0, 0.0));
    }
}
