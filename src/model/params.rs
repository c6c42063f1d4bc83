//! Material parameters of the paper (eqs. 1–9) and the readings of its ambiguities.
//!
//! [`MaterialParams`] is the validated set of numbers a [`crate::model::World`] runs with;
//! [`ContactParams`] is what one contact law evaluation needs, computed once at set-up (the
//! LAMMPS habit: pair coefficients are derived before the loop, never inside it).

use crate::math::Real;
use serde::{Deserialize, Serialize};

/// How eq. (1) `k_n = (3/4)√3 E_m / r_m` is read. As printed it has units N/m³, not N/m, so
/// the engine offers every reading that makes it a stiffness (DESIGN §3, ambiguity 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StiffnessReading {
    /// The SI number taken as N/m: 5.2e6 N/m for the paper's values. Very stiff, dt ≈ 0.7 µs.
    Literal,
    /// r_m in millimetres with E_m in Pa (a code working in mm): 5196 N/m, dt ≈ 20 µs.
    /// Default: stiff enough (static overlap ≈ 1.6 % of r at the base of a 600 mm pipe) and
    /// affordable, as the paper's "E_m set for CPU time" suggests.
    #[default]
    Mm,
    /// A Hooke bar of area A_m and length 2 r_m: E_m A_m / (2 r_m) = (3/4)√3 E_m r_m, 32.5 N/m.
    Bar,
    /// Eq. (1) read as a stiffness per unit contact area, multiplied by A_m: 84 N/m.
    Area,
}

/// Where the shear dashpot sits relative to the slider (DESIGN §3, ambiguity 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ShearDashpot {
    /// The dashpot acts in parallel with the capped spring: only the spring force is limited by
    /// the slider, the viscous force `c_s v_t` is always added (a Bingham body: yield + viscosity).
    /// With the `mm` stiffness this is a plastic viscosity of order 10² Pa·s, which dominates the
    /// slider: Γm then hardly depends on f_s, against the paper (see `docs/reproduction-notes.md`).
    Parallel,
    /// The dashpot is inside the cap: the whole tangential force, spring plus dashpot, is limited
    /// to `A_m f_s` (the usual Coulomb-slider DEM convention, as in LAMMPS `tangential linear_history`).
    /// Default: the reading under which Γm is governed by f_s, as the paper reports.
    #[default]
    InsideCap,
}

/// Validated material and model-option values \[SI\].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaterialParams {
    /// Element radius r_m \[m\].
    pub radius: Real,
    /// Element density ρ \[kg/m³\].
    pub density: Real,
    /// Elastic modulus of the element E_m \[Pa\].
    pub elastic_modulus: Real,
    /// Poisson's ratio ν_m \[-\].
    pub poisson_ratio: Real,
    /// Shear strength f_s \[Pa\]; the tensile strength is f_n = 2 f_s (eq. 8).
    pub f_s: Real,
    /// Damping coefficient h \[-\], in [0, 1).
    pub h: Real,
    /// Reading of eq. (1).
    pub stiffness: StiffnessReading,
    /// Shear dashpot inside or parallel to the slider.
    pub shear_dashpot: ShearDashpot,
    /// Whether the normal dashpot force counts in the tensile test of eq. (6). The paper writes
    /// the test on the spring force alone (`k_n δ_n ≥ −A_m f_n`), so the default is `false`.
    pub tensile_dashpot: bool,
    /// Rolling-resistance coefficient μ_r \[-\] (an unmodelled effect of the paper, off = 0;
    /// see `crate::effects::rolling`).
    #[serde(default)]
    pub rolling_resistance: Real,
    /// Surface tension γ \[N/m\] at the free surface (an unmodelled effect of the paper, off =
    /// 0; see `crate::effects::surface_tension`).
    #[serde(default)]
    pub surface_tension: Real,
    /// Plastic viscosity η_p \[Pa·s\] of the viscous shear term parallel to the slider (an
    /// unmodelled effect of the paper, off = 0; see `crate::effects::plastic_viscosity`).
    #[serde(default)]
    pub plastic_viscosity: Real,
    /// The values of the other effects of the library, by name (an effect file added after
    /// these typed ones needs no field of its own: `crate::model::law::terms`). Always
    /// serialised: the FMU state is a positional (bincode) format.
    #[serde(default)]
    pub more: std::collections::BTreeMap<String, Real>,
}

