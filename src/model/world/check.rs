//! The check of a world read back from elsewhere (an FMU state blob, `cosim::state`, or any
//! other deserialisation): its parameters as [`World::new`] checks them, and every list the
//! passes index through. [`World::step`] makes it before its first step on lists it did not
//! build, so no path around it reaches the passes.
//!
//! The passes slice the pair and wall records by their CSR starts without a bounds check
//! (disjoint ranges per block, `SharedMut::slice`), fill `pair_row` from the row lengths, and
//! read positions by a pair's j: a blob whose starts run backwards, past the records, or whose
//! j is no element would be undefined behaviour, not an error. A world made by this program
//! always passes (the rebuild and the passes keep every rule below); a blob edited, truncated
//! to a plausible length or made by another build gets the first broken rule, by field and
//! value, as an error before any step reads it.

use super::*;

/// `field` is a CSR of `rows` rows over `len` records: `rows + 1` starts from 0, never going
/// back, ending at `len`.
fn check_csr(field: &str, starts: &[u32], rows: usize, len: usize, of: &str) -> Result<(), String> {
    if starts.len() != rows + 1 {
        return Err(format!(
            "{field} has {} entries, not {} (one per row and one more)",
            starts.len(),
            rows + 1
        ));
    }
    if starts[0] != 0 {
        return Err(format!("{field}[0] is {}, not 0", starts[0]));
    }
    if let Some(k) = starts.windows(2).position(|w| w[1] < w[0]) {
        return Err(format!(
            "{field}[{}] = {} is below {field}[{k}] = {} (the rows must not run backwards)",
            k + 1,
            starts[k + 1],
            starts[k]
        ));
    }
    let last = starts[rows] as usize;
    if last != len {
        return Err(format!(
            "{field}[{rows}] = {last}, but there are {len} {of} (it must end at their number)"
        ));
    }
    Ok(())
}

/// `field` has `len` entries, as `what` says it must.
fn check_len(field: &str, got: usize, len: usize, what: &str) -> Result<(), String> {
    if got == len {
        Ok(())
    } else {
        Err(format!("{field} has {got} entries, not {len} ({what})"))
    }
}

impl World {
    /// Check a world whose lists this program did not build (or rebuild since): every one
    /// deserialised, whatever the format, since `lists_checked` is not serialised. On success
    /// the lists are marked checked, so a world is checked once, by the first of
    /// `deserialize_state` and its first step.
    pub(crate) fn check_read_back(&mut self) -> Result<(), ModelError> {
        if !self.lists_checked {
            self.broken_rule().map_err(ModelError::Inconsistent)?;
            self.lists_checked = true;
        }
        Ok(())
    }

