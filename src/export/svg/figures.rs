//! The map figures: Fig. 2, 3, 8, 10 and 11.

use super::page::{Glyph, Page, target_colour};
use super::writer::PathData;
use super::{FigureOptions, MAX_GRAPH_EDGES, MAX_MIDPOINTS, TRACK_STEP_PX};
use crate::decide::{MissionPlan, Route};
use crate::geom::{Pose, Vec2};
use crate::graph::Graph;
use crate::scenario::{Region, Scenario, TrajectoryMode};
use crate::sim::{EventKind, SimResult};
use crate::triangulation::Triangulation;

/// Fill of target stars where targets are not told apart by colour.
const TARGET_GOLD: &str = "#f2c200";

/// Threat positions of a triangulation (its threat vertices, in vertex order).
fn threat_vertices(tri: &Triangulation) -> Vec<Vec2> {
    (0..tri.num_vertices()).filter(|&i| tri.is_threat_vertex(i)).map(|i| tri.vertex(i)).collect()
}

/// Every UAV at its start pose and every target, labelled with their ids.
fn uavs_and_targets(page: &mut Page, s: &Scenario, coloured: bool) {
    for u in &s.uavs {
        page.uav(Pose::new(u.position, u.heading), &u.id);
    }
    for (j, t) in s.targets.iter().enumerate() {
        page.target(t.position, &t.id, if coloured { target_colour(j) } else { TARGET_GOLD });
    }
    page.key(Glyph::Uav, "UAV");
    if !coloured {
        page.key(Glyph::Target(TARGET_GOLD), "target");
    }
}

/// UAV ids as the paper writes them: a run of three or more consecutive UAVs as `U1–U4`.
fn uav_list(s: &Scenario, uavs: &[usize]) -> String {
    let mut v = uavs.to_vec();
    v.sort_unstable();
    v.dedup();
    let mut parts = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut e = i;
        while e + 1 < v.len() && v[e + 1] == v[e] + 1 {
            e += 1;
        }
        if e - i >= 2 {
            parts.push(format!("{}\u{2013}{}", s.uavs[v[i]].id, s.uavs[v[e]].id));
        } else {
            parts.extend((i..=e).map(|k| s.uavs[v[k]].id.clone()));
        }
        i = e + 1;
    }
    parts.join(", ")
}

/// Legend entries "U… → TAj" for each target some route flies to, in target order.
fn route_keys(page: &mut Page, s: &Scenario, routes: &[&Route]) {
    let mut targets: Vec<usize> = routes.iter().map(|r| r.target).collect();
    targets.sort_unstable();
    targets.dedup();
    for j in targets {
        let uavs: Vec<usize> = routes.iter().filter(|r| r.target == j).map(|r| r.uav).collect();
        page.key(Glyph::Line("traj".into(), Some(target_colour(j))), format!("{} \u{2192} {}", uav_list(s, &uavs), s.targets[j].id));
    }
}

/// Fig. 2: the threat-based Delaunay triangulation with threats, UAVs, targets and the eligible
/// midpoints of Delaunay edges (candidate waypoints); no-fly triangles shaded.
pub fn fig2_triangulation(p: &MissionPlan, o: &FigureOptions) -> String {
    let s = &p.scenario;
    let tri = &p.planner.triangulation;
    let g = &p.decision.paths.graph;
    let mut page = Page::full(s.region, o, "Fig. 2  Threat-based Delaunay triangulation");
    if o.heat_map {
        page.heat_map(&p.planner.field);
    }
    page.no_fly(tri, &g.no_fly);
    page.triangulation(tri);
    let n_mid = g.num_midpoints();
    if n_mid <= MAX_MIDPOINTS {
        let mut d = PathData::new();
        let h = (0.12 * page.spacing(n_mid)).clamp(0.8, 2.6 * page.k);
        for &m in &g.positions[..n_mid] {
            d.cross(page.px(m), h);
        }
        page.svg.path(&d, "mid", "");
        page.key(Glyph::Midpoint, "eligible midpoint");
    } else {
        page.note(format!("{n_mid} eligible midpoints (not drawn above {MAX_MIDPOINTS})"));
    }
    page.threats(&threat_vertices(tri));
    page.end_clip();
    uavs_and_targets(&mut page, s, false);
    page.note(format!(
        "{} threats, {} triangles, {} eligible midpoints (safe distance {} m)",
        s.threats.len(),
        tri.num_triangles(),
        n_mid,
        s.planner.safe_distance
    ));
    page.finish()
}

