//! Plain-text tables for the terminal.

use uavcoop::assignment::{Assignment, MissingPatterns, PatternBest, table_order};
use uavcoop::scenario::Scenario;

/// An assignment as the paper writes it: 1-based target numbers (scenario order) per UAV, `-`
/// for a UAV left unassigned, e.g. `[2 2 2 2 1 1]`. `columns` maps assignment columns to
/// scenario target indices.
pub fn bracket(_s: &Scenario, columns: &[usize], targets: &[Option<usize>]) -> String {
    let parts: Vec<String> =
        targets.iter().map(|t| t.map_or_else(|| "-".to_string(), |c| (columns[c] + 1).to_string())).collect();
    format!("[{}]", parts.join(" "))
}

/// The Fig. 9 table: every vehicle pattern, its best assignment and objective, the optimum
/// marked; rows a time budget left out say "not computed", and a last line counts them.
pub fn patterns(s: &Scenario, rows: &[PatternBest], missing: Option<&MissingPatterns>, best: &Assignment) -> String {
    let columns: Vec<usize> = (0..s.targets.len()).collect();
    let width = 3 + 2 * s.uavs.len();
    let mut lines: Vec<(Vec<usize>, String)> = Vec::with_capacity(rows.len());
    for r in rows {
        let mark = if r.targets == best.targets { "  <- optimum" } else { "" };
        let text = format!("{:<width$} {:>12.6}{mark}", bracket(s, &columns, &r.targets), r.objective);
        lines.push((r.pattern.clone(), text));
    }
    if let Some(m) = missing {
        for pat in &m.not_computed {
            lines.push((pat.clone(), format!("{:<width$} {:>12}", "not computed", "-")));
        }
        lines.sort_by(|a, b| table_order(&a.0, &b.0));
    }
    let mut out = String::new();
    out.push_str(&format!("{:<18} {:<width$} {:>12}\n", "pattern", "assignment", "objective"));
    for (pat, text) in &lines {
        let pattern = format!("({})", pat.iter().map(usize::to_string).collect::<Vec<_>>().join(","));
        out.push_str(&format!("{pattern:<18} {text}\n"));
    }
    if let Some(m) = missing {
        let unlisted = m.count.saturating_sub(m.not_computed.len() as u128);
        let more = if unlisted > 0 { format!(" ({unlisted} of them not listed)") } else { String::new() };
        out.push_str(&format!("{} of the vehicle patterns not computed: {}{more}\n", m.count, m.reason));
    }
    out.push_str(&format!("optimum {} objective {:.6}\n", bracket(s, &columns, &best.targets), best.objective));
    out
}