    /// Every rule the passes rely on; the first broken one by field and value (module docs).
    fn broken_rule(&self) -> Result<(), String> {
        let period = Self::check_params(&self.params, &self.walls).map_err(|e| e.to_string())?;
        if period != self.period {
            return Err(format!(
                "period is {:?} m, but the domain and numerics.periodic give {period:?} m",
                self.period
            ));
        }
        let n = self.bodies.len();
        if n >= JOINED as usize {
            return Err(format!("bodies has {n} elements, more than 2^31 - 1"));
        }
        check_len("ids", self.ids.len(), n, "one per element")?;
        check_len("loads", self.loads.len(), n, "one per element")?;
        if !self.needs_rebuild {
            check_len(
                "pos_at_rebuild",
                self.pos_at_rebuild.len(),
                n,
                "one per element since the last rebuild",
            )?;
        }
        let (nw, walls) = (self.walls.len(), "one per wall");
        check_len("wall_loads", self.wall_loads.len(), nw, walls)?;
        check_len(
            "wall_offset_at_rebuild",
            self.wall_offset_at_rebuild.len(),
            nw,
            walls,
        )?;

        // The three CSRs: one row per element; while a rebuild is pending, one per element up
        // to the last rebuild (elements added since have none yet, and only the rebuild reads
        // them).
        let np = self.pairs.len();
        for (field, starts, len, of) in [
            ("row_start", &self.row_start, np, "pairs"),
            (
                "rev_start",
                &self.rev_start,
                self.rev_pair.len(),
                "rev_pair entries",
            ),
            (
                "wall_start",
                &self.wall_start,
                self.wall_contacts.len(),
                "wall contacts",
            ),
        ] {
            let rows = if self.needs_rebuild {
                starts.len().saturating_sub(1).min(n)
            } else {
                n
            };
            check_csr(field, starts, rows, len, of)?;
        }
        if !self.pair_loads.is_empty() {
            // (Empty in a state read back: the first pair pass makes them.)
            check_len("pair_loads", self.pair_loads.len(), np, "one per pair")?;
        }
        check_len("rev_pair", self.rev_pair.len(), np, "one per pair")?;
        for (i, w) in self.row_start.windows(2).enumerate() {
            for (q, pr) in self.pairs[w[0] as usize..w[1] as usize].iter().enumerate() {
                if !(pr.j as usize > i && (pr.j as usize) < n) {
                    return Err(format!(
                        "pairs[{}].j = {} in the row of element {i}: a pair's j must be an \
                         element after its row's ({}..{n})",
                        w[0] as usize + q,
                        pr.j,
                        i + 1
                    ));
                }
            }
        }

        for (j, w) in self.rev_start.windows(2).enumerate() {
            for (k, &q) in self.rev_pair[w[0] as usize..w[1] as usize]
                .iter()
                .enumerate()
            {
                if self.pairs.get(q as usize).map(|pr| pr.j as usize) != Some(j) {
                    return Err(format!(
                        "rev_pair[{}] = {q} in the column of element {j}: not a pair whose j is \
                         {j}",
                        w[0] as usize + k
                    ));
                }
            }
        }

        // The watched pairs are read by index at each watch (`watch.rs`); the schedule's two
        // figures decide when (a NaN would never watch again).
        if let Some(k) = self
            .watch_pairs
            .iter()
            .position(|&[i, j]| !(i < j && (j as usize) < n))
        {
            let [i, j] = self.watch_pairs[k];
            return Err(format!(
                "watch_pairs[{k}] = [{i}, {j}]: a watched pair must be two elements i < j below {n}"
            ));
        }
        if self.watch_gap.is_nan() {
            return Err("watch_gap is NaN (a gap in metres, +inf when nothing is watched)".into());
        }
        if !(self.watch_motion.is_finite() && self.watch_motion >= 0.0) {
            return Err(format!(
                "watch_motion = {}: finite and >= 0 (metres since the last watch)",
                self.watch_motion
            ));
        }
        if let Some(k) = self
            .wall_contacts
            .iter()
            .position(|wc| wc.wall as usize >= nw)
        {
            return Err(format!(
                "wall_contacts[{k}].wall = {}, but the world has {nw} walls",
                self.wall_contacts[k].wall
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small collapse stepped a while: joined pairs, reverse entries and wall contacts all
    /// present.
    fn stepped() -> World {
        let mut w = crate::bench::small_world([10, 10, 6], &[]);
        for _ in 0..40 {
            w.step().unwrap();
        }
        assert!(!w.pairs.is_empty() && !w.wall_contacts.is_empty());
        w
    }

    #[test]
    fn a_world_made_here_passes_and_each_broken_list_is_named() {
        // Built and not stepped: elements added, no rows yet, a rebuild pending.
        let built = crate::bench::small_world([10, 10, 6], &[]);
        assert!(built.needs_rebuild && built.row_start.len() == 1);
        built.broken_rule().unwrap();
        // And once the rebuild has run, the rows must cover every element.
        let mut short = stepped();
        short.row_start.truncate(short.bodies.len());
        short.needs_rebuild = true;
        short.broken_rule().unwrap();
        short.needs_rebuild = false;
        assert!(short.broken_rule().unwrap_err().contains("row_start"));
        let w = stepped();
        w.broken_rule().unwrap();
        let fails = |f: &dyn Fn(&mut World), field: &str| {
            let mut b = w.clone();
            f(&mut b);
            let e = b.broken_rule().expect_err(field);
            assert!(e.contains(field), "{field}: {e}");
        };
        let mid = w.bodies.len() / 2;
        // Rows running backwards, past the pairs, or short of them.
        fails(
            &|b| b.row_start[mid] = b.row_start[mid + 1] + 1,
            "row_start",
        );
        fails(&|b| *b.row_start.last_mut().unwrap() += 1, "row_start");
        fails(&|b| b.row_start.truncate(mid), "row_start");
        fails(&|b| b.row_start[0] = 1, "row_start[0]");
        // A j that is no element, or not after its row.
        fails(&|b| b.pairs[3].j = b.bodies.len() as u32, "pairs[3].j");
        fails(&|b| b.pairs[0].j = 0, "pairs[0].j");
        fails(&|b| b.pair_loads.truncate(b.pairs.len() - 1), "pair_loads");
        // The transpose: ends, lengths, and an entry of another column.
        fails(&|b| *b.rev_start.last_mut().unwrap() -= 1, "rev_start");
        fails(&|b| b.rev_pair.swap(0, b.pairs.len() - 1), "rev_pair[0]");
        fails(&|b| b.rev_pair[5] = u32::MAX, "rev_pair[5]");
        // Wall contacts.
        fails(
            &|b| b.wall_start[mid] = b.wall_start[mid + 1] + 1,
            "wall_start",
        );
        fails(&|b| b.wall_contacts[0].wall = 16, "wall_contacts[0].wall");
        // Per-element and per-wall arrays, and the parameters.
        fails(&|b| b.loads.truncate(b.loads.len() - 1), "loads");
        fails(&|b| b.ids.truncate(b.ids.len() - 1), "ids");
        fails(
            &|b| b.wall_loads.truncate(b.wall_loads.len() - 1),
            "wall_loads",
        );
        // The watched pairs (none in the lattice before it has slumped).
        let mut slumped = w.clone();
        while slumped.watch_pairs.len() < 3 {
            slumped.step().unwrap();
            assert!(slumped.steps < 5000);
        }
        slumped.broken_rule().unwrap();
        for (k, pair) in [(2, [5, 5]), (0, [0, slumped.bodies.len() as u32])] {
            let mut b = slumped.clone();
            b.watch_pairs[k] = pair;
            let e = b.broken_rule().unwrap_err();
            assert!(e.contains(&format!("watch_pairs[{k}]")), "{e}");
        }
        fails(&|b| b.watch_gap = Real::NAN, "watch_gap");
        fails(&|b| b.watch_motion = -1.0, "watch_motion");
        fails(&|b| b.params.watch = -1.0, "numerics.watch");
        fails(&|b| b.params.dt = Real::NAN, "numerics.dt");
        fails(&|b| b.period = [1.0, 1.0], "period");
    }
}
