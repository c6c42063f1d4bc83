//! The recalibrating method: each candidate at its far value, f_s recalibrated on the
//! calibration tests on a ladder of rungs, then the tests predicted (`docs/gap.md`).

use super::*;

/// The recalibrating form of the which stage (`--which recalibrate`), for expensive tests:
/// every model is calibrated the paper's way — f_s from the calibration tests — and predicts
/// the others. For the base model and for each candidate at the far end of its grid, f_s is
/// solved on the calibration tests from five runs (f_s × 1.6^−2..2 around `f0`, a quadratic in
/// ln f_s of the mean residual; the ladder extends when the calibration lies off it,
/// [`ladder_roots`]); the other tests are then run once at that f_s. A candidate whose far
/// value cannot meet the calibration tests at any f_s is tried at half, then a quarter of its
/// strength (the report notes it). A candidate's response between "off" and the strength
/// run is taken as linear in its parameter. Leave one
/// out over the prediction tests: the parameter is fitted on the others (f_s re-calibrated
/// with it), the left-out test predicted; the base model has no parameter fitted to them, so
/// its left-out residuals are its plain residuals. DEM runs: (1 + candidates) × (5 ×
/// calibration tests + prediction tests), plus the rungs of extended ladders. No fill
/// replicates: the model's own noise is not measured here and the scores use the
/// measurement σ.
pub fn which_recalibrated(
    tests: &[&LabTest],
    cands: &[&'static Candidate],
    f0: f64,
    h: f64,
    extra: &[Override],
    runner: &Runner,
) -> Result<Which, GapError> {
    let cal: Vec<&LabTest> = tests.iter().copied().filter(|t| t.calibration).collect();
    let pred: Vec<&LabTest> = tests.iter().copied().filter(|t| !t.calibration).collect();
    if cal.is_empty() || pred.len() < 2 {
        return Err(GapError::Data(format!(
            "--which recalibrate needs calibration tests and at least 2 others, got {} and {}",
            cal.len(),
            pred.len()
        )));
    }
    let prim = |t: &LabTest| primary(t).ok_or_else(|| GapError::NoPrimary { test: t.id.clone() });
    let z_of = |t: &LabTest, c: &Cached| -> Result<f64, GapError> {
        let (q, v, s) = prim(t)?;
        let y = c
            .outcome
            .as_ref()
            .and_then(|o| simulated(o, q))
            .ok_or_else(|| GapError::NoValue {
                key: c.key.clone(),
                what: q.to_string(),
                error: c.error.clone(),
            })?;
        Ok((y - v) / s)
    };
    // The strengths a candidate is tried at: the far end of its grid, then half and a
    // quarter of the way from off to it, until the calibration tests can be met (a strong
    // plastic viscosity alone keeps a mortar cone narrower than measured at any f_s).
    let strengths = |c: &Candidate| -> [f64; 3] {
        let far = c.far();
        [
            far,
            c.off + 0.5 * (far - c.off),
            c.off + 0.25 * (far - c.off),
        ]
    };
    let mut notes = Vec::new();
    let mut tried = vec![0usize; cands.len()];
    let mut models: Vec<Option<(&Candidate, f64)>> = std::iter::once(None)
        .chain(cands.iter().map(|c| Some((*c, strengths(c)[0]))))
        .collect();
    let mut f_cal: Vec<Option<f64>> = vec![None; models.len()];
    let mut n_cal_runs = 0;
    loop {
        let todo: Vec<usize> = (0..models.len()).filter(|&m| f_cal[m].is_none()).collect();
        let sub: Vec<Option<(&Candidate, f64)>> = todo.iter().map(|&m| models[m]).collect();
        let (found, runs) = calibrate_on_ladder(&sub, &cal, f0, h, extra, runner, &z_of)?;
        n_cal_runs += runs;
        let mut retry = false;
        for (&m, r) in todo.iter().zip(found) {
            match (r, models[m]) {
                (Ok(f), _) => f_cal[m] = Some(f),
                (Err(why), None) => {
                    return Err(GapError::Calibration(format!("the base model: {why}")))
                }
                (Err(why), Some((c, v))) => {
                    let ci = m - 1;
                    tried[ci] += 1;
                    let next = strengths(c).get(tried[ci]).copied();
                    let note = format!(
                        "{} = {v} {} cannot be calibrated ({why}){}",
                        c.path,
                        c.unit,
                        next.map_or(String::new(), |n| format!(
                            "; tried at {n} {} instead",
                            c.unit
                        ))
                    );
                    runner.progress.note(&format!("gap: {note}"));
                    notes.push(note);
                    match next {
                        Some(n) => {
                            models[m] = Some((c, n));
                            retry = true;
                        }
                        None => {
                            return Err(GapError::Calibration(format!(
                                "{} cannot be calibrated at any strength of its grid",
                                c.name
                            )))
                        }
                    }
                }
            }
        }
        if !retry {
            break;
        }
    }
    let f_cal: Vec<f64> = f_cal
        .into_iter()
        .map(|f| f.expect("every model calibrated"))
        .collect();
    let far_of: Vec<f64> = models[1..]
        .iter()
        .map(|m| m.expect("a candidate").1)
        .collect();
    let mut pjobs = Vec::new();
    for (m, f) in models.iter().zip(&f_cal) {
        for t in &pred {
            pjobs.push(job(t, *f, h, 1, extra, *m));
        }
    }
    runner
        .progress
        .note(&format!("gap: {} prediction runs", pjobs.len()));
    let pruns = runner.run(&pjobs)?;
    let np = pred.len();
    // z[model][test]
    let z: Vec<Vec<f64>> = (0..models.len())
        .map(|mi| {
            pred.iter()
                .zip(&pruns[mi * np..(mi + 1) * np])
                .map(|(t, c)| z_of(t, c))
                .collect::<Result<Vec<f64>, GapError>>()
        })
        .collect::<Result<_, GapError>>()?;
    let zero_fit = |fs: f64, chi2: f64| Fit {
        theta: 0.0,
        fs,
        chi2,
    };
    let chi = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
    let base = Score {
        name: "none".into(),
        loo_z: z[0].clone(),
        loo_chi2: chi(&z[0]),
        penalty: 0.0,
        noise_term: 0.0,
        score: chi(&z[0]),
        fit: zero_fit(f_cal[0], chi(&z[0])),
    };
    let mut reports = Vec::new();
    for (ci, c) in cands.iter().enumerate() {
        let (z_off, z_far) = (&z[0], &z[ci + 1]);
        // z at fraction u ∈ [0, 1] of the way from off to far (linear), and the f_s with it.
        let at = |t: usize, u: f64| z_off[t] + u * (z_far[t] - z_off[t]);
        let fit_on = |ts: &[usize]| -> (f64, f64) {
            (0..=200)
                .map(|i| {
                    let u = i as f64 / 200.0;
                    (u, ts.iter().map(|&t| at(t, u).powi(2)).sum::<f64>())
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0.0, f64::INFINITY))
        };
        let loo: Vec<f64> = (0..np)
            .map(|left| {
                let others: Vec<usize> = (0..np).filter(|&t| t != left).collect();
                at(left, fit_on(&others).0)
            })
            .collect();
        let all: Vec<usize> = (0..np).collect();
        let (u, c2) = fit_on(&all);
        let theta = c.off + u * (far_of[ci] - c.off);
        let penalty = (np as f64).ln();
        let s = Score {
            name: c.name.into(),
            loo_chi2: chi(&loo),
            penalty,
            noise_term: 0.0,
            score: chi(&loo) + penalty,
            loo_z: loo,
            fit: Fit {
                theta,
                fs: (f_cal[0].ln() + u * (f_cal[ci + 1].ln() - f_cal[0].ln())).exp(),
                chi2: c2,
            },
        };
        reports.push(CandidateReport {
            name: c.name.into(),
            path: c.path.into(),
            unit: c.unit.into(),
            grid: vec![c.off, far_of[ci]],
            score: s,
            surface_scatter: vec![],
        });
    }
    let scores: Vec<Score> = reports.iter().map(|r| r.score.clone()).collect();
    let v = verdict(&base, &scores);
    let verdict_text = verdict_text(&base, &reports, v, np);
    let before = base.loo_z.clone();
    let after = v.map_or(before.clone(), |k| scores[k].loo_z.clone());
    let prim_all: Vec<(&str, f64, f64)> = pred
        .iter()
        .map(|t| prim(t))
        .collect::<Result<_, GapError>>()?;
    Ok(Which {
        method: "recalibrate".into(),
        tests: pred.iter().map(|t| t.id.clone()).collect(),
        quantities: prim_all.iter().map(|p| p.0.to_string()).collect(),
        measured: prim_all.iter().map(|p| p.1).collect(),
        sigma: prim_all.iter().map(|p| p.2).collect(),
        model_noise: vec![0.0; np],
        sigma_effective: prim_all.iter().map(|p| p.2).collect(),
        f_s_grid: f_cal,
        base,
        candidates: reports,
        verdict: v.map(|k| scores[k].name.clone()),
        explains: v.is_some_and(|k| scores[k].loo_chi2 <= noise_gate(np)),
        verdict_text,
        before,
        after,
        dem_runs: n_cal_runs + pjobs.len(),
        surfaces: vec![],
        notes,
    })
}

/// A model whose calibration tests cannot be met at any f_s of the ladder's bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unreached {
    /// The lowest f_s tried \[Pa\].
    pub from_pa: f64,
    /// The highest f_s tried \[Pa\].
    pub to_pa: f64,
    /// The mean residual closest to zero \[σ\].
    pub closest_z: f64,
    /// Where it was \[Pa\].
    pub closest_pa: f64,
}

