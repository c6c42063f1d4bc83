//! Neighbour search: a cell grid plus a Verlet list with a skin.
//!
//! At a rebuild every element is binned into cubic cells of edge `2r + skin`, and elements are
//! reordered by cell (then by id) so that neighbours sit close in memory. Since the elements are
//! then sorted by cell key, a cell's members form a contiguous range found by binary search: the
//! grid needs no dense array, and memory stays proportional to the number of elements however
//! far the mortar spreads. Contact history (joined flag and shear spring) is carried over by
//! stable element ids; it survives every rebuild and reorder.

use super::world::{nearest_image, Body, Load, Pair, WallContact, World, BLOCK};
use crate::math::{Real, Vector};
use rayon::prelude::*;

struct BlockLists {
    pair_counts: Vec<u32>,
    pairs: Vec<Pair>,
    wall_counts: Vec<u32>,
    walls: Vec<WallContact>,
    lost: u64,
}

/// The cell `c + d` along an axis of `n` cells: wrapped round on a periodic axis, None past
/// the edge of a bounded one.
#[inline]
fn neighbour_cell(c: u64, d: i64, n: u64, periodic: bool) -> Option<u64> {
    let v = c as i64 + d;
    let v = if periodic { v.rem_euclid(n as i64) } else { v };
    (0..n as i64).contains(&v).then_some(v as u64)
}

