//! Command-line interface: raw flags → validated settings → library calls → files.

mod batch;
mod bench;
mod bench_output;
mod quality;
#[cfg(feature = "serve")]
mod serve;
mod ground;
mod progress;
mod table;

use anyhow::Context;
use clap::{Parser, Subcommand};
use progress::Progress;
use std::path::{Path, PathBuf};
use uavcoop::assignment::{self, Solver};
use uavcoop::decide::{Agent, MissionPlan, PlanOptions, Targeting, plan_mission_with};
use uavcoop::export::svg::{self, FigureOptions};
use uavcoop::export::ground::ExportFormat;
use uavcoop::export::{self, json};
use uavcoop::sim::{DEFAULT_MAX_RECORD_THREATS, DEFAULT_MAX_SAMPLES, SimOptions, SimProgress, SimResult, simulate_planned_with_progress, simulate_with_progress};
use uavcoop::scenario::{self, Format, Scenario, ScenarioError};

#[derive(Parser, Debug)]
#[command(name = "uavcoop", version, about = "Cooperative UAV mission planner (Zhu, Sun & Zhou, JGCD 2005)")]
struct Cli {
    /// Print nothing but errors.
    #[arg(long, short, global = true)]
    quiet: bool,
    /// Draw the threat-cost heat map under the map figures.
    #[arg(long, global = true)]
    heat_map: bool,
    /// Sync every output to the disk before renaming it into place (fsync), so that a power cut
    /// just after the run cannot leave a file without its bytes. Without it outputs are still
    /// atomic: whole or absent, never partial.
    #[arg(long, global = true)]
    sync: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The paper's whole pipeline: plan + simulation, every output and figure, in DIR.
    Mission {
        /// Scenario file (TOML, or JSON by extension); default: the built-in paper mission.
        scenario: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Assignment solver.
        #[arg(long, default_value = "exact")]
        solver: SolverArg,
        #[command(flatten)]
        budget: BudgetFlag,
        #[command(flatten)]
        export_flags: ExportFlags,
        /// Most track samples the simulation may record (all UAVs together); a run that would
        /// pass it is refused (exit 2).
        #[arg(long, default_value_t = DEFAULT_MAX_SAMPLES)]
        max_samples: u64,
        /// Most threats the decision records of sim.json may list (each replan lists every
        /// threat then known); a run that would pass it is refused (exit 2).
        #[arg(long, default_value_t = DEFAULT_MAX_RECORD_THREATS)]
        max_record_threats: u64,
    },
    /// Plan the t = 0 decision → DIR/plan.json and the figures of the plan.
    Plan {
        /// Scenario file (TOML, or JSON by extension); default: the built-in paper mission.
        scenario: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Assignment solver.
        #[arg(long, default_value = "exact")]
        solver: SolverArg,
        #[command(flatten)]
        budget: BudgetFlag,
        #[command(flatten)]
        export_flags: ExportFlags,
    },
    /// The objective of every vehicle pattern (paper Fig. 9) as a table on stdout.
    Assign {
        /// Scenario file; default: the built-in paper mission.
        scenario: Option<PathBuf>,
        /// Assignment solver: exact, or brute (enumerates all M^N assignments; refused when large).
        #[arg(long, default_value = "exact")]
        solver: SolverArg,
        #[command(flatten)]
        budget: BudgetFlag,
    },
    /// Fly the mission: pop-up threats, replans, strikes, reassignments → sim.json, tracks.csv.
    Simulate {
        /// Scenario file; default: the built-in paper mission.
        scenario: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Assignment solver.
        #[arg(long, default_value = "exact")]
        solver: SolverArg,
        /// Most track samples the simulation may record (all UAVs together); a run that would
        /// pass it is refused (exit 2).
        #[arg(long, default_value_t = DEFAULT_MAX_SAMPLES)]
        max_samples: u64,
        /// Most threats the decision records of sim.json may list (each replan lists every
        /// threat then known); a run that would pass it is refused (exit 2).
        #[arg(long, default_value_t = DEFAULT_MAX_RECORD_THREATS)]
        max_record_threats: u64,
    },
    /// Write a random scenario (FORMATS.md structure, TOML; JSON when --out ends in .json).
    Generate {
        /// Number of UAVs.
        #[arg(long, default_value_t = 6)]
        uavs: usize,
        /// Number of targets.
        #[arg(long, default_value_t = 4)]
        targets: usize,
        /// Number of known threats.
        #[arg(long, default_value_t = 40)]
        threats: usize,
        /// Number of pop-up threats.
        #[arg(long, default_value_t = 0)]
        popups: usize,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Region width and height (m).
        #[arg(long, num_args = 2, value_names = ["W", "H"], default_values_t = [8000.0, 6000.0])]
        size: Vec<f64>,
        /// Output file; default: standard output.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Ground-station files of a plan.json or sim.json: GeoJSON, QGroundControl .plan, WPL 110.
    Export {
        /// The plan.json or sim.json to export.
        result: PathBuf,
        /// Formats: geojson, qgc, wpl (comma-separated).
        #[arg(long, required = true, value_delimiter = ',', value_parser = ground::parse_format, value_name = "FORMATS")]
        format: Vec<ExportFormat>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        #[command(flatten)]
        geo: ground::GeoFlags,
    },
    /// Many seeded missions with attrition: policies compared over swept parameters →
    /// runs.csv, summary.csv (95 % Wilson intervals), plots.
    Batch(batch::BatchArgs),
    /// Join the outputs of `batch --shard i/K` runs into the files one run writes.
    BatchMerge(batch::MergeArgs),
    /// The mission workbench in the browser: map, timeline, pop-up threats by click (README "Workbench").
    #[cfg(feature = "serve")]
    Serve {
        /// Scenario file; default: the built-in paper mission.
        scenario: Option<PathBuf>,
        /// TCP port (0: a free one); the URL is printed on stdout.
        #[arg(long, default_value_t = 8080)]
        port: u16,
        /// Address to listen on (a non-loopback one prints a warning: the workbench has no authentication).
        #[arg(long, default_value = "127.0.0.1")]
        bind: std::net::IpAddr,
    },
    /// Print benchmark figures (use a release build).
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
}

#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// The planning core on a generated scenario: per-stage times and peak memory.
    Plan {
        #[arg(long, default_value_t = 100_000)]
        threats: usize,
        #[arg(long, default_value_t = 100)]
        uavs: usize,
        #[arg(long, default_value_t = 10)]
        targets: usize,
        #[arg(long, default_value_t = 5)]
        runs: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Trajectory constructions: rate, shares, length ratio to Dubins (default: the paper
    /// mission; --threats N: a generated scenario with 100 UAVs and 10 targets).
    Trajectory {
        #[arg(long)]
        threats: Option<usize>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Trajectory quality of both modes (corridor, paper) on the paper mission and generated
    /// scenarios: ratio to the pulled polyline, loops, length outside the region.
    Quality {
        /// Generated scenarios besides the paper mission.
        #[arg(long, default_value_t = 21)]
        scenarios: usize,
        /// UAVs per generated scenario.
        #[arg(long, default_value_t = 10)]
        uavs: usize,
    },
    /// One pop-up event with every UAV in flight: incremental replanning against planning the
    /// same state from scratch. --sweep: the growth with threats and UAVs.
    Sim {
        #[arg(long, default_value_t = 100_000)]
        threats: usize,
        #[arg(long, default_value_t = 100)]
        uavs: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        sweep: bool,
    },
    /// Planning a generated mission (with an origin) against exporting its plan in all three
    /// ground-station formats.
    Export {
        #[arg(long, default_value_t = 10_000)]
        threats: usize,
        #[arg(long, default_value_t = 50)]
        uavs: usize,
        #[arg(long, default_value_t = 10)]
        targets: usize,
        #[arg(long, default_value_t = 3)]
        runs: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// The whole `plan` command on a generated mission: planning against rendering and
    /// writing plan.json and the figures (pattern table off).
    Output {
        #[arg(long, default_value_t = 20_000)]
        threats: usize,
        #[arg(long, default_value_t = 50)]
        uavs: usize,
        #[arg(long, default_value_t = 10)]
        targets: usize,
        /// Runs of each measurement (medians; the processes' wall times vary by tens of ms).
        #[arg(long, default_value_t = 9)]
        runs: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Exact assignment against brute force on real plans' costs, and the pattern table.
    Assign {
        #[arg(long, default_value_t = 1000)]
        threats: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Time budget of each pattern table (s).
        #[arg(long, value_name = "SECONDS", default_value_t = assignment::PATTERN_BUDGET_S, value_parser = parse_budget)]
        pattern_budget: f64,
    },
    /// Batch runs per second (paper mission; a generated mission) with attrition.
    Batch {
        /// Runs of the paper mission (the generated mission gets a fiftieth, at least 20).
        #[arg(long, default_value_t = 5000)]
        runs: u64,
        #[arg(long, default_value_t = 10_000)]
        threats: usize,
        #[arg(long, default_value_t = 50)]
        uavs: usize,
        /// Hazard per unit of exposure of the paper mission (the README's value).
        #[arg(long, default_value_t = 3e5)]
        kappa: f64,
        /// Hazard per unit of exposure of the generated mission. The paper's value loses every
        /// UAV there (a flight through its dense field collects about 2.6e-5 of exposure,
        /// survived with probability exp(−3e5 · 2.6e-5) ≈ 0.04 %); 1e4 loses about a quarter,
        /// as the paper's value does on its own mission (1.2 of 6).
        #[arg(long, default_value_t = 1e4)]
        kappa_generated: f64,
    },
}

/// `--pattern-budget`, shared by `mission`, `plan` and `assign`.
#[derive(clap::Args, Debug, Clone, Copy)]
struct BudgetFlag {
        /// Time budget of the vehicle-pattern table (s; `inf`: none). Rows not computed in time
        /// are listed as such; the optimum is never subject to it.
        #[arg(long, value_name = "SECONDS", default_value_t = assignment::PATTERN_BUDGET_S, value_parser = parse_budget)]
        pattern_budget: f64,
}

/// `--export` and its geographic options, shared by `mission` and `plan`.
#[derive(clap::Args, Debug, Clone)]
struct ExportFlags {
        /// Also write ground-station files: geojson, qgc, wpl (comma-separated).
        #[arg(long, value_delimiter = ',', value_parser = ground::parse_format, value_name = "FORMATS")]
        export: Vec<ExportFormat>,
        #[command(flatten)]
        geo: ground::GeoFlags,
}

/// The `--solver` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum SolverArg {
    /// The exact fast solver (branch and bound with min-cost flows).
    Exact,
    /// Plain enumeration of all M^N assignments (the reference).
    Brute,
}

impl From<SolverArg> for Solver {
    fn from(s: SolverArg) -> Self {
        match s {
            SolverArg::Exact => Solver::Exact,
            SolverArg::Brute => Solver::Brute,
        }
    }
}

/// A failure, classified for the exit code.
enum Failure {
    /// Bad input (exit 2).
    Input(anyhow::Error),
    /// Anything else (exit 1).
    Internal(anyhow::Error),
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Internal(e)
    }
}

/// Run the command line; returns the exit code.
pub fn main() -> i32 {
    let cli = Cli::parse();
    export::sync_outputs(cli.sync);
    if !matches!(cli.command, Command::Serve { .. }) {
        die_on_broken_pipe();
    }
    match run(&cli) {
        Ok(()) => 0,
        Err(Failure::Input(e)) => {
            eprintln!("error: {}", format!("{e:#}").trim_end());
            2
        }
        Err(Failure::Internal(e)) => {
            eprintln!("internal error: {}", format!("{e:#}").trim_end());
            1
        }
    }
}

/// Let a closed standard output end the process as it ends other command-line tools
/// (`uavcoop bench … | head`): by `SIGPIPE`, which Rust programs ignore by default, so that
/// `println!` would panic instead. Not for `serve`, whose sockets report broken connections
/// as errors to their handlers.
fn die_on_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: restores the default disposition of one signal before any thread is started;
    // no handler runs Rust code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// A decision's failure: a refusal of the input (exit 2) or an internal error (exit 1).
fn decide_failure(e: uavcoop::decide::DecideError) -> Failure {
    if e.is_input() { Failure::Input(e.into()) } else { Failure::Internal(e.into()) }
}

/// A simulation's failure, as [`decide_failure`].
fn sim_failure(e: uavcoop::sim::SimError) -> Failure {
    match e {
        uavcoop::sim::SimError::Decide(d) => decide_failure(d),
        e => Failure::Input(e.into()),
    }
}

/// Warnings on stderr (unless `--quiet`): what a user must know about the routes.
fn warn(quiet: bool, notes: Vec<String>) {
    if !quiet {
        for n in notes {
            eprintln!("warning: {n}");
        }
    }
}

/// Leaves `value` to the end of the process instead of freeing it: the command is done and its
/// files are in place, and freeing a large plan or simulation (millions of allocations at 100k
/// threats) only delays the exit.
fn leave<T>(value: T) {
    std::mem::forget(value);
}

/// `--pattern-budget`: seconds, `>= 0` (`inf` for none).
fn parse_budget(v: &str) -> Result<f64, String> {
    match v.parse::<f64>() {
        Ok(x) if x >= 0.0 => Ok(x),
        _ => Err(format!("--pattern-budget must be a number of seconds >= 0 (or inf), got {v:?}")),
    }
}

/// The library's plan options from the command line's.
fn plan_options(solver: Solver, pattern_budget: f64) -> PlanOptions {
    PlanOptions { solver, patterns: assignment::TableOptions::with_budget_s(pattern_budget) }
}

fn run(cli: &Cli) -> Result<(), Failure> {
    let progress = Progress::new(cli.quiet);
    let figures = FigureOptions { heat_map: cli.heat_map, ..FigureOptions::default() };
    match &cli.command {
        Command::Mission { scenario, out, solver, budget, export_flags, max_samples, max_record_threats } => {
            check_out_dir(out)?;
            let s = load(scenario.as_deref(), cli.quiet)?;
            let solver = Solver::from(*solver);
            progress.stage("planning");
            let opts = plan_options(solver, budget.pattern_budget);
            let plan = plan_mission_with(&s, &opts).map_err(decide_failure)?;
            // The simulation starts from this plan (its t = 0 decision, Eq. 3 with the same
            // solver) instead of planning t = 0 again with its own pattern table.
            let sim_opts = SimOptions {
                solver,
                max_samples: *max_samples,
                max_record_threats: *max_record_threats,
                ..SimOptions::default()
            };
            let sim = run_simulation(&s, Some(plan.clone()), &sim_opts, &progress)?;
            warn(cli.quiet, sim.notes());
            progress.stage("rendering");
            let mut files = plan_files(&plan, &figures);
            files.extend(sim_files(&sim, &figures));
            let exports = ground::extend(&mut files, &plan, &export_flags.export, &export_flags.geo)?;
            progress.stage("writing");
            write(out, &files)?;
            progress.finish();
            if !cli.quiet {
                print_plan_summary(&plan);
                print_sim_summary(&sim);
                ground::print_reports(&exports, &export_flags.geo, plan.timings.total);
                print_written(out, &files);
            }
            leave((s, plan, sim, files));
            Ok(())
        }
        Command::Plan { scenario, out, solver, budget, export_flags } => {
            check_out_dir(out)?;
            let s = load(scenario.as_deref(), cli.quiet)?;
            let solver = Solver::from(*solver);
            progress.stage("planning");
            let plan = plan_mission_with(&s, &plan_options(solver, budget.pattern_budget)).map_err(decide_failure)?;
            warn(cli.quiet, uavcoop::decide::route_notes(&s, &plan.decision.routes, None));
            progress.stage("rendering and writing");
            let staging = export::Staging::new(out).map_err(|e| cannot_write(out, e))?;
            let names = stage_plan_files(&plan, &figures, &staging).map_err(|e| cannot_write(out, e))?;
            let mut files = Vec::new();
            let exports = ground::extend(&mut files, &plan, &export_flags.export, &export_flags.geo)?;
            for (name, bytes) in &files {
                staging.stage(name, bytes).map_err(|e| cannot_write(out, e))?;
            }
            staging.commit().map_err(|e| cannot_write(out, e))?;
            progress.finish();
            if !cli.quiet {
                print_plan_summary(&plan);
                ground::print_reports(&exports, &export_flags.geo, plan.timings.total);
                print_names(out, names.iter().map(String::as_str).chain(files.iter().map(|(n, _)| n.as_str())));
            }
            leave((s, plan, files));
            Ok(())
        }
        Command::Assign { scenario, solver, budget } => {
            let s = load(scenario.as_deref(), cli.quiet)?;
            progress.stage("planning paths");
            let (mut planner, _, _) = uavcoop::plan::plan_paths(&s).map_err(|e| Failure::Input(e.into()))?;
            let agents = Agent::initial(&s);
            let targets: Vec<usize> = (0..s.targets.len()).collect();
            progress.stage("assigning");
            let solver = Solver::from(*solver);
            let d = planner
                .decide(&s, &agents, &targets, Targeting::Assign(solver))
                .map_err(|e| Failure::Input(e.into()))?;
            let (problem, best) = d.assignment.as_ref().context("an assignment decision has an assignment")?;
            let (rows, missing) = match solver {
                Solver::Exact => {
                    let t = assignment::pattern_table_within(problem, &plan_options(solver, budget.pattern_budget).patterns);
                    let missing = t.missing_patterns();
                    (t.rows, missing)
                }
                Solver::Brute => (
                    assignment::pattern_table_brute(problem, assignment::BRUTE_FORCE_LIMIT)
                        .map_err(|e| Failure::Input(e.into()))?,
                    None,
                ),
            };
            progress.finish();
            print!("{}", table::patterns(&s, &rows, missing.as_ref(), best));
            Ok(())
        }
        Command::Simulate { scenario, out, solver, max_samples, max_record_threats } => {
            check_out_dir(out)?;
            let s = load(scenario.as_deref(), cli.quiet)?;
            let solver = Solver::from(*solver);
            let sim = run_simulation(&s, None, &SimOptions {
                solver,
                max_samples: *max_samples,
                max_record_threats: *max_record_threats,
                ..SimOptions::default()
            }, &progress)?;
            warn(cli.quiet, sim.notes());
            progress.stage("rendering");
            let files = sim_files(&sim, &figures);
            progress.stage("writing");
            write(out, &files)?;
            progress.finish();
            if !cli.quiet {
                print_sim_summary(&sim);
                print_written(out, &files);
            }
            leave((s, sim, files));
            Ok(())
        }
        Command::Generate { uavs, targets, threats, popups, seed, size, out } => {
            if let Some(p) = out {
                check_out_file(p)?;
            }
            let params = uavcoop::generate::GenerateParams {
                uavs: *uavs,
                targets: *targets,
                threats: *threats,
                popups: *popups,
                seed: *seed,
                size: uavcoop::geom::Vec2::new(size[0], size[1]),
                ..Default::default()
            };
            let s = uavcoop::generate::generate(&params).map_err(|e| Failure::Input(e.into()))?;
            let json = out.as_deref().is_some_and(|p| Format::from_path(p) == Format::Json);
            let text = if json { String::from_utf8(json::to_bytes(&s)).context("JSON is UTF-8")? } else { s.to_toml_string() };
            match out {
                Some(p) => export::write_atomic(p, text.as_bytes())
                    .map_err(|e| Failure::Input(anyhow::anyhow!("--out {}: cannot write: {e}", p.display())))?,
                None => print!("{text}"),
            }
            Ok(())
        }
        Command::Export { result, format, out, geo } => ground::run(result, format, out, geo, cli.quiet),
        Command::Batch(args) => batch::run(args, cli.quiet),
        Command::BatchMerge(args) => batch::merge(args, cli.quiet),
        #[cfg(feature = "serve")]
        Command::Serve { scenario, port, bind } => serve::run(load(scenario.as_deref(), cli.quiet)?, *bind, *port, &progress),
        Command::Bench { what } => match *what {
            BenchCommand::Plan { threats, uavs, targets, runs, seed } => {
                bench::plan(threats, uavs, targets, runs.max(1), seed).map_err(Failure::Internal)
            }
            BenchCommand::Trajectory { threats, seed } => {
                let s = match threats {
                    Some(n) => bench::scenario(n, 100, 10, seed).map_err(Failure::Internal)?,
                    None => load(None, true)?,
                };
                bench::trajectory(&s).map_err(Failure::Internal)
            }
            BenchCommand::Quality { scenarios, uavs } => {
                quality::quality(&load(None, true)?, scenarios, uavs).map_err(Failure::Internal)
            }
            BenchCommand::Sim { threats, uavs, seed, sweep } => {
                let cases: Vec<(usize, usize)> = if sweep {
                    vec![(10_000, 100), (30_000, 100), (100_000, 100), (100_000, 10), (100_000, 30)]
                } else {
                    vec![(threats, uavs)]
                };
                for (threats, uavs) in cases {
                    let r = uavcoop::sim::bench::event_bench(threats, uavs, seed).map_err(|e| Failure::Internal(e.into()))?;
                    println!("{r}");
                }
                Ok(())
            }
            BenchCommand::Batch { runs, threats, uavs, kappa, kappa_generated } => {
                batch::bench(runs, threats, uavs, kappa, kappa_generated).map_err(Failure::Internal)
            }
            BenchCommand::Export { threats, uavs, targets, runs, seed } => {
                ground::bench(threats, uavs, targets, runs, seed).map_err(Failure::Internal)
            }
            BenchCommand::Output { threats, uavs, targets, runs, seed } => {
                bench_output::output(threats, uavs, targets, runs, seed).map_err(Failure::Internal)
            }
            BenchCommand::Assign { threats, seed, pattern_budget } => {
                let sizes = [
                    (6, 4), (8, 5), (10, 4), (12, 4), (12, 12), (14, 14), (16, 16), (30, 30), (50, 50), (100, 100),
                    (100, 10), (200, 10), (100, 20), (100, 30), (300, 30), (1000, 30), (2000, 30),
                ];
                let opts = assignment::TableOptions::with_budget_s(pattern_budget);
                bench::assign(threats, &sizes, seed, &opts).map_err(Failure::Internal)
            }
        },
    }
}

/// The files of a plan, in memory: plan.json and the plan's figures (paper Figs. 2, 3, 8, 9,
/// 10).
pub(crate) fn plan_files(plan: &MissionPlan, o: &FigureOptions) -> Vec<(String, Vec<u8>)> {
    let (json, figures) = rayon::join(|| json::plan_json(plan), || svg::plan_figures(plan, o));
    let mut files = vec![("plan.json".to_owned(), json)];
    files.extend(figures.into_iter().map(|(n, svg)| (n.to_owned(), svg.into_bytes())));
    files
}

/// [`plan_files`] staged in `staging` as they are made, so that no core idles and no rendering
/// thread waits on the disk: every thread of the pool takes the next job of one queue, and a
/// thread of its own stages (writes, and with `--sync` syncs) each file as it is made,
/// plan.json part by part in order as the parts come ([`staging_jobs`]). The names staged, in
/// [`plan_files`]'s order.
pub(crate) fn stage_plan_files(plan: &MissionPlan, o: &FigureOptions, staging: &export::Staging) -> std::io::Result<Vec<String>> {
    type Staged<'s> = std::thread::ScopedJoinHandle<'s, std::io::Result<()>>;
    let join = |h: Staged<'_>| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
    let figures = svg::PLAN_FIGURES;
    let n = json::PlanJson::count(plan);
    // Made by the Doc job; a part job that comes first waits for it. Its making uses rayon, but
    // no job it could run while it waits asks for the document (the queue's jobs are not
    // rayon tasks), so the wait cannot come back to itself.
    let doc = std::sync::OnceLock::new();
    let doc = || doc.get_or_init(|| json::PlanJson::new(plan));
    std::thread::scope(|scope| -> std::io::Result<_> {
        let (parts, received) = std::sync::mpsc::channel();
        let json_staged = scope.spawn(move || staging.stage_stream("plan.json", n, received));
        let figures_staged = std::sync::Mutex::new(Vec::new());
        let jobs = staging_jobs(n);
        in_order_on_every_thread(jobs.len(), &|k| match jobs[k] {
            StagingJob::Doc => {
                doc();
            }
            StagingJob::Part(k) => {
                // A closed channel: the writer failed, and says why when joined.
                let _ = parts.send((k, doc().part(k)));
            }
            StagingJob::Figure(i) => {
                let (name, draw) = figures[i];
                let svg = draw(plan, o);
                let staged = scope.spawn(move || staging.stage(name, svg.as_bytes()));
                figures_staged.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(staged);
            }
        });
        drop(parts);
        let figures_staged = figures_staged.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
        // All joined before the first error is returned.
        let figures_staged = figures_staged.into_iter().map(join).fold(Ok(()), std::io::Result::and);
        join(json_staged).and(figures_staged)?;
        Ok(std::iter::once("plan.json").chain(figures.iter().map(|(n, _)| *n)).map(str::to_owned).collect())
    })
}

#[cfg(test)]
mod staging_tests {
    use super::*;

    #[test]
    fn the_staging_queue_holds_every_figure_and_part_once_and_the_document_before_the_parts() {
        for parts in [1, 2, 40] {
            let jobs = staging_jobs(parts);
            let figures: Vec<usize> = jobs.iter().filter_map(|j| if let StagingJob::Figure(i) = *j { Some(i) } else { None }).collect();
            let mut sorted = figures.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..svg::PLAN_FIGURES.len()).collect::<Vec<_>>());
            let part_jobs: Vec<usize> = jobs.iter().filter_map(|j| if let StagingJob::Part(k) = *j { Some(k) } else { None }).collect();
            assert_eq!(part_jobs, (0..parts).collect::<Vec<_>>(), "the parts once each, in order");
            let doc = jobs.iter().position(|j| *j == StagingJob::Doc).expect("the document is made");
            assert!(jobs.iter().position(|j| matches!(j, StagingJob::Part(_))).expect("parts") > doc);
        }
    }
}

/// `job(0)`, …, `job(n - 1)` on every thread of rayon's pool, each thread taking the next job
/// not yet taken, so that jobs start in their order (a writer waiting for the first parts gets
/// them first) and no thread idles while one is left.
fn in_order_on_every_thread(n: usize, job: &(dyn Fn(usize) + Sync)) {
    let next = std::sync::atomic::AtomicUsize::new(0);
    rayon::broadcast(|_| {
        loop {
            let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            if k >= n {
                break;
            }
            job(k);
        }
    });
}

/// A job of [`stage_plan_files`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum StagingJob {
    /// Make the document plan.json is cut from.
    Doc,
    /// Format part `k` of plan.json.
    Part(usize),
    /// Draw figure `i` of [`svg::PLAN_FIGURES`].
    Figure(usize),
}

