//! Per (point, policy) statistics of a batch's runs: `summary.csv`.

use super::{Param, Policy, RunRecord};
use serde::Serialize;

/// The 97.5 % quantile of the standard normal distribution: the `z` of a two-sided 95 % interval.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// The Wilson score interval of `successes` out of `n` trials at normal quantile `z`
/// (Wilson 1927): centre `(p̂ + z²/2n) / (1 + z²/n)`, half-width
/// `z √(p̂(1 − p̂)/n + z²/4n²) / (1 + z²/n)`, clamped to [0, 1]. `(0, 1)` for `n = 0`.
pub fn wilson_interval(successes: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (successes as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    // At k = 0 and k = n the ends are exactly 0 and 1 (rounding would leave 1 − 1 ulp).
    let lo = if successes == 0 { 0.0 } else { (centre - half).max(0.0) };
    let hi = if successes as f64 == n { 1.0 } else { (centre + half).min(1.0) };
    (lo, hi)
}

/// One row of `summary.csv`: the runs of one parameter point and policy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SummaryRow {
    /// Parameter point index.
    pub point: u64,
    /// Policy.
    pub policy: Policy,
    /// The swept values at the point.
    #[serde(skip)]
    pub params: Vec<(Param, f64)>,
    /// Runs.
    pub runs: u64,
    /// Runs in which every target was destroyed.
    pub successes: u64,
    /// `successes / runs`.
    pub success: f64,
    /// Lower end of the 95 % Wilson interval of the success probability.
    pub success_lo: f64,
    /// Upper end of it.
    pub success_hi: f64,
    /// Mean number of targets destroyed.
    pub mean_targets_destroyed: f64,
    /// Mean number of UAVs lost.
    pub mean_uavs_lost: f64,
    /// Mean mission end time (s).
    pub mean_end_time: f64,
}

/// Group `records` by (point, policy), in the order the groups first appear (run-index order
/// when the records are, as [`super::Batch::run_range`] returns them), and summarise each. Sums
/// run in record order, so the same records give the same bits.
pub fn summarize(records: &[RunRecord]) -> Vec<SummaryRow> {
    struct Acc {
        row: SummaryRow,
        destroyed: f64,
        lost: f64,
        end: f64,
    }
    let mut groups: Vec<Acc> = Vec::new();
    let mut last: Option<usize> = None;
    for r in records {
        let same = |a: &Acc| a.row.point == r.point && a.row.policy == r.policy;
        let g = match last.filter(|&g| same(&groups[g])).or_else(|| groups.iter().position(same)) {
            Some(g) => g,
            None => {
                groups.push(Acc {
                    row: SummaryRow {
                        point: r.point,
                        policy: r.policy,
                        params: r.params.clone(),
                        runs: 0,
                        successes: 0,
                        success: 0.0,
                        success_lo: 0.0,
                        success_hi: 0.0,
                        mean_targets_destroyed: 0.0,
                        mean_uavs_lost: 0.0,
                        mean_end_time: 0.0,
                    },
                    destroyed: 0.0,
                    lost: 0.0,
                    end: 0.0,
                });
                groups.len() - 1
            }
        };
        last = Some(g);
        let a = &mut groups[g];
        a.row.runs += 1;
        a.row.successes += u64::from(r.success);
        a.destroyed += f64::from(r.targets_destroyed);
        a.lost += f64::from(r.uavs_lost);
        a.end += r.end_time;
    }
    groups
        .into_iter()
        .map(|a| {
            let mut row = a.row;
            let n = row.runs as f64;
            row.success = row.successes as f64 / n;
            (row.success_lo, row.success_hi) = wilson_interval(row.successes, row.runs, Z_95);
            row.mean_targets_destroyed = a.destroyed / n;
            row.mean_uavs_lost = a.lost / n;
            row.mean_end_time = a.end / n;
            row
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_reference_values() {
        // Reference values (Newcombe 1998, Table I): 81/263 → 0.2553–0.3662; 15/148 → 0.0624–0.1605.
        let (lo, hi) = wilson_interval(81, 263, Z_95);
        assert!((lo - 0.2553).abs() < 1e-4 && (hi - 0.3662).abs() < 1e-4, "{lo} {hi}");
        let (lo, hi) = wilson_interval(15, 148, Z_95);
        assert!((lo - 0.0624).abs() < 1e-4 && (hi - 0.1605).abs() < 1e-4, "{lo} {hi}");
        let (lo, hi) = wilson_interval(0, 10, Z_95);
        assert!(lo == 0.0 && (hi - 0.2775).abs() < 1e-4);
        let (lo, hi) = wilson_interval(10, 10, Z_95);
        assert!((lo - 0.7225).abs() < 1e-4 && hi == 1.0);
    }
}
