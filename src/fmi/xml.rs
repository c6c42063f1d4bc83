//! `modelDescription.xml` for FMI 3.0 and FMI 2.0, generated from the catalogue. Start values
//! are the component's own values for the packed scenario, so an importer that does not pass
//! start values (FMPy applies them only when asked) runs exactly what the XML says.

use super::fmi2::ARRAY_BASE;
use crate::cosim::Component;
use crate::scenario::Scenario;
use scmflow_interface::catalogue::{Causality, Variability, Variable, VariableType, CATALOGUE};
use std::fmt::Write;

/// FMI version of a package.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0 Co-Simulation.
    V2,
    /// FMI 3.0 Co-Simulation.
    V3,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The shortest text that reads back as the same f64.
fn num(x: f64) -> String {
    format!("{x:?}")
}

fn units() -> Vec<(&'static str, &'static str)> {
    // (unit, SI base-unit exponents as XML attributes)
    let mut v: Vec<(&str, &str)> = vec![];
    for var in CATALOGUE {
        if var.unit == "1" || v.iter().any(|(u, _)| *u == var.unit) {
            continue;
        }
        let base = match var.unit {
            "m" => r#"m="1""#,
            "s" => r#"s="1""#,
            "Pa" => r#"kg="1" m="-1" s="-2""#,
            "Pa.s" => r#"kg="1" m="-1" s="-1""#,
            "m/s" => r#"m="1" s="-1""#,
            "kg" => r#"kg="1""#,
            "J" => r#"kg="1" m="2" s="-2""#,
            "N" => r#"kg="1" m="1" s="-2""#,
            other => panic!("catalogue unit {other} has no SI definition"),
        };
        v.push((var.unit, base));
    }
    v
}

fn causality(v: &Variable) -> &'static str {
    match v.causality {
        Causality::Independent => "independent",
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

fn variability(v: &Variable) -> &'static str {
    match (v.variability, v.kind) {
        (Variability::Fixed, _) => "fixed",
        (Variability::Tunable, _) => "tunable",
        (Variability::Continuous, VariableType::Float64) => "continuous",
        _ => "discrete",
    }
}

