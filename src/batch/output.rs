//! The files of a batch: `runs.csv`, `summary.csv`, `batch.json` and the plots, as bytes; and
//! reading shard outputs back to merge them (`uavcoop batch-merge`).
//!
//! Numbers are written with Rust's shortest round-trip form (`{:?}`), so reading a file back
//! gives the same bits, and a merge of shards writes the same bytes as one run.

use super::plot;
use super::{Batch, BatchError, BatchSpec, Param, Policy, RunRecord, Shard, SummaryRow, summarize};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// `runs.csv`: a header, then one row per record, in the order given.
pub fn runs_csv(params: &[Param], records: &[RunRecord]) -> Vec<u8> {
    let mut s = String::with_capacity(64 + 96 * records.len());
    s.push_str("point,policy,run,seed,");
    for p in params {
        let _ = write!(s, "{},", p.as_str());
    }
    s.push_str("targets_destroyed,success,end_time,uavs_lost,exposure_total\n");
    for r in records {
        let _ = write!(s, "{},{},{},{},", r.point, r.policy, r.run, r.seed);
        for (_, v) in &r.params {
            let _ = write!(s, "{v:?},");
        }
        let _ = writeln!(
            s,
            "{},{},{:?},{},{:?}",
            r.targets_destroyed,
            u8::from(r.success),
            r.end_time,
            r.uavs_lost,
            r.exposure_total
        );
    }
    s.into_bytes()
}

/// `summary.csv`: per point and policy, runs, successes, the success probability with its 95 %
/// Wilson interval, mean targets destroyed, mean losses, mean end time.
pub fn summary_csv(params: &[Param], rows: &[SummaryRow]) -> Vec<u8> {
    let mut s = String::new();
    s.push_str("point,policy,");
    for p in params {
        let _ = write!(s, "{},", p.as_str());
    }
    s.push_str("runs,successes,success,success_lo,success_hi,mean_targets_destroyed,mean_uavs_lost,mean_end_time\n");
    for r in rows {
        let _ = write!(s, "{},{},", r.point, r.policy);
        for (_, v) in &r.params {
            let _ = write!(s, "{v:?},");
        }
        let _ = writeln!(
            s,
            "{},{},{:?},{:?},{:?},{:?},{:?},{:?}",
            r.runs, r.successes, r.success, r.success_lo, r.success_hi, r.mean_targets_destroyed, r.mean_uavs_lost, r.mean_end_time
        );
    }
    s.into_bytes()
}

/// `batch.json`: what was run, so that shards can be checked and merged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The scenario's name.
    pub scenario: String,
    /// Runs per point and policy.
    pub runs: u64,
    /// The batch seed.
    pub seed: u64,
    /// Policy names, in order.
    pub policies: Vec<String>,
    /// The sweep strings, in order.
    pub sweeps: Vec<String>,
    /// Total runs of the whole batch.
    pub total_runs: u64,
    /// `[i, K]` for a shard's output, absent for a whole batch (or a merge).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shard: Option<[u64; 2]>,
}

impl Manifest {
    /// The manifest of `batch` (of `shard`, if given).
    pub fn new(scenario: &str, batch: &Batch, shard: Option<Shard>) -> Manifest {
        let spec = batch.spec();
        Manifest {
            scenario: scenario.to_owned(),
            runs: spec.runs,
            seed: spec.seed,
            policies: spec.policies.iter().map(|p| p.as_str().to_owned()).collect(),
            sweeps: spec.sweeps.iter().map(|w| w.text.clone()).collect(),
            total_runs: batch.len(),
            shard: shard.map(|s| [s.index, s.count]),
        }
    }

    fn spec(&self) -> Result<BatchSpec, BatchError> {
        let policies = self.policies.iter().map(|p| p.parse().map_err(BatchError::Spec)).collect::<Result<_, _>>()?;
        let sweeps = self.sweeps.iter().map(|w| w.parse()).collect::<Result<_, _>>()?;
        Ok(BatchSpec { runs: self.runs, seed: self.seed, policies, sweeps })
    }

    fn to_bytes(&self) -> Vec<u8> {
        let mut v = serde_json::to_vec_pretty(self).unwrap_or_default();
        v.push(b'\n');
        v
    }
}

/// The files of a batch's records: `(name, bytes)`. For a shard, `batch.json` and `runs.csv`
/// (its slice); otherwise also `summary.csv` and the plots.
pub fn files(manifest: &Manifest, spec: &BatchSpec, records: &[RunRecord]) -> Vec<(String, Vec<u8>)> {
    let params: Vec<Param> = spec.sweeps.iter().map(|w| w.param).collect();
    let mut out = vec![("batch.json".to_owned(), manifest.to_bytes()), ("runs.csv".to_owned(), runs_csv(&params, records))];
    if manifest.shard.is_none() {
        let rows = summarize(records);
        out.push(("summary.csv".to_owned(), summary_csv(&params, &rows)));
        out.extend(plot::plots(&manifest.scenario, spec, &rows));
    }
    out
}