impl MaterialParams {
    /// The paper's values: r = 2.5 mm, ρ = 3670 kg/m³, E = 10 kPa, ν = 0.5, f_s = 10 Pa, h = 0.5.
    pub fn paper() -> Self {
        Self {
            radius: 0.0025,
            density: 3670.0,
            elastic_modulus: 1.0e4,
            poisson_ratio: 0.5,
            f_s: 10.0,
            h: 0.5,
            stiffness: StiffnessReading::Mm,
            shear_dashpot: ShearDashpot::InsideCap,
            tensile_dashpot: false,
            rolling_resistance: 0.0,
            surface_tension: 0.0,
            plastic_viscosity: 0.0,
            more: Default::default(),
        }
    }

    /// The value of the effect parameter `key` (`crate::effects::Effect::key`: its scenario
    /// path without `effects.`); 0 (off) when the material does not set it.
    pub fn effect(&self, key: &str) -> Real {
        match key {
            "rolling_resistance" => self.rolling_resistance,
            "surface_tension" => self.surface_tension,
            "plastic_viscosity" => self.plastic_viscosity,
            other => self.more.get(other).copied().unwrap_or(0.0),
        }
    }

    /// Element mass m_m = ρ (4/3) π r³ \[kg\].
    pub fn mass(&self) -> Real {
        self.density * 4.0 / 3.0 * std::f64::consts::PI * self.radius.powi(3)
    }

    /// Moment of inertia of a solid sphere I = (2/5) m r² \[kg·m²\].
    pub fn inertia(&self) -> Real {
        0.4 * self.mass() * self.radius * self.radius
    }

    /// Shear modulus G_m = E_m / (2 (1 + ν_m)) (eq. 5) \[Pa\].
    pub fn shear_modulus(&self) -> Real {
        self.elastic_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Contact area A_m = (3/2)√3 r_m² (eq. 9) \[m²\].
    pub fn contact_area(&self) -> Real {
        1.5 * 3f64.sqrt() * self.radius * self.radius
    }

    /// Spring stiffness from a modulus under the chosen reading of eq. (1) \[N/m\].
    fn spring(&self, modulus: Real) -> Real {
        let c = 0.75 * 3f64.sqrt();
        let r = self.radius;
        match self.stiffness {
            StiffnessReading::Literal => c * modulus / r,
            StiffnessReading::Mm => c * modulus / (r * 1000.0),
            StiffnessReading::Bar => c * modulus * r,
            StiffnessReading::Area => c * modulus / r * self.contact_area(),
        }
    }

    /// Normal stiffness k_n (eq. 1 under the chosen reading) \[N/m\].
    pub fn k_n(&self) -> Real {
        self.spring(self.elastic_modulus)
    }

    /// Shear stiffness k_s (eq. 2 under the chosen reading) \[N/m\].
    pub fn k_s(&self) -> Real {
        self.spring(self.shear_modulus())
    }

    /// Contact parameters for an element–element contact, or an element–wall contact with the
    /// wall's own f_s and h (the wall is an element of infinite mass: the same formulas hold with
    /// the element's mass m_m).
    pub fn contact(&self, f_s: Real, h: Real) -> ContactParams {
        let m = self.mass();
        let k_n = self.k_n();
        let k_s = self.k_s();
        let a = self.contact_area();
        ContactParams {
            k_n,
            k_s,
            c_n: 2.0 * h * (m * k_n).sqrt(),
            c_s: 2.0 * h * (m * k_s).sqrt(),
            shear_cap: a * f_s,
            tensile_cap: a * 2.0 * f_s,
            dashpot_inside_cap: self.shear_dashpot == ShearDashpot::InsideCap,
            tensile_dashpot: self.tensile_dashpot,
            friction: true,
            cohesion: true,
            c_v: crate::effects::plastic_viscosity::coefficient(
                self.plastic_viscosity,
                self.radius,
            ),
            coulomb: 0.0,
        }
    }

    /// Check every value and say which field is wrong, with its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        // Upper bounds far beyond any mortar, so that a typo (1e300) is refused here rather
        // than turned into a time step of 1e145 s or a fill of zero elements.
        let bounded = |name: &str, v: Real, hi: Real, unit: &str| {
            if v.is_finite() && v > 0.0 && v <= hi {
                Ok(())
            } else {
                Err(ParamError::new(
                    &format!("material.{name}"),
                    v,
                    &format!("in (0, {hi:e}] {unit}"),
                ))
            }
        };
        bounded("radius", self.radius, 1.0, "m")?;
        bounded("density", self.density, 1.0e5, "kg/m³")?;
        bounded("elastic_modulus", self.elastic_modulus, 1.0e12, "Pa")?;
        if !(self.poisson_ratio.is_finite()
            && self.poisson_ratio > -1.0
            && self.poisson_ratio <= 0.5)
        {
            return Err(ParamError::new(
                "material.poisson_ratio",
                self.poisson_ratio,
                "in (-1, 0.5]",
            ));
        }
        check_f_s("material.f_s", self.f_s)?;
        check_h("material.h", self.h)?;
        ParamError::non_negative("effects.plastic_viscosity", self.plastic_viscosity)
            .map_err(|e| e.described("plastic viscosity, Pa s"))?;
        for (name, &v) in &self.more {
            let field = format!("effects.{name}");
            let Some(e) = crate::effects::EFFECTS.iter().find(|e| e.key() == name) else {
                let known: Vec<&str> = crate::effects::EFFECTS
                    .iter()
                    .map(|e| e.key())
                    .filter(|k| !k.is_empty())
                    .collect();
                return Err(ParamError::new(
                    &field,
                    v,
                    &format!("an effect of the library (one of: {})", known.join(", ")),
                ));
            };
            ParamError::within(&field, v, e.range[0], e.range[1])?;
        }
        Ok(())
    }
}

