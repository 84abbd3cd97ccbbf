// uavcoop workbench: draws GET /api/view on a canvas, plays the simulation back, sends pop-ups
// (POST /api/popup) and scenario edits (PUT /api/scenario). Plain JavaScript, no dependencies.
'use strict';
(() => {
  const $ = (id) => document.getElementById(id);
  const canvas = $('map');
  const ctx = canvas.getContext('2d');
  const PALETTE = ['#f5c542', '#7fd1ff', '#b388ff', '#69f0ae', '#ff8a65', '#f48fb1', '#aed581', '#4dd0e1', '#ffd180', '#e0e0e0'];
  const PICK_PX = 8;          // hover and drag reach (CSS px)
  const CLICK_PX = 4;         // a press that moves less than this is a click
  const ARC_STEP_RAD = 0.08;  // arcs drawn as chords of at most this turn

  // What tests and users' scripts may read (README "Workbench").
  const api = {
    ready: false,
    routes: 0,
    // World metres → viewport pixels (what page.mouse.click takes).
    worldToScreen: (p) => {
      const r = canvas.getBoundingClientRect();
      const [x, y] = toScreen(p[0], p[1]);
      return [r.left + x, r.top + y];
    },
    timings: {},
    view: null,
  };
  window.uavcoop = api;

  let view = null;          // GET /api/view
  let scenario = null;      // GET /api/scenario (what a drag edits and PUTs back)
  let flights = [];         // per UAV: [{t0, t1, speed, target, pieces, poly}]
  let endTime = 0;
  let t = 0;
  let playing = false;
  let cam = { s: 1, x0: 0, y0: 0 };  // px per metre; world x at the left edge, world y at the top edge
  let camVersion = 0;
  let base = { key: '', canvas: document.createElement('canvas') };
  let busy = false;

  // ---------- geometry ----------
  function toScreen(x, y) { return [(x - cam.x0) * cam.s, (cam.y0 - y) * cam.s]; }
  function toWorld(px, py) { return [px / cam.s + cam.x0, cam.y0 - py / cam.s]; }

  // Pose at arc length s along one line/arc piece (SPEC §1: heading from +x towards +y).
  function piecePose(p, s) {
    const h = p.heading, k = p.curvature;
    if (Math.abs(k) < 1e-12) return [p.start[0] + s * Math.cos(h), p.start[1] + s * Math.sin(h), h];
    const h1 = h + k * s;
    return [p.start[0] + (Math.sin(h1) - Math.sin(h)) / k, p.start[1] - (Math.cos(h1) - Math.cos(h)) / k, h1];
  }

  function trajectoryPose(pieces, s) {
    let acc = 0;
    for (const p of pieces) {
      if (s <= acc + p.length) return piecePose(p, Math.max(0, s - acc));
      acc += p.length;
    }
    const last = pieces[pieces.length - 1];
    return last ? piecePose(last, last.length) : null;
  }

  function polyline(pieces) {
    const pts = [];
    for (const p of pieces) {
      const n = Math.max(1, Math.ceil(Math.abs(p.curvature * p.length) / ARC_STEP_RAD));
      for (let i = 0; i <= n; i++) {
        const q = piecePose(p, (p.length * i) / n);
        pts.push(q[0], q[1]);
      }
    }
    return pts;
  }

  const totalLength = (pieces) => pieces.reduce((a, p) => a + p.length, 0);

  // A trajectory piece from GET /api/view (`[x, y, heading, length, curvature]`) or from a
  // sim.json route (`{start, heading, length, curvature, ...}`).
  const toPiece = (p) => (Array.isArray(p) ? { start: [p[0], p[1]], heading: p[2], length: p[3], curvature: p[4] } : p);
  const routePieces = (r) => (r.pieces || r.trajectory).map(toPiece);

  // ---------- the mission as flights ----------
  function buildFlights() {
    const s = view.scenario;
    const uavIndex = new Map(s.uav.map((u, i) => [u.id, i]));
    const targetIndex = new Map(s.target.map((x, j) => [x.id, j]));
    flights = s.uav.map(() => []);
    const start = (i, t0, pieces, target) => {
      const fl = flights[i];
      if (fl.length) fl[fl.length - 1].t1 = Math.min(fl[fl.length - 1].t1, t0);
      fl.push({ t0, t1: Infinity, speed: s.uav[i].speed, target, pieces, poly: polyline(pieces), length: totalLength(pieces) });
    };
    const stop = (i, t1) => { const fl = flights[i]; if (fl.length) fl[fl.length - 1].t1 = t1; };
    for (const r of view.routes) start(uavIndex.get(r.uav), 0, routePieces(r), targetIndex.get(r.target));
    for (const e of view.events) {
      if (e.kind === 'replan' || e.kind === 'reassign') {
        for (const r of e.routes) start(uavIndex.get(r.uav), e.t, routePieces(r), targetIndex.get(r.target));
      } else if (e.kind === 'strike' || e.kind === 'hold' || e.kind === 'loss') {
        stop(uavIndex.get(e.uav), e.t);
      } else if (e.kind === 'loiter') {
        const i = uavIndex.get(e.uav);
        const pose = poseAt(i, e.t);
        if (pose) {
          const r = s.uav[i].min_turn_radius;
          const circle = [{ kind: 'arc', start: [pose[0], pose[1]], heading: pose[2], length: 2 * Math.PI * r, curvature: 1 / r }];
          start(i, e.t, circle, targetIndex.get(e.target));
          flights[i][flights[i].length - 1].loop = true;
        }
      }
    }
  }

  function flightAt(i, time) {
    const fl = flights[i];
    let f = null;
    for (const x of fl) if (x.t0 <= time) f = x;
    return f;
  }

  // Pose of UAV i at `time` ([x, y, heading]); null before it flies (idle UAVs: their start).
  function poseAt(i, time) {
    const f = flightAt(i, time);
    const u = view.scenario.uav[i];
    if (!f) return [u.position[0], u.position[1], u.heading];
    const tt = Math.min(time, f.t1);
    let s = f.speed * (tt - f.t0);
    if (f.loop) s = s % f.length;
    return trajectoryPose(f.pieces, Math.min(s, f.length));
  }

  const firstDetection = () => {
    const e = view.events.find((x) => x.kind === 'popup_detected');
    return e ? e.t : Infinity;
  };

  // ---------- camera ----------
  function resize() {
    const dpr = window.devicePixelRatio || 1;
    const r = canvas.getBoundingClientRect();
    canvas.width = Math.max(1, Math.round(r.width * dpr));
    canvas.height = Math.max(1, Math.round(r.height * dpr));
    camVersion++;
  }

  function fit() {
    const r = canvas.getBoundingClientRect();
    const g = view.scenario.region;
    const w = g.max[0] - g.min[0], h = g.max[1] - g.min[1];
    const pad = 20;
    cam.s = Math.min((r.width - 2 * pad) / w, (r.height - 2 * pad) / h);
    cam.x0 = g.min[0] - (r.width / cam.s - w) / 2;
    cam.y0 = g.max[1] + (r.height / cam.s - h) / 2;
    camVersion++;
  }

  // ---------- drawing ----------
  // The static layer (region, no-fly triangles, Delaunay edges, threats): drawn once per plan
  // and camera, then copied under every frame.
  function drawBase(tri) {
    const dpr = window.devicePixelRatio || 1;
    const showHeat = $('show-heat').checked && heat.version === api.viewVersion;
    const key = `${camVersion}|${tri === view.triangulation ? 0 : 1}|${$('show-edges').checked}|${$('show-nofly').checked}|${showHeat}|${api.viewVersion}`;
    if (base.key === key) return base.canvas;
    const c = base.canvas;
    c.width = canvas.width; c.height = canvas.height;
    const b = c.getContext('2d');
    b.setTransform(dpr, 0, 0, dpr, 0, 0);
    b.fillStyle = '#0c1117';
    b.fillRect(0, 0, c.width, c.height);
    const g = view.scenario.region;
    const [ax, ay] = toScreen(g.min[0], g.max[1]);
    const [bx, by] = toScreen(g.max[0], g.min[1]);
    b.fillStyle = '#131c26';
    b.fillRect(ax, ay, bx - ax, by - ay);
    if (showHeat) {
      const [hx, hy] = toScreen(heat.region[0], heat.region[3]);
      const [kx, ky] = toScreen(heat.region[2], heat.region[1]);
      b.imageSmoothingEnabled = true;
      b.drawImage(heat.image, hx, hy, kx - hx, ky - hy);
    }
    const V = tri.vertices.map((v) => toScreen(v[0], v[1]));
    if ($('show-nofly').checked) {
      b.fillStyle = 'rgba(224, 82, 74, 0.28)';
      b.beginPath();
      tri.triangles.forEach((f, k) => {
        if (!tri.no_fly[k]) return;
        b.moveTo(V[f[0]][0], V[f[0]][1]); b.lineTo(V[f[1]][0], V[f[1]][1]); b.lineTo(V[f[2]][0], V[f[2]][1]); b.closePath();
      });
      b.fill();
    }
    if ($('show-edges').checked) {
      b.strokeStyle = 'rgba(120, 150, 180, 0.35)';
      b.lineWidth = 0.6;
      b.beginPath();
      const E = edgesOf(tri);
      for (let k = 0; k < E.length; k += 2) {
        const p = E[k], q = E[k + 1];
        b.moveTo(V[p][0], V[p][1]); b.lineTo(V[q][0], V[q][1]);
      }
      b.stroke();
    }
    b.fillStyle = '#e0524a';
    const rr = Math.max(1.2, Math.min(3, cam.s * 60));
    b.beginPath();
    for (const th of view.scenario.threat) {
      const [x, y] = toScreen(th.position[0], th.position[1]);
      b.moveTo(x + rr, y); b.arc(x, y, rr, 0, 2 * Math.PI);
    }
    b.fill();
    b.strokeStyle = '#5b6b7c';
    b.lineWidth = 1;
    b.strokeRect(ax, ay, bx - ax, by - ay);
    base.key = key;
    return c;
  }

  // The optional heat map (GET /api/heatmap: log10 J on a grid), fetched once per mission
  // and drawn as an image under the static layer: dark blue (low) to yellow (high), between
  // the 5th and 99.5th percentiles of the grid.
  const heat = { image: null, region: null, version: -1 };
  async function loadHeat() {
    if (heat.version === api.viewVersion) return;
    const h = await fetchJson('/api/heatmap');
    const finite = h.log10_j.filter((v) => v !== null).sort((a, b) => a - b);
    const q = (f) => finite[Math.round((finite.length - 1) * f)];
    const lo = finite.length ? q(0.05) : 0, hi = finite.length ? q(0.995) : 1;
    const img = document.createElement('canvas');
    img.width = h.cols; img.height = h.rows;
    const g = img.getContext('2d');
    const data = g.createImageData(h.cols, h.rows);
    h.log10_j.forEach((v, k) => {
      const u = v === null ? 0 : Math.min(1, Math.max(0, (v - lo) / Math.max(hi - lo, 1e-12)));
      data.data[4 * k] = Math.round(20 + 235 * u);
      data.data[4 * k + 1] = Math.round(40 + 180 * u * u);
      data.data[4 * k + 2] = Math.round(110 * (1 - u));
      data.data[4 * k + 3] = v === null ? 0 : Math.round(60 + 120 * u);
    });
    g.putImageData(data, 0, 0);
    heat.image = img; heat.region = h.region; heat.version = api.viewVersion;
  }

  // Each Delaunay edge once (an interior edge borders two triangles), as vertex index pairs.
  function edgesOf(tri) {
    if (tri.edges) return tri.edges;
    const n = tri.vertices.length, seen = new Set(), out = [];
    for (const f of tri.triangles) {
      for (let e = 0; e < 3; e++) {
        const p = Math.min(f[e], f[(e + 1) % 3]), q = Math.max(f[e], f[(e + 1) % 3]);
        const key = p * n + q;
        if (!seen.has(key)) { seen.add(key); out.push(p, q); }
      }
    }
    tri.edges = out;
    return out;
  }

  function color(target) { return PALETTE[target % PALETTE.length]; }

  function strokePoly(poly, from, to) {
    ctx.beginPath();
    for (let k = from; k < to; k += 2) {
      const [x, y] = toScreen(poly[k], poly[k + 1]);
      if (k === from) ctx.moveTo(x, y); else ctx.lineTo(x, y);
    }
    ctx.stroke();
  }

  function drawFrame() {
    if (!view) return;
    const dpr = window.devicePixelRatio || 1;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    const tri = view.final_triangulation && t >= firstDetection() ? view.final_triangulation : view.triangulation;
    ctx.drawImage(drawBase(tri), 0, 0);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const s = view.scenario;
    // Pop-up threats: hollow until detected.
    const detected = new Map();
    for (const e of view.events) if (e.kind === 'popup_detected') detected.set(e.popup, e.t);
    s.popup.forEach((p, k) => {
      const [x, y] = toScreen(p.position[0], p.position[1]);
      const known = detected.has(k) && detected.get(k) <= t;
      ctx.strokeStyle = k >= view.file_popups ? '#ff4fd8' : '#ff9f43';
      ctx.fillStyle = ctx.strokeStyle;
      ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(x, y, 5, 0, 2 * Math.PI);
      if (known) ctx.fill(); else ctx.stroke();
    });
    // Trajectories: the flight each UAV follows now (and, faint, those it left).
    let drawn = 0;
    flights.forEach((fl, i) => {
      fl.forEach((f) => {
        const current = f.t0 <= t && t < f.t1 || (f === fl[fl.length - 1] && f.t0 <= t);
        if (f.t0 > t) return;
        ctx.strokeStyle = color(f.target);
        ctx.globalAlpha = current ? 0.95 : 0.3;
        ctx.lineWidth = current ? 2 : 1;
        ctx.setLineDash(current ? [] : [4, 4]);
        strokePoly(f.poly, 0, f.poly.length);
        if (current) drawn++;
      });
    });
    ctx.setLineDash([]);
    ctx.globalAlpha = 1;
    if ($('show-waypoints').checked) {
      ctx.strokeStyle = 'rgba(255,255,255,0.5)';
      ctx.lineWidth = 1;
      for (const r of view.routes) {
        const u = s.uav.find((x) => x.id === r.uav);
        const tg = s.target.find((x) => x.id === r.target);
        const pts = [u.position, ...r.midpoints, tg.position];
        ctx.beginPath();
        pts.forEach((p, k) => { const [x, y] = toScreen(p[0], p[1]); if (k) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
        ctx.stroke();
      }
    }
    // Targets.
    s.target.forEach((tg, j) => {
      const [x, y] = toScreen(tg.position[0], tg.position[1]);
      ctx.fillStyle = color(j);
      ctx.fillRect(x - 6, y - 6, 12, 12);
      const dt = view.summary.destroyed[tg.id];
      if (dt !== undefined && dt <= t) {
        ctx.strokeStyle = '#fff'; ctx.lineWidth = 2;
        ctx.beginPath(); ctx.moveTo(x - 8, y - 8); ctx.lineTo(x + 8, y + 8); ctx.moveTo(x + 8, y - 8); ctx.lineTo(x - 8, y + 8); ctx.stroke();
      }
      ctx.fillStyle = '#dde3ea';
      ctx.font = '11px system-ui';
      ctx.fillText(tg.id, x + 8, y - 8);
    });
    // UAV glyphs.
    s.uav.forEach((u, i) => {
      const f = flightAt(i, t);
      const gone = f && t >= f.t1 && f === flights[i][flights[i].length - 1];
      const p = poseAt(i, t);
      if (!p) return;
      const [x, y] = toScreen(p[0], p[1]);
      const h = -p[2];  // screen y points down
      ctx.save();
      ctx.translate(x, y); ctx.rotate(h);
      ctx.fillStyle = f ? color(f.target) : '#9e9e9e';
      ctx.globalAlpha = gone ? 0.35 : 1;
      ctx.beginPath(); ctx.moveTo(9, 0); ctx.lineTo(-6, 5); ctx.lineTo(-3, 0); ctx.lineTo(-6, -5); ctx.closePath();
      ctx.fill();
      ctx.strokeStyle = '#0c1117'; ctx.lineWidth = 1; ctx.stroke();
      ctx.restore();
      ctx.fillStyle = '#dde3ea';
      ctx.font = '11px system-ui';
      ctx.fillText(u.id, x + 8, y + 12);
    });
    api.routes = drawn;
    $('clock').textContent = `t = ${t.toFixed(1)} s of ${endTime.toFixed(1)}`;
    $('time').value = String(t);
    drawTimeline();
    markEvents();
  }

  function drawTimeline() {
    const c = $('timeline');
    const w = c.clientWidth, h = c.clientHeight;
    if (!w) return;
    const dpr = window.devicePixelRatio || 1;
    if (c.width !== Math.round(w * dpr)) { c.width = Math.round(w * dpr); c.height = Math.round(h * dpr); }
    const g = c.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    g.fillStyle = '#223042'; g.fillRect(0, h / 2 - 1, w, 2);
    const colors = { popup_detected: '#ff9f43', replan: '#7fd1ff', strike: '#f5c542', target_destroyed: '#e0524a', reassign: '#b388ff', loiter: '#9e9e9e', hold: '#9e9e9e', end: '#dde3ea' };
    for (const e of view.events) {
      const x = endTime > 0 ? (e.t / endTime) * (w - 4) + 2 : 2;
      g.fillStyle = colors[e.kind] || '#fff';
      g.fillRect(x - 1, 3, 2, h - 6);
    }
    g.fillStyle = '#fff';
    const x = endTime > 0 ? (t / endTime) * (w - 4) + 2 : 2;
    g.fillRect(x - 1, 0, 2, h);
  }

  let lastMarked = -1;
  function markEvents() {
    const items = $('events').children;
    let n = 0;
    for (const e of view.events) if (e.t <= t) n++;
    if (n === lastMarked) return;
    lastMarked = n;
    for (let k = 0; k < items.length; k++) items[k].classList.toggle('past', k < n);
  }

  // ---------- panels ----------
  function describe(e) {
    switch (e.kind) {
      case 'popup_detected': return `pop-up ${e.popup} detected${e.by ? ' by ' + e.by : ''} at [${e.threat.position.map((v) => v.toFixed(0))}]`;
      case 'replan': return `replan of ${e.routes.length} UAVs (${(1e3 * e.compute_s).toFixed(1)} ms)`;
      case 'reassign': return `reassign ${e.routes.map((r) => r.uav + '→' + r.target).join(' ')} (${(1e3 * e.compute_s).toFixed(1)} ms)`;
      case 'strike': return `${e.uav} strikes ${e.target}${e.hit === false ? ' (no kill)' : ''}`;
      case 'loss': return `${e.uav} lost at [${e.position.map((v) => v.toFixed(0))}]`;
      case 'target_destroyed': return `${e.target} destroyed`;
      case 'loiter': return `${e.uav} loiters (${e.target} gone, no route)`;
      case 'hold': return `${e.uav} holds`;
      case 'end': return `end: ${e.status}`;
      default: return e.kind;
    }
  }

  function fillPanels() {
    const s = view.scenario;
    $('name').textContent = `${s.name}: ${s.uav.length} UAVs, ${s.target.length} targets, ${s.threat.length} threats, ${s.popup.length} pop-ups`;
    $('status').textContent = `ends at ${view.summary.end_time.toFixed(1)} s: ${view.summary.reason}`;
    const tb = $('assignment').querySelector('tbody');
    tb.textContent = '';
    const a = view.assignment;
    if (a) {
      a.targets.forEach((id, i) => {
        const j = s.target.findIndex((x) => x.id === id);
        const tr = document.createElement('tr');
        const cell = (text, cls) => { const td = document.createElement('td'); td.textContent = text; if (cls) td.className = cls; tr.appendChild(td); return td; };
        cell(s.uav[i].id);
        const td = cell(id === null ? 'none' : id);
        if (j >= 0) { const sw = document.createElement('span'); sw.className = 'swatch'; sw.style.background = color(j); td.prepend(sw); }
        const mt = j >= 0 ? view.costs.mu_threat[i][j] : null;
        const ml = j >= 0 ? view.costs.mu_length[i][j] : null;
        cell(mt === null ? '–' : mt.toFixed(4), 'num');
        cell(ml === null ? '–' : ml.toFixed(4), 'num');
        tb.appendChild(tr);
      });
      $('objective').textContent = `objective f = ${a.objective.toFixed(6)} (pattern ${JSON.stringify(a.pattern)})`;
    } else {
      $('objective').textContent = 'no assignment';
    }
    drawPatterns();
    const ol = $('events');
    ol.textContent = '';
    lastMarked = -1;
    for (const e of view.events) {
      const li = document.createElement('li');
      li.textContent = `${e.t.toFixed(1).padStart(7)} s  ${describe(e)}`;
      li.addEventListener('click', () => { t = e.t; playing = false; $('play').textContent = 'play'; drawFrame(); });
      ol.appendChild(li);
    }
    const geo = !!s.origin;
    for (const id of ['dl-geojson', 'dl-qgc']) {
      $(id).disabled = !geo;
      $(id).title = geo ? 'ground-station files of the t = 0 plan' : 'disabled: the scenario has no geographic origin (add an [origin] table with lat, lon, alt)';
    }
  }

  function drawPatterns() {
    const c = $('patterns');
    const g = c.getContext('2d');
    g.clearRect(0, 0, c.width, c.height);
    const rows = (view.assignment && view.assignment.patterns || []).filter((r) => r.objective !== null && r.objective !== undefined);
    if (!rows.length) { g.fillStyle = '#8fa3b8'; g.fillText('no pattern table', 10, 20); return; }
    const maxF = Math.max(...rows.map((r) => r.objective));
    const minF = Math.min(...rows.map((r) => r.objective));
    const w = c.width - 40, h = c.height - 40;
    const bw = Math.max(2, w / rows.length - 2);
    g.font = '9px system-ui';
    rows.forEach((r, k) => {
      const x = 30 + k * (w / rows.length);
      const bh = maxF > 0 ? (r.objective / maxF) * h : 0;
      g.fillStyle = r.objective === minF ? '#f5c542' : '#4f6a86';
      g.fillRect(x, 10 + h - bh, bw, bh);
      if (rows.length <= 24) {
        g.save(); g.translate(x + bw / 2, 14 + h); g.rotate(Math.PI / 4);
        g.fillStyle = '#8fa3b8'; g.fillText(r.pattern.join(','), 0, 0); g.restore();
      }
    });
    g.fillStyle = '#8fa3b8';
    g.fillText(maxF.toFixed(2), 0, 14);
    g.fillText('0', 18, 10 + h);
  }

  // ---------- loading ----------
  async function fetchJson(url, init) {
    const r = await fetch(url, init);
    const body = await r.json();
    if (!r.ok) { const e = new Error(body.error || r.statusText); e.body = body; e.status = r.status; throw e; }
    return body;
  }

  async function load(first) {
    const t0 = performance.now();
    const [v, sc] = await Promise.all([fetchJson('/api/view'), fetchJson('/api/scenario')]);
    const fetched = performance.now();
    view = v; scenario = sc;
    api.view = view;
    api.viewVersion = (api.viewVersion || 0) + 1;
    endTime = view.summary.end_time;
    $('time').max = String(endTime);
    t = Math.min(t, endTime);
    buildFlights();
    if (first) { resize(); fit(); }
    const built = performance.now();
    fillPanels();
    const filled = performance.now();
    drawFrame();
    if ($('show-heat').checked) loadHeat().then(drawFrame, (e) => message(`heat map: ${e.message}`, 'error'));
    const now = performance.now();
    api.timings.load = { fetch_ms: fetched - t0, flights_ms: built - fetched, panels_ms: filled - built, draw_ms: now - filled };
    api.timings.load_ms = now - t0;
  }

  function message(text, kind) {
    const m = $('message');
    m.textContent = text;
    m.className = kind || '';
  }

  // ---------- interaction ----------
  function nearest(px, py) {
    const s = view.scenario;
    let best = null, bestD = PICK_PX * PICK_PX;
    const consider = (kind, index, x, y) => {
      const [sx, sy] = toScreen(x, y);
      const d = (sx - px) ** 2 + (sy - py) ** 2;
      if (d <= bestD) { bestD = d; best = { kind, index }; }
    };
    s.threat.forEach((th, k) => consider('threat', k, th.position[0], th.position[1]));
    s.popup.forEach((p, k) => consider('popup', k, p.position[0], p.position[1]));
    s.target.forEach((tg, j) => consider('target', j, tg.position[0], tg.position[1]));
    s.uav.forEach((u, i) => { const p = poseAt(i, t); if (p) consider('uav', i, p[0], p[1]); });
    return best;
  }

  function threatCost(x, y) {
    let j = 0;
    const add = (p, s) => { const d2 = (p[0] - x) ** 2 + (p[1] - y) ** 2; j += s / (d2 * d2); };
    for (const th of view.scenario.threat) add(th.position, th.strength);
    const detected = new Set(view.events.filter((e) => e.kind === 'popup_detected' && e.t <= t).map((e) => e.popup));
    view.scenario.popup.forEach((p, k) => { if (detected.has(k)) add(p.position, p.strength); });
    return j;
  }

  function tooltip(px, py) {
    const tip = $('tooltip');
    if (!view) return;
    const [x, y] = toWorld(px, py);
    const n = nearest(px, py);
    const s = view.scenario;
    let text = `x ${x.toFixed(0)} m, y ${y.toFixed(0)} m\nJ = ${threatCost(x, y).toExponential(3)}`;
    if (n && n.kind === 'uav') {
      const u = s.uav[n.index], p = poseAt(n.index, t), f = flightAt(n.index, t);
      text = `${u.id} → ${f ? s.target[f.target].id : 'idle'}\nheading ${(p[2] * 180 / Math.PI).toFixed(1)}°, V ${u.speed} m/s, alt ${u.altitude} m\n` + text;
    } else if (n && n.kind === 'target') {
      const tg = s.target[n.index];
      const d = view.summary.destroyed[tg.id];
      text = `${tg.id}${d !== undefined ? ` destroyed at ${d.toFixed(1)} s` : ''}\n` + text;
    } else if (n && n.kind === 'threat') {
      text = `threat ${n.index}, strength ${s.threat[n.index].strength}\n` + text;
    } else if (n && n.kind === 'popup') {
      const p = s.popup[n.index];
      text = `pop-up ${n.index}${n.index >= view.file_popups ? ' (added)' : ''}, ${p.time === null ? 'sensed' : 'known at ' + p.time + ' s'}\n` + text;
    }
    tip.textContent = text;
    tip.hidden = false;
    tip.style.left = `${px + 14}px`;
    tip.style.top = `${py + 14}px`;
  }

  // A decision answered by POST /api/popup (sim.json's event), drawn at once: each routed UAV
  // leaves its flight at the decision's time for the new one. The whole mission follows.
  function applyDecision(ev, position) {
    const s = view.scenario;
    const uavIndex = new Map(s.uav.map((u, i) => [u.id, i]));
    const targetIndex = new Map(s.target.map((x, j) => [x.id, j]));
    for (const r of ev.routes) {
      const i = uavIndex.get(r.uav);
      const fl = flights[i].filter((f) => f.t0 < ev.t);
      if (fl.length) fl[fl.length - 1].t1 = ev.t;
      const pieces = routePieces(r);
      fl.push({ t0: ev.t, t1: Infinity, speed: s.uav[i].speed, target: targetIndex.get(r.target), pieces, poly: polyline(pieces), length: totalLength(pieces) });
      flights[i] = fl;
    }
    s.popup.push({ position, strength: 1, time: ev.t });
    view.events.push({ t: ev.t, kind: 'popup_detected', popup: s.popup.length - 1, threat: { position, strength: 1 } });
  }

  async function addPopup(x, y) {
    if (busy) return;
    busy = true;
    const clicked = performance.now();
    message(`pop-up at [${x.toFixed(0)}, ${y.toFixed(0)}] at t = ${t.toFixed(1)} s: replanning…`);
    try {
      const ev = await fetchJson('/api/popup', {
        method: 'POST', headers: { 'Content-Type': 'application/json' },
        // The decision in the view's form (routes as pieces, no threat list): what the page
        // draws, a tenth of sim.json's event at 10 000 threats.
        body: JSON.stringify({ position: [x, y], t, answer: 'view' }),
      });
      const answered = performance.now();
      applyDecision(ev, [x, y]);
      drawFrame();
      const redrawn = performance.now();
      const timing = { answer_ms: answered - clicked, redraw_ms: redrawn - clicked, compute_s: ev.compute_s, kind: ev.kind };
      const summary = `${ev.kind} at t = ${ev.t.toFixed(1)} s: ${ev.routes.length} UAVs, compute_s = ${(1e3 * ev.compute_s).toFixed(1)} ms; redrawn ${timing.redraw_ms.toFixed(0)} ms after the click`;
      message(`${summary}; completing the mission…`, 'ok');
      await load(false);
      timing.mission_ms = performance.now() - clicked;
      api.timings.popup = timing;
      api.lastPopupEvent = ev;
      message(`${summary}; whole mission ${timing.mission_ms.toFixed(0)} ms`, 'ok');
    } catch (e) {
      message(`pop-up refused: ${e.message}`, 'error');
    } finally {
      busy = false;
    }
  }

  async function putScenario(text, type, what) {
    busy = true;
    message(`${what}: planning…`);
    try {
      await fetchJson('/api/scenario', { method: 'PUT', headers: { 'Content-Type': type }, body: text });
      t = 0;
      base.key = '';
      await load(false);
      message(`${what}: planned and simulated`, 'ok');
      return true;
    } catch (e) {
      message(`${what} refused: ${e.message}`, 'error');
      return false;
    } finally {
      busy = false;
    }
  }

  let press = null;  // {px, py, cam, drag: {kind, index} | null, moved}
  canvas.addEventListener('mousedown', (ev) => {
    if (!view) return;
    const px = ev.offsetX, py = ev.offsetY;
    const n = t === 0 && !busy ? nearest(px, py) : null;
    press = { px, py, cam: { ...cam }, drag: n && n.kind !== 'popup' ? n : null, moved: false };
  });
  window.addEventListener('mousemove', (ev) => {
    const r = canvas.getBoundingClientRect();
    const px = ev.clientX - r.left, py = ev.clientY - r.top;
    if (press) {
      if (Math.hypot(px - press.px, py - press.py) > CLICK_PX) press.moved = true;
      if (press.moved && !press.drag) {
        cam.x0 = press.cam.x0 - (px - press.px) / cam.s;
        cam.y0 = press.cam.y0 + (py - press.py) / cam.s;
        camVersion++;
        drawFrame();
      } else if (press.moved && press.drag) {
        drawFrame();
        ctx.strokeStyle = '#fff'; ctx.setLineDash([3, 3]);
        ctx.beginPath(); ctx.arc(px, py, 8, 0, 2 * Math.PI); ctx.stroke(); ctx.setLineDash([]);
      }
    }
    if (px >= 0 && py >= 0 && px < r.width && py < r.height) tooltip(px, py); else $('tooltip').hidden = true;
  });
  window.addEventListener('mouseup', (ev) => {
    if (!press) return;
    const p = press;
    press = null;
    const r = canvas.getBoundingClientRect();
    const px = ev.clientX - r.left, py = ev.clientY - r.top;
    const [x, y] = toWorld(px, py);
    if (!p.moved && ev.target === canvas) { addPopup(x, y); return; }
    if (p.moved && p.drag) {
      const sc = JSON.parse(JSON.stringify(scenario));
      const list = { uav: sc.uav, target: sc.target, threat: sc.threat }[p.drag.kind];
      const item = list[p.drag.index];
      item.position = [x, y];
      delete item.lat_lon;  // the loader checks lat_lon against position: the moved position wins
      putScenario(JSON.stringify(sc), 'application/json', `moved ${p.drag.kind} ${item.id || p.drag.index}`);
    }
  });
  canvas.addEventListener('mouseleave', () => { $('tooltip').hidden = true; });
  canvas.addEventListener('wheel', (ev) => {
    ev.preventDefault();
    const [wx, wy] = toWorld(ev.offsetX, ev.offsetY);
    cam.s *= Math.exp(-ev.deltaY * 0.0015);
    cam.x0 = wx - ev.offsetX / cam.s;
    cam.y0 = wy + ev.offsetY / cam.s;
    camVersion++;
    drawFrame();
  }, { passive: false });

  // Scenario files dropped on the page.
  window.addEventListener('dragover', (ev) => { ev.preventDefault(); $('drop-hint').hidden = false; });
  window.addEventListener('dragleave', () => { $('drop-hint').hidden = true; });
  window.addEventListener('drop', async (ev) => {
    ev.preventDefault();
    $('drop-hint').hidden = true;
    const f = ev.dataTransfer && ev.dataTransfer.files[0];
    if (!f) return;
    const text = await f.text();
    const type = f.name.toLowerCase().endsWith('.json') ? 'application/json' : 'application/toml';
    await putScenario(text, type, f.name);
  });

  // Playback.
  let lastFrame = null;
  function tick(now) {
    if (playing && view) {
      if (lastFrame !== null) t = Math.min(endTime, t + ((now - lastFrame) / 1000) * Number($('speed').value));
      if (t >= endTime) { playing = false; $('play').textContent = 'play'; }
      drawFrame();
    }
    lastFrame = now;
    requestAnimationFrame(tick);
  }
  $('play').addEventListener('click', () => {
    if (t >= endTime) t = 0;
    playing = !playing;
    $('play').textContent = playing ? 'pause' : 'play';
  });
  $('time').addEventListener('input', () => { t = Number($('time').value); drawFrame(); });
  $('timeline').addEventListener('click', (ev) => { t = (ev.offsetX / $('timeline').clientWidth) * endTime; drawFrame(); });
  for (const id of ['show-edges', 'show-nofly', 'show-waypoints']) $(id).addEventListener('change', drawFrame);
  $('show-heat').addEventListener('change', async () => {
    if ($('show-heat').checked) {
      try { await loadHeat(); } catch (e) { message(`heat map: ${e.message}`, 'error'); }
    }
    drawFrame();
  });
  $('fit').addEventListener('click', () => { fit(); drawFrame(); });
  window.addEventListener('resize', () => { if (view) { resize(); drawFrame(); } });

  // Downloads.
  const save = (url) => { const a = document.createElement('a'); a.href = url; a.download = ''; document.body.appendChild(a); a.click(); a.remove(); };
  $('dl-plan').addEventListener('click', () => save('/api/plan'));
  $('dl-sim').addEventListener('click', () => save('/api/sim'));
  $('dl-geojson').addEventListener('click', () => save('/api/export/geojson'));
  $('dl-qgc').addEventListener('click', async () => {
    try {
      const list = await fetchJson('/api/export/qgc');
      for (const f of list.files) save('/api/export/qgc/' + encodeURIComponent(f));
    } catch (e) { message(`QGC export: ${e.message}`, 'error'); }
  });

  // API for scripts: set the time and redraw.
  api.seek = (time) => { t = Math.max(0, Math.min(endTime, time)); drawFrame(); };
  api.time = () => t;
  api.play = (speed) => { if (speed) $('speed').value = String(speed); if (!playing) $('play').click(); };
  api.pause = () => { if (playing) $('play').click(); };

  const started = performance.now();
  load(true).then(() => {
    api.ready = true;
    api.timings.ready_ms = performance.now() - started;
    requestAnimationFrame(tick);
  }, (e) => message(`cannot load the mission: ${e.message}`, 'error'));
})();
