//! Seeded random scenarios, laid out like the paper's mission (Fig. 8), for tests, benchmarks
//! and `uavcoop generate`.
//!
//! # Layout
//!
//! In a region `[0, W] × [0, H]` (m):
//! - UAVs start in the west band `x ∈ [0.02 W, 0.10 W]`, spread over the height (one random
//!   point in each of `uavs` equal horizontal strips of the middle 90 %), heading east within
//!   ±[`HEADING_SPREAD`] rad; speed uniform in [`SPEED_RANGE`], `r_min` = [`MIN_TURN_RADIUS`],
//!   `sensor_range` = [`SENSOR_RANGE`], altitudes [`ALTITUDE_BASE`] + [`ALTITUDE_STEP`] × i
//!   (written into the scenario, so always distinct).
//! - Targets in the east band `x ∈ [0.90 W, 0.98 W]`, stratified in height the same way.
//! - Threats, strength 1, between the two bands, `x ∈ [0.15 W, 0.85 W]`, `y ∈ [0, H]`: uniform,
//!   except a fraction [`GenerateParams::clustered`] drawn around [`GenerateParams::clusters`]
//!   uniform centres (normal offsets of σ = half the mean spacing, clamped to the band).
//! - Pop-ups in `x ∈ [0.30 W, 0.70 W]`: the even-numbered ones (0, 2, …) appear at a `time`
//!   uniform in [`POPUP_TIME_RANGE`], the odd ones are detected by sensor.
//! - `alpha = beta = 0.5`; with the mean threat spacing `d = sqrt(W H / threats)`,
//!   `safe_distance = 0.15 d` and `no_fly_radius = 0.25 d` (both 0 without threats); simulation
//!   parameters are the defaults.
//!
//! Coordinates are rounded to 0.1 m, speeds to 0.1 m/s, headings to 1e-4 rad and times to
//! 1 s, so generated files are short and readable.
//!
//! # Reproducibility
//!
//! The only randomness is a [`ChaCha8Rng`] seeded with [`GenerateParams::seed`] through
//! `seed_from_u64` (portable and stable across platforms and `rand` versions, unlike `StdRng`),
//! drawn in a fixed order: UAVs, targets, threats, pop-ups. Uniform draws use
//! `Rng::random::<f64>()` scaled by hand, not a distribution whose algorithm could change.
//!
//! # Complexity
//!
//! O(uavs + targets + threats + popups) time and memory; 100 000 threats take a few ms.

use crate::geom::Vec2;
use crate::scenario::{
    ALTITUDE_BASE, ALTITUDE_STEP, MAX_COORDINATE, MIN_COORDINATE, Short, PlannerParams, Popup, Region, Scenario, SimParams, Target, Threat, Uav,
    Weights,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// UAV speed range (m/s).
pub const SPEED_RANGE: (f64, f64) = (25.0, 35.0);
/// Minimum turn radius of every generated UAV (m).
pub const MIN_TURN_RADIUS: f64 = 100.0;
/// Pop-up sensing range of every generated UAV (m).
pub const SENSOR_RANGE: f64 = 800.0;
/// Largest deviation of an initial heading from east (rad), about 15°.
pub const HEADING_SPREAD: f64 = 0.26;
/// Range of the detection times of timed pop-ups (s).
pub const POPUP_TIME_RANGE: (f64, f64) = (30.0, 600.0);
/// `safe_distance` as a fraction of the mean threat spacing.
pub const SAFE_DISTANCE_FACTOR: f64 = 0.15;
/// `no_fly_radius` as a fraction of the mean threat spacing.
pub const NO_FLY_FACTOR: f64 = 0.25;

/// Most UAVs, targets, threats or pop-ups one call generates (each): ten million threats hold
/// 240 MB before planning; a larger count is a typo far more often than a wish.
pub const MAX_ITEMS: usize = 10_000_000;

/// What to generate. `Default`: the paper's mission size — 6 UAVs, 4 targets, 40 threats,
/// 2 pop-ups, seed 0, an 8000 × 6000 m region, no clusters.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerateParams {
    /// Number of UAVs (≥ 1).
    pub uavs: usize,
    /// Number of targets (≥ 1).
    pub targets: usize,
    /// Number of known threats.
    pub threats: usize,
    /// Number of pop-up threats.
    pub popups: usize,
    /// Seed of the random generator.
    pub seed: u64,
    /// Region width and height (m), both finite and > 0; the region is `[0, W] × [0, H]`.
    pub size: Vec2,
    /// Number of threat clusters (0: all threats uniform).
    pub clusters: usize,
    /// Fraction of the threats placed in clusters, in `[0, 1]` (ignored when `clusters` = 0).
    pub clustered: f64,
    /// Scenario name; `None`: `generated-s{seed}-u{uavs}-t{targets}-th{threats}-p{popups}`.
    pub name: Option<String>,
}

