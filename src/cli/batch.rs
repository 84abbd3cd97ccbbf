//! `uavcoop batch`, `uavcoop batch-merge` and `uavcoop bench batch`: flags → [`BatchSpec`] →
//! [`Batch`] → files.

use super::{Failure, check_out_dir, load, print_written, write};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use uavcoop::batch::output::{self, Manifest, ShardOutput};
use uavcoop::batch::{Batch, BatchError, BatchSpec, Param, Policy, RunRecord, Shard, Sweep, SummaryRow, summarize};
use uavcoop::scenario::Scenario;

/// The flags of `uavcoop batch`.
#[derive(clap::Args, Debug)]
pub struct BatchArgs {
    /// Scenario file (TOML, or JSON by extension); default: the built-in paper mission. It needs
    /// an [attrition] table or a kappa sweep for runs to differ.
    scenario: Option<PathBuf>,
    /// Runs per parameter point and policy.
    #[arg(long)]
    runs: u64,
    /// Batch seed: every run's seed derives from it, the point, the policy and the run number.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Policies to compare, comma-separated: eq3, nearest, spread.
    #[arg(long, value_delimiter = ',', default_value = "eq3,nearest,spread")]
    policy: Vec<String>,
    /// A swept parameter, name=start:stop:step (inclusive) or name=value; name is alpha, beta or
    /// kappa. Repeat for a grid (the first varies slowest).
    #[arg(long)]
    sweep: Vec<String>,
    /// Run only the i-th of K disjoint slices of the runs (1-based), for a job array; join the
    /// slices with batch-merge.
    #[arg(long, value_name = "i/K")]
    shard: Option<String>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

/// The flags of `uavcoop batch-merge`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Output directory of the merged batch.
    #[arg(long)]
    out: PathBuf,
    /// The shards' output directories (every shard of the batch, any order).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
}

fn input(e: BatchError) -> Failure {
    if e.is_input() { Failure::Input(e.into()) } else { Failure::Internal(e.into()) }
}

