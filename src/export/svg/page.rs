//! A map page: the region drawn to scale (equal x and y scale, y flipped so north is up), axes in
//! km or m with tick labels, a title, a legend column, and the layers every map figure shares
//! (heat map, no-fly triangles, triangulation, threats, UAV and target markers, trajectories).

use super::writer::{PathData, Svg, num};
use super::{FigureOptions, HEAT_COLS, HEAT_LEVELS, MIN_WIDTH_PX};
use crate::field::ThreatField;
use crate::geom::{Pose, Vec2};
use crate::scenario::Region;
use crate::trajectory::{Piece, Trajectory};
use crate::triangulation::Triangulation;
use std::f64::consts::PI;

/// Colours of targets (and of the trajectories flying to them), cycled.
pub const TARGET_COLOURS: [&str; 10] =
    ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"];

/// The colour of target `j`.
pub fn target_colour(j: usize) -> &'static str {
    TARGET_COLOURS[j % TARGET_COLOURS.len()]
}

/// The heat map's colour scale runs between these quantiles of `log J` over its cells: the
/// lowest cells stay blank, the cells at threats saturate.
const HEAT_LOW_QUANTILE: f64 = 0.15;
const HEAT_HIGH_QUANTILE: f64 = 0.99;

/// Heat-map ramp, low to high (level 0 is not drawn).
const HEAT_RAMP: [(f64, f64, f64); 3] = [(255.0, 247.0, 200.0), (253.0, 141.0, 60.0), (165.0, 0.0, 38.0)];

/// The style sheet, every size scaled by `k` = width / 900.
pub(super) fn style(k: f64) -> String {
    let s = |x: f64| num(x * k, 2);
    let mut css = format!(
        ".bg{{fill:#fff}}\
         text{{fill:#111}}\
         .title{{font-size:{t}px;font-weight:bold}}\
         .lbl{{font-size:{l}px}}\
         .tick{{font-size:{tk}px;fill:#333}}\
         .note{{font-size:{tk}px;fill:#555;font-style:italic}}\
         .frame{{fill:none;stroke:#222;stroke-width:{f}}}\
         .region{{fill:none;stroke:#444;stroke-width:{pw};stroke-dasharray:{d2} {d1}}}\
         .ticks{{fill:none;stroke:#222;stroke-width:{f}}}\
         .tri{{fill:none;stroke:#8a9bb0;stroke-width:{tw};stroke-linejoin:round}}\
         .nofly{{fill:#f6b8b8;fill-opacity:0.75;stroke:none}}\
         .threat{{fill:#111}}\
         .threats{{fill:none;stroke:#111;stroke-width:{td};stroke-linecap:round}}\
         .popup{{fill:#fff;stroke:#c00;stroke-width:{pw}}}\
         .popup-undetected{{fill:#fff;stroke:#c00;stroke-width:{pw};stroke-dasharray:{d2} {d2}}}\
         .uav{{fill:#111;stroke:#fff;stroke-width:{hw}}}\
         .target{{stroke:#111;stroke-width:{hw}}}\
         .mid{{fill:none;stroke:#2257b0;stroke-width:{mw}}}\
         .node{{fill:none;stroke:#555;stroke-width:{nd};stroke-linecap:round}}\
         .traj{{fill:none;stroke-width:{jw};stroke-linejoin:round;stroke-linecap:round}}\
         .init{{fill:none;stroke-width:{iw};stroke-dasharray:{d1} {d2};stroke-linecap:round}}\
         .track{{fill:none;stroke:#000;stroke-opacity:0.5;stroke-width:{kw};stroke-linejoin:round}}\
         .opt{{fill:none;stroke:#d01010;stroke-width:{ow};stroke-linejoin:round;stroke-linecap:round}}\
         .detect{{fill:#ffd400;stroke:#111;stroke-width:{hw}}}\
         .sensor{{fill:none;stroke:#c00;stroke-width:{hw};stroke-dasharray:{d1} {d2}}}\
         .key{{fill:#fff;fill-opacity:0.92;stroke:#999;stroke-width:{hw}}}\
         .optimum{{fill:#d01010;stroke:#111;stroke-width:{hw}}}\
         .dot{{fill:#1f77b4;stroke:#111;stroke-width:{hw}}}\
         .grid{{stroke:#e3e3e3;stroke-width:{hw}}}",
        t = s(16.0),
        l = s(13.0),
        tk = s(12.0),
        f = s(1.0),
        tw = s(0.7),
        td = s(5.0),
        pw = s(2.0),
        hw = s(0.8),
        mw = s(1.0),
        nd = s(2.6),
        jw = s(2.2),
        iw = s(1.7),
        kw = s(1.0),
        ow = s(3.4),
        d1 = s(1.5),
        d2 = s(3.5),
    );
    for e in 0..super::EDGE_SHADES {
        // Graph edges, light (low weight) to dark (high weight).
        let g = 180.0 - 160.0 * e as f64 / (super::EDGE_SHADES - 1).max(1) as f64;
        css.push_str(&format!(
            ".e{e}{{fill:none;stroke:rgb({g:.0},{g:.0},{g:.0});stroke-width:{}}}",
            s(0.6 + 0.5 * e as f64 / (super::EDGE_SHADES - 1).max(1) as f64)
        ));
    }
    for l in 1..HEAT_LEVELS {
        css.push_str(&format!(".h{l}{{fill:{};stroke:none}}", heat_colour(l)));
    }
    css
}