impl Default for GenerateParams {
    fn default() -> Self {
        GenerateParams {
            uavs: 6,
            targets: 4,
            threats: 40,
            popups: 2,
            seed: 0,
            size: Vec2::new(8000.0, 6000.0),
            clusters: 0,
            clustered: 0.5,
            name: None,
        }
    }
}

/// Why [`generate`] refused its parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GenerateError {
    /// No UAVs asked for.
    #[error("uavs = 0: a scenario needs at least one UAV")]
    NoUavs,
    /// No targets asked for.
    #[error("targets = 0: a scenario needs at least one target")]
    NoTargets,
    /// The region size is not finite, or not within [`MIN_COORDINATE`, `MAX_COORDINATE`] (a
    /// scenario could not hold its corner).
    #[error(
        "size = [{}, {}]: width and height must be finite and between {} and {} (m)",
        Short(.0.x), Short(.0.y), Short(MIN_COORDINATE), Short(MAX_COORDINATE)
    )]
    BadSize(Vec2),
    /// More UAVs, targets, threats or pop-ups than [`MAX_ITEMS`].
    #[error("{what} = {n}: at most {MAX_ITEMS} can be generated")]
    TooMany {
        /// The parameter.
        what: &'static str,
        /// Its value.
        n: usize,
    },
    /// The clustered fraction is outside `[0, 1]`.
    #[error("clustered = {0}: must be in [0, 1]")]
    BadClustered(f64),
}

/// Round to a multiple of `step` (an exact decimal such as 0.1: the result is the double nearest
/// that decimal, so it prints and parses back short and exact).
fn round_to(x: f64, inv_step: f64) -> f64 {
    (x * inv_step).round() / inv_step
}

