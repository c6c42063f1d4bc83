//! Walls: rigid boundaries that interact with elements through the same contact law, with the
//! wall as an element of infinite mass (paper §2; DESIGN §3).
//!
//! Each shape only answers one geometric question — where is the closest point of the wall to an
//! element centre — and returns a unit normal (from the element towards the wall) and the
//! distance. The law never knows which shape produced a contact; a new shape never touches the law.
//!
//! Shapes are defined in the wall's own frame and translated by the wall's accumulated `offset`;
//! a wall moves with a prescribed `velocity` \[m/s\] (lifting a mould, sliding a gate).

use super::params::ContactParams;
use crate::math::{Real, Vector};
use serde::{Deserialize, Serialize};

/// Geometry of a wall in its own frame \[m\].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// One-sided infinite plane through `point`; `normal` (unit) points into the material side.
    /// Elements on the other side are pushed back (a base plate, a symmetry plane).
    HalfSpace {
        /// A point of the plane \[m\].
        point: Vector,
        /// Unit normal towards the material \[-\].
        normal: Vector,
    },
    /// Two-sided, thin, convex planar polygon (a finite plane, a funnel face, a gate). Vertices in
    /// order around the boundary.
    Polygon {
        /// Vertices \[m\], coplanar, convex, ordered.
        vertices: Vec<Vector>,
    },
    /// Several shapes acting as one wall: the closest point is the nearest over the parts, so an
    /// element at a seam (a funnel's outlet meeting its taper) feels one contact, not two.
    Union {
        /// The parts.
        parts: Vec<Shape>,
    },
    /// Thin, two-sided frustum shell about a vertical axis: a cone mould, or a cylinder (pipe)
    /// when the radii are equal. Open at both ends; its rims act as sharp edges.
    Frustum {
        /// Centre of the bottom circle \[m\].
        base: Vector,
        /// Radius at the bottom \[m\].
        radius_bottom: Real,
        /// Radius at the top \[m\].
        radius_top: Real,
        /// Height \[m\].
        height: Real,
    },
}

/// The closest point of a wall to an element centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallGeom {
    /// Unit normal from the element centre towards the wall \[-\].
    pub normal: Vector,
    /// Distance from the element centre to the wall surface \[m\]; the overlap is `r − distance`.
    pub distance: Real,
}

impl Shape {
    /// Closest point query in the wall's own frame; `x` is the element centre in that frame.
    #[inline]
    pub fn query(&self, x: &Vector) -> Option<WallGeom> {
        match self {
            Shape::HalfSpace { point, normal } => Some(half_space(point, normal, x)),
            Shape::Polygon { vertices } => polygon_query(vertices, x),
            Shape::Frustum {
                base,
                radius_bottom,
                radius_top,
                height,
            } => frustum_query(base, *radius_bottom, *radius_top, *height, x),
            Shape::Union { parts } => parts
                .iter()
                .filter_map(|p| p.query(x))
                .min_by(|a, b| a.distance.total_cmp(&b.distance)),
        }
    }

    /// How far a displacement `d` of the wall frame can bring the wall closer to any point
    /// \[m\] (what the neighbour list's skin must cover): |d| in general, only its normal part
    /// for an infinite plane, which sliding along itself does not move (a shear-cell plate).
    #[inline]
    pub fn reach(&self, d: &Vector) -> Real {
        match self {
            Shape::HalfSpace { normal, .. } => d.dot(normal).abs(),
            _ => d.norm(),
        }
    }

    /// Check the shape is well formed; `name` is the wall's name for the message.
    pub fn validate(&self, name: &str) -> Result<(), ShapeError> {
        let bad = |problem: String| ShapeError {
            wall: name.to_string(),
            problem,
        };
        match self {
            Shape::HalfSpace { normal, .. } => {
                if (normal.norm() - 1.0).abs() > 1e-9 {
                    return Err(bad(format!("normal must be a unit vector, got {normal:?}")));
                }
            }
            Shape::Polygon { vertices } => {
                if vertices.len() < 3 {
                    return Err(bad("a polygon needs at least 3 vertices".into()));
                }
                let n = (vertices[1] - vertices[0]).cross(&(vertices[2] - vertices[0]));
                if n.norm() < 1e-12 {
                    return Err(bad("polygon vertices are collinear".into()));
                }
            }
            Shape::Union { parts } => {
                if parts.is_empty() {
                    return Err(bad("a union needs at least one part".into()));
                }
                for p in parts {
                    p.validate(name)?;
                }
            }
            Shape::Frustum {
                radius_bottom,
                radius_top,
                height,
                ..
            } => {
                if !(*radius_bottom > 0.0 && *radius_top > 0.0 && *height > 0.0) {
                    return Err(bad(format!(
                        "frustum radii and height must be positive, got {radius_bottom}, {radius_top}, {height}"
                    )));
                }
            }
        }
        Ok(())
    }
}

/// A wall whose shape is not well formed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("wall `{wall}`: {problem}")]
pub struct ShapeError {
    /// The wall's name.
    pub wall: String,
    /// What is wrong with its shape.
    pub problem: String,
}

