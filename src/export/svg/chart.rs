//! Fig. 9: the objective of Eq. 3 by vehicle pattern, as a dot chart.

use super::FigureOptions;
use super::page::{nice_ticks, style, tick_label, wrap};
use super::writer::{PathData, Svg, num};
use crate::decide::MissionPlan;

/// One column of the chart.
struct Column {
    /// `(4,2)`.
    pattern: String,
    /// `[2 2 2 2 1 1]`: 1-based target numbers (scenario order) of U1…Un; `–` unassigned.
    assignment: String,
    /// Objective `f` (dimensionless).
    objective: f64,
}

/// Above this many columns only the optimum's assignment is labelled.
const MAX_LABELLED_COLUMNS: usize = 40;

/// Approximate advance of one character of 12 px text (px, at 900 px width).
const CHAR_PX: f64 = 6.8;

/// The paper's assignment label: per UAV, its target's 1-based number in scenario order.
fn assignment_label(p: &MissionPlan, targets: &[Option<usize>]) -> String {
    let parts: Vec<String> = targets
        .iter()
        .map(|t| match t.and_then(|c| p.decision.targets.get(c)) {
            Some(j) => (j + 1).to_string(),
            None => "\u{2013}".to_string(),
        })
        .collect();
    format!("[{}]", parts.join(" "))
}

fn pattern_label(pattern: &[usize]) -> String {
    let parts: Vec<String> = pattern.iter().map(usize::to_string).collect();
    format!("({})", parts.join(","))
}

