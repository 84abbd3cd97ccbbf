//! The plots of a batch (SVG, with the helpers of [`crate::export::svg`]): the success
//! probability against the swept parameter with its 95 % Wilson band per policy
//! (`success.svg`; with no sweep, one interval per policy), and with two swept parameters one
//! heat map per policy (`heatmap-<policy>.svg`). Only sweeps of more than one value count as
//! swept here (`--sweep kappa=3e5` fixes a value); three get no plot (summary.csv has it all).

use super::{BatchSpec, Policy, SummaryRow};
use crate::export::svg::page::{nice_ticks, tick_label};
use crate::export::svg::writer::{PathData, Svg, num};

/// Plot width and height (px).
const W: f64 = 900.0;
const H: f64 = 560.0;
/// Plot margins (px): left, right, top, bottom.
const MARGIN: (f64, f64, f64, f64) = (80.0, 170.0, 56.0, 70.0);

const CSS: &str = ".bg{fill:#fff}text{fill:#111}.title{font-size:17px;font-weight:bold}.lbl{font-size:14px}\
.tick{font-size:12px;fill:#333}.note{font-size:12px;fill:#555;font-style:italic}\
.frame{fill:none;stroke:#222;stroke-width:1}.grid{fill:none;stroke:#ddd;stroke-width:1}\
.line{fill:none;stroke-width:2}.band{stroke:none;fill-opacity:0.18}.cell{stroke:#fff;stroke-width:1}";

/// The colour of a policy's curve.
fn colour(p: Policy) -> &'static str {
    match p {
        Policy::Eq3 => "#1f5fa8",
        Policy::Nearest => "#c23b22",
        Policy::Spread => "#2b8a3e",
    }
}

/// Every plot of a batch: `(file name, bytes)`.
pub fn plots(scenario: &str, spec: &BatchSpec, rows: &[SummaryRow]) -> Vec<(String, Vec<u8>)> {
    let varying: Vec<usize> = (0..spec.sweeps.len()).filter(|&k| spec.sweeps[k].values.len() > 1).collect();
    match varying.as_slice() {
        [] => vec![("success.svg".to_owned(), success(scenario, spec, rows, None).into_bytes())],
        &[k] => vec![("success.svg".to_owned(), success(scenario, spec, rows, Some(k)).into_bytes())],
        &[kx, ky] => spec
            .policies
            .iter()
            .map(|&p| (format!("heatmap-{p}.svg"), heat_map(scenario, spec, rows, p, (kx, ky)).into_bytes()))
            .collect(),
        _ => Vec::new(),
    }
}

fn frame(svg: &mut Svg, title: &str, x_label: &str, y_label: &str) {
    let (l, r, t, b) = MARGIN;
    svg.text((W / 2.0 - (r - l) / 2.0, 28.0), title, "title", "text-anchor=\"middle\"");
    svg.text((l + (W - l - r) / 2.0, H - 22.0), x_label, "lbl", "text-anchor=\"middle\"");
    let (lx, ly) = (22.0, t + (H - t - b) / 2.0);
    svg.text((lx, ly), y_label, "lbl", &format!("text-anchor=\"middle\" transform=\"rotate(-90 {} {})\"", num(lx, 1), num(ly, 1)));
}

/// Success probability against swept parameter `swept` (an index of `spec.sweeps`), or per
/// policy without one.
fn success(scenario: &str, spec: &BatchSpec, rows: &[SummaryRow], swept: Option<usize>) -> String {
    let (l, r, t, b) = MARGIN;
    let (pw, ph) = (W - l - r, H - t - b);
    let mut svg = Svg::new(W, H, CSS);
    let runs = spec.runs;
    let sweep = swept.map(|k| &spec.sweeps[k]);
    let x_name = sweep.map_or("policy".to_owned(), |w| w.param.as_str().to_owned());
    frame(
        &mut svg,
        &format!("{scenario}: success probability ({runs} runs per point, 95 % Wilson interval)"),
        &x_name,
        "P(every target destroyed)",
    );
    // y from a round value below the lowest interval (tenths) up to 1.
    let lowest = rows.iter().map(|r| r.success_lo).fold(1.0, f64::min);
    let y_lo = ((lowest * 10.0).floor() / 10.0).min(0.9);
    let y = |p: f64| t + (1.0 - p) / (1.0 - y_lo) * ph;
    let mut grid = PathData::new();
    let ticks = nice_ticks(y_lo, 1.0, 8.0);
    for &v in &ticks.values {
        grid.segment((l, y(v)), (l + pw, y(v)));
        svg.text((l - 8.0, y(v) + 4.0), &tick_label(v, ticks.step), "tick", "text-anchor=\"end\"");
    }
    // x positions: the swept values, or one slot per policy.
    let xs: Vec<f64> = match sweep {
        Some(w) => w.values.clone(),
        None => (0..spec.policies.len()).map(|k| k as f64).collect(),
    };
    let (x_lo, x_hi) = (xs.first().copied().unwrap_or(0.0), xs.last().copied().unwrap_or(1.0));
    let (x_lo, x_hi) = if x_hi > x_lo { (x_lo, x_hi) } else { (x_lo - 0.5, x_hi + 0.5) };
    let pad = 0.04 * (x_hi - x_lo);
    let x = |v: f64| l + (v - x_lo + pad) / (x_hi - x_lo + 2.0 * pad) * pw;
    if sweep.is_none() {
        for (k, p) in spec.policies.iter().enumerate() {
            svg.text((x(k as f64), t + ph + 18.0), p.as_str(), "tick", "text-anchor=\"middle\"");
        }
    } else {
        for v in nice_ticks(x_lo, x_hi, 8.0).values {
            grid.segment((x(v), t), (x(v), t + ph));
            svg.text((x(v), t + ph + 18.0), &tick_label(v, nice_ticks(x_lo, x_hi, 8.0).step), "tick", "text-anchor=\"middle\"");
        }
    }
    svg.path(&grid, "grid", "");
    svg.rect(l, t, pw, ph, "frame");
    for (k, &p) in spec.policies.iter().enumerate() {
        let c = colour(p);
        let pts: Vec<(f64, &SummaryRow)> = rows
            .iter()
            .filter(|row| row.policy == p)
            .map(|row| (swept.and_then(|i| row.params.get(i)).map_or(k as f64, |v| v.1), row))
            .collect();
        if sweep.is_none() {
            for &(v, row) in &pts {
                let mut bar = PathData::new();
                bar.segment((x(v), y(row.success_lo)), (x(v), y(row.success_hi)));
                bar.segment((x(v) - 8.0, y(row.success_lo)), (x(v) + 8.0, y(row.success_lo)));
                bar.segment((x(v) - 8.0, y(row.success_hi)), (x(v) + 8.0, y(row.success_hi)));
                svg.path(&bar, "line", &format!("stroke=\"{c}\""));
                svg.circle((x(v), y(row.success)), 5.0, "");
                svg.text((x(v) + 12.0, y(row.success) + 4.0), &format!("{:.3}", row.success), "tick", "");
            }
        } else {
            let mut band: Vec<(f64, f64)> = pts.iter().map(|&(v, row)| (x(v), y(row.success_hi))).collect();
            band.extend(pts.iter().rev().map(|&(v, row)| (x(v), y(row.success_lo))));
            svg.polygon(&band, "band", &format!("fill=\"{c}\""));
            let mut line = PathData::new();
            for (i, &(v, row)) in pts.iter().enumerate() {
                if i == 0 {
                    line.move_to((x(v), y(row.success)));
                } else {
                    line.line_to((x(v), y(row.success)));
                }
            }
            svg.path(&line, "line", &format!("stroke=\"{c}\""));
        }
        let ky = t + 20.0 + 22.0 * k as f64;
        let mut key = PathData::new();
        key.segment((l + pw + 16.0, ky - 4.0), (l + pw + 40.0, ky - 4.0));
        svg.path(&key, "line", &format!("stroke=\"{c}\""));
        svg.text((l + pw + 46.0, ky), p.as_str(), "lbl", "");
    }
    svg.finish()
}