fn closest_on_segment(a: &Vector, b: &Vector, x: &Vector) -> Vector {
    let ab = b - a;
    let t = ((x - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    a + ab * t
}

fn polygon_query(v: &[Vector], x: &Vector) -> Option<WallGeom> {
    let n = (v[1] - v[0]).cross(&(v[2] - v[0])).normalize();
    let h = (x - v[0]).dot(&n);
    let p = x - n * h;
    // Inside test: p is on the same side of every edge.
    let mut inside = true;
    let mut sign = 0.0;
    for k in 0..v.len() {
        let a = v[k];
        let b = v[(k + 1) % v.len()];
        let s = (b - a).cross(&(p - a)).dot(&n);
        if sign == 0.0 {
            sign = s.signum();
        } else if s * sign < 0.0 {
            inside = false;
            break;
        }
    }
    let c = if inside {
        p
    } else {
        let mut best = closest_on_segment(&v[0], &v[1], x);
        let mut best_d = (best - x).norm_squared();
        for k in 1..v.len() {
            let q = closest_on_segment(&v[k], &v[(k + 1) % v.len()], x);
            let d = (q - x).norm_squared();
            if d < best_d {
                best = q;
                best_d = d;
            }
        }
        best
    };
    let d = c - x;
    let dist = d.norm();
    if dist < 1e-15 {
        return None;
    }
    Some(WallGeom {
        normal: d / dist,
        distance: dist,
    })
}

fn frustum_query(base: &Vector, r0: Real, r1: Real, hgt: Real, x: &Vector) -> Option<WallGeom> {
    let rel = x - base;
    let rho = (rel.x * rel.x + rel.y * rel.y).sqrt();
    if rho < 1e-12 {
        return None;
    }
    // Closest point on the generator segment (r0, 0)–(r1, hgt) in the (ρ, z) half-plane.
    let (ax, az) = (r0, 0.0);
    let (bx, bz) = (r1, hgt);
    let (ux, uz) = (bx - ax, bz - az);
    let t = (((rho - ax) * ux + (rel.z - az) * uz) / (ux * ux + uz * uz)).clamp(0.0, 1.0);
    let (cx, cz) = (ax + ux * t, az + uz * t);
    let (dr, dz) = (cx - rho, cz - rel.z);
    let dist = (dr * dr + dz * dz).sqrt();
    if dist < 1e-15 {
        return None;
    }
    let er = Vector::new(rel.x / rho, rel.y / rho, 0.0);
    Some(WallGeom {
        normal: (er * dr + Vector::z() * dz) / dist,
        distance: dist,
    })
}

/// A rigid wall and its contact parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wall {
    /// Name used in messages and wall-load outputs (`mould`, `plate`, `gate`, …).
    pub name: String,
    /// Geometry in the wall's own frame.
    pub shape: Shape,
    /// Accumulated displacement of the wall frame \[m\].
    pub offset: Vector,
    /// Prescribed velocity \[m/s\].
    pub velocity: Vector,
    /// An inactive wall exerts nothing (a mould that has been lifted clear and taken away).
    pub active: bool,
    /// Contact law with this wall (its own f_s and h, or frictionless for symmetry planes).
    pub contact: ContactParams,
    /// Per-wall overrides of f_s \[Pa\] and h \[-\]; `None` follows the material.
    pub f_s: Option<Real>,
    /// See `f_s`.
    pub h: Option<Real>,
    /// A symmetry plane (a `HalfSpace`), treated as a mirror: each element meets its mirror
    /// image with the element–element law — the normal spring, dashpot and tensile joint act,
    /// friction cannot (the image's contact point moves with the element's), so the plane has
    /// no friction and holds elements only as strongly as the full model's mid-plane would.
    pub symmetry: bool,
    /// Factor on the material's f_s for this wall when it has no explicit `f_s` (wall slip,
    /// mould adhesion: `crate::effects`); 1 in the paper's model.
    #[serde(default = "one")]
    pub f_s_factor: Real,
}

fn one() -> Real {
    1.0
}

/// The plane through `point` with outward unit `normal`, seen from `x`.
#[inline(always)]
fn half_space(point: &Vector, normal: &Vector, x: &Vector) -> WallGeom {
    WallGeom {
        normal: -normal,
        distance: (x - point).dot(normal),
    }
}

impl Wall {
    /// A fixed, active wall that follows the material's f_s and h (its contact parameters are
    /// filled in by [`crate::model::World::new`]).
    pub fn new(name: &str, shape: Shape) -> Self {
        Self {
            name: name.to_string(),
            shape,
            offset: Vector::zeros(),
            velocity: Vector::zeros(),
            active: true,
            contact: crate::model::MaterialParams::paper().contact(0.0, 0.0),
            f_s: None,
            h: None,
            symmetry: false,
            f_s_factor: 1.0,
        }
    }

    /// Closest point to the element centre `x` (world frame), honouring the wall's offset.
    /// A plane is answered here, in line: it is the plate of every apparatus and the floor of
    /// the bench, and as a call into [`Shape::query`] (too large to inline) its one dot
    /// product went through a returned `Option` in memory.
    #[inline]
    pub fn query(&self, x: &Vector) -> Option<WallGeom> {
        let x = x - self.offset;
        match &self.shape {
            Shape::HalfSpace { point, normal } => Some(half_space(point, normal, &x)),
            shape => shape.query(&x),
        }
    }
}
