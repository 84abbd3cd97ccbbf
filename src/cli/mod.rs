//! Command-line interface: raw flags → validated settings → library calls → files.

mod bench;

use anyhow::Context;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use uavcoop::export::{self, json};
use uavcoop::assignment::Solver;
use uavcoop::scenario::{self, Format, Scenario, ScenarioError};

/// The paper's mission (SPEC §8), the default input of every command.
const PAPER_SCENARIO: &str = include_str!("../../scenarios/paper.toml");

#[derive(Parser, Debug)]
#[command(name = "uavcoop", version, about = "Cooperative UAV mission planner (Zhu, Sun & Zhou, JGCD 2005)")]
struct Cli {
    /// Print nothing but errors.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Plan the t = 0 decision: triangulation, graph, optimal paths, costs → DIR/plan.json.
    Plan {
        /// Scenario file (TOML, or JSON by extension); default: the built-in paper mission.
        scenario: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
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
    match run(&cli) {
        Ok(()) => 0,
        Err(Failure::Input(e)) => {
            eprintln!("error: {e:#}");
            2
        }
        Err(Failure::Internal(e)) => {
            eprintln!("internal error: {e:#}");
            1
        }
    }
}

fn run(cli: &Cli) -> Result<(), Failure> {
    match &cli.command {
        Command::Plan { scenario, out } => {
            let s = load(scenario.as_deref())?;
            let solver = Solver::Exact;
            let plan = uavcoop::decide::plan_mission(&s, solver).map_err(|e| Failure::Input(e.into()))?;
            let doc = json::PlanDoc::new(&plan, solver);
            let files = vec![("plan.json".to_string(), json::to_bytes(&doc))];
            export::write_all(out, &files).with_context(|| format!("writing {}", out.display()))?;
            if !cli.quiet {
                println!(
                    "{}: {} threats, {} triangles, {} graph nodes; {} of {} pairs reachable",
                    s.name,
                    s.threats.len(),
                    plan.planner.triangulation.num_triangles(),
                    plan.decision.paths.graph.num_nodes(),
                    plan.decision.paths.paths.iter().filter(|p| p.is_some()).count(),
                    plan.decision.paths.paths.len()
                );
                println!("wrote {}", out.join("plan.json").display());
            }
            Ok(())
        }
        Command::Generate { uavs, targets, threats, popups, seed, size, out } => {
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
                Some(p) => export::write_atomic(p, text.as_bytes()).with_context(|| format!("writing {}", p.display()))?,
                None => print!("{text}"),
            }
            Ok(())
        }
        Command::Bench { what } => match *what {
            BenchCommand::Plan { threats, uavs, targets, runs, seed } => {
                bench::plan(threats, uavs, targets, runs.max(1), seed).map_err(Failure::Internal)
            }
        },
    }
}

/// Load the scenario at `path`, or the built-in paper mission.
fn load(path: Option<&Path>) -> Result<Scenario, Failure> {
    let r: Result<Scenario, ScenarioError> = match path {
        Some(p) => scenario::load_file(p),
        None => scenario::load_str(PAPER_SCENARIO, Format::Toml),
    };
    r.map_err(|e| Failure::Input(e.into()))
}