/// A value outside its allowed range: the field (a scenario path, a catalogue name or an
/// option), the value and the range, as in "material.h (damping coefficient) must be in
/// [0, 1), got 1.3".
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}{} must be {range}, got {}", .what.map(|w| format!(" ({w})")).unwrap_or_default(), crate::math::short_number(*.value))]
pub struct ParamError {
    /// The field as the user named it.
    pub field: String,
    /// What the field is, when the name alone does not say.
    pub what: Option<&'static str>,
    /// The value given.
    pub value: Real,
    /// The allowed range in words ("a positive number", "in [0, 1)", ">= 0 Pa").
    pub range: String,
}

impl ParamError {
    /// `field` must be `range`, got `value`.
    pub fn new(field: &str, value: Real, range: &str) -> ParamError {
        ParamError {
            field: field.to_string(),
            what: None,
            value,
            range: range.to_string(),
        }
    }

    /// The same with what the field is.
    pub fn described(mut self, what: &'static str) -> ParamError {
        self.what = Some(what);
        self
    }

    /// `value` must be finite and > 0.
    pub fn positive(field: &str, value: Real) -> Result<(), ParamError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(ParamError::new(field, value, "a positive number"))
        }
    }

    /// `value` must be finite and >= 0.
    pub fn non_negative(field: &str, value: Real) -> Result<(), ParamError> {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(ParamError::new(field, value, ">= 0"))
        }
    }

    /// `value` must be finite and in [lo, hi].
    pub fn within(field: &str, value: Real, lo: Real, hi: Real) -> Result<(), ParamError> {
        if value.is_finite() && value >= lo && value <= hi {
            Ok(())
        } else {
            Err(ParamError::new(field, value, &format!("in [{lo}, {hi}]")))
        }
    }
}

/// Largest accepted shear strength \[Pa\] (a cured concrete is ~10⁷ Pa).
pub const MAX_F_S: Real = 1.0e9;

/// f_s must be finite and in [0, [`MAX_F_S`]] \[Pa\].
pub fn check_f_s(field: &str, v: Real) -> Result<(), ParamError> {
    if v.is_finite() && (0.0..=MAX_F_S).contains(&v) {
        Ok(())
    } else {
        Err(ParamError::new(field, v, "in [0, 1e9] Pa").described("shear strength"))
    }
}

