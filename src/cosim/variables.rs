//! Getting and setting variables by value reference (the catalogue of `scmflow-interface`):
//! every set is checked against the variable's causality, variability, range and the state.

use super::*;

impl Component {
    fn lookup(
        vr: u32,
        kind: VariableType,
        asked: &'static str,
    ) -> Result<&'static Variable, FmiError> {
        let v = catalogue::by_value_reference(vr).ok_or(FmiError::UnknownValueReference(vr))?;
        if v.kind != kind {
            return Err(FmiError::WrongType {
                vr,
                name: v.name,
                kind: v.kind,
                asked,
            });
        }
        Ok(v)
    }

    /// The current value of a scalar, or of an array's elements, as f64.
    fn values_of(&self, v: &Variable, out: &mut Vec<f64>) {
        let s = self.core.sample.as_ref();
        let sim = self.core.sim.as_ref();
        let c = &self.core.cfg;
        let f = |g: &dyn Fn(&Sample) -> f64| s.map(g).unwrap_or(0.0);
        let x = match v.name {
            "time" => self.core.time,
            "f_s" => sim.map_or(c.material.f_s, |s| s.base_f_s()),
            "h" => sim.map_or(c.material.h, |s| s.world().params().material.h),
            "lift_speed" => sim.map_or(c.procedure.lift_speed, |s| s.lift_speed()),
            "gate_opening" => sim.map_or(c.procedure.gate_opening, |s| s.gate_opening()),
            "rest_time" => c.procedure.rest_time,
            "seed" => c.procedure.seed as f64,
            "max_time" => c.procedure.max_time,
            "plastic_viscosity" => c.effects.plastic_viscosity,
            "d1" => f(&|s| s.d1),
            "d2" => f(&|s| s.d2),
            "gamma_m" => f(&|s| s.gamma_m),
            "front_radius" => f(&|s| s.front_radius),
            "front_speed" => f(&|s| s.front_speed),
            "discharged_mass" => f(&|s| s.discharged_mass),
            "funnel_time" => sim.and_then(|s| s.funnel_time()).unwrap_or(0.0),
            "r_m" => sim.and_then(|s| s.funnel_time()).map_or(0.0, |t| 10.0 / t),
            "kinetic_energy" => f(&|s| s.kinetic_energy),
            "mould_load" => sim.zip(s).map_or(0.0, |(sim, s)| sim.mould_load(s)),
            "plate_load" => sim.zip(s).map_or(0.0, |(sim, s)| sim.plate_load(s)),
            "phase" => sim.map_or(0.0, |s| s.phase() as i32 as f64),
            "elements" => sim.map_or(0.0, |s| s.world().len() as f64),
            "max_overlap_ratio" => f(&|s| s.max_overlap_ratio),
            "test_ended" => sim.map_or(0.0, |s| s.phase().is_final() as i32 as f64),
            "front_radii" => {
                let radii = s.map(|s| s.front_radii.as_slice()).unwrap_or(&[]);
                out.extend((0..FRONT_BINS).map(|k| resample(radii, k)));
                return;
            }
            other => unreachable!("catalogue variable {other} has no accessor"),
        };
        out.push(x);
    }

    fn get_values(
        &self,
        call: &'static str,
        vrs: &[u32],
        kind: VariableType,
        n: usize,
    ) -> Result<Vec<f64>, FmiError> {
        let mut out = Vec::with_capacity(n);
        for &vr in vrs {
            let v = Self::lookup(vr, kind, call)?;
            self.values_of(v, &mut out);
        }
        if out.len() != n {
            return Err(FmiError::BufferSize {
                call,
                values: n,
                needed: out.len(),
            });
        }
        Ok(out)
    }

    /// `fmi3GetFloat64`: arrays occupy their length in `values`, in order.
    pub fn get_float64(&self, vrs: &[u32], values: &mut [f64]) -> Result<(), FmiError> {
        let v = self.get_values("get_float64", vrs, VariableType::Float64, values.len())?;
        values.copy_from_slice(&v);
        Ok(())
    }

    /// `fmi3GetInt64`.
    pub fn get_int64(&self, vrs: &[u32], values: &mut [i64]) -> Result<(), FmiError> {
        let v = self.get_values("get_int64", vrs, VariableType::Int64, values.len())?;
        for (o, x) in values.iter_mut().zip(v) {
            *o = x as i64;
        }
        Ok(())
    }

    /// `fmi3GetBoolean`.
    pub fn get_boolean(&self, vrs: &[u32], values: &mut [bool]) -> Result<(), FmiError> {
        let v = self.get_values("get_boolean", vrs, VariableType::Boolean, values.len())?;
        for (o, x) in values.iter_mut().zip(v) {
            *o = x != 0.0;
        }
        Ok(())
    }

    /// One variable by name (any type, as f64; the first element of an array).
    pub fn get(&self, name: &str) -> Option<f64> {
        let v = catalogue::by_name(name)?;
        let mut out = Vec::new();
        self.values_of(v, &mut out);
        out.first().copied()
    }

    /// Check one value against its variable and the state, without changing anything.
    fn check_set(&self, v: &'static Variable, x: f64) -> Result<(), FmiError> {
        use ComponentState::*;
        let vr = v.value_reference;
        match v.causality {
            Causality::Output | Causality::Independent => {
                return Err(FmiError::NotSettable {
                    vr,
                    name: v.name,
                    why: "(it is an output)",
                })
            }
            Causality::Parameter | Causality::Input => {}
        }
        match self.core.state {
            Instantiated | InitializationMode => {}
            StepMode if v.variability != Variability::Fixed => {}
            StepMode => return Err(FmiError::NotSettable {
                vr,
                name: v.name,
                why:
                    "in step mode (it is a fixed parameter: set it before exit_initialization_mode)",
            }),
            Terminated | Failed => {
                return Err(FmiError::NotSettable {
                    vr,
                    name: v.name,
                    why: "after the run has terminated or failed (reset first)",
                })
            }
        }
        if !x.is_finite() {
            return Err(FmiError::NotFinite {
                vr,
                name: v.name,
                value: x,
            });
        }
        if x < v.min || x > v.max || (v.kind != VariableType::Float64 && x.fract() != 0.0) {
            return Err(FmiError::OutOfRange {
                name: v.name,
                value: x,
                min: v.min,
                max: v.max,
                unit: v.unit,
            });
        }
        Ok(())
    }

    /// Set one checked value.
    fn apply(&mut self, v: &'static Variable, x: f64) -> Result<(), FmiError> {
        if let Some(sim) = self.core.sim.as_mut() {
            let r = match v.name {
                "f_s" => sim.set_strength(x, sim.world().params().material.h),
                "h" => sim.set_strength(sim.base_f_s(), x),
                "lift_speed" => sim.set_lift_speed(x),
                "gate_opening" => sim.set_gate_opening(x),
                other => unreachable!("{other} is tunable but has no setter"),
            };
            return Ok(r?);
        }
        let text = if v.kind == VariableType::Float64 {
            format!("{}={x:?}", v.scenario_path)
        } else {
            format!("{}={}", v.scenario_path, x as i64)
        };
        let mut sc = Scenario::from_config(self.core.cfg.clone());
        sc.apply_set(&text).map_err(|source| FmiError::Scenario {
            variable: v.name,
            source,
        })?;
        self.core.cfg = sc.config().clone();
        Ok(())
    }

    fn set_values(
        &mut self,
        call: &'static str,
        vrs: &[u32],
        kind: VariableType,
        values: &[f64],
    ) -> Result<(), FmiError> {
        let mut checked = Vec::with_capacity(vrs.len());
        let mut k = 0;
        for &vr in vrs {
            let v = Self::lookup(vr, kind, call)?;
            if v.len != 1 {
                return Err(FmiError::NotSettable {
                    vr,
                    name: v.name,
                    why: "(it is an output array)",
                });
            }
            let Some(&x) = values.get(k) else {
                return Err(FmiError::BufferSize {
                    call,
                    values: values.len(),
                    needed: catalogue::values_of(vrs).unwrap_or(vrs.len()),
                });
            };
            self.check_set(v, x)?;
            checked.push((v, x));
            k += 1;
        }
        if k != values.len() {
            return Err(FmiError::BufferSize {
                call,
                values: values.len(),
                needed: k,
            });
        }
        // All or nothing: every value was checked above; should a setter still refuse one,
        // what was applied before it is put back.
        let saved = (
            self.core.cfg.clone(),
            self.core.sim.as_ref().map(|s| {
                let m = &s.world().params().material;
                (s.base_f_s(), m.h, s.lift_speed(), s.gate_opening())
            }),
        );
        for (v, x) in checked {
            if let Err(e) = self.apply(v, x) {
                self.core.cfg = saved.0;
                if let (Some(sim), Some((f_s, h, lift, gate))) = (self.core.sim.as_mut(), saved.1) {
                    let _ = sim.set_strength(f_s, h);
                    let _ = sim.set_lift_speed(lift);
                    let _ = sim.set_gate_opening(gate);
                }
                return Err(e);
            }
        }
        Ok(())
    }

    /// `fmi3SetFloat64`. All values are checked before any is applied.
    pub fn set_float64(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmiError> {
        self.set_values("set_float64", vrs, VariableType::Float64, values)
    }

    /// `fmi3SetInt64`.
    pub fn set_int64(&mut self, vrs: &[u32], values: &[i64]) -> Result<(), FmiError> {
        let v: Vec<f64> = values.iter().map(|x| *x as f64).collect();
        self.set_values("set_int64", vrs, VariableType::Int64, &v)
    }

    /// Set one variable by name (the CLI's and the service's path).
    pub fn set(&mut self, name: &str, x: f64) -> Result<(), FmiError> {
        let v = catalogue::by_name(name).ok_or_else(|| FmiError::UnknownName(name.to_string()))?;
        self.set_values("set", &[v.value_reference], v.kind, &[x])
    }

    /// Check a set without doing it (the service answers with this before a step boundary).
    pub fn validate_set(&self, vr: u32, x: f64) -> Result<&'static Variable, FmiError> {
        let v = catalogue::by_value_reference(vr).ok_or(FmiError::UnknownValueReference(vr))?;
        if v.len != 1 {
            return Err(FmiError::NotSettable {
                vr,
                name: v.name,
                why: "(it is an output array)",
            });
        }
        self.check_set(v, x)?;
        Ok(v)
    }
}