/// The first routed UAV's optimal path as graph nodes (start, waypoints, target), with its UAV
/// and target indices.
fn first_path(p: &MissionPlan) -> Option<(Vec<u32>, usize, usize)> {
    let d = &p.decision;
    let r = d.routes.first()?;
    let i = d.agents.iter().position(|a| a.uav == r.uav)?;
    let col = d.targets.iter().position(|&t| t == r.target)?;
    let path = d.paths.path(i, col)?;
    let g = &d.paths.graph;
    let mut nodes = vec![g.start_node(i)];
    nodes.extend_from_slice(&path.waypoints);
    nodes.push(g.target_node(col));
    Some((nodes, r.uav, r.target))
}

/// The window of Fig. 3 on a large graph: the path's bounding box, grown to the region's aspect
/// ratio and by a margin, inside the region.
fn window(region: Region, pts: &[Vec2]) -> Region {
    let (mut lo, mut hi) = (pts[0], pts[0]);
    for p in pts {
        lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    let rs = region.size();
    let aspect = rs.y / rs.x;
    let mut w = (hi.x - lo.x) * 1.3 + rs.x * 0.02;
    let mut h = (hi.y - lo.y) * 1.3 + rs.y * 0.02;
    if h < w * aspect {
        h = w * aspect;
    } else {
        w = h / aspect;
    }
    let (w, h) = (w.min(rs.x), h.min(rs.y));
    let c = lo.midpoint(hi);
    let x0 = (c.x - w / 2.0).clamp(region.min.x, region.max.x - w);
    let y0 = (c.y - h / 2.0).clamp(region.min.y, region.max.y - h);
    Region { min: Vec2::new(x0, y0), max: Vec2::new(x0 + w, y0 + h) }
}

/// Fig. 3: the weighted graph of midpoints (edges shaded by their Eq. 2 weight, light = low),
/// with the first routed UAV's optimal path in bold, its start and target labelled.
pub fn fig3_graph(p: &MissionPlan, o: &FigureOptions) -> String {
    let s = &p.scenario;
    let g: &Graph = &p.decision.paths.graph;
    let path = first_path(p);
    let title = match &path {
        Some((_, i, j)) => format!("Fig. 3  Weighted graph of midpoints; optimal path {} \u{2192} {}", s.uavs[*i].id, s.targets[*j].id),
        None => "Fig. 3  Weighted graph of midpoints".to_string(),
    };
    let view = match &path {
        Some((nodes, _, _)) if g.edges.len() > MAX_GRAPH_EDGES => {
            let pts: Vec<Vec2> = nodes.iter().map(|&n| g.positions[n as usize]).collect();
            window(s.region, &pts)
        }
        _ => s.region,
    };
    let windowed = view != s.region;
    let mut page = Page::new(s.region, view, o, &title);
    if o.heat_map {
        page.heat_map(&p.planner.field);
    }
    page.no_fly(&p.planner.triangulation, &g.no_fly);
    let in_view = |q: Vec2| view.contains(q);
    let (wmin, wmax) = g.edges.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), e| (a.min(e.weight), b.max(e.weight)));
    let mut shades = vec![PathData::new(); super::EDGE_SHADES];
    let mut drawn = 0usize;
    for e in &g.edges {
        let (a, b) = (g.positions[e.a as usize], g.positions[e.b as usize]);
        if windowed && !in_view(a) && !in_view(b) {
            continue;
        }
        let u = if wmax > wmin { (e.weight - wmin) / (wmax - wmin) } else { 0.0 };
        let k = ((u * super::EDGE_SHADES as f64) as usize).min(super::EDGE_SHADES - 1);
        shades[k].segment(page.px(a), page.px(b));
        drawn += 1;
    }
    // Dense graphs get thinner edges (the classes' widths are for a few hundred edges).
    let thin = (0.12 * page.spacing(g.num_midpoints())).min(1.0);
    for (k, d) in shades.iter().enumerate() {
        let w = (0.7 + 0.6 * k as f64 / (super::EDGE_SHADES - 1).max(1) as f64) * page.k * thin;
        page.svg.path(d, &format!("e{k}"), &format!("style=\"stroke-width:{}\"", super::writer::num(w.max(0.2), 2)));
    }
    if !g.edges.is_empty() {
        page.key(Glyph::Line("e0".into(), None), "edge, low weight W");
        page.key(Glyph::Line(format!("e{}", super::EDGE_SHADES - 1), None), "edge, high weight W");
    }
    let mids: Vec<Vec2> = g.positions[..g.num_midpoints()].iter().copied().filter(|&q| !windowed || in_view(q)).collect();
    if mids.len() <= MAX_MIDPOINTS {
        let mut d = PathData::new();
        for &m in &mids {
            d.dot(page.px(m));
        }
        let w = (0.2 * page.spacing(mids.len())).clamp(0.8, 3.4 * page.k);
        page.svg.path(&d, "node", &format!("style=\"stroke-width:{}\"", super::writer::num(w, 2)));
        if !mids.is_empty() {
            page.key(Glyph::Node, "midpoint node");
        }
    }
    let threats: Vec<Vec2> = threat_vertices(&p.planner.triangulation).into_iter().filter(|&q| !windowed || in_view(q)).collect();
    page.threats(&threats);
    if let Some((nodes, _, _)) = &path {
        let mut d = PathData::new();
        for (k, &n) in nodes.iter().enumerate() {
            let q = page.px(g.positions[n as usize]);
            if k == 0 { d.move_to(q) } else { d.line_to(q) }
        }
        page.svg.path(&d, "opt", "");
        page.key(Glyph::Line("opt".into(), None), "optimal path");
    }
    page.end_clip();
    if let Some((nodes, _, _)) = &path {
        // The waypoints p1, p2, … as the paper labels them (up to a readable number).
        if nodes.len() - 2 <= 40 {
            for (k, &n) in nodes[1..nodes.len() - 1].iter().enumerate() {
                let q = page.px(g.positions[n as usize]);
                page.svg.text((q.0 + 4.0 * page.k, q.1 + 13.0 * page.k), &format!("p{}", k + 1), "tick", "");
            }
        }
    }
    uavs_and_targets(&mut page, s, false);
    if g.edges.is_empty() {
        page.note("the graph has no edges");
    } else {
        page.note(format!("W from {:.3} to {:.3} (Eq. 2, \u{3b1} = {}, \u{3b2} = {})", wmin, wmax, s.weights.alpha, s.weights.beta));
    }
    if windowed {
        page.note(format!("window around the path: {drawn} of {} edges", g.edges.len()));
    }
    if path.is_none() {
        page.note("no UAV has a route: no optimal path to show");
    }
    page.finish()
}