impl std::fmt::Display for Unreached {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the calibration tests' mean residual keeps one sign from {:.1} to {:.1} Pa; closest {:+.1} sigma at {:.1} Pa",
            self.from_pa, self.to_pa, self.closest_z, self.closest_pa
        )
    }
}

/// The f_s \[Pa\] of rung `k` of the recalibrating method's ladder around `f0`: f0 × 1.6^k.
fn rung(f0: f64, k: i32) -> f64 {
    f0 * 1.6f64.powi(k)
}

/// The lowest and highest f_s \[Pa\] the recalibrating method's ladder may reach.
const LADDER_BOUNDS: [f64; 2] = [1.0, 2000.0];

/// Calibrate every model of `models` on the calibration tests `cal` by a ladder of f_s
/// values f0 × 1.6^k. First k = −2..2 for all models in one batch, and f_s where a quadratic
/// in ln f_s through the five mean residuals crosses zero (from + to −). A model whose five
/// residuals all have one sign (its f_s lies off the ladder: a candidate that shifts the
/// calibration far) has its ladder extended that way, two rungs at a time, to one rung past
/// the first sign change, within [`LADDER_BOUNDS`]; the quadratic is then fitted on the five
/// rungs around the change. A model whose residuals change sign nowhere within the bounds
/// gets an error saying how close it came. Returns each model's f_s (or why not) and the
/// number of DEM runs made.
fn calibrate_on_ladder(
    models: &[Option<(&Candidate, f64)>],
    cal: &[&LabTest],
    f0: f64,
    h: f64,
    extra: &[Override],
    runner: &Runner,
    z_of: &dyn Fn(&LabTest, &Cached) -> Result<f64, GapError>,
) -> Result<(Vec<Result<f64, Unreached>>, usize), GapError> {
    let name = |m: usize| {
        models[m].map_or("the base model".to_string(), |m| {
            format!("{} = {}", m.0.path, m.1)
        })
    };
    let f_at = |k: i32| rung(f0, k);
    // (model, rung) pairs → their mean residual over the calibration tests.
    let mut n_runs = 0;
    let mut eval = |reqs: &[(usize, i32)]| -> Result<Vec<f64>, GapError> {
        let mut jobs = Vec::new();
        for &(m, k) in reqs {
            for t in cal {
                jobs.push(job(t, f_at(k), h, 1, extra, models[m]));
            }
        }
        n_runs += jobs.len();
        let runs = runner.run(&jobs)?;
        reqs.iter()
            .enumerate()
            .map(|(r, _)| {
                let at = r * cal.len();
                Ok(cal
                    .iter()
                    .zip(&runs[at..at + cal.len()])
                    .map(|(t, c)| z_of(t, c))
                    .sum::<Result<f64, GapError>>()?
                    / cal.len() as f64)
            })
            .collect()
    };
    runner.progress.note(&format!(
        "gap: candidate stage (recalibrate), {} calibration runs for {} models",
        models.len() * 5 * cal.len(),
        models.len()
    ));
    let out = ladder_roots(models.len(), f0, &mut eval, &name, &|m| {
        runner.progress.note(m)
    })?;
    Ok((out, n_runs))
}

