//! The metric time series of a run as CSV, and its figures.

use super::svg::{Chart, Series};
use crate::sim::Sample;
use std::fmt::Write;

/// CSV with one row per sample; wall loads as `<wall>_fx,_fy,_fz` \[N\].
pub fn samples_csv(samples: &[Sample], wall_names: &[String]) -> String {
    let mut s = String::from(
        "t_s,phase,elements,front_radius_m,d1_m,d2_m,gamma_m,front_speed_m_s,discharged_mass_kg,kinetic_energy_j,max_overlap_ratio,main_body_fraction",
    );
    for w in wall_names {
        let _ = write!(s, ",{w}_fx_n,{w}_fy_n,{w}_fz_n");
    }
    s.push('\n');
    for x in samples {
        let phase = serde_json::to_value(x.phase)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            x.t,
            phase,
            x.elements,
            x.front_radius,
            x.d1,
            x.d2,
            x.gamma_m,
            x.front_speed,
            x.discharged_mass,
            x.kinetic_energy,
            x.max_overlap_ratio,
            x.main_body_fraction
        );
        for l in &x.wall_loads {
            let _ = write!(s, ",{},{},{}", l[0], l[1], l[2]);
        }
        s.push('\n');
    }
    s
}

/// Spread radius (mean front radius, d1/2, d2/2) against time, in mm.
pub fn spread_chart(name: &str, samples: &[Sample]) -> Chart {
    let pick = |f: fn(&Sample) -> f64| {
        samples
            .iter()
            .map(|s| (s.t, f(s) * 1000.0))
            .collect::<Vec<_>>()
    };
    Chart {
        title: format!("{name}: spread radius against time"),
        x_label: "simulated time [s]".into(),
        y_label: "radius [mm]".into(),
        series: vec![
            Series {
                label: "mean front radius".into(),
                points: pick(|s| s.front_radius),
                markers: false,
            },
            Series {
                label: "d1 / 2".into(),
                points: pick(|s| s.d1 / 2.0),
                markers: false,
            },
            Series {
                label: "d2 / 2".into(),
                points: pick(|s| s.d2 / 2.0),
                markers: false,
            },
        ],
        boxes: vec![],
        y_from_zero: true,
    }
}

/// Discharged mass against time, in kg.
pub fn discharge_chart(name: &str, samples: &[Sample]) -> Chart {
    Chart {
        title: format!("{name}: discharged mass against time"),
        x_label: "simulated time [s]".into(),
        y_label: "discharged mass [kg]".into(),
        series: vec![Series {
            label: "discharged".into(),
            points: samples.iter().map(|s| (s.t, s.discharged_mass)).collect(),
            markers: false,
        }],
        boxes: vec![],
        y_from_zero: true,
    }
}