/// Fig. 8: the mission scenario: UAVs U1… (triangles along their headings), targets TA1…
/// (stars), known threats (dots) and pop-up threats (hollow), in the region's frame.
pub fn fig8_scenario(p: &MissionPlan, o: &FigureOptions) -> String {
    let s = &p.scenario;
    let mut page = Page::full(s.region, o, "Fig. 8  Mission scenario");
    if o.heat_map {
        page.heat_map(&p.planner.field);
    }
    let known: Vec<Vec2> = s.threats.iter().map(|t| t.position).collect();
    page.threats(&known);
    page.end_clip();
    let popups: Vec<(Vec2, bool)> = s.popups.iter().map(|q| (q.position, true)).collect();
    page.popups(&popups);
    uavs_and_targets(&mut page, s, false);
    page.note(format!(
        "{} UAVs, {} targets, {} known threats, {} pop-up threats (unknown at t = 0)",
        s.uavs.len(),
        s.targets.len(),
        s.threats.len(),
        s.popups.len()
    ));
    page.finish()
}

/// Fig. 10: the planned trajectories over the triangulation, one colour per target, with an
/// arrowhead halfway along each.
pub fn fig10_trajectories(p: &MissionPlan, o: &FigureOptions) -> String {
    let s = &p.scenario;
    let tri = &p.planner.triangulation;
    let d = &p.decision;
    let trajs = d.routes.iter().map(|r| &r.trajectory);
    let title = format!("Fig. 10  Mission scenario: planned trajectories ({})", mode_caption(s));
    let mut page = Page::fitting(s.region, trajs, o, &title);
    if o.heat_map {
        page.heat_map(&p.planner.field);
    }
    page.no_fly(tri, &d.paths.graph.no_fly);
    page.triangulation(tri);
    page.threats(&threat_vertices(tri));
    for r in &d.routes {
        page.trajectory(&r.trajectory, "traj", target_colour(r.target), true);
    }
    page.end_clip();
    uavs_and_targets(&mut page, s, true);
    let routes: Vec<&Route> = d.routes.iter().collect();
    route_keys(&mut page, s, &routes);
    if let Some((_, a)) = &d.assignment {
        page.note(format!("objective f = {:.4} (Eq. 3)", a.objective));
    }
    if !d.unrouted.is_empty() {
        page.note(format!("no route: {}", uav_list(s, &d.unrouted)));
    }
    page.finish()
}