/// The queue of [`stage_plan_files`] for a plan.json of `parts` parts: the document, with the
/// longest figure beside it, plan.json's parts in their order (the largest file reaches the
/// disk first and is flushed while the figures are drawn), the other figures longest first. At
/// 20,000 threats Fig. 3 takes about 29 ms, Figs. 2 and 10 about 21, Figs. 8 and 9 two or less.
fn staging_jobs(parts: usize) -> Vec<StagingJob> {
    use StagingJob::*;
    let mut jobs = vec![Figure(1), Doc];
    jobs.extend((0..parts).map(Part));
    jobs.extend([Figure(0), Figure(4), Figure(2), Figure(3)]);
    jobs
}

/// The files of a simulation: sim.json, tracks.csv and the replanning figure (paper Fig. 11).
fn sim_files(sim: &SimResult, o: &FigureOptions) -> Vec<(String, Vec<u8>)> {
    let ((json, csv), figures) = rayon::join(
        || rayon::join(|| export::sim::sim_json(sim), || export::csv::tracks_csv(sim)),
        || svg::sim_figures(sim, o),
    );
    let mut files = vec![("sim.json".to_owned(), json), ("tracks.csv".to_owned(), csv)];
    files.extend(figures.into_iter().map(|(n, svg)| (n.to_owned(), svg.into_bytes())));
    files
}