/// One shard's output read back: its manifest and records.
pub struct ShardOutput {
    /// Its `batch.json`.
    pub manifest: Manifest,
    /// Its `runs.csv` rows.
    pub records: Vec<RunRecord>,
}

/// Read `runs.csv` of a batch with sweeps `params` (the header must match), naming `file` and
/// the line in refusals.
pub fn parse_runs_csv(file: &str, text: &str, params: &[Param]) -> Result<Vec<RunRecord>, BatchError> {
    let bad = |line: usize, why: String| BatchError::Spec(format!("{file}:{line}: {why}"));
    let mut lines = text.lines();
    let header = String::from_utf8(runs_csv(params, &[])).unwrap_or_default();
    if lines.next() != Some(header.trim_end()) {
        return Err(bad(1, format!("header is not {:?} (a runs.csv of another batch?)", header.trim_end())));
    }
    let mut out = Vec::new();
    for (n, line) in lines.enumerate() {
        let line_no = n + 2;
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 9 + params.len() {
            return Err(bad(line_no, format!("{} fields, expected {}", f.len(), 9 + params.len())));
        }
        let int = |k: usize| f[k].parse::<u64>().map_err(|_| bad(line_no, format!("field {} = {:?} is not a whole number", k + 1, f[k])));
        let num = |k: usize| f[k].parse::<f64>().map_err(|_| bad(line_no, format!("field {} = {:?} is not a number", k + 1, f[k])));
        let policy: Policy = f[1].parse().map_err(|e| bad(line_no, e))?;
        let np = params.len();
        let params = params.iter().enumerate().map(|(k, &p)| Ok((p, num(4 + k)?))).collect::<Result<Vec<_>, BatchError>>()?;
        let success = match f[5 + np] {
            "1" => true,
            "0" => false,
            x => return Err(bad(line_no, format!("success = {x:?}, expected 0 or 1"))),
        };
        out.push(RunRecord {
            point: int(0)?,
            policy,
            run: int(2)?,
            seed: int(3)?,
            params,
            targets_destroyed: int(4 + np)? as u32,
            success,
            end_time: num(6 + np)?,
            uavs_lost: int(7 + np)? as u32,
            exposure_total: num(8 + np)?,
        });
    }
    Ok(out)
}

/// Merge shard outputs into the files one run of the whole batch writes (same bytes). Refuses
/// shards of different batches, missing or repeated shards, and records that do not fill the
/// batch's runs exactly.
pub fn merge(shards: Vec<ShardOutput>) -> Result<(Manifest, BatchSpec, Vec<RunRecord>), BatchError> {
    let first = shards.first().ok_or_else(|| BatchError::Spec("give at least one shard directory".into()))?;
    let whole = Manifest { shard: None, ..first.manifest.clone() };
    let k = first.manifest.shard.map_or(1, |s| s[1]);
    let mut seen = vec![false; k as usize];
    for s in &shards {
        if (Manifest { shard: None, ..s.manifest.clone() }) != whole {
            return Err(BatchError::Spec("the shards are of different batches (their batch.json differ beyond `shard`)".into()));
        }
        let [i, kk] = s.manifest.shard.unwrap_or([1, 1]);
        if kk != k || i == 0 || i > k {
            return Err(BatchError::Spec(format!("shard {i}/{kk} does not belong to a batch of {k} shards")));
        }
        if std::mem::replace(&mut seen[i as usize - 1], true) {
            return Err(BatchError::Spec(format!("shard {i}/{k} given twice")));
        }
    }
    if let Some(i) = seen.iter().position(|s| !s) {
        return Err(BatchError::Spec(format!("shard {}/{k} is missing", i + 1)));
    }
    let spec = whole.spec()?;
    let p = spec.policies.len() as u64;
    let index = |r: &RunRecord| -> Option<u64> {
        let k = spec.policies.iter().position(|&x| x == r.policy)? as u64;
        Some((r.point * p + k) * spec.runs + r.run)
    };
    let mut keyed: Vec<(u64, RunRecord)> = Vec::with_capacity(whole.total_runs.min(1 << 24) as usize);
    for s in shards {
        for r in s.records {
            let i = index(&r).filter(|&i| i < whole.total_runs && r.run < spec.runs).ok_or_else(|| {
                BatchError::Spec(format!("run {} of point {} policy {} is outside the batch", r.run, r.point, r.policy))
            })?;
            keyed.push((i, r));
        }
    }
    keyed.sort_by_key(|(i, _)| *i);
    for (n, (i, _)) in keyed.iter().enumerate() {
        if *i != n as u64 {
            return Err(BatchError::Spec(format!("run index {} is {}", n, if *i > n as u64 { "missing" } else { "repeated" })));
        }
    }
    if keyed.len() as u64 != whole.total_runs {
        return Err(BatchError::Spec(format!("{} runs in the shards, the batch has {}", keyed.len(), whole.total_runs)));
    }
    Ok((whole, spec, keyed.into_iter().map(|(_, r)| r).collect()))
}