/// A track thinned to points at least [`TRACK_STEP_PX`] apart on the page (first and last kept).
fn track_path(page: &Page, pts: impl Iterator<Item = Vec2>) -> PathData {
    let mut d = PathData::new();
    let mut last: Option<(f64, f64)> = None;
    let mut pending: Option<(f64, f64)> = None;
    for p in pts {
        let q = page.px(p);
        match last {
            None => {
                d.move_to(q);
                last = Some(q);
            }
            Some(l) => {
                if (q.0 - l.0).hypot(q.1 - l.1) >= TRACK_STEP_PX * page.k {
                    d.line_to(q);
                    last = Some(q);
                    pending = None;
                } else {
                    pending = Some(q);
                }
            }
        }
    }
    if let Some(q) = pending {
        d.line_to(q);
    }
    d
}

/// Fig. 11: the updated trajectories (solid) against the initial ones (dotted) after pop-up
/// threats are detected, the pop-up threats (hollow, with the detecting sensor's range), the
/// detection points A, B, … and the flown tracks (thin black).
///
/// The triangulation drawn is the simulation's final one (every detected pop-up inserted), with
/// its no-fly triangles, as the simulation result carries them.
///
/// An updated trajectory is drawn up to the next decision that changed that UAV's route; the
/// last one to its end.
pub fn fig11_replan(sim: &SimResult, o: &FigureOptions) -> String {
    let s = &sim.scenario;
    let planner = &sim.final_planner;
    let no_fly = &sim.final_no_fly;
    let detections: Vec<(usize, Option<Vec2>, Option<usize>)> = sim
        .events
        .iter()
        .filter_map(|e| match &e.kind {
            EventKind::PopupDetected { popup, by, by_position, .. } => Some((*popup, *by_position, *by)),
            _ => None,
        })
        .collect();
    let trajs = sim.initial.decision.routes.iter().chain(sim.events.iter().flat_map(|e| match &e.kind {
        EventKind::Replan(r) => r.routes.as_slice(),
        EventKind::Reassign { record, .. } => record.routes.as_slice(),
        _ => &[],
    }));
    let title = format!("Fig. 11  Updated trajectories after a pop-up threat is detected ({})", mode_caption(s));
    let mut page = Page::fitting(s.region, trajs.map(|r| &r.trajectory), o, &title);
    if o.heat_map {
        page.heat_map(&planner.field);
    }
    page.no_fly(&planner.triangulation, no_fly);
    page.triangulation(&planner.triangulation);
    let known: Vec<Vec2> = s.threats.iter().map(|t| t.position).collect();
    page.threats(&known);

    // Every decision after t = 0, with its time.
    let decisions: Vec<(f64, &[Route])> = sim
        .events
        .iter()
        .filter_map(|e| match &e.kind {
            EventKind::Replan(r) => Some((e.t, r.routes.as_slice())),
            EventKind::Reassign { record, .. } => Some((e.t, record.routes.as_slice())),
            _ => None,
        })
        .collect();
    // Flown tracks underneath, then the initial plan dotted, then the updates solid.
    for track in &sim.tracks {
        let d = track_path(&page, track.iter().map(|t| t.pose.position));
        page.svg.path(&d, "track", "");
    }
    let initial: Vec<&Route> = sim.initial.decision.routes.iter().collect();
    for r in &initial {
        page.trajectory(&r.trajectory, "init", target_colour(r.target), false);
    }
    let mut updated: Vec<&Route> = Vec::new();
    for (k, (t, routes)) in decisions.iter().enumerate() {
        for r in routes.iter() {
            // Drawn until the next decision that gave this UAV a new route.
            let next = decisions[k + 1..].iter().find(|(_, rs)| rs.iter().any(|q| q.uav == r.uav)).map(|(t2, _)| *t2);
            let traj = match next {
                Some(t2) => r.trajectory.split_at(s.uavs[r.uav].speed * (t2 - t)).0,
                None => r.trajectory.clone(),
            };
            page.trajectory(&traj, "traj", target_colour(r.target), next.is_none());
            updated.push(r);
        }
    }
    page.end_clip();
    let popups: Vec<(Vec2, bool)> =
        s.popups.iter().enumerate().map(|(i, q)| (q.position, detections.iter().any(|d| d.0 == i))).collect();
    for (i, q) in s.popups.iter().enumerate() {
        if let Some((_, _, Some(by))) = detections.iter().find(|d| d.0 == i) {
            let r = s.uavs[*by].sensor_range * page.frame.scale;
            page.svg.circle(page.px(q.position), r, "sensor");
        }
    }
    page.popups(&popups);
    for (n, (_, at, _)) in detections.iter().enumerate() {
        if let Some(at) = at {
            let q = page.px(*at);
            page.svg.circle(q, 5.0 * page.k, "detect");
            let letter = detection_label(n);
            page.svg.text((q.0 - 8.0 * page.k, q.1 - 8.0 * page.k), &letter, "title", "text-anchor=\"end\"");
        }
    }
    uavs_and_targets(&mut page, s, true);
    page.key(Glyph::Line("traj".into(), Some("#444")), "updated trajectory");
    page.key(Glyph::Line("init".into(), Some("#444")), "initial trajectory");
    let mut targets: Vec<usize> = updated.iter().chain(&initial).map(|r| r.target).collect();
    targets.sort_unstable();
    targets.dedup();
    for j in targets {
        page.key(Glyph::Line("traj".into(), Some(target_colour(j))), format!("to {}", s.targets[j].id));
    }
    if !sim.tracks.is_empty() {
        page.key(Glyph::Line("track".into(), None), "flown track");
    }
    if detections.iter().any(|d| d.1.is_some()) {
        page.key(Glyph::Detection, "detection point");
    }
    for (n, (i, at, by)) in detections.iter().enumerate() {
        let t = sim.events.iter().find_map(|e| match &e.kind {
            EventKind::PopupDetected { popup, .. } if popup == i => Some(e.t),
            _ => None,
        });
        let who = by.map(|b| format!(" by {}", s.uavs[b].id)).unwrap_or_default();
        let place = if at.is_some() { format!(" at {}", detection_label(n)) } else { String::new() };
        page.note(format!("pop-up {} detected{who}{place}, t = {:.0} s", i + 1, t.unwrap_or(0.0)));
    }
    if detections.is_empty() {
        page.note("no pop-up threat was detected");
    }
    page.finish()
}

/// The trajectory mode for a caption.
fn mode_caption(s: &Scenario) -> &'static str {
    match s.planner.trajectory {
        TrajectoryMode::Corridor => "corridor mode, SPEC 5.1",
        TrajectoryMode::Paper => "paper mode, Eqs. 6-9",
    }
}

/// `A`, `B`, … `Z`, `A2`, … for the n-th detection.
fn detection_label(n: usize) -> String {
    let c = (b'A' + (n % 26) as u8) as char;
    if n < 26 { c.to_string() } else { format!("{c}{}", n / 26 + 1) }
}
