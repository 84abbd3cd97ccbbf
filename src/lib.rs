//! # uavcoop
//!
//! A mission planner for teams of UAVs intercepting several targets in a field of radar
//! threats, after Zhu, Sun & Zhou, "Cooperation Strategy of Unmanned Air Vehicles for Multitarget
//! Interception", J. Guidance, Control, and Dynamics, 2005.
//!
//! The pipeline, one module per stage (see ARCHITECTURE.md):
//! [`scenario`] → [`field`] → [`triangulation`] → [`graph`] → [`search`] → [`plan`] →
//! [`assignment`] → [`trajectory`] → [`sim`] → [`export`]; [`geo`] maps local metres to WGS84.
//! [`batch`] runs many seeded missions with attrition on top of them.

// `!(x > 0.0)` rather than `x <= 0.0` is this crate's test that also refuses NaN: on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod airspace;
pub mod assignment;
pub mod batch;
pub mod decide;
pub mod export;
pub mod field;
pub mod generate;
pub mod geo;
pub mod geom;
pub mod graph;
pub mod plan;
pub mod scenario;
#[cfg(feature = "serve")]
pub mod serve;
pub mod search;
pub mod sim;
pub mod trajectory;
pub mod triangulation;
