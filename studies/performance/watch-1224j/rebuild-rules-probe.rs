//! EXPERIMENT: a rebuild criterion on relative displacements (coarse cells of edge
//! 2 (2r + skin)) and per-element wall slack. Counts only; not for main.
use super::world::World;
use crate::math::{Real, Vector};
use std::collections::HashMap;

#[derive(Default, Clone, Debug)]
pub struct RelCheck {
    pub on: bool,
    cell: Vec<u32>,
    ncells: usize,
    adj: Vec<(u32, u32)>,
    slack: Vec<Real>,
    lo: Vec<Vector>,
    hi: Vec<Vector>,
    pub checks: u64,
}

impl RelCheck {
    pub fn build(w: &World) -> RelCheck {
        let on = std::env::var("XREL").is_ok() && w.period == [0.0; 2];
        if !on {
            return RelCheck::default();
        }
        let r = w.radius;
        let cutoff = 2.0 * r + w.params.skin;
        let e = 2.0 * cutoff;
        let n = w.bodies.len();
        let mut lo = Vector::repeat(Real::INFINITY);
        for b in &w.bodies {
            lo = lo.inf(&b.pos);
        }
        let mut map: HashMap<(i64, i64, i64), u32> = HashMap::new();
        let mut cell = Vec::with_capacity(n);
        for b in &w.bodies {
            let c = (b.pos - lo) / e;
            let k = (c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64);
            let l = map.len() as u32;
            let id = *map.entry(k).or_insert(l);
            cell.push(id);
        }
        let mut adj = Vec::new();
        for (&(x, y, z), &a) in &map {
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(&b) = map.get(&(x + dx, y + dy, z + dz)) {
                            if a <= b {
                                adj.push((a, b));
                            }
                        }
                    }
                }
            }
        }
        let mut slack = vec![Real::INFINITY; n];
        for (i, b) in w.bodies.iter().enumerate() {
            let listed = &w.wall_contacts[w.wall_start[i] as usize..w.wall_start[i + 1] as usize];
            for (k, wall) in w.walls.iter().enumerate() {
                if !wall.active || listed.iter().any(|c| c.wall as usize == k) {
                    continue;
                }
                let s = match wall.query(&b.pos) {
                    Some(g) => g.distance.abs() - r,
                    None => w.params.skin,
                };
                slack[i] = slack[i].min(s);
            }
        }
        let ncells = map.len();
        RelCheck {
            on,
            cell,
            ncells,
            adj,
            slack,
            lo: vec![Vector::zeros(); ncells],
            hi: vec![Vector::zeros(); ncells],
            checks: 0,
        }
    }

    /// The wall rule alone.
    pub fn must_rebuild_walls(&self, w: &World, wd: Real) -> bool {
        w.bodies.iter().enumerate().any(|(i, b)| (b.pos - w.pos_at_rebuild[i]).norm() + wd >= self.slack[i])
    }

    /// True when the list may miss a contact.
    pub fn must_rebuild(&mut self, w: &World, d_max: Real, wd: Real) -> bool {
        self.checks += 1;
        let r = w.radius;
        let skin = w.params.skin;
        if 2.0 * d_max >= 2.0 * r + 2.0 * skin {
            return true;
        }
        self.lo.iter_mut().for_each(|v| *v = Vector::repeat(Real::INFINITY));
        self.hi.iter_mut().for_each(|v| *v = Vector::repeat(Real::NEG_INFINITY));
        for (i, b) in w.bodies.iter().enumerate() {
            let d = b.pos - w.pos_at_rebuild[i];
            if d.norm() + wd >= self.slack[i] {
                if std::env::var("XRELV").is_ok() { eprintln!("wall fire i {} slack {:.3e} d {:.3e}", i, self.slack[i], d.norm()); }
                return true;
            }
            let c = self.cell[i] as usize;
            self.lo[c] = self.lo[c].inf(&d);
            self.hi[c] = self.hi[c].sup(&d);
        }
        let mut worst: Real = 0.0;
        for &(a, b) in &self.adj {
            let (a, b) = (a as usize, b as usize);
            let ea = 0.5 * (self.hi[a] - self.lo[a]).norm();
            let eb = 0.5 * (self.hi[b] - self.lo[b]).norm();
            let ua = 0.5 * (self.hi[a] + self.lo[a]);
            let ub = 0.5 * (self.hi[b] + self.lo[b]);
            worst = worst.max(ea + eb + (ua - ub).norm());
        }
        if worst >= skin && std::env::var("XRELV").is_ok() { eprintln!("rel fire worst {:.3e} dmax {:.3e}", worst, d_max); }
        worst >= skin
    }
}

