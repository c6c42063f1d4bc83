//! The variable catalogue: every quantity a front end can set or read, by value reference.
//!
//! Names are snake_case and used the same way everywhere: `scmflow run --set f_s=12`, an FMU
//! `fmi3SetFloat64` on the value reference, a control message. `scenario_path` says where a
//! settable variable lives in a scenario file. Start values equal the engine's compiled
//! defaults (the built-in `mortar-cone` scenario for apparatus-specific values).

use serde::Serialize;

/// FMI causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Causality {
    /// The independent variable (simulated time).
    Independent,
    /// Fixed or tunable parameter.
    Parameter,
    /// Input, may change at every communication point.
    Input,
    /// Output.
    Output,
}

/// FMI variability.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Variability {
    /// Set before initialisation only.
    Fixed,
    /// May change between steps (at a step boundary).
    Tunable,
    /// Changes at discrete events.
    Discrete,
    /// Changes continuously.
    Continuous,
}

/// Value type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum VariableType {
    /// IEEE double.
    Float64,
    /// Signed integer.
    Int64,
    /// Boolean.
    Boolean,
}

/// One catalogue entry.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Variable {
    /// Value reference (stable across versions).
    pub value_reference: u32,
    /// snake_case name.
    pub name: &'static str,
    /// Unit symbol ("1" for dimensionless).
    pub unit: &'static str,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Type.
    pub kind: VariableType,
    /// Start value (the compiled default).
    pub start: f64,
    /// Smallest allowed value.
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
    /// Number of elements for array variables (1 for scalars).
    pub len: usize,
    /// Dotted path in a scenario file for settable variables, empty for outputs.
    pub scenario_path: &'static str,
    /// One-line description.
    pub description: &'static str,
}

/// Angular bins of the flow front in the full model (quarter models fill the first quarter).
pub const FRONT_BINS: usize = 36;

#[allow(clippy::too_many_arguments)]
const fn var(
    value_reference: u32,
    name: &'static str,
    unit: &'static str,
    causality: Causality,
    variability: Variability,
    start: f64,
    min: f64,
    max: f64,
    scenario_path: &'static str,
    description: &'static str,
) -> Variable {
    Variable {
        value_reference,
        name,
        unit,
        causality,
        variability,
        kind: VariableType::Float64,
        start,
        min,
        max,
        len: 1,
        scenario_path,
        description,
    }
}

/// An integer variable (otherwise as [`var`]).
#[allow(clippy::too_many_arguments)]
const fn int(
    value_reference: u32,
    name: &'static str,
    causality: Causality,
    variability: Variability,
    start: f64,
    min: f64,
    max: f64,
    scenario_path: &'static str,
    description: &'static str,
) -> Variable {
    let mut v = var(
        value_reference,
        name,
        "1",
        causality,
        variability,
        start,
        min,
        max,
        scenario_path,
        description,
    );
    v.kind = VariableType::Int64;
    v
}

use Causality::*;
use Variability::*;