/// Colour of heat level `l` (1 ..= HEAT_LEVELS − 1).
fn heat_colour(l: usize) -> String {
    let u = l as f64 / (HEAT_LEVELS - 1) as f64;
    let (a, b, t) = if u < 0.5 { (HEAT_RAMP[0], HEAT_RAMP[1], u * 2.0) } else { (HEAT_RAMP[1], HEAT_RAMP[2], u * 2.0 - 1.0) };
    let mix = |x: f64, y: f64| (x + (y - x) * t).round() as u8;
    format!("#{:02x}{:02x}{:02x}", mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// One legend entry's glyph.
#[derive(Clone, Debug)]
pub enum Glyph {
    /// A UAV triangle.
    Uav,
    /// A target star of this colour.
    Target(&'static str),
    /// A known threat dot.
    Threat,
    /// A pop-up threat (hollow).
    Popup,
    /// An undetected pop-up threat (hollow, dashed).
    PopupUndetected,
    /// An eligible midpoint cross.
    Midpoint,
    /// A graph node dot.
    Node,
    /// A no-fly triangle swatch.
    NoFly,
    /// A triangulation edge.
    TriEdge,
    /// A line with this class and optional colour.
    Line(String, Option<&'static str>),
    /// The detection point marker.
    Detection,
    /// The heat-map ramp.
    Heat,
    /// The region's outline.
    Region,
}

/// World-to-page mapping of a map figure.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// The part of the plane shown (m).
    pub view: Region,
    /// Page position of the view's north-west corner (px).
    pub origin: (f64, f64),
    /// px per m.
    pub scale: f64,
    /// Plot width and height (px).
    pub size: (f64, f64),
}

impl Frame {
    /// Page position (px) of a plane point (m).
    #[inline]
    pub fn px(&self, p: Vec2) -> (f64, f64) {
        (self.origin.0 + (p.x - self.view.min.x) * self.scale, self.origin.1 + (self.view.max.y - p.y) * self.scale)
    }

    /// Screen direction of a heading (y down).
    #[inline]
    pub fn dir(&self, heading: f64) -> (f64, f64) {
        (heading.cos(), -heading.sin())
    }
}

/// A map page being drawn.
pub struct Page {
    /// The document.
    pub svg: Svg,
    /// The mapping.
    pub frame: Frame,
    /// Size factor: width / 900.
    pub k: f64,
    /// Page width and height (px).
    pub page: (f64, f64),
    legend: Vec<(Glyph, String)>,
    notes: Vec<String>,
    region: Region,
    clip_open: bool,
}

/// Layout constants at 900 px width (px).
const LEFT: f64 = 64.0;
const RIGHT: f64 = 200.0;
const TOP: f64 = 46.0;
const BOTTOM: f64 = 52.0;

impl Page {
    /// A page showing `view` (m) of `region`, titled.
    pub fn new(region: Region, view: Region, o: &FigureOptions, title: &str) -> Page {
        let w = o.width_px.max(MIN_WIDTH_PX);
        let k = w / 900.0;
        let size = view.size();
        let mut plot_w = w - (LEFT + RIGHT) * k;
        let mut plot_h = plot_w * size.y / size.x;
        let max_h = 1.3 * w;
        let min_h = 0.25 * plot_w;
        if plot_h > max_h {
            plot_h = max_h;
            plot_w = plot_h * size.x / size.y;
        }
        let plot_h_drawn = plot_h.max(min_h);
        let scale = plot_w / size.x;
        let origin = (LEFT * k, TOP * k + (plot_h_drawn - plot_h) / 2.0);
        let height = (TOP + BOTTOM) * k + plot_h_drawn;
        let mut svg = Svg::new(w, height, &style(k));
        svg.text((w / 2.0, 26.0 * k), title, "title", "text-anchor=\"middle\"");
        let frame = Frame { view, origin, scale, size: (plot_w, plot_h) };
        // Data layers are clipped to the plot plus a margin, so a trajectory leaving the region
        // shows a little but never runs over the axes or the legend.
        let m = 10.0 * k;
        svg.raw("<defs><clipPath id=\"plot\">");
        svg.rect(origin.0 - m, origin.1 - m, plot_w + 2.0 * m, plot_h + 2.0 * m, "");
        svg.raw("</clipPath></defs>\n");
        svg.open_group("clip-path=\"url(#plot)\"");
        Page { svg, frame, k, page: (w, height), legend: Vec::new(), notes: Vec::new(), region, clip_open: true }
    }

    /// A page showing the region, grown to hold every trajectory (a trajectory may leave the
    /// region: the figure shows where it goes). The bounds are exact and cost O(pieces),
    /// whatever the trajectories' lengths: [`piece_extremes`].
    pub fn fitting<'a>(region: Region, trajs: impl Iterator<Item = &'a Trajectory>, o: &FigureOptions, title: &str) -> Page {
        let (mut lo, mut hi) = (region.min, region.max);
        for t in trajs {
            let start = std::iter::once(t.start().position);
            for q in start.chain(t.pieces().iter().flat_map(piece_extremes)) {
                if q.is_finite() {
                    lo = Vec2::new(lo.x.min(q.x), lo.y.min(q.y));
                    hi = Vec2::new(hi.x.max(q.x), hi.y.max(q.y));
                }
            }
        }
        let mut view = Region { min: lo, max: hi };
        if view != region {
            let m = view.size() * 0.02;
            view = Region { min: view.min - m, max: view.max + m };
        }
        Page::new(region, view, o, title)
    }

    /// A page showing the whole region.
    pub fn full(region: Region, o: &FigureOptions, title: &str) -> Page {
        Page::new(region, region, o, title)
    }

    /// Page position of a plane point.
    #[inline]
    pub fn px(&self, p: Vec2) -> (f64, f64) {
        self.frame.px(p)
    }

    /// Whether the bounding box of `pts` meets the view (what lies wholly outside is not written).
    pub fn visible(&self, pts: &[Vec2]) -> bool {
        let v = self.frame.view;
        let (mut lo, mut hi) = (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
        for p in pts {
            lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        lo.x <= v.max.x && hi.x >= v.min.x && lo.y <= v.max.y && hi.y >= v.min.y
    }

    /// Mean page spacing (px) of `n` items spread over the plot: marker sizes shrink with it so
    /// that dense scenarios stay legible.
    pub fn spacing(&self, n: usize) -> f64 {
        (self.frame.size.0 * self.frame.size.1 / n.max(1) as f64).sqrt()
    }

    /// Add a legend entry (drawn by [`Page::finish`]).
    pub fn key(&mut self, g: Glyph, label: impl Into<String>) {
        self.legend.push((g, label.into()));
    }

    /// Add a note under the legend.
    pub fn note(&mut self, s: impl Into<String>) {
        self.notes.push(s.into());
    }

    /// End the clipped data layers: markers and labels after this are not clipped.
    pub fn end_clip(&mut self) {
        if self.clip_open {
            self.svg.close_group();
            self.clip_open = false;
        }
    }

    /// Heat map of `log J` on a coarse grid over the view (rects merged along rows).
    pub fn heat_map(&mut self, field: &ThreatField) {
        if field.is_empty() {
            return;
        }
        // The field over the region only (outside it there is nothing to plan).
        let (fv, r) = (self.frame.view, self.region);
        let v = Region {
            min: Vec2::new(fv.min.x.max(r.min.x), fv.min.y.max(r.min.y)),
            max: Vec2::new(fv.max.x.min(r.max.x), fv.max.y.min(r.max.y)),
        };
        let size = v.size();
        if !(size.x > 0.0 && size.y > 0.0) {
            return;
        }
        let cols = HEAT_COLS;
        let (rows, j) = field.costs_on_grid(&v, cols, 4);
        let (cw, ch) = (size.x / cols as f64, size.y / rows as f64);
        let logs: Vec<f64> = j.iter().map(|&x| if x > 0.0 && x.is_finite() { x.log10() } else { f64::NAN }).collect();
        let mut sorted: Vec<f64> = logs.iter().copied().filter(|x| x.is_finite()).collect();
        if sorted.is_empty() {
            return;
        }
        sorted.sort_by(f64::total_cmp);
        let q = |f: f64| sorted[((sorted.len() - 1) as f64 * f).round() as usize];
        let (lo, hi) = (q(HEAT_LOW_QUANTILE), q(HEAT_HIGH_QUANTILE));
        let span = (hi - lo).max(1e-12);
        let level = |x: f64| -> usize {
            if !x.is_finite() {
                return 0;
            }
            (((x - lo) / span).clamp(0.0, 1.0) * (HEAT_LEVELS - 1) as f64).round() as usize
        };
        // One path per level; each run of equal cells along a row is one rectangle subpath.
        let (px_w, px_h) = (cw * self.frame.scale, ch * self.frame.scale);
        let mut paths = vec![PathData::new(); HEAT_LEVELS];
        for r in 0..rows {
            let mut c = 0;
            while c < cols {
                let l = level(logs[r * cols + c]);
                let mut e = c + 1;
                while e < cols && level(logs[r * cols + e]) == l {
                    e += 1;
                }
                if l > 0 {
                    let (x, y) = self.frame.px(Vec2::new(v.min.x + c as f64 * cw, v.max.y - r as f64 * ch));
                    // Slight overlap hides hairline seams between cells.
                    paths[l].rect(x, y, (e - c) as f64 * px_w + 0.3, px_h + 0.3);
                }
                c = e;
            }
        }
        self.svg.open_group("opacity=\"0.6\"");
        for (l, d) in paths.iter().enumerate() {
            self.svg.path(d, &format!("h{l}"), "");
        }
        self.svg.close_group();
        self.key(Glyph::Heat, "threat cost J (log scale)");
    }

    /// No-fly triangles shaded, as one path.
    pub fn no_fly(&mut self, tri: &Triangulation, no_fly: &[bool]) {
        let mut d = PathData::new();
        for (t, _) in no_fly.iter().enumerate().filter(|(_, f)| **f) {
            if t < tri.num_triangles() {
                let corners = tri.triangle_positions(t);
                if self.visible(&corners) {
                    d.polygon(&corners.map(|p| self.px(p)));
                }
            }
        }
        if !d.is_empty() {
            self.svg.path(&d, "nofly", "");
            self.key(Glyph::NoFly, "no-fly triangle");
        }
    }

    /// Every triangulation edge, as one path.
    pub fn triangulation(&mut self, tri: &Triangulation) {
        let mut d = PathData::new();
        for e in 0..tri.num_edges() {
            let [a, b] = tri.edge(e);
            let (a, b) = (tri.vertex(a), tri.vertex(b));
            if self.visible(&[a, b]) {
                d.segment(self.px(a), self.px(b));
            }
        }
        let w = (0.07 * self.spacing(tri.num_vertices())).clamp(0.15, 0.7 * self.k);
        self.svg.path(&d, "tri", &format!("style=\"stroke-width:{}\"", num(w, 2)));
        self.key(Glyph::TriEdge, "Delaunay edge");
    }

    /// Threat dots: one `<circle>` each up to [`super::MAX_THREAT_CIRCLES`], one dotted path beyond.
    pub fn threats(&mut self, pts: &[Vec2]) {
        if pts.is_empty() {
            return;
        }
        let r = (0.1 * self.spacing(pts.len())).clamp(0.45, 3.0 * self.k);
        if pts.len() <= super::MAX_THREAT_CIRCLES {
            for &p in pts {
                let q = self.px(p);
                self.svg.circle(q, r, "threat");
            }
        } else {
            let mut d = PathData::new();
            for &p in pts {
                if self.visible(&[p]) {
                    d.dot(self.px(p));
                }
            }
            self.svg.path(&d, "threats", &format!("style=\"stroke-width:{}\"", num(2.0 * r, 2)));
        }
        self.key(Glyph::Threat, "threat");
    }

    /// Pop-up threats: hollow circles (dashed when never detected).
    pub fn popups(&mut self, pts: &[(Vec2, bool)]) {
        for &(p, detected) in pts {
            let q = self.px(p);
            self.svg.circle(q, 5.0 * self.k, if detected { "popup" } else { "popup-undetected" });
        }
        if pts.iter().any(|p| p.1) {
            self.key(Glyph::Popup, "pop-up threat");
        }
        if pts.iter().any(|p| !p.1) {
            self.key(Glyph::PopupUndetected, "pop-up (not detected)");
        }
    }

    /// A UAV triangle pointing along its heading, labelled above.
    pub fn uav(&mut self, pose: Pose, label: &str) {
        let q = self.px(pose.position);
        let pts = uav_triangle(q, self.frame.dir(pose.heading), 7.0 * self.k);
        self.svg.polygon(&pts, "uav", "");
        self.svg.text((q.0, q.1 - 11.0 * self.k), label, "lbl", "text-anchor=\"middle\"");
    }

    /// A target star of the given colour, labelled to the upper right.
    pub fn target(&mut self, p: Vec2, label: &str, colour: &str) {
        let q = self.px(p);
        let pts = star(q, 9.0 * self.k);
        self.svg.polygon(&pts, "target", &format!("fill=\"{colour}\""));
        self.svg.text((q.0 + 9.0 * self.k, q.1 - 9.0 * self.k), label, "lbl", "");
    }

    /// A trajectory as one `<path>`: `L` for lines, `A` for arcs (exact), with a small arrowhead
    /// at half its length.
    pub fn trajectory(&mut self, traj: &Trajectory, class: &str, colour: &str, arrow: bool) {
        let d = trajectory_path(&self.frame, traj);
        self.svg.path(&d, class, &format!("stroke=\"{colour}\""));
        if arrow && traj.length() > 0.0 {
            let pose = traj.pose_at(0.5 * traj.length());
            let pts = arrow_head(self.px(pose.position), self.frame.dir(pose.heading), 6.0 * self.k);
            self.svg.polygon(&pts, "", &format!("fill=\"{colour}\""));
        }
    }

    /// Frame, axes with ticks in km (or m for regions under [`super::KM_THRESHOLD`]), legend,
    /// notes; returns the document.
    pub fn finish(mut self) -> String {
        self.end_clip();
        let k = self.k;
        let f = self.frame;
        let (x0, y0) = f.origin;
        let (w, h) = f.size;
        // The region's outline when the view is not the region.
        if self.region != f.view {
            let (a, b) = (f.px(self.region.min), f.px(self.region.max));
            self.svg.rect(a.0.min(b.0), a.1.min(b.1), (b.0 - a.0).abs(), (b.1 - a.1).abs(), "region");
            self.key(Glyph::Region, "region");
        }
        self.svg.rect(x0, y0, w, h, "frame");
        let v = f.view;
        let km = v.size().x.max(v.size().y) >= super::KM_THRESHOLD;
        let (unit, div) = if km { ("km", 1000.0) } else { ("m", 1.0) };
        let mut ticks = PathData::new();
        let tl = 5.0 * k;
        let xt = nice_ticks(v.min.x, v.max.x, (w / (90.0 * k)).clamp(2.0, 10.0));
        for &x in &xt.values {
            let (px, _) = f.px(Vec2::new(x, v.min.y));
            ticks.segment((px, y0 + h), (px, y0 + h + tl));
            let s = tick_label(x / div, xt.step / div);
            self.svg.text((px, y0 + h + tl + 13.0 * k), &s, "tick", "text-anchor=\"middle\"");
        }
        let yt = nice_ticks(v.min.y, v.max.y, (h / (70.0 * k)).clamp(2.0, 10.0));
        for &y in &yt.values {
            let (_, py) = f.px(Vec2::new(v.min.x, y));
            ticks.segment((x0 - tl, py), (x0, py));
            let s = tick_label(y / div, yt.step / div);
            self.svg.text((x0 - tl - 3.0 * k, py + 4.0 * k), &s, "tick", "text-anchor=\"end\"");
        }
        self.svg.path(&ticks, "ticks", "");
        self.svg.text((x0 + w / 2.0, y0 + h + 40.0 * k), &format!("x ({unit}, east)"), "lbl", "text-anchor=\"middle\"");
        let (lx, ly) = (16.0 * k, y0 + h / 2.0);
        self.svg.text(
            (lx, ly),
            &format!("y ({unit}, north)"),
            "lbl",
            &format!("text-anchor=\"middle\" transform=\"rotate(-90 {} {})\"", num(lx, 1), num(ly, 1)),
        );
        self.draw_legend();
        self.svg.finish()
    }

    fn draw_legend(&mut self) {
        let k = self.k;
        let x = self.frame.origin.0 + self.frame.size.0 + 14.0 * k;
        let (row, line) = (20.0 * k, 15.0 * k);
        let width = self.page.0 - x - 6.0 * k;
        // Labels wrapped to the column (13 px text averages about 7 px per character).
        let per_line = (((width - 34.0 * k) / (7.0 * k)) as usize).max(6);
        let entries: Vec<(Glyph, Vec<String>)> =
            std::mem::take(&mut self.legend).into_iter().map(|(g, l)| (g, wrap(&l, per_line))).collect();
        let mut y = self.frame.origin.1;
        if !entries.is_empty() {
            let lines: usize = entries.iter().map(|e| e.1.len().max(1) - 1).sum();
            let h = row * entries.len() as f64 + line * lines as f64 + 8.0 * k;
            self.svg.rect(x, y, width, h, "key");
            y += 4.0 * k;
            for (g, label) in &entries {
                let c = (x + 14.0 * k, y + row / 2.0);
                self.glyph(g, c);
                for (n, l) in label.iter().enumerate() {
                    self.svg.text((x + 30.0 * k, c.1 + 4.5 * k + n as f64 * line), l, "lbl", "");
                }
                y += row + line * (label.len().max(1) - 1) as f64;
            }
            y += 12.0 * k;
        }
        let notes = std::mem::take(&mut self.notes);
        let per_line = ((width / (6.3 * k)) as usize).max(8);
        for n in &notes {
            for l in wrap(n, per_line) {
                y += line;
                self.svg.text((x, y), &l, "note", "");
            }
            y += 4.0 * k;
        }
    }

    fn glyph(&mut self, g: &Glyph, c: (f64, f64)) {
        let k = self.k;
        let seg = ((c.0 - 10.0 * k, c.1), (c.0 + 10.0 * k, c.1));
        match g {
            Glyph::Uav => {
                let pts = uav_triangle(c, (1.0, 0.0), 6.0 * k);
                self.svg.polygon(&pts, "uav key-glyph", "");
            }
            Glyph::Target(colour) => {
                let pts = star(c, 8.0 * k);
                self.svg.polygon(&pts, "target key-glyph", &format!("fill=\"{colour}\""));
            }
            Glyph::Threat => self.svg.circle(c, 3.0 * k, "threat key-glyph"),
            Glyph::Popup => self.svg.circle(c, 5.0 * k, "popup key-glyph"),
            Glyph::PopupUndetected => self.svg.circle(c, 5.0 * k, "popup-undetected key-glyph"),
            Glyph::Midpoint => {
                let mut d = PathData::new();
                d.cross(c, 3.0 * k);
                self.svg.path(&d, "mid key-glyph", "");
            }
            Glyph::Node => {
                let mut d = PathData::new();
                d.dot(c);
                self.svg.path(&d, "node key-glyph", "");
            }
            Glyph::NoFly => {
                let pts = [(c.0 - 9.0 * k, c.1 + 6.0 * k), (c.0 + 9.0 * k, c.1 + 6.0 * k), (c.0, c.1 - 7.0 * k)];
                self.svg.polygon(&pts, "nofly key-glyph", "");
            }
            Glyph::TriEdge => self.svg.line(seg.0, seg.1, "tri key-glyph"),
            Glyph::Line(class, colour) => {
                let mut d = PathData::new();
                d.segment(seg.0, seg.1);
                let extra = colour.map(|c| format!("stroke=\"{c}\"")).unwrap_or_default();
                self.svg.path(&d, &format!("{class} key-glyph"), &extra);
            }
            Glyph::Region => self.svg.rect(c.0 - 9.0 * k, c.1 - 6.0 * k, 18.0 * k, 12.0 * k, "region key-glyph"),
            Glyph::Detection => self.svg.circle(c, 5.0 * k, "detect key-glyph"),
            Glyph::Heat => {
                let n = HEAT_LEVELS - 1;
                let w = 20.0 * k / n as f64;
                for l in 1..HEAT_LEVELS {
                    let x = c.0 - 10.0 * k + (l - 1) as f64 * w;
                    self.svg.rect(x, c.1 - 5.0 * k, w + 0.2, 10.0 * k, &format!("h{l} key-glyph"));
                }
            }
        }
    }
}

/// A UAV triangle at `c` pointing along screen direction `u`, of size `s` (px).
pub fn uav_triangle(c: (f64, f64), u: (f64, f64), s: f64) -> [(f64, f64); 3] {
    let n = (-u.1, u.0);
    [
        (c.0 + 1.5 * s * u.0, c.1 + 1.5 * s * u.1),
        (c.0 - s * u.0 + s * n.0, c.1 - s * u.1 + s * n.1),
        (c.0 - s * u.0 - s * n.0, c.1 - s * u.1 - s * n.1),
    ]
}

/// A filled arrowhead whose tip is `s` ahead of `c` along `u`.
pub fn arrow_head(c: (f64, f64), u: (f64, f64), s: f64) -> [(f64, f64); 3] {
    let n = (-u.1, u.0);
    [
        (c.0 + s * u.0, c.1 + s * u.1),
        (c.0 - s * u.0 + 0.7 * s * n.0, c.1 - s * u.1 + 0.7 * s * n.1),
        (c.0 - s * u.0 - 0.7 * s * n.0, c.1 - s * u.1 - 0.7 * s * n.1),
    ]
}

/// A five-pointed star of outer radius `r` (px), point up.
pub fn star(c: (f64, f64), r: f64) -> [(f64, f64); 10] {
    let mut pts = [(0.0, 0.0); 10];
    for (i, p) in pts.iter_mut().enumerate() {
        let a = -PI / 2.0 + i as f64 * PI / 5.0;
        let rr = if i % 2 == 0 { r } else { 0.42 * r };
        *p = (c.0 + rr * a.cos(), c.1 + rr * a.sin());
    }
    pts
}

/// Largest arc turn drawn by one `A` command (rad): an arc whose end meets its start would draw
/// nothing, so longer arcs (loops) are split.
const MAX_ARC_PER_COMMAND: f64 = 1.5 * PI;

/// Arcs sweeping less than this (rad) are drawn as their chord (and the rest of a whole turn
/// below it is not drawn at all).
const MIN_ARC_SWEEP: f64 = 1e-12;

/// Arcs with a page radius above this (px) are drawn as their chord: the two differ by less than
/// a hundredth of a pixel on any figure.
const MAX_ARC_RADIUS_PX: f64 = 1e7;

/// A trajectory's path data: `M` at its start, then per piece `L` (line) or `A r r 0 large sweep`
/// (arc). SVG's sweep flag 1 turns towards increasing page angle, which is clockwise on the
/// screen because the page's y axis points down; the plane's y axis points up, so a left turn
/// (`kappa > 0`, counter-clockwise in the plane, also counter-clockwise as seen on the page) has
/// sweep flag 0 and a right turn sweep flag 1.
pub fn trajectory_path(f: &Frame, traj: &Trajectory) -> PathData {
    let mut d = PathData::new();
    d.move_to(f.px(traj.start().position));
    for p in traj.pieces() {
        if p.length <= 0.0 {
            continue;
        }
        let turn = p.sweep().abs();
        let r = p.radius() * f.scale;
        if p.curvature == 0.0 || r > MAX_ARC_RADIUS_PX || turn < MIN_ARC_SWEEP {
            d.line_to(f.px(p.end().position));
            continue;
        }
        // A piece turning more than once round draws its circle once, then the rest of the turn:
        // the number of commands is bounded whatever the sweep.
        let loops = (turn / (2.0 * PI)).floor();
        let s0 = if loops >= 1.0 { p.length * (loops * 2.0 * PI) / turn } else { 0.0 };
        if loops >= 1.0 {
            let half = p.pose_at(0.5 * s0 / loops).position;
            d.arc_to(r, false, p.curvature < 0.0, f.px(half));
            d.arc_to(r, false, p.curvature < 0.0, f.px(p.pose_at(s0).position));
        }
        let rest = turn - loops * 2.0 * PI;
        if loops >= 1.0 && rest < MIN_ARC_SWEEP {
            continue;
        }
        let n = (rest / MAX_ARC_PER_COMMAND).ceil().max(1.0) as usize;
        let chunk = rest / n as f64;
        for i in 1..=n {
            let end = p.pose_at(s0 + (p.length - s0) * i as f64 / n as f64).position;
            d.arc_to(r, chunk > PI, p.curvature < 0.0, f.px(end));
        }
    }
    d
}

/// The points of a piece that bound it: its end, and for an arc every point it passes where the
/// heading is a multiple of π/2 (where the circle is extreme in x or y). At most five points,
/// whatever the piece's length, so a huge turn radius costs nothing more.
pub fn piece_extremes(p: &Piece) -> impl Iterator<Item = Vec2> + '_ {
    let quarter = 0.5 * PI;
    let arc = p.curvature != 0.0 && p.length > 0.0;
    (0..4)
        .filter_map(move |q| {
            if !arc {
                return None;
            }
            // Arc length from the start to the next heading q·π/2 in the direction of turning.
            let target = q as f64 * quarter;
            let turn = if p.curvature > 0.0 { target - p.heading } else { p.heading - target };
            let s = turn.rem_euclid(2.0 * PI) / p.curvature.abs();
            (s <= p.length).then(|| p.pose_at(s).position)
        })
        .chain(std::iter::once(p.end().position))
}

/// Tick positions.
pub struct Ticks {
    /// Tick values (same unit as the bounds).
    pub values: Vec<f64>,
    /// Step between ticks.
    pub step: f64,
}

/// "Nice" ticks (1, 2, 5 × 10^k) inside `[lo, hi]`, about `target` of them.
pub fn nice_ticks(lo: f64, hi: f64, target: f64) -> Ticks {
    let span = hi - lo;
    if !(span > 0.0) || !span.is_finite() {
        return Ticks { values: vec![lo], step: 1.0 };
    }
    let raw = span / target.max(1.0);
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * mag).find(|&s| s >= raw * 0.999).unwrap_or(10.0 * mag);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let values = (first..=last).map(|i| i as f64 * step).collect();
    Ticks { values, step }
}

/// A tick label with as many decimals as the step needs.
pub fn tick_label(x: f64, step: f64) -> String {
    let decimals = (0..6)
        .find(|&d| {
            let scaled = step * 10f64.powi(d as i32);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0)
        })
        .unwrap_or(6);
    let mut s = num(x, decimals);
    if s == "-0" {
        s = "0".into();
    }
    s
}

/// Greedy word wrap to `width` characters.
pub fn wrap(s: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    for w in s.split_whitespace() {
        if !cur.is_empty() && cur.chars().count() + 1 + w.chars().count() > width {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(w);
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}