/// Unit definitions, log categories, the default experiment and the opening of the variables:
/// the same in FMI 2.0 and 3.0.
fn common_sections(x: &mut String, stop: f64, step: f64) {
    x.push_str("  <UnitDefinitions>\n");
    for (u, base) in units() {
        let _ = writeln!(
            x,
            r#"    <Unit name="{}"><BaseUnit {base}/></Unit>"#,
            esc(u)
        );
    }
    x.push_str("  </UnitDefinitions>\n  <LogCategories>\n");
    for (c, d) in super::LOG_CATEGORIES {
        let _ = writeln!(x, r#"    <Category name="{c}" description="{}"/>"#, esc(d));
    }
    let _ = writeln!(
            x,
            "  </LogCategories>\n  <DefaultExperiment startTime=\"0.0\" stopTime=\"{}\" stepSize=\"{}\"/>\n  <ModelVariables>",
            num(stop),
            num(step)
        );
}

/// The model description for `sc`.
pub fn model_description(sc: &Scenario, version: FmiVersion, scenario_text: &str) -> String {
    let comp = Component::new(sc);
    let start = |v: &Variable| comp.get(v.name).unwrap_or(v.start);
    let cfg = sc.config();
    let token = super::token(scenario_text);
    let name = format!("scmflow-{}", cfg.name);
    let descr = esc(&format!(
        "scmflow {}: {} ({}). DEM of fresh self-compacting mortar.",
        env!("CARGO_PKG_VERSION"),
        cfg.name,
        cfg.description.lines().next().unwrap_or("")
    ));
    let step = cfg.procedure.output_interval;
    let stop = cfg.procedure.max_time;
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    match version {
        FmiVersion::V3 => {
            let _ = writeln!(
                x,
                r#"<fmiModelDescription fmiVersion="3.0" modelName="{name}" instantiationToken="{token}" description="{descr}" generationTool="scmflow {}" variableNamingConvention="flat">"#,
                env!("CARGO_PKG_VERSION")
            );
            let _ = writeln!(
                x,
                r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="true" canSerializeFMUState="true" canReturnEarlyAfterIntermediateUpdate="true" providesIntermediateUpdate="true" hasEventMode="false" canBeInstantiatedOnlyOncePerProcess="false"/>"#,
                super::MODEL_IDENTIFIER
            );
            common_sections(&mut x, stop, step);
            for v in CATALOGUE {
                let tag = match v.kind {
                    VariableType::Float64 => "Float64",
                    VariableType::Int64 => "Int64",
                    VariableType::Boolean => "Boolean",
                };
                let _ = write!(
                    x,
                    r#"    <{tag} name="{}" valueReference="{}" causality="{}" variability="{}" description="{}""#,
                    v.name,
                    v.value_reference,
                    causality(v),
                    variability(v),
                    esc(v.description)
                );
                if v.unit != "1" && v.kind == VariableType::Float64 {
                    let _ = write!(x, r#" unit="{}""#, esc(v.unit));
                }
                if v.kind != VariableType::Boolean {
                    let (lo, hi) = if v.kind == VariableType::Int64 {
                        (format!("{}", v.min as i64), format!("{}", v.max as i64))
                    } else {
                        (num(v.min), num(v.max))
                    };
                    let _ = write!(x, r#" min="{lo}" max="{hi}""#);
                }
                match v.causality {
                    Causality::Parameter | Causality::Input => {
                        let s = start(v);
                        let s = if v.kind == VariableType::Int64 {
                            format!("{}", s as i64)
                        } else {
                            num(s)
                        };
                        let _ = write!(x, r#" start="{s}""#);
                    }
                    _ => {}
                }
                if v.len > 1 {
                    let _ = writeln!(x, ">\n      <Dimension start=\"{}\"/>\n    </{tag}>", v.len);
                } else {
                    x.push_str("/>\n");
                }
            }
            x.push_str("  </ModelVariables>\n  <ModelStructure>\n");
            for v in CATALOGUE
                .iter()
                .filter(|v| v.causality == Causality::Output)
            {
                let _ = writeln!(x, r#"    <Output valueReference="{}"/>"#, v.value_reference);
            }
            for v in CATALOGUE
                .iter()
                .filter(|v| v.causality == Causality::Output)
            {
                let _ = writeln!(
                    x,
                    r#"    <InitialUnknown valueReference="{}"/>"#,
                    v.value_reference
                );
            }
            x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
        }
        FmiVersion::V2 => {
            let _ = writeln!(
                x,
                r#"<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{token}" description="{descr}" generationTool="scmflow {}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
                env!("CARGO_PKG_VERSION")
            );
            let _ = writeln!(
                x,
                r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>"#,
                super::MODEL_IDENTIFIER
            );
            common_sections(&mut x, stop, step);
            let mut outputs = Vec::new();
            let mut index = 0usize;
            for v in CATALOGUE {
                let scalars: Vec<(String, u32)> = if v.len > 1 {
                    (0..v.len)
                        .map(|k| {
                            (
                                format!("{}[{k}]", v.name),
                                ARRAY_BASE * v.value_reference + k as u32,
                            )
                        })
                        .collect()
                } else {
                    vec![(v.name.to_string(), v.value_reference)]
                };
                for (n, vr) in scalars {
                    index += 1;
                    if v.causality == Causality::Output {
                        outputs.push(index);
                    }
                    let _ = write!(
                        x,
                        r#"    <ScalarVariable name="{n}" valueReference="{vr}" causality="{}" variability="{}" description="{}""#,
                        causality(v),
                        variability(v),
                        esc(v.description)
                    );
                    if matches!(v.causality, Causality::Parameter) {
                        x.push_str(r#" initial="exact""#);
                    }
                    x.push('>');
                    let has_start = matches!(v.causality, Causality::Parameter | Causality::Input);
                    let s = start(v);
                    match v.kind {
                        VariableType::Float64 => {
                            let _ = write!(x, "<Real");
                            if v.unit != "1" {
                                let _ = write!(x, r#" unit="{}""#, esc(v.unit));
                            }
                            let _ = write!(x, r#" min="{}" max="{}""#, num(v.min), num(v.max));
                            if has_start {
                                let _ = write!(x, r#" start="{}""#, num(s));
                            }
                            x.push_str("/>");
                        }
                        VariableType::Int64 => {
                            let hi = v.max.min(i32::MAX as f64) as i64;
                            let _ = write!(x, r#"<Integer min="{}" max="{hi}""#, v.min as i64);
                            if has_start {
                                let _ = write!(x, r#" start="{}""#, s as i64);
                            }
                            x.push_str("/>");
                        }
                        VariableType::Boolean => x.push_str("<Boolean/>"),
                    }
                    x.push_str("</ScalarVariable>\n");
                }
            }
            x.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
            for k in &outputs {
                let _ = writeln!(x, r#"      <Unknown index="{k}"/>"#);
            }
            x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
            for k in &outputs {
                let _ = writeln!(x, r#"      <Unknown index="{k}"/>"#);
            }
            x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
        }
    }
    x
}
