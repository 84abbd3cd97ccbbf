//! The paper's figures as SVG documents (SPEC §7): Fig. 2 (triangulation), Fig. 3 (weighted
//! graph with one optimal path), Fig. 8 (scenario), Fig. 9 (objective by vehicle pattern),
//! Fig. 10 (planned trajectories) and Fig. 11 (updated against initial trajectories after a
//! pop-up threat).
//!
//! Every figure is drawn from a finished [`MissionPlan`] or [`SimResult`], the same data the JSON
//! writer reads; nothing here runs inside the planner (STYLE.md point 9). The one exception is
//! Fig. 11's recomposed triangulation, which replays the simulation's own incremental insertion
//! of the detected pop-up threats into a copy of the t = 0 planner (see [`fig11_replan`]).
//!
//! # Drawing
//!
//! Maps use one scale for x and y (so arcs stay circles) with y flipped (north up), axes in km
//! (m for regions smaller than [`KM_THRESHOLD`]). Trajectory arcs are exact SVG arc commands
//! (`A r r 0 large sweep x y`), lines are `L`; see [`page::trajectory_path`]. Text is at least
//! 11 px at the default 900 px width; all sizes scale with [`FigureOptions::width_px`].
//!
//! # Size
//!
//! Large scenarios stay small: the triangulation is one `<path>`, threats become one dotted
//! `<path>` above [`MAX_THREAT_CIRCLES`], midpoint markers are left out above [`MAX_MIDPOINTS`],
//! and Fig. 3 shows a window around its optimal path when the graph has more than
//! [`MAX_GRAPH_EDGES`] edges. Numbers are printed to 0.1 px. A 10 000-threat scenario gives
//! figures of about 1 MB.
//!
//! # Determinism
//!
//! The same input gives the same bytes: iteration follows the plan's own orders and numbers are
//! printed with fixed precision.

mod chart;
mod figures;
pub mod page;
pub mod writer;

pub use chart::fig9_objective;
pub use figures::{fig2_triangulation, fig3_graph, fig8_scenario, fig10_trajectories, fig11_replan};
pub use writer::well_formed;

use crate::{decide::MissionPlan, sim::SimResult};

/// A figure of a t = 0 plan: its file name and how it is drawn.
pub type PlanFigure = (&'static str, fn(&MissionPlan, &FigureOptions) -> String);

/// The figures of a t = 0 plan as the CLI writes them: paper Figs. 2, 3, 8, 9 and 10, in this
/// fixed order.
pub const PLAN_FIGURES: [PlanFigure; 5] = [
    ("fig2-triangulation.svg", fig2_triangulation),
    ("fig3-graph.svg", fig3_graph),
    ("fig8-scenario.svg", fig8_scenario),
    ("fig9-objective.svg", fig9_objective),
    ("fig10-trajectories.svg", fig10_trajectories),
];

/// [`PLAN_FIGURES`] rendered in parallel, `(file name, SVG)`, in their order.
pub fn plan_figures(p: &MissionPlan, o: &FigureOptions) -> Vec<(&'static str, String)> {
    use rayon::prelude::*;
    PLAN_FIGURES.par_iter().map(|&(name, draw)| (name, draw(p, o))).collect()
}

/// The figure of a simulation as the CLI writes it, `(file name, SVG)`: paper Fig. 11.
pub fn sim_figures(r: &SimResult, o: &FigureOptions) -> Vec<(&'static str, String)> {
    vec![("fig11-replan.svg", fig11_replan(r, o))]
}

/// Options of every figure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FigureOptions {
    /// Page width (px); every size scales with it. Default 900; at least [`MIN_WIDTH_PX`] is used.
    pub width_px: f64,
    /// Draw a heat map of the threat cost `J` (Eq. 1, log scale) under the figure. Default false.
    pub heat_map: bool,
}

impl Default for FigureOptions {
    fn default() -> Self {
        FigureOptions { width_px: 900.0, heat_map: false }
    }
}

/// Smallest page width used (px).
pub const MIN_WIDTH_PX: f64 = 300.0;
/// Heat-map columns (rows follow the aspect ratio, at most twice this).
pub const HEAT_COLS: usize = 80;
/// Heat-map colour levels (level 0, the lowest, is left blank).
pub const HEAT_LEVELS: usize = 12;
/// Grey levels of Fig. 3's graph edges by weight.
pub const EDGE_SHADES: usize = 6;
/// Above this many threats they are drawn as one dotted path instead of one circle each.
pub const MAX_THREAT_CIRCLES: usize = 2000;
/// Above this many eligible midpoints (in view) their markers are left out.
pub const MAX_MIDPOINTS: usize = 4000;
/// Above this many graph edges, Fig. 3 shows a window around its optimal path.
pub const MAX_GRAPH_EDGES: usize = 20_000;
/// Regions at least this wide or tall (m) get axes in km.
pub const KM_THRESHOLD: f64 = 2000.0;
/// Flown tracks are thinned to points at least this far apart on the page (px).
pub const TRACK_STEP_PX: f64 = 1.5;

#[cfg(test)]
mod tests;