fn write(out: &Path, files: &[(String, Vec<u8>)]) -> Result<(), Failure> {
    export::write_all(out, files).map_err(|e| cannot_write(out, e))
}

fn cannot_write(out: &Path, e: std::io::Error) -> Failure {
    Failure::Input(anyhow::anyhow!("--out {}: cannot write: {e}", out.display()))
}


/// Refuse an `--out` directory that cannot be one, before any work: an existing path that is
/// not a directory (a file, `/dev/null`), or a path below one.
fn check_out_dir(out: &Path) -> Result<(), Failure> {
    let refuse = |why: String| Err(Failure::Input(anyhow::anyhow!("--out {}: {why}", out.display())));
    match std::fs::metadata(out) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => refuse("exists and is not a directory; give a directory for the outputs".into()),
        Err(_) => {
            // Not there yet: it is created, so its nearest existing ancestor must be a directory.
            let mut up = out.parent();
            while let Some(a) = up.filter(|a| !a.as_os_str().is_empty()) {
                if let Ok(m) = std::fs::metadata(a) {
                    return if m.is_dir() {
                        Ok(())
                    } else {
                        refuse(format!("{} is not a directory", a.display()))
                    };
                }
                up = a.parent();
            }
            Ok(())
        }
    }
}

/// Refuse an `--out` file that cannot be written in place atomically, before any work: its
/// directory must exist, and an existing path must be a regular file (never a device such as
/// `/dev/null`, which the atomic rename would replace, nor a directory).
fn check_out_file(out: &Path) -> Result<(), Failure> {
    let refuse = |why: String| Err(Failure::Input(anyhow::anyhow!("--out {}: {why}", out.display())));
    if let Ok(m) = std::fs::symlink_metadata(out) {
        if !m.is_file() {
            return refuse("exists and is not a regular file; give a file path".into());
        }
    }
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => refuse(format!("{} is not a directory", dir.display())),
        Err(e) => refuse(format!("directory {}: {e}", dir.display())),
    }
}