impl World {
    /// Rebuild the Verlet list: remove escaped elements, reorder by cell, find candidate pairs
    /// and wall contacts, carry contact history over.
    pub(crate) fn rebuild(&mut self) {
        let r = self.radius;
        let skin = self.params.skin;
        let cutoff = 2.0 * r + skin;
        let domain = self.params.domain;
        let n_old = self.bodies.len();
        let period = self.period;
        let periodic = period != [0.0; 2];

        // 0. Periodic axes: every element back into the cell.
        if periodic {
            for b in &mut self.bodies {
                for (k, &len) in period.iter().enumerate() {
                    if len > 0.0 {
                        let lo = domain.min[k];
                        b.pos[k] = lo + (b.pos[k] - lo).rem_euclid(len);
                        // rem_euclid can round up to the period itself.
                        if b.pos[k] >= lo + len {
                            b.pos[k] = lo;
                        }
                    }
                }
            }
        }

        // 1. Removal of elements that left the domain.
        let mut kept: Vec<u32> = Vec::with_capacity(n_old);
        for (i, b) in self.bodies.iter().enumerate() {
            if domain.contains(&b.pos) {
                kept.push(i as u32);
            } else if b.pos.z < domain.min.z {
                self.removed.below += 1;
            } else {
                self.removed.sides += 1;
            }
        }

        // 2. Cell keys over the bounding box of the kept elements.
        let mut lo = Vector::repeat(Real::INFINITY);
        let mut hi = Vector::repeat(Real::NEG_INFINITY);
        for &i in &kept {
            let p = self.bodies[i as usize].pos;
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        if kept.is_empty() {
            lo = Vector::zeros();
            hi = Vector::zeros();
        }
        let mut dims = ((hi - lo) / cutoff).map(|v| v.floor() as u64 + 1);
        // Cell edges: the cut-off, or on a periodic axis the period split into whole cells
        // of at least the cut-off (three or more: World::new checks).
        let mut edge = Vector::repeat(cutoff);
        for k in 0..2 {
            if period[k] > 0.0 {
                lo[k] = domain.min[k];
                dims[k] = ((period[k] / cutoff).floor() as u64).max(1);
                edge[k] = period[k] / dims[k] as Real;
            }
        }
        let (nx, ny) = (dims.x, dims.y);
        let cell_of = |p: &Vector| -> (u64, u64, u64) {
            let c = (p - lo).component_div(&edge);
            (
                (c.x.max(0.0) as u64).min(dims.x - 1),
                (c.y.max(0.0) as u64).min(dims.y - 1),
                (c.z.max(0.0) as u64).min(dims.z - 1),
            )
        };
        let key_of = |c: (u64, u64, u64)| c.0 + nx * (c.1 + ny * c.2);
        let mut order: Vec<(u64, u32, u32)> = kept
            .iter()
            .map(|&i| {
                let b = &self.bodies[i as usize];
                (key_of(cell_of(&b.pos)), self.ids[i as usize], i)
            })
            .collect();
        order.par_sort_unstable_by_key(|&(k, id, _)| (k, id));

        // 3. Permute element arrays.
        let n = order.len();
        let mut old_to_new = vec![u32::MAX; n_old];
        let mut bodies: Vec<Body> = Vec::with_capacity(n);
        let mut loads: Vec<Load> = Vec::with_capacity(n);
        let mut ids: Vec<u32> = Vec::with_capacity(n);
        let mut keys: Vec<u64> = Vec::with_capacity(n);
        for (new, &(k, id, old)) in order.iter().enumerate() {
            old_to_new[old as usize] = new as u32;
            bodies.push(self.bodies[old as usize]);
            loads.push(self.loads[old as usize]);
            ids.push(id);
            keys.push(k);
        }

        // 4. Contact history of joined pairs, bucketed by the new lower index.
        let mut hist_count = vec![0u32; n + 1];
        let mut hist_tmp: Vec<(u32, u32, Vector)> = Vec::new();
        for i_old in 0..n_old.min(self.row_start.len().saturating_sub(1)) {
            let a = old_to_new[i_old];
            for pr in
                &self.pairs[self.row_start[i_old] as usize..self.row_start[i_old + 1] as usize]
            {
                if !pr.bonded {
                    continue;
                }
                let b = old_to_new[pr.j as usize];
                if a == u32::MAX || b == u32::MAX {
                    continue;
                }
                let (l, h, s) = if a < b {
                    (a, b, pr.shear)
                } else {
                    (b, a, -pr.shear)
                };
                hist_tmp.push((l, h, s));
                hist_count[l as usize + 1] += 1;
            }
        }
        for k in 0..n {
            hist_count[k + 1] += hist_count[k];
        }
        let mut hist: Vec<(u32, Vector)> = vec![(0, Vector::zeros()); hist_tmp.len()];
        let mut fill = hist_count.clone();
        for (l, h, s) in hist_tmp {
            let slot = &mut fill[l as usize];
            hist[*slot as usize] = (h, s);
            *slot += 1;
        }
        for k in 0..n {
            hist[hist_count[k] as usize..hist_count[k + 1] as usize].sort_unstable_by_key(|e| e.0);
        }

        // Wall history by new index.
        let old_wall_start = std::mem::take(&mut self.wall_start);
        let old_wall_contacts = std::mem::take(&mut self.wall_contacts);

        // 5. Candidate pairs and wall contacts, per block in parallel.
        let cut2 = cutoff * cutoff;
        let wall_reach = r + skin;
        let walls = &self.walls;
        let nblocks = n.div_ceil(BLOCK);
        let lists: Vec<BlockLists> = (0..nblocks)
            .into_par_iter()
            .map(|b| {
                let i0 = b * BLOCK;
                let i1 = (i0 + BLOCK).min(n);
                let mut out = BlockLists {
                    pair_counts: Vec::with_capacity(i1 - i0),
                    pairs: Vec::with_capacity((i1 - i0) * 8),
                    wall_counts: Vec::with_capacity(i1 - i0),
                    walls: Vec::new(),
                    lost: 0,
                };
                let mut cand: Vec<u32> = Vec::with_capacity(64);
                for i in i0..i1 {
                    let pi = bodies[i].pos;
                    let (cx, cy, cz) = cell_of(&pi);
                    cand.clear();
                    for dz in -1i64..=1 {
                        let z = cz as i64 + dz;
                        if z < 0 || z >= dims.z as i64 {
                            continue;
                        }
                        if periodic {
                            // Nine (x, y) cells with wrap-around, each its own key range.
                            for dy in -1i64..=1 {
                                let Some(y) = neighbour_cell(cy, dy, ny, period[1] > 0.0) else {
                                    continue;
                                };
                                for dx in -1i64..=1 {
                                    let Some(x) = neighbour_cell(cx, dx, nx, period[0] > 0.0)
                                    else {
                                        continue;
                                    };
                                    let key = key_of((x, y, z as u64));
                                    let s = keys.partition_point(|&k| k < key);
                                    let e = keys.partition_point(|&k| k <= key);
                                    let from = s.max(i + 1);
                                    for (k, bj) in bodies[from..e.max(from)].iter().enumerate() {
                                        if nearest_image(bj.pos - pi, &period).norm_squared() < cut2
                                        {
                                            cand.push((from + k) as u32);
                                        }
                                    }
                                }
                            }
                            continue;
                        }
                        for dy in -1i64..=1 {
                            let y = cy as i64 + dy;
                            if y < 0 || y >= dims.y as i64 {
                                continue;
                            }
                            let x0 = cx.saturating_sub(1);
                            let x1 = (cx + 1).min(nx - 1);
                            let k0 = key_of((x0, y as u64, z as u64));
                            let k1 = key_of((x1, y as u64, z as u64));
                            let s = keys.partition_point(|&k| k < k0);
                            let e = keys.partition_point(|&k| k <= k1);
                            let from = s.max(i + 1);
                            for (k, bj) in bodies[from..e.max(from)].iter().enumerate() {
                                if (bj.pos - pi).norm_squared() < cut2 {
                                    cand.push((from + k) as u32);
                                }
                            }
                        }
                    }
                    cand.sort_unstable();
                    let h = &hist[hist_count[i] as usize..hist_count[i + 1] as usize];
                    let mut hk = 0;
                    for &j in &cand {
                        while hk < h.len() && h[hk].0 < j {
                            out.lost += 1;
                            hk += 1;
                        }
                        let mut pr = Pair {
                            j,
                            ..Default::default()
                        };
                        if hk < h.len() && h[hk].0 == j {
                            pr.bonded = true;
                            pr.shear = h[hk].1;
                            hk += 1;
                        }
                        out.pairs.push(pr);
                    }
                    out.lost += (h.len() - hk) as u64;
                    out.pair_counts.push(cand.len() as u32);

                    // Wall contacts: history from the element's old list.
                    let old = order[i].2 as usize;
                    let old_list: &[WallContact] = if old + 1 < old_wall_start.len() {
                        &old_wall_contacts
                            [old_wall_start[old] as usize..old_wall_start[old + 1] as usize]
                    } else {
                        &[]
                    };
                    let before = out.walls.len();
                    for (w, wall) in walls.iter().enumerate() {
                        if !wall.active {
                            continue;
                        }
                        let prev = old_list.iter().find(|c| c.wall as usize == w && c.bonded);
                        let near = wall.query(&pi).is_some_and(|g| g.distance < wall_reach);
                        if near || prev.is_some() {
                            out.walls.push(prev.copied().unwrap_or(WallContact {
                                wall: w as u16,
                                ..Default::default()
                            }));
                        }
                    }
                    out.wall_counts.push((out.walls.len() - before) as u32);
                }
                out
            })
            .collect();

        // 6. Concatenate in block order.
        let total_pairs: usize = lists.iter().map(|l| l.pairs.len()).sum();
        let total_walls: usize = lists.iter().map(|l| l.walls.len()).sum();
        let mut row_start = Vec::with_capacity(n + 1);
        let mut wall_start = Vec::with_capacity(n + 1);
        let mut pairs = Vec::with_capacity(total_pairs);
        let mut wall_contacts = Vec::with_capacity(total_walls);
        row_start.push(0u32);
        wall_start.push(0u32);
        for l in lists {
            for c in l.pair_counts {
                row_start.push(row_start.last().unwrap() + c);
            }
            for c in l.wall_counts {
                wall_start.push(wall_start.last().unwrap() + c);
            }
            pairs.extend_from_slice(&l.pairs);
            wall_contacts.extend_from_slice(&l.walls);
            self.lost_bonds += l.lost;
        }

        // Transposed index: pair indices by partner, in increasing pair order.
        let mut rev_start = vec![0u32; n + 1];
        for pr in &pairs {
            rev_start[pr.j as usize + 1] += 1;
        }
        for k in 0..n {
            rev_start[k + 1] += rev_start[k];
        }
        let mut rev_pair = vec![0u32; pairs.len()];
        let mut fill = rev_start.clone();
        for (q, pr) in pairs.iter().enumerate() {
            let slot = &mut fill[pr.j as usize];
            rev_pair[*slot as usize] = q as u32;
            *slot += 1;
        }

        self.pos_at_rebuild = bodies.iter().map(|b| b.pos).collect();
        self.bodies = bodies;
        self.loads = loads;
        self.ids = ids;
        self.row_start = row_start;
        self.pair_loads = vec![Load::default(); pairs.len()];
        self.pairs = pairs;
        self.rev_start = rev_start;
        self.rev_pair = rev_pair;
        self.wall_start = wall_start;
        self.wall_contacts = wall_contacts;
        self.wall_offset_at_rebuild = self.walls.iter().map(|w| w.offset).collect();
        self.needs_rebuild = false;
        self.rebuilds += 1;
    }
}