/// h must lie in [0, 1) (h = 1 is critical damping of a wall contact).
pub fn check_h(field: &str, v: Real) -> Result<(), ParamError> {
    if v.is_finite() && (0.0..1.0).contains(&v) {
        Ok(())
    } else {
        Err(ParamError::new(field, v, "in [0, 1)").described("damping coefficient"))
    }
}

/// Everything one contact-law evaluation needs \[SI\]. Computed once at set-up.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactParams {
    /// Normal stiffness \[N/m\].
    pub k_n: Real,
    /// Shear stiffness \[N/m\].
    pub k_s: Real,
    /// Normal dashpot \[N·s/m\].
    pub c_n: Real,
    /// Shear dashpot \[N·s/m\].
    pub c_s: Real,
    /// Slider cap A_m f_s \[N\].
    pub shear_cap: Real,
    /// Tensile strength of the joint A_m f_n = 2 A_m f_s \[N\].
    pub tensile_cap: Real,
    /// Shear dashpot inside the cap (true) or parallel to it (false).
    pub dashpot_inside_cap: bool,
    /// Normal dashpot counted in the tensile test.
    pub tensile_dashpot: bool,
    /// Tangential forces on (false for symmetry planes).
    pub friction: bool,
    /// Tension carried by the joint (false for symmetry planes).
    pub cohesion: bool,
    /// Viscous shear coefficient c_v = η_p ℓ_v \[N·s/m\], parallel to the slider; 0 = off.
    #[serde(default)]
    pub c_v: Real,
    /// Coulomb friction coefficient μ \[-\]: when > 0 the slider caps the tangential force at
    /// μ |f_n| instead of A_m f_s. Not the paper's law: the peer benchmark's (LAMMPS'
    /// `gran/hooke/history`), see [`ContactParams::coulomb`]. 0 in every mortar scenario.
    #[serde(default)]
    pub coulomb: Real,
}

impl ContactParams {
    /// The granular law of LAMMPS' `gran/hooke/history` with the same springs and normal
    /// dashpot: Coulomb friction μ |f_n| in place of the joint's strength, no cohesion, no
    /// tangential dashpot, no viscous term. What the peer benchmark compares against. The
    /// effect library's pair terms are the material's, not the contact's
    /// (`crate::model::law::terms`): the benchmark's material has none on.
    pub fn coulomb(mut self, mu: Real) -> Self {
        self.cohesion = false;
        self.c_s = 0.0;
        self.coulomb = mu;
        self.c_v = 0.0;
        self
    }

    /// A frictionless, cohesionless contact (symmetry planes): normal spring and dashpot only.
    pub fn symmetry(mut self) -> Self {
        self.friction = false;
        self.cohesion = false;
        self.c_v = 0.0;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The four readings of eq. (1) give the numbers quoted in DESIGN §3.
    #[test]
    fn stiffness_readings_match_design_numbers() {
        let mut p = MaterialParams::paper();
        let expect = [
            (StiffnessReading::Literal, 5.196e6),
            (StiffnessReading::Mm, 5196.0),
            (StiffnessReading::Bar, 32.48),
            (StiffnessReading::Area, 84.4),
        ];
        for (reading, k) in expect {
            p.stiffness = reading;
            assert!((p.k_n() / k - 1.0).abs() < 2e-3, "{reading:?}: {}", p.k_n());
            assert!((p.k_s() / p.k_n() - 1.0 / 3.0).abs() < 1e-12);
        }
        assert!((p.mass() - 2.40e-4).abs() < 1e-6);
        assert!((p.contact_area() - 1.624e-5).abs() < 1e-8);
    }

    #[test]
    fn validation_names_field_and_value() {
        let mut p = MaterialParams::paper();
        p.h = 1.3;
        let e = p.validate().unwrap_err();
        assert_eq!((e.field.as_str(), e.value), ("material.h", 1.3));
        assert_eq!(
            e.to_string(),
            "material.h (damping coefficient) must be in [0, 1), got 1.3"
        );
        p.h = 0.5;
        p.f_s = -1.0;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("material.f_s") && e.contains("-1"), "{e}");
    }
}