/// The validated spec of the flags.
fn spec(args: &BatchArgs) -> Result<(BatchSpec, Option<Shard>), Failure> {
    let policies = args
        .policy
        .iter()
        .map(|p| p.trim().parse::<Policy>().map_err(|e| Failure::Input(anyhow::anyhow!("--policy: {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    let sweeps = args.sweep.iter().map(|w| w.parse::<Sweep>()).collect::<Result<Vec<_>, _>>().map_err(input)?;
    let shard = args.shard.as_deref().map(str::parse::<Shard>).transpose().map_err(input)?;
    Ok((BatchSpec { runs: args.runs, seed: args.seed, policies, sweeps }, shard))
}

/// A progress bar on stderr (runs, runs/s, ETA) when it is a terminal and not `--quiet`.
fn bar(len: u64, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template("{elapsed_precise} [{bar:36}] {pos}/{len} runs  {per_sec}  ETA {eta}")
        .expect("valid template")
        .progress_chars("=> ");
    b.set_style(style);
    b
}

/// `uavcoop batch`.
pub fn run(args: &BatchArgs, quiet: bool) -> Result<(), Failure> {
    let (spec, shard) = spec(args)?;
    check_out_dir(&args.out)?;
    let s = load(args.scenario.as_deref(), quiet)?;
    let clock = Instant::now();
    let batch = Batch::new(&s, spec).map_err(input)?;
    let prepared = clock.elapsed().as_secs_f64();
    let range = shard.map_or(0..batch.len(), |sh| sh.range(batch.len()));
    let n = range.end - range.start;
    let pb = bar(n, quiet);
    let clock = Instant::now();
    let records = batch.run_range_with(range, &|| pb.inc(1)).map_err(input)?;
    pb.finish_and_clear();
    let secs = clock.elapsed().as_secs_f64();
    let manifest = Manifest::new(&s.name, &batch, shard);
    let files = output::files(&manifest, batch.spec(), &records);
    write(&args.out, &files)?;
    if !quiet {
        if shard.is_none() {
            print!("{}", table(&s, batch.spec(), &summarize(&records)));
        }
        println!(
            "{n} runs in {secs:.2} s ({:.0} runs/s, {} threads) after {prepared:.2} s preparing {} parameter points",
            n as f64 / secs.max(1e-9),
            rayon::current_num_threads(),
            batch.points().len()
        );
        print_written(&args.out, &files);
    }
    Ok(())
}

/// The summary as an aligned table for the terminal.
pub fn table(s: &Scenario, spec: &BatchSpec, rows: &[SummaryRow]) -> String {
    let mut out = format!("{}: {} runs per point and policy, seed {}\n", s.name, spec.runs, spec.seed);
    let params: Vec<Param> = spec.sweeps.iter().map(|w| w.param).collect();
    for p in &params {
        out.push_str(&format!("{:>10} ", p.as_str()));
    }
    out.push_str("policy   P(success)  95 % Wilson       targets  lost   end (s)\n");
    for r in rows {
        for (_, v) in &r.params {
            out.push_str(&format!("{v:>10} "));
        }
        out.push_str(&format!(
            "{:<8} {:>10.3}  [{:.3}, {:.3}]  {:>7.2} {:>5.2} {:>9.1}\n",
            r.policy.as_str(),
            r.success,
            r.success_lo,
            r.success_hi,
            r.mean_targets_destroyed,
            r.mean_uavs_lost,
            r.mean_end_time
        ));
    }
    out
}

fn read(dir: &Path, name: &str) -> Result<String, Failure> {
    let p = dir.join(name);
    std::fs::read_to_string(&p).map_err(|e| Failure::Input(anyhow::anyhow!("{}: cannot read: {e}", p.display())))
}

/// `uavcoop batch-merge`.
pub fn merge(args: &MergeArgs, quiet: bool) -> Result<(), Failure> {
    check_out_dir(&args.out)?;
    let mut shards = Vec::with_capacity(args.shards.len());
    for dir in &args.shards {
        let text = read(dir, "batch.json")?;
        let manifest: Manifest = serde_json::from_str(&text)
            .map_err(|e| Failure::Input(anyhow::anyhow!("{}: not a batch.json: {e}", dir.join("batch.json").display())))?;
        let params = manifest
            .sweeps
            .iter()
            .map(|w| w.parse::<Sweep>().map(|w| w.param))
            .collect::<Result<Vec<_>, _>>()
            .map_err(input)?;
        let file = dir.join("runs.csv");
        let records: Vec<RunRecord> =
            output::parse_runs_csv(&file.display().to_string(), &read(dir, "runs.csv")?, &params).map_err(input)?;
        shards.push(ShardOutput { manifest, records });
    }
    let (manifest, spec, records) = output::merge(shards).map_err(input)?;
    let files = output::files(&manifest, &spec, &records);
    write(&args.out, &files)?;
    if !quiet {
        println!("merged {} shards: {} runs", args.shards.len(), records.len());
        print_written(&args.out, &files);
    }
    Ok(())
}

/// `uavcoop bench batch`: runs per second of the paper mission and of a generated mission.
pub fn bench(runs: u64, threats: usize, uavs: usize, kappa_paper: f64, kappa_generated: f64) -> anyhow::Result<()> {
    let paper = load(None, true).map_err(|_| anyhow::anyhow!("the built-in paper mission loads"))?;
    let generated = super::bench::scenario(threats, uavs, 10, 1)?;
    for (name, s, runs, kappa) in [
        ("paper mission".to_owned(), paper, runs, kappa_paper),
        (format!("generated: {threats} threats, {uavs} UAVs, 10 targets"), generated, (runs / 50).max(20), kappa_generated),
    ] {
        let spec = BatchSpec { runs, seed: 1, policies: vec![Policy::Eq3], sweeps: vec![format!("kappa={kappa}").parse()?] };
        let clock = Instant::now();
        let batch = Batch::new(&s, spec)?;
        let prepared = clock.elapsed().as_secs_f64();
        let cpu0 = uavcoop::sim::bench::process_cpu_seconds().unwrap_or(0.0);
        let clock = Instant::now();
        let records = batch.run_range(0..batch.len())?;
        let secs = clock.elapsed().as_secs_f64();
        let cpu = uavcoop::sim::bench::process_cpu_seconds().unwrap_or(0.0) - cpu0;
        let rows = summarize(&records);
        let lost = rows.first().map_or(0.0, |r| r.mean_uavs_lost);
        let success = rows.first().map_or(0.0, |r| r.success);
        let n = records.len() as f64;
        println!(
            "{name}: {} runs in {secs:.2} s = {:.1} runs/s ({} threads; {:.0} ms of CPU per run); preparing (t = 0 plan + \
             baseline mission) {prepared:.2} s; kappa = {kappa}: mean UAVs lost {lost:.2} of {}, P(success) {success:.3}",
            records.len(),
            n / secs.max(1e-9),
            rayon::current_num_threads(),
            1e3 * cpu / n.max(1.0),
            s.uavs.len(),
        );
    }
    Ok(())
}