/// A white-to-blue ramp for a probability in [0, 1].
fn ramp(p: f64) -> String {
    let p = p.clamp(0.0, 1.0);
    let ch = |a: f64, b: f64| (a + (b - a) * p).round() as u8;
    format!("#{:02x}{:02x}{:02x}", ch(247.0, 8.0), ch(251.0, 48.0), ch(255.0, 107.0))
}

/// Success probability over two swept parameters for one policy.
fn heat_map(scenario: &str, spec: &BatchSpec, rows: &[SummaryRow], policy: Policy, (kx, ky): (usize, usize)) -> String {
    let (l, r, t, b) = MARGIN;
    let (pw, ph) = (W - l - r, H - t - b);
    let (wx, wy) = (&spec.sweeps[kx], &spec.sweeps[ky]);
    let mut svg = Svg::new(W, H, CSS);
    frame(&mut svg, &format!("{scenario}: success probability, policy {policy} ({} runs per cell)", spec.runs), wx.param.as_str(), wy.param.as_str());
    let (nx, ny) = (wx.values.len(), wy.values.len());
    let (cw, chh) = (pw / nx as f64, ph / ny as f64);
    for row in rows.iter().filter(|row| row.policy == policy) {
        let (Some(vx), Some(vy)) = (row.params.get(kx), row.params.get(ky)) else { continue };
        let (Some(i), Some(j)) = (wx.values.iter().position(|&v| v == vx.1), wy.values.iter().position(|&v| v == vy.1)) else {
            continue;
        };
        let (cx, cy) = (l + i as f64 * cw, t + (ny - 1 - j) as f64 * chh);
        svg.rect_styled(cx, cy, cw, chh, "cell", &format!("fill=\"{}\"", ramp(row.success)));
        if nx * ny <= 400 {
            let ink = if row.success > 0.55 { "fill=\"#fff\"" } else { "" };
            svg.text((cx + cw / 2.0, cy + chh / 2.0 + 4.0), &format!("{:.2}", row.success), "tick", &format!("text-anchor=\"middle\" {ink}"));
        }
    }
    let every = |n: usize| n.div_ceil(12).max(1);
    for (i, v) in wx.values.iter().enumerate().step_by(every(nx)) {
        svg.text((l + (i as f64 + 0.5) * cw, t + ph + 18.0), &format!("{v}"), "tick", "text-anchor=\"middle\"");
    }
    for (j, v) in wy.values.iter().enumerate().step_by(every(ny)) {
        svg.text((l - 8.0, t + (ny as f64 - j as f64 - 0.5) * chh + 4.0), &format!("{v}"), "tick", "text-anchor=\"end\"");
    }
    svg.rect(l, t, pw, ph, "frame");
    // Colour key.
    let kx = l + pw + 24.0;
    for k in 0..10 {
        let p = (k as f64 + 0.5) / 10.0;
        svg.rect_styled(kx, t + (9 - k) as f64 * 24.0, 24.0, 24.0, "cell", &format!("fill=\"{}\"", ramp(p)));
    }
    svg.text((kx + 30.0, t + 12.0), "1", "tick", "");
    svg.text((kx + 30.0, t + 240.0), "0", "tick", "");
    svg.text((kx, t + 262.0), "P(success)", "tick", "");
    svg.finish()
}