/// The simulation of `s`, with its progress (simulated time, events, pop-ups) on the spinner:
/// from `initial` when given (its t = 0 plan with `opts`' solver and policy, see
/// [`uavcoop::sim::simulate_planned`]), else planning t = 0 first.
fn run_simulation(s: &Scenario, initial: Option<MissionPlan>, opts: &SimOptions, progress: &Progress) -> Result<SimResult, Failure> {
    progress.stage("simulating");
    let n_popups = s.popups.len();
    let mut show = |p: &SimProgress| {
        if progress.active() {
            progress.detail(format!(
                "simulating: t = {:.0} of {:.0} s, {} events, {} of {n_popups} pop-ups detected",
                p.t, p.time_limit, p.events, p.popups_known
            ));
        }
    };
    match initial {
        Some(plan) => simulate_planned_with_progress(s, plan, opts, &mut show),
        None => simulate_with_progress(s, opts, &mut show),
    }
    .map_err(sim_failure)
}

fn print_written(out: &Path, files: &[(String, Vec<u8>)]) {
    print_names(out, files.iter().map(|(n, _)| n.as_str()));
}

fn print_names<'a>(out: &Path, names: impl IntoIterator<Item = &'a str>) {
    println!("wrote {}: {}", out.display(), names.into_iter().collect::<Vec<_>>().join(", "));
}