/// Every variable, ordered by value reference.
pub const CATALOGUE: &[Variable] = &[
    var(
        0,
        "time",
        "s",
        Independent,
        Continuous,
        0.0,
        0.0,
        1.0e5,
        "",
        "Simulated time",
    ),
    // Parameters and inputs.
    var(
        1,
        "f_s",
        "Pa",
        Parameter,
        Tunable,
        10.0,
        0.0,
        1.0e4,
        "material.f_s",
        "Shear strength between elements; the tensile strength is 2 f_s",
    ),
    var(
        2,
        "h",
        "1",
        Parameter,
        Tunable,
        0.5,
        0.0,
        0.999,
        "material.h",
        "Damping coefficient of the dashpots, c = 2 h sqrt(m k)",
    ),
    var(
        3,
        "lift_speed",
        "m/s",
        Input,
        Continuous,
        0.15,
        0.0,
        5.0,
        "procedure.lift_speed",
        "Upward speed of the mould (cone or pipe) once released",
    ),
    var(
        4,
        "gate_opening",
        "1",
        Input,
        Continuous,
        1.0,
        0.0,
        1.0,
        "procedure.gate_opening",
        "Target opening of the funnel gate as a fraction of the outlet width",
    ),
    var(
        5,
        "rest_time",
        "s",
        Parameter,
        Fixed,
        0.0,
        0.0,
        600.0,
        "procedure.rest_time",
        "Rest between filling and release",
    ),
    int(
        6,
        "seed",
        Parameter,
        Fixed,
        1.0,
        0.0,
        4.294967295e9,
        "procedure.seed",
        "Seed of the filling lattice jitter",
    ),
    var(
        7,
        "max_time",
        "s",
        Parameter,
        Fixed,
        20.0,
        0.0,
        1.0e5,
        "procedure.max_time",
        "Simulated time after which the run stops",
    ),
    var(
        8,
        "plastic_viscosity",
        "Pa.s",
        Parameter,
        Fixed,
        0.0,
        0.0,
        1.0e3,
        "effects.plastic_viscosity",
        "Target plastic viscosity of the viscous shear term between elements (0 = the paper's model)",
    ),
    // Outputs.
    var(
        100,
        "d1",
        "m",
        Output,
        Continuous,
        0.0,
        0.0,
        1.0e3,
        "",
        "Largest spread diameter (full model); first axis diameter (quarter model)",
    ),
    var(
        101,
        "d2",
        "m",
        Output,
        Continuous,
        0.0,
        0.0,
        1.0e3,
        "",
        "Spread diameter perpendicular to d1",
    ),
    var(
        102,
        "gamma_m",
        "1",
        Output,
        Continuous,
        0.0,
        -1.0,
        1.0e6,
        "",
        "Relative flow area (d1 d2 - d0^2) / d0^2",
    ),
    var(
        103,
        "front_radius",
        "m",
        Output,
        Continuous,
        0.0,
        0.0,
        1.0e3,
        "",
        "Mean flow-front radius over the angular bins",
    ),
    var(
        104,
        "front_speed",
        "m/s",
        Output,
        Continuous,
        0.0,
        -1.0e3,
        1.0e3,
        "",
        "Rate of change of the mean front radius",
    ),
    var(
        105,
        "discharged_mass",
        "kg",
        Output,
        Continuous,
        0.0,
        0.0,
        1.0e3,
        "",
        "Mass that has left the funnel through the outlet",
    ),
    var(
        106,
        "funnel_time",
        "s",
        Output,
        Discrete,
        0.0,
        0.0,
        1.0e5,
        "",
        "Time from gate opening until the funnel is empty (0 until known)",
    ),
    var(
        107,
        "r_m",
        "1",
        Output,
        Discrete,
        0.0,
        0.0,
        1.0e5,
        "",
        "Relative funnel speed 10 / t (0 until known)",
    ),
    var(
        108,
        "kinetic_energy",
        "J",
        Output,
        Continuous,
        0.0,
        0.0,
        1.0e9,
        "",
        "Kinetic energy of all elements, translation and rotation",
    ),
    var(
        109,
        "mould_load",
        "N",
        Output,
        Continuous,
        0.0,
        -1.0e6,
        1.0e6,
        "",
        "Downward force of the material on the mould (funnel: its walls), full apparatus",
    ),
    var(
        110,
        "plate_load",
        "N",
        Output,
        Continuous,
        0.0,
        -1.0e6,
        1.0e6,
        "",
        "Downward force of the material on the base plate (funnel: the gate), full apparatus",
    ),
    int(
        111,
        "phase",
        Output,
        Discrete,
        0.0,
        0.0,
        10.0,
        "",
        "0 filling, 1 resting, 2 releasing, 3 flowing, 4 arrested, 5 empty, 6 jammed, 7 stopped",
    ),
    int(
        112,
        "elements",
        Output,
        Discrete,
        0.0,
        0.0,
        1.0e9,
        "",
        "Elements in the domain",
    ),
    var(
        113,
        "max_overlap_ratio",
        "1",
        Output,
        Continuous,
        0.0,
        0.0,
        1.0e3,
        "",
        "Largest overlap seen so far, as a fraction of the element radius",
    ),
    Variable {
        len: FRONT_BINS,
        ..var(
            114,
            "front_radii",
            "m",
            Output,
            Continuous,
            0.0,
            0.0,
            1.0e3,
            "",
            "Flow-front radius per angular bin (10 degree bins from +x, counter-clockwise; a quarter model fills bins 0-8 and mirrors them)",
        )
    },
    Variable {
        kind: VariableType::Boolean,
        ..var(
            115,
            "test_ended",
            "1",
            Output,
            Discrete,
            0.0,
            0.0,
            1.0,
            "",
            "The test has ended (arrest, funnel empty or jammed, time limit, stop)",
        )
    },
];

/// Number of scalar values a variable occupies in a get/set buffer (its array length).
pub fn values_of(vrs: &[u32]) -> Option<usize> {
    vrs.iter()
        .map(|vr| by_value_reference(*vr).map(|v| v.len))
        .sum()
}

/// Short names accepted by `--set` besides dotted scenario paths.
pub fn by_name(name: &str) -> Option<&'static Variable> {
    CATALOGUE.iter().find(|v| v.name == name)
}

/// Look a variable up by value reference.
pub fn by_value_reference(vr: u32) -> Option<&'static Variable> {
    CATALOGUE.iter().find(|v| v.value_reference == vr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_and_names_are_unique() {
        for (k, a) in CATALOGUE.iter().enumerate() {
            for b in &CATALOGUE[k + 1..] {
                assert_ne!(a.value_reference, b.value_reference);
                assert_ne!(a.name, b.name);
            }
            assert!(a.min <= a.start && a.start <= a.max, "{}", a.name);
            if a.kind != VariableType::Float64 {
                assert_eq!(a.start.fract(), 0.0, "{}", a.name);
            }
        }
    }
}