/// Uniform in `[lo, hi)`.
fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// A standard normal draw (Box–Muller, one of the pair).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>(); // (0, 1]: ln is finite
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A point rounded to 0.1 m and clamped into `[x0, x1] × [y0, y1]`.
fn point(x: f64, y: f64, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> Vec2 {
    Vec2::new(round_to(x, 10.0).clamp(x0, x1), round_to(y, 10.0).clamp(y0, y1))
}

/// Generate a scenario (module docs give the layout). Same parameters → same scenario.
pub fn generate(p: &GenerateParams) -> Result<Scenario, GenerateError> {
    if p.uavs == 0 {
        return Err(GenerateError::NoUavs);
    }
    if p.targets == 0 {
        return Err(GenerateError::NoTargets);
    }
    for (what, n) in [("uavs", p.uavs), ("targets", p.targets), ("threats", p.threats), ("popups", p.popups)] {
        if n > MAX_ITEMS {
            return Err(GenerateError::TooMany { what, n });
        }
    }
    let (w, h) = (p.size.x, p.size.y);
    // Every derived value (spacing, distances, coordinates) is then finite and representable.
    let supported = |x: f64| (MIN_COORDINATE..=MAX_COORDINATE).contains(&x);
    if !(supported(w) && supported(h)) {
        return Err(GenerateError::BadSize(p.size));
    }
    if !(0.0..=1.0).contains(&p.clustered) {
        return Err(GenerateError::BadClustered(p.clustered));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let full_y = (0.0, h);

    // Stratified heights: one point per strip of the middle 90 %.
    let strip = |rng: &mut ChaCha8Rng, i: usize, n: usize| 0.05 * h + 0.9 * h * (i as f64 + rng.random::<f64>()) / n as f64;

    let uav_x = (0.02 * w, 0.10 * w);
    let uavs = (0..p.uavs)
        .map(|i| {
            let x = uniform(&mut rng, uav_x.0, uav_x.1);
            let y = strip(&mut rng, i, p.uavs);
            let heading = round_to(uniform(&mut rng, -HEADING_SPREAD, HEADING_SPREAD), 1e4);
            let speed = round_to(uniform(&mut rng, SPEED_RANGE.0, SPEED_RANGE.1), 10.0);
            Uav {
                id: format!("U{}", i + 1),
                position: point(x, y, uav_x, full_y),
                heading,
                speed,
                min_turn_radius: MIN_TURN_RADIUS,
                altitude: ALTITUDE_BASE + ALTITUDE_STEP * i as f64,
                sensor_range: SENSOR_RANGE,
            }
        })
        .collect();

    let target_x = (0.90 * w, 0.98 * w);
    let targets = (0..p.targets)
        .map(|j| {
            let x = uniform(&mut rng, target_x.0, target_x.1);
            let y = strip(&mut rng, j, p.targets);
            Target { id: format!("TA{}", j + 1), position: point(x, y, target_x, full_y) }
        })
        .collect();

    let spacing = if p.threats == 0 { 0.0 } else { (w * h / p.threats as f64).sqrt() };
    let threat_x = (0.15 * w, 0.85 * w);
    let n_clustered = if p.clusters == 0 { 0 } else { (p.clustered * p.threats as f64).round() as usize };
    let centres: Vec<(f64, f64)> = (0..p.clusters.min(n_clustered))
        .map(|_| (uniform(&mut rng, threat_x.0, threat_x.1), uniform(&mut rng, 0.0, h)))
        .collect();
    let sigma = 0.5 * spacing;
    let mut threats = Vec::with_capacity(p.threats);
    for k in 0..p.threats {
        let (x, y) = if k < n_clustered && !centres.is_empty() {
            let (cx, cy) = centres[k % centres.len()];
            (cx + sigma * normal(&mut rng), cy + sigma * normal(&mut rng))
        } else {
            (uniform(&mut rng, threat_x.0, threat_x.1), uniform(&mut rng, 0.0, h))
        };
        threats.push(Threat { position: point(x, y, threat_x, full_y), strength: 1.0 });
    }

    let popup_x = (0.30 * w, 0.70 * w);
    let popups = (0..p.popups)
        .map(|k| {
            let x = uniform(&mut rng, popup_x.0, popup_x.1);
            let y = uniform(&mut rng, 0.0, h);
            let time = (k % 2 == 0).then(|| uniform(&mut rng, POPUP_TIME_RANGE.0, POPUP_TIME_RANGE.1).round());
            Popup { position: point(x, y, popup_x, full_y), strength: 1.0, time }
        })
        .collect();

    let name = p.name.clone().unwrap_or_else(|| {
        format!("generated-s{}-u{}-t{}-th{}-p{}", p.seed, p.uavs, p.targets, p.threats, p.popups)
    });
    Ok(Scenario {
        name,
        origin: None,
        region: Region { min: Vec2::ZERO, max: p.size },
        weights: Weights { alpha: 0.5, beta: 0.5 },
        planner: PlannerParams {
            safe_distance: round_to(SAFE_DISTANCE_FACTOR * spacing, 10.0),
            no_fly_radius: round_to(NO_FLY_FACTOR * spacing, 10.0),
            ..PlannerParams::default()
        },
        simulation: SimParams::default(),
        attrition: None,
        uavs,
        targets,
        threats,
        popups,
        altitudes_assigned: false,
        notes: Vec::new(),
    })
}