fn print_plan_summary(plan: &MissionPlan) {
    let s = &plan.scenario;
    let d = &plan.decision;
    println!(
        "{}: {} UAVs, {} targets, {} threats; {} triangles, {} graph nodes; {} of {} pairs reachable",
        s.name,
        s.uavs.len(),
        s.targets.len(),
        s.threats.len(),
        plan.planner.triangulation.num_triangles(),
        d.paths.graph.num_nodes(),
        d.paths.paths.iter().filter(|p| p.is_some()).count(),
        d.paths.paths.len()
    );
    if let Some((_, a)) = &d.assignment {
        println!("assignment {}  objective {:.6}", table::bracket(s, &d.targets, &a.targets), a.objective);
        for id in &a.unassigned {
            println!("  {} reaches no target: left unassigned", s.uavs[d.agents[*id].uav].id);
        }
    }
    if let Some(m) = &plan.patterns_missing {
        let computed = plan.patterns.as_ref().map_or(0, Vec::len);
        println!("pattern table: {computed} rows computed, {} candidate patterns not computed ({})", m.count, m.reason);
    }
    let t = &plan.timings;
    println!(
        "times (ms): triangulation {:.1}, threat field {:.1}, graph {:.1}, paths {:.1}, assignment {:.1}, trajectories {:.1}, total {:.1}",
        1e3 * t.triangulation,
        1e3 * t.threat_field,
        1e3 * t.graph,
        1e3 * t.paths,
        1e3 * t.assignment,
        1e3 * t.trajectories,
        1e3 * t.total
    );
}

fn print_sim_summary(sim: &SimResult) {
    let s = &sim.scenario;
    let m = &sim.summary;
    let destroyed: Vec<String> = s
        .targets
        .iter()
        .zip(&m.destroyed)
        .filter_map(|(t, d)| d.map(|d| format!("{} at {:.1} s", t.id, d)))
        .collect();
    println!(
        "simulation: {} events; {}; ended at {:.1} s: {}",
        sim.events.len(),
        if destroyed.is_empty() { "no target destroyed".to_string() } else { format!("destroyed {}", destroyed.join(", ")) },
        m.end_time,
        m.status.reason()
    );
}

/// Load the scenario at `path`, or the built-in paper mission; its notes (e.g. an ignored key)
/// go to stderr once, unless `quiet`.
fn load(path: Option<&Path>, quiet: bool) -> Result<Scenario, Failure> {
    let r: Result<Scenario, ScenarioError> = match path {
        Some(p) => scenario::load_file(p),
        None => Ok(scenario::paper()),
    };
    let s = r.map_err(|e| Failure::Input(e.into()))?;
    if !quiet {
        for n in &s.notes {
            eprintln!("note: {n}");
        }
    }
    Ok(s)
}
