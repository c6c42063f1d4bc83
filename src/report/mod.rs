//! Tables and figures a person looks at: CSV time series and SVG line plots (no plotting
//! dependency; SVG opens in any browser). Functions return text; the caller writes files.

pub mod svg;
pub mod timeseries;
pub mod vtk;