/// The mean residual of the calibration tests for each (model, rung k) asked for.
pub type RungResiduals<'a> = dyn FnMut(&[(usize, i32)]) -> Result<Vec<f64>, GapError> + 'a;

/// The ladder search of `calibrate_on_ladder` on any mean-residual function: `eval` gives
/// the mean residual of each (model, rung k) asked for, at f_s = f0 × 1.6^k; `name` names
/// model m in the notes given to `note`.
pub fn ladder_roots(
    n_models: usize,
    f0: f64,
    eval: &mut RungResiduals,
    name: &dyn Fn(usize) -> String,
    note: &dyn Fn(&str),
) -> Result<Vec<Result<f64, Unreached>>, GapError> {
    let f_at = |k: i32| rung(f0, k);
    let first: Vec<(usize, i32)> = (0..n_models)
        .flat_map(|m| (-2..=2).map(move |k| (m, k)))
        .collect();
    let z = eval(&first)?;
    // Each model's rungs, ascending in k, with their mean residuals.
    let mut ladders: Vec<Vec<(i32, f64)>> = (0..n_models)
        .map(|m| (0..5).map(|i| (i as i32 - 2, z[m * 5 + i])).collect())
        .collect();
    let mut out: Vec<Option<Result<f64, Unreached>>> = vec![None; n_models];
    // The quadratic's zero on the five rungs of `w` (from + to −), as ln(f/f0).
    let root_on = |w: &[(i32, f64)]| -> Result<Option<f64>, GapError> {
        let xs: Vec<f64> = w.iter().map(|p| (f_at(p.0) / f0).ln()).collect();
        let rows: Vec<Vec<f64>> = xs.iter().map(|&x| vec![1.0, x, x * x]).collect();
        let y: Vec<f64> = w.iter().map(|p| p.1).collect();
        let c = least_squares(&rows, &y)
            .ok_or_else(|| GapError::Calibration("degenerate fit".into()))?;
        let (x0, x1) = (xs[0], xs[xs.len() - 1]);
        let q = |x: f64| c[0] + c[1] * x + c[2] * x * x;
        let grid: Vec<f64> = (0..=400)
            .map(|i| x0 + (x1 - x0) * i as f64 / 400.0)
            .collect();
        Ok(grid
            .windows(2)
            .find(|w| q(w[0]) > 0.0 && q(w[1]) <= 0.0)
            .map(|w| w[0] + (w[1] - w[0]) * q(w[0]) / (q(w[0]) - q(w[1]))))
    };
    let mut dir = vec![0i32; n_models];
    for (m, l) in ladders.iter().enumerate() {
        if let Some(x) = root_on(l)? {
            out[m] = Some(Ok(f0 * x.exp()));
        } else if l.iter().all(|p| p.1 > 0.0) {
            // Wider than measured everywhere: a stronger material, a larger f_s.
            dir[m] = 1;
        } else if l.iter().all(|p| p.1 < 0.0) {
            dir[m] = -1;
        } else {
            // Mixed signs and no zero of the quadratic: the noise of the runs; the rung
            // closest to zero (as before the ladder could extend).
            let k = (0..l.len())
                .min_by(|&a, &b| l[a].1.abs().total_cmp(&l[b].1.abs()))
                .unwrap_or(2);
            note(&format!(
                "gap: warning: the calibration of {} does not cross zero on {:.0}..{:.0} Pa; using the closest ladder point",
                name(m),
                f_at(-2),
                f_at(2)
            ));
            out[m] = Some(Ok(f0 * (f_at(l[k].0) / f0).ln().exp()));
        }
    }
    // Extend, two rungs a round, every model that still needs it.
    loop {
        let mut reqs = Vec::new();
        for m in 0..n_models {
            if out[m].is_some() {
                continue;
            }
            let l = &ladders[m];
            let edge = if dir[m] > 0 { l[l.len() - 1].0 } else { l[0].0 };
            let next: Vec<i32> = [edge + dir[m], edge + 2 * dir[m]]
                .into_iter()
                .filter(|&k| (LADDER_BOUNDS[0]..=LADDER_BOUNDS[1]).contains(&f_at(k)))
                .collect();
            if next.is_empty() {
                let closest = l
                    .iter()
                    .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
                    .expect("five rungs");
                out[m] = Some(Err(Unreached {
                    from_pa: f_at(l[0].0),
                    to_pa: f_at(l[l.len() - 1].0),
                    closest_z: closest.1,
                    closest_pa: f_at(closest.0),
                }));
                continue;
            }
            reqs.extend(next.into_iter().map(|k| (m, k)));
        }
        if reqs.is_empty() {
            break;
        }
        note(&format!(
            "gap: extending the calibration ladder of {} ({} rungs)",
            reqs.iter()
                .map(|r| r.0)
                .collect::<std::collections::BTreeSet<_>>()
                .iter()
                .map(|&m| name(m))
                .collect::<Vec<_>>()
                .join(", "),
            reqs.len()
        ));
        let z = eval(&reqs)?;
        for (&(m, k), z) in reqs.iter().zip(z) {
            ladders[m].push((k, z));
            ladders[m].sort_by_key(|p| p.0);
        }
        for m in 0..n_models {
            if out[m].is_some() {
                continue;
            }
            let l = &ladders[m];
            // The first change from + to − in the rungs, ascending in f_s.
            let Some(a) = (0..l.len() - 1).find(|&i| l[i].1 > 0.0 && l[i + 1].1 <= 0.0) else {
                continue;
            };
            // One rung past the change, when the bounds allow it.
            let past = if dir[m] > 0 { a + 2 < l.len() } else { a >= 1 };
            let edge = if dir[m] > 0 { l[l.len() - 1].0 } else { l[0].0 };
            let room = (LADDER_BOUNDS[0]..=LADDER_BOUNDS[1]).contains(&f_at(edge + dir[m]));
            if !past && room {
                continue;
            }
            // The five rungs with the change most central.
            let s = a.saturating_sub(1).min(l.len() - 5);
            let w = &l[s..s + 5];
            let x = match root_on(w)? {
                Some(x) => x,
                None => {
                    // Linear across the bracket.
                    let (xa, xb) = ((f_at(l[a].0) / f0).ln(), (f_at(l[a + 1].0) / f0).ln());
                    xa + (xb - xa) * l[a].1 / (l[a].1 - l[a + 1].1)
                }
            };
            out[m] = Some(Ok(f0 * x.exp()));
        }
    }
    for (m, l) in ladders.iter().enumerate() {
        if let Some(Ok(f)) = &out[m] {
            note(&format!(
                "gap: {} calibrated f_s = {f:.2} Pa (mean residuals on the ladder: {})",
                name(m),
                l.iter()
                    .map(|p| format!("{:+.1}", p.1))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    Ok(out
        .into_iter()
        .map(|o| o.expect("every model decided"))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;

    /// The ladder on closed-form residuals z = −2 ln(f / f*): a model whose f* lies on the
    /// first five rungs is solved from them alone; one whose f* lies far below is solved after
    /// the ladder extends down to it (and only that model's ladder extends); one whose
    /// residual never changes sign within the bounds is refused, saying how close it came.
    #[test]
    fn the_ladder_extends_to_a_far_calibration_and_refuses_an_unreachable_one() {
        let f0 = 100.0;
        let truth = [Some(80.0), Some(5.0), None];
        let asked = RefCell::new(vec![Vec::new(); 3]);
        let mut eval = |reqs: &[(usize, i32)]| -> Result<Vec<f64>, GapError> {
            Ok(reqs
                .iter()
                .map(|&(m, k)| {
                    asked.borrow_mut()[m].push(k);
                    let f = f0 * 1.6f64.powi(k);
                    match truth[m] {
                        Some(fs) => -2.0 * (f / fs).ln(),
                        // Narrower than measured at every f_s (a saturating residual).
                        None => -1.5 - 0.01 * f.ln(),
                    }
                })
                .collect())
        };
        let notes = RefCell::new(Vec::new());
        let out = ladder_roots(3, f0, &mut eval, &|m| format!("model {m}"), &|n| {
            notes.borrow_mut().push(n.to_string())
        })
        .unwrap();
        let f = |m: usize| *out[m].as_ref().unwrap();
        assert!((f(0) / 80.0 - 1.0).abs() < 1e-6, "{}", f(0));
        assert!((f(1) / 5.0 - 1.0).abs() < 1e-6, "{}", f(1));
        let why = out[2].unwrap_err();
        assert!(why.from_pa < 1.5 && why.closest_z < -1.5, "{why:?}");
        assert!(why.to_string().contains("keeps one sign"), "{why}");
        let asked = asked.into_inner();
        assert_eq!(asked[0], vec![-2, -1, 0, 1, 2], "solved on the first rungs");
        // 5 → rungs to 100 × 1.6^−7 = 3.7 Pa (one past the change at −6.4): two a round.
        assert_eq!(asked[1], vec![-2, -1, 0, 1, 2, -3, -4, -5, -6, -7, -8]);
        // Down to the 1 Pa bound: 100 × 1.6^−9 = 1.46 Pa; 1.6^−10 would be 0.91.
        assert_eq!(*asked[2].iter().min().unwrap(), -9);
        assert!(notes.into_inner().iter().any(|n| n.contains("model 1")));
    }
}