/// Fig. 9: the objective function of every vehicle pattern's best assignment (x = patterns such
/// as (4,2) or (2,2,1,1), in the pattern table's order; y = `f` of Eq. 3), each labelled with its
/// assignment as in the paper (`[2 2 2 2 1 1]`: the targets of U1…U6), the optimum marked.
/// Without a pattern table (`patterns` is `Err`), the optimum alone, with the reason.
pub fn fig9_objective(p: &MissionPlan, o: &FigureOptions) -> String {
    let w = o.width_px.max(super::MIN_WIDTH_PX);
    let k = w / 900.0;
    let optimum = p.decision.assignment.as_ref().map(|(_, a)| a);
    let mut notes: Vec<String> = Vec::new();
    let columns: Vec<Column> = match (&p.patterns, optimum) {
        (Ok(rows), _) if !rows.is_empty() => rows
            .iter()
            .map(|r| Column {
                pattern: pattern_label(&r.pattern),
                assignment: assignment_label(p, &r.targets),
                objective: r.objective,
            })
            .collect(),
        (Err(why), Some(a)) => {
            notes.push(format!("pattern table not computed: {why}; the optimum alone is shown"));
            vec![Column { pattern: pattern_label(&a.pattern), assignment: assignment_label(p, &a.targets), objective: a.objective }]
        }
        (_, Some(a)) => {
            vec![Column { pattern: pattern_label(&a.pattern), assignment: assignment_label(p, &a.targets), objective: a.objective }]
        }
        (Err(why), None) => {
            notes.push(format!("pattern table not computed: {why}"));
            Vec::new()
        }
        (Ok(_), None) => Vec::new(),
    };
    if optimum.is_none() {
        notes.push("no assignment: no UAV reaches a target".to_string());
    }
    // The optimum: the column with the assignment's pattern (the table's best of that pattern
    // is the optimum); failing that the smallest objective.
    let opt_col = optimum
        .and_then(|a| columns.iter().position(|c| c.pattern == pattern_label(&a.pattern)))
        .or_else(|| (0..columns.len()).min_by(|&a, &b| columns[a].objective.total_cmp(&columns[b].objective)));

    let (left, right, top, bottom) = (78.0 * k, 24.0 * k, 52.0 * k, 96.0 * k);
    let plot_w = w - left - right;
    let plot_h = 0.46 * w;
    let per_line = ((plot_w / (CHAR_PX * k)) as usize).max(20);
    let notes: Vec<String> = notes.iter().flat_map(|n| wrap(n, per_line)).collect();
    let notes_h = 16.0 * k * (notes.len() + 1) as f64;
    let height = top + plot_h + bottom + notes_h;
    let mut svg = Svg::new(w, height, &style(k));
    svg.text(
        (w / 2.0, 26.0 * k),
        "Fig. 9  Objective functions and corresponding resource-target assignments",
        "title",
        "text-anchor=\"middle\"",
    );
    let n = columns.len().max(1);
    let slot = plot_w / n as f64;
    let labelled = |i: usize| columns.len() <= MAX_LABELLED_COLUMNS || Some(i) == opt_col;
    let max_chars = columns.iter().map(|c| c.assignment.chars().count()).max().unwrap_or(0) as f64;
    let label_w = max_chars * CHAR_PX * k;
    let rotate = label_w + 6.0 * k > slot;
    let label_px = if rotate { label_w + 14.0 * k } else { 18.0 * k };

    // y range: the objectives with room above the highest for its label.
    let (lo, hi) = columns
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| (a.min(c.objective), b.max(c.objective)));
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let spread = if hi > lo { hi - lo } else { lo.abs().max(1.0) * 0.1 };
    let y_lo = lo - 0.12 * spread;
    let frac = (label_px / plot_h).min(0.6);
    let y_hi = hi + frac * (hi - y_lo) / (1.0 - frac);
    let y = |f: f64| top + (y_hi - f) / (y_hi - y_lo) * plot_h;
    let x = |i: usize| left + (i as f64 + 0.5) * slot;

    // Grid and y ticks.
    let ticks = nice_ticks(y_lo, y_hi, 6.0);
    let mut grid = PathData::new();
    let mut tick_marks = PathData::new();
    for &t in &ticks.values {
        grid.segment((left, y(t)), (left + plot_w, y(t)));
        tick_marks.segment((left - 5.0 * k, y(t)), (left, y(t)));
        svg.text((left - 8.0 * k, y(t) + 4.0 * k), &tick_label(t, ticks.step), "tick", "text-anchor=\"end\"");
    }
    svg.path(&grid, "grid", "");
    svg.path(&tick_marks, "ticks", "");
    svg.rect(left, top, plot_w, plot_h, "frame");

    // Stems, dots, labels.
    let mut stems = PathData::new();
    for (i, c) in columns.iter().enumerate() {
        stems.segment((x(i), top + plot_h), (x(i), y(c.objective)));
    }
    svg.path(&stems, "grid", "");
    let x_every = ((columns.len() as f64 * 5.0 * CHAR_PX * k / plot_w).ceil() as usize).max(1);
    let x_rotate = columns.iter().map(|c| c.pattern.chars().count()).max().unwrap_or(0) as f64 * CHAR_PX * k > slot * x_every as f64;
    for (i, c) in columns.iter().enumerate() {
        let (cx, cy) = (x(i), y(c.objective));
        if Some(i) == opt_col {
            svg.circle((cx, cy), 7.5 * k, "optimum");
        } else {
            svg.circle((cx, cy), 5.0 * k, "dot");
        }
        if labelled(i) {
            if rotate {
                let (lx, ly) = (cx + 4.0 * k, cy - 10.0 * k);
                svg.text(
                    (lx, ly),
                    &c.assignment,
                    "tick",
                    &format!("transform=\"rotate(-90 {} {})\"", num(lx, 1), num(ly, 1)),
                );
            } else {
                svg.text((cx, cy - 11.0 * k), &c.assignment, "tick", "text-anchor=\"middle\"");
            }
        }
        if i % x_every == 0 || Some(i) == opt_col {
            let (lx, ly) = (cx, top + plot_h + 18.0 * k);
            if x_rotate {
                svg.text(
                    (lx + 4.0 * k, ly - 6.0 * k),
                    &c.pattern,
                    "tick",
                    &format!("text-anchor=\"end\" transform=\"rotate(-45 {} {})\"", num(lx + 4.0 * k, 1), num(ly - 6.0 * k, 1)),
                );
            } else {
                svg.text((lx, ly), &c.pattern, "tick", "text-anchor=\"middle\"");
            }
        }
    }
    svg.text(
        (left + plot_w / 2.0, top + plot_h + 62.0 * k),
        "vehicle pattern (numbers of UAVs per target)",
        "lbl",
        "text-anchor=\"middle\"",
    );
    let (lx, ly) = (20.0 * k, top + plot_h / 2.0);
    svg.text(
        (lx, ly),
        "objective function f (Eq. 3)",
        "lbl",
        &format!("text-anchor=\"middle\" transform=\"rotate(-90 {} {})\"", num(lx, 1), num(ly, 1)),
    );
    let mut ny = top + plot_h + 84.0 * k;
    if let (Some(a), Some(i)) = (optimum, opt_col) {
        let s = format!(
            "optimum {} {}: f = {:.4} (\u{3b1} = {}, \u{3b2} = {})",
            columns[i].pattern, columns[i].assignment, a.objective, p.scenario.weights.alpha, p.scenario.weights.beta
        );
        svg.circle((left + 6.0 * k, ny - 4.0 * k), 5.0 * k, "optimum key-glyph");
        svg.text((left + 16.0 * k, ny), &s, "lbl", "");
        ny += 16.0 * k;
    }
    for line in &notes {
        svg.text((left, ny), line, "note", "");
        ny += 16.0 * k;
    }
    svg.finish()
}
