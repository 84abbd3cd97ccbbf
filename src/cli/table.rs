//! Plain-text tables for the terminal.

use uavcoop::assignment::{Assignment, PatternBest};
use uavcoop::scenario::Scenario;

/// An assignment as the paper writes it: 1-based target numbers (scenario order) per UAV, `-`
/// for a UAV left unassigned, e.g. `[2 2 2 2 1 1]`. `columns` maps assignment columns to
/// scenario target indices.
pub fn bracket(_s: &Scenario, columns: &[usize], targets: &[Option<usize>]) -> String {
    let parts: Vec<String> =
        targets.iter().map(|t| t.map_or_else(|| "-".to_string(), |c| (columns[c] + 1).to_string())).collect();
    format!("[{}]", parts.join(" "))
}

/// The Fig. 9 table: every vehicle pattern, its best assignment and objective, the optimum marked.
pub fn patterns(s: &Scenario, rows: &[PatternBest], best: &Assignment) -> String {
    let columns: Vec<usize> = (0..s.targets.len()).collect();
    let mut out = String::new();
    out.push_str(&format!("{:<18} {:<width$} {:>12}\n", "pattern", "assignment", "objective", width = 3 + 2 * s.uavs.len()));
    for r in rows {
        let pattern = format!("({})", r.pattern.iter().map(usize::to_string).collect::<Vec<_>>().join(","));
        let mark = if r.targets == best.targets { "  <- optimum" } else { "" };
        out.push_str(&format!(
            "{:<18} {:<width$} {:>12.6}{mark}\n",
            pattern,
            bracket(s, &columns, &r.targets),
            r.objective,
            width = 3 + 2 * s.uavs.len()
        ));
    }
    out.push_str(&format!("optimum {} objective {:.6}\n", bracket(s, &columns, &best.targets), best.objective));
    out
}
