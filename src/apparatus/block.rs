//! A free block of elements on a plate (a test set-up, no mould): released at once.

use super::{half_space, wall, Ctx, Kind, Rng};
use crate::math::{Real, Vector};
use crate::model::{Aabb, Wall};
use crate::scenario::BlockConfig;

/// The simulation box: the plate's square, up to 0.5 m above the block.
pub(super) fn domain(b: &BlockConfig) -> Aabb {
    let s = b.plate_size / 2.0;
    Aabb {
        min: Vector::new(-s, -s, -0.05),
        max: Vector::new(s, s, b.base_height + b.counts[2] as Real * b.spacing + 0.5),
    }
}

/// The plate and a jittered cubic lattice of elements.
pub(super) fn build(
    b: &BlockConfig,
    ctx: &Ctx,
    walls: &mut Vec<Wall>,
) -> (Kind, Vec<Vector>, Real) {
    let mut rng = Rng::new(ctx.seed);
    walls.push(wall(
        "plate",
        half_space(Vector::zeros(), Vector::z()),
        None,
        None,
        false,
        ctx.proto,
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