/// EXPERIMENT: the oracle: true when some element now touches another element or a wall that
/// its list does not hold (what any valid criterion must catch at the latest).
pub fn oracle_missed(w: &World) -> bool {
    let r = w.radius;
    let e = 2.0 * r;
    let mut map: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    for (i, b) in w.bodies.iter().enumerate() {
        let c = b.pos / e;
        map.entry((c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64))
            .or_default()
            .push(i as u32);
    }
    let listed = |i: usize, j: u32| -> bool {
        let (a, b) = if (i as u32) < j { (i, j) } else { (j as usize, i as u32) };
        let row = &w.pairs[w.row_start[a] as usize..w.row_start[a + 1] as usize];
        row.iter().any(|p| p.j == b)
    };
    for (i, b) in w.bodies.iter().enumerate() {
        let c = b.pos / e;
        let k = (c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = map.get(&(k.0 + dx, k.1 + dy, k.2 + dz)) {
                        for &j in v {
                            if j as usize > i
                                && (w.bodies[j as usize].pos - b.pos).norm() < e
                                && !listed(i, j)
                            {
                                return true;
                            }
                        }
                    }
                }
            }
        }
        let lw = &w.wall_contacts[w.wall_start[i] as usize..w.wall_start[i + 1] as usize];
        for (k, wall) in w.walls.iter().enumerate() {
            if wall.active && !lw.iter().any(|c| c.wall as usize == k) {
                if let Some(g) = wall.query(&b.pos) {
                    if g.distance.abs() < r {
                        return true;
                    }
                }
            }
        }
    }
    false
}

/// EXPERIMENT: the best bound on relative displacement: true when some pair not listed has
/// |X_i - X_j| - |d_i - d_j| < 2r (it may touch), or a wall as the slack rule says.
pub fn pair_bound(w: &World, d_max: Real) -> bool {
    let r = w.radius;
    let e = 2.0 * r + 2.0 * d_max + 1e-9;
    let x0 = &w.pos_at_rebuild;
    let mut map: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    for (i, p) in x0.iter().enumerate() {
        let c = p / e;
        map.entry((c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64))
            .or_default()
            .push(i as u32);
    }
    let listed = |i: usize, j: u32| -> bool {
        let (a, b) = if (i as u32) < j { (i, j) } else { (j as usize, i as u32) };
        let row = &w.pairs[w.row_start[a] as usize..w.row_start[a + 1] as usize];
        row.iter().any(|p| p.j == b)
    };
    for (i, p) in x0.iter().enumerate() {
        let di = w.bodies[i].pos - p;
        let c = p / e;
        let k = (c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = map.get(&(k.0 + dx, k.1 + dy, k.2 + dz)) {
                        for &j in v {
                            let j_ = j as usize;
                            if j_ > i {
                                let dj = w.bodies[j_].pos - x0[j_];
                                if (x0[j_] - p).norm() - (di - dj).norm() < 2.0 * r && !listed(i, j) {
                                    return true;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    false
}

/// EXPERIMENT: the smallest gap (|x_i - x_j| - 2r) over the pairs not listed with
/// |X_i - X_j| < cutoff + w_shell, and (distance - r) over the wall contacts not listed.
pub fn shell_gap(w: &World, w_shell: Real) -> Real {
    let r = w.radius;
    let reach = 2.0 * r + w.params.skin + w_shell;
    let x0 = &w.pos_at_rebuild;
    let mut map: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    for (i, p) in x0.iter().enumerate() {
        let c = p / reach;
        map.entry((c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64))
            .or_default()
            .push(i as u32);
    }
    let listed = |i: usize, j: u32| -> bool {
        let (a, b) = if (i as u32) < j { (i, j) } else { (j as usize, i as u32) };
        let row = &w.pairs[w.row_start[a] as usize..w.row_start[a + 1] as usize];
        row.iter().any(|p| p.j == b)
    };
    let mut g = Real::INFINITY;
    for (i, p) in x0.iter().enumerate() {
        let c = p / reach;
        let k = (c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = map.get(&(k.0 + dx, k.1 + dy, k.2 + dz)) {
                        for &j in v {
                            let j_ = j as usize;
                            if j_ > i && (x0[j_] - p).norm() < reach && !listed(i, j) {
                                g = g.min((w.bodies[j_].pos - w.bodies[i].pos).norm() - 2.0 * r);
                            }
                        }
                    }
                }
            }
        }
        let b = &w.bodies[i];
        let lw = &w.wall_contacts[w.wall_start[i] as usize..w.wall_start[i + 1] as usize];
        for (k, wall) in w.walls.iter().enumerate() {
            if wall.active && !lw.iter().any(|c| c.wall as usize == k) {
                if let Some(q) = wall.query(&b.pos) {
                    g = g.min(q.distance.abs() - r);
                }
            }
        }
    }
    g
}

/// EXPERIMENT: the schedule's state.
#[derive(Default, Clone, Debug)]
pub struct Sched {
    pub gap: Real,
    pub motion: Real,
    pub checks: u64,
    pub rebuilds: u64,
}
