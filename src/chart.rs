//! The chart vocabulary: what a figure shows, never how it is drawn (the report's SVG renderer
//! draws it). Worlds build their own figures in it.

use crate::env::gridworld::Action;

/// One line with a band: points (x, centre, lower, upper).
#[derive(Debug, Clone, PartialEq)]
pub struct BandSeries {
    /// Legend label.
    pub label: String,
    /// Points in x order.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// One box of a [`Chart::Distribution`].
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    /// Axis label.
    pub label: String,
    /// Observed values, sorted.
    pub observed: Vec<f64>,
    /// Runs censored (never observed within the horizon).
    pub censored: u64,
    /// Whether the cell is supervised (drawn in the supervised colour) or a baseline.
    pub supervised: bool,
}

/// Where a chart's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPlace {
    /// Lower right.
    LowerRight,
    /// Upper right.
    UpperRight,
}

/// A waypoint drawn on a map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapArrow {
    /// Row.
    pub row: usize,
    /// Column.
    pub col: usize,
    /// The advised action.
    pub action: Action,
}

/// One series of a [`Chart::Axis`]: an estimate (centre, lower, upper) at each of the axis's
/// values, `None` where the series has no cell there. A centre or upper end that is not finite
/// (a median never reached) is drawn as reaching past the horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisSeries {
    /// Legend label.
    pub label: String,
    /// One point per axis value.
    pub points: Vec<Option<(f64, f64, f64)>>,
}

/// A figure's content: what to draw, never how.
#[derive(Debug, Clone, PartialEq)]
pub enum Chart {
    /// Estimates with intervals against the values of one swept axis, one series per arm.
    Axis {
        /// Title.
        title: String,
        /// The axis's name.
        x_name: String,
        /// Its values, in the spec's order.
        x_labels: Vec<String>,
        /// y axis label.
        y_label: String,
        /// The series (supervised, baseline).
        series: Vec<AxisSeries>,
        /// The metric's horizon (the budget).
        horizon: f64,
    },
    /// Lines with bands (learning curves, Kaplan–Meier curves, impulse responses over seeds).
    Bands {
        /// Title.
        title: String,
        /// x axis label.
        x_label: String,
        /// y axis label.
        y_label: String,
        /// The series.
        series: Vec<BandSeries>,
        /// A logarithmic y axis.
        log_y: bool,
        /// Dashed horizontal lines (y, legend label).
        references: Vec<(f64, String)>,
    },
    /// Box plots of observed values per cell.
    Distribution {
        /// Title.
        title: String,
        /// y axis label.
        y_label: String,
        /// Top of the y axis (a metric's horizon).
        horizon: f64,
        /// One box per cell.
        cells: Vec<Distribution>,
        /// Dashed horizontal lines (y, legend label), e.g. the LQ controllers' values.
        references: Vec<(f64, String)>,
        /// Whether the values are times to an event, some of them censored (the chart then says
        /// how many per cell); false for per-run values such as tolerances.
        censoring: bool,
    },
    /// A heat map of `values[y][x]`.
    HeatMap {
        /// Title.
        title: String,
        /// x axis name.
        x_name: String,
        /// x tick labels.
        x_labels: Vec<String>,
        /// y axis name.
        y_name: String,
        /// y tick labels.
        y_labels: Vec<String>,
        /// Values (NaN = undefined).
        values: Vec<Vec<f64>>,
        /// What the colour shows.
        value_name: String,
        /// Text of an undefined cell.
        undefined_text: String,
    },
    /// Plain lines, e.g. one impulse response.
    Lines {
        /// Title.
        title: String,
        /// x axis label.
        x_label: String,
        /// y axis label.
        y_label: String,
        /// (label, points) per line.
        series: Vec<(String, Vec<(f64, f64)>)>,
        /// Dashed horizontal lines (y, legend label; empty label = no legend entry).
        reference_lines: Vec<(f64, String)>,
        /// Legend position.
        legend: LegendPlace,
    },
    /// The grid map with its walls, S and G, one optimal path and the waypoints.
    Map {
        /// Title.
        title: String,
        /// The map, one string per row (`S`, `G`, `.`, `#`).
        rows: Vec<String>,
        /// One optimal path's cells, S first.
        path: Vec<(usize, usize)>,
        /// The waypoints.
        arrows: Vec<MapArrow>,
    },
}

/// Where a figure goes in the report: the headline figures beside the findings, the rest in
/// the figures section.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// After the findings (the map, the figures across a swept axis).
    Findings,
    /// In the figures section.
    Figures,
}

/// A figure of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name under `figures/`.
    pub file: String,
    /// Where the report shows it.
    pub placement: Placement,
    /// Caption.
    pub caption: String,
    /// Content.
    pub chart: Chart,
}
