//! `uavcoop serve`: simulate the scenario once, then hand it to the library's server.

use super::{Failure, progress::Progress, sim_failure};
use std::net::IpAddr;
use uavcoop::scenario::Scenario;
use uavcoop::serve::{AppState, Mission};
use uavcoop::sim::SimOptions;

/// Plan and simulate `s`, then serve it on `bind:port` until the process ends.
pub fn run(s: Scenario, bind: IpAddr, port: u16, progress: &Progress) -> Result<(), Failure> {
    progress.stage("planning and simulating");
    let opts = SimOptions::default();
    let file_popups = s.popups.len();
    let mission = Mission::simulate(s, file_popups, &opts).map_err(sim_failure)?;
    // The page's document is ready before the first page asks for it.
    mission.view_json();
    progress.finish();
    uavcoop::serve::run(AppState::new(mission, opts), bind, port).map_err(Failure::Internal)
}
