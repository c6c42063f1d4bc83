//! The diagnosis's catalogue: every effect of the library (`crate::effects`) with the grid of
//! DEM runs the candidate stage makes over its parameter. The grids live here, in one table,
//! and not in the effect files, which hold physics only: what strengths are worth testing is
//! the diagnosis's choice (the grid method runs off and the far value by default, and all three
//! with `--strengths 2`, and fits a smooth surface through them; the
//! recalibrating method runs the far one and falls back to half and a quarter of it).

use crate::effects::{self, Effect};

/// One candidate of the diagnosis: an effect and its grid.
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    /// The effect (name, parameter path, unit, off value, range, direction).
    pub effect: &'static Effect,
    /// The grid of DEM runs over the parameter (ascending, one of them `off`).
    pub grid: [f64; 3],
}

impl Candidate {
    /// The end of the grid away from "off" (the strongest value tried): the grid's last value
    /// when "off" is its first, else its first (the lift speed, whose "off" is 1).
    pub fn far(&self) -> f64 {
        if self.off == self.grid[0] {
            self.grid[2]
        } else {
            self.grid[0]
        }
    }
}

impl std::ops::Deref for Candidate {
    type Target = Effect;
    fn deref(&self) -> &Effect {
        self.effect
    }
}

/// Every candidate, in the order of `effects::EFFECTS` (physical first).
pub const CANDIDATES: &[Candidate] = &[
    Candidate {
        effect: &effects::rolling::EFFECT,
        grid: [0.0, 0.15, 0.3],
    },
    Candidate {
        effect: &effects::plate_slip::EFFECT,
        grid: [0.0, 0.4, 0.8],
    },
    Candidate {
        effect: &effects::mould_adhesion::EFFECT,
        grid: [0.0, 25.0, 50.0],
    },
    Candidate {
        effect: &effects::surface_tension::EFFECT,
        grid: [0.0, 0.25, 0.5],
    },
    Candidate {
        effect: &effects::thixotropy::EFFECT,
        grid: [0.0, 1.0, 2.0],
    },
    Candidate {
        effect: &effects::plastic_viscosity::EFFECT,
        grid: [0.0, 5.0, 20.0],
    },
    // A fraction of each test's own lift speed: 1 = as the lab lifts = off.
    Candidate {
        effect: &effects::lift_speed::EFFECT,
        grid: [0.2, 0.5, 1.0],
    },
    Candidate {
        effect: &effects::numerical::ELEMENT_SIZE,
        grid: [0.0015, 0.0025, 0.004],
    },
];

/// A candidate by name.
pub fn candidate(name: &str) -> Option<&'static Candidate> {
    CANDIDATES.iter().find(|c| c.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The catalogue covers the library once each, in its order, and every grid ascends
    /// within the parameter's range and holds its off value.
    #[test]
    fn every_effect_has_one_grid_that_holds_off() {
        assert_eq!(CANDIDATES.len(), effects::EFFECTS.len());
        for (c, e) in CANDIDATES.iter().zip(effects::EFFECTS) {
            assert!(std::ptr::eq(c.effect, *e), "{} out of order", c.name);
            let g = c.grid;
            assert!(g[0] < g[1] && g[1] < g[2], "{}: {g:?}", c.name);
            assert!(g.contains(&c.off), "{}: off {} not in {g:?}", c.name, c.off);
            assert!(
                c.range[0] <= g[0] && g[2] <= c.range[1],
                "{}: {g:?} outside {:?}",
                c.name,
                c.range
            );
        }
        assert!(candidate("plastic_viscosity").is_some_and(|c| c.grid[2] == 20.0));
        assert!(candidate("viscosity").is_none());
    }
}
