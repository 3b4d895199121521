// manitrack report: everything the page needs is in the two JSON blocks above this script
// (no network). Plain Canvas 2D: the skeleton view projects the 3-D joint positions with an
// orbit camera. window.manitrackReport is the handle the browser test drives.
(function () {
  'use strict';
  const problemsBox = el('div', { id: 'problems' });
  function showProblem(text) { problemsBox.textContent += text + '\n'; }
  window.addEventListener('error', function (e) { showProblem('error: ' + e.message); });

  function el(tag, attrs, children) {
    const e = document.createElement(tag);
    for (const k in (attrs || {})) {
      if (k === 'text') e.textContent = attrs[k]; else e.setAttribute(k, attrs[k]);
    }
    for (const c of (children || [])) e.appendChild(typeof c === 'string' ? document.createTextNode(c) : c);
    return e;
  }

  const D = JSON.parse(document.getElementById('manitrack-data').textContent);
  let E = null;
  try { E = JSON.parse(document.getElementById('manitrack-evaluation').textContent); } catch (err) {
    showProblem('the embedded evaluation report is not valid JSON: ' + err.message);
  }
  const N = D.frames, K = D.joints.length, hasTruth = !!D.true_positions;
  const EST_COLOUR = '#1f77b4', TRUE_COLOUR = '#e4572e';

  // One colour per activity, well separated in hue.
  function activityColour(a, alpha) {
    if (a < 0) return alpha === undefined ? '#bbb' : 'rgba(187,187,187,' + alpha + ')';
    const hue = (a * 137.508) % 360;
    return 'hsla(' + hue.toFixed(1) + ',65%,50%,' + (alpha === undefined ? 1 : alpha) + ')';
  }
  function activityName(a) { return a >= 0 ? D.activities[a] : 'none'; }

  // ---------------------------------------------------------------- page layout
  document.body.appendChild(el('h1', { text: D.title }));
  document.body.appendChild(el('div', { class: 'sources', text: D.sources }));
  document.body.appendChild(problemsBox);

  const skeleton = el('canvas', { id: 'skeleton', width: 640, height: 480 });
  const info = {};
  function infoRow(label, id) { info[id] = el('td', { id: id, class: 'value' }); return el('tr', {}, [el('td', { text: label }), info[id]]); }
  const playButton = el('button', { id: 'play', text: 'Play' });
  const scrub = el('input', { id: 'scrub', type: 'range', min: 0, max: N - 1, value: 0, step: 1 });
  const speed = el('select', { id: 'speed' }, ['0.25', '0.5', '1', '2', '4'].map(function (s) {
    const o = el('option', { value: s, text: s + '×' }); if (s === '1') o.selected = true; return o;
  }));
  const sideBySide = el('input', { id: 'side-by-side', type: 'checkbox' });
  const panel = el('div', { class: 'panel' }, [
    el('table', {}, [infoRow('frame', 'frame-number'), infoRow('estimated activity', 'current-activity'),
      infoRow('confidence', 'current-confidence'), infoRow('true activity', 'true-activity'),
      infoRow('e_ang', 'current-e-ang'), infoRow('e_dist', 'current-e-dist'), infoRow('re-initialised', 'current-reinit')]),
    el('div', { class: 'controls' }, [playButton, el('label', {}, ['speed ', speed]),
      el('label', {}, [sideBySide, ' side by side'])]),
    scrub,
    el('div', { class: 'legend' }, [
      el('span', {}, [el('span', { class: 'swatch', style: 'background:' + EST_COLOUR }), 'estimate']),
      hasTruth ? el('span', {}, [el('span', { class: 'swatch', style: 'background:' + TRUE_COLOUR }), 'truth']) : el('span')]),
    el('p', { class: 'note', text: 'Drag to orbit, wheel to zoom. Heading and root translation are not observable ' +
      'from pitch and roll: both skeletons face one way with the pelvis fixed.' })]);
  document.body.appendChild(el('div', { class: 'row' }, [skeleton, panel]));

  document.body.appendChild(el('h2', { text: 'Activity over time' }));
  const timeline = el('canvas', { id: 'timeline', width: 1000, height: hasTruth ? 110 : 70 });
  const activityLegend = el('div', { class: 'legend' }, D.activities.map(function (name, i) {
    return el('span', {}, [el('span', { class: 'swatch', style: 'background:' + activityColour(i) }), name]);
  }));
  document.body.appendChild(el('div', { id: 'timeline-box' }, [timeline, activityLegend]));
  document.body.appendChild(el('p', { class: 'note', text: (hasTruth ? 'Top: true activity. ' : '') +
    'Bottom: estimated activity, bar height = confidence. Red ticks: filter re-initialised. Click to seek.' }));

  let errorsCanvas = null;
  if (hasTruth) {
    document.body.appendChild(el('h2', { text: 'Per-frame error' }));
    errorsCanvas = el('canvas', { id: 'errors', width: 1000, height: 180 });
    document.body.appendChild(errorsCanvas);
    document.body.appendChild(el('p', { class: 'note', text: 'e_ang (degrees per joint, blue, left scale) and e_dist ' +
      '(mm per joint, orange, right scale); docs/formats.md "Metrics". Click to seek.' }));
  }

  let massCanvas = null;
  if (D.particle_mass) {
    document.body.appendChild(el('h2', { text: 'Particle mass per activity' }));
    massCanvas = el('canvas', { id: 'mass', width: 1000, height: 120 });
    document.body.appendChild(massCanvas);
    document.body.appendChild(el('p', { class: 'note', text: 'Share of the particle filter\'s posterior weight on ' +
      'each activity\'s manifold (stacked, colours as in the timeline). Click to seek.' }));
  }

  const manifoldViews = [];
  if (D.manifolds.length) {
    document.body.appendChild(el('h2', { text: 'Latent manifolds' }));
    const box = el('div', { class: 'manifolds' });
    for (let i = 0; i < D.manifolds.length; i++) {
      const c = el('canvas', { class: 'manifold', width: 200, height: 170 });
      box.appendChild(el('figure', {}, [c, el('figcaption', { text: D.manifolds[i].name })]));
      manifoldViews.push({ canvas: c, m: D.manifolds[i], index: D.activities.indexOf(D.manifolds[i].name) });
    }
    document.body.appendChild(box);
    document.body.appendChild(el('p', { class: 'note', text: 'First two latent coordinates of each activity\'s ' +
      'training frames (colour: training time, light to dark), the prior p(x) as contours (orange, at 0.1, 0.3, ' +
      '0.6 and 0.9 of its maximum; for a 3-D manifold its marginal over the third coordinate), the tracked path where the filter chose that manifold (black) and the current frame (red).' }));
  }

  // ---------------------------------------------------------------- skeleton view
  const cam = { az: 0.6, el: 0.25, dist: 3400 };
  function bounds(arr) {
    let lo = Infinity, hi = -Infinity;
    for (let i = 1; i < arr.length; i += 3 * 7) { if (arr[i] < lo) lo = arr[i]; if (arr[i] > hi) hi = arr[i]; }
    return [lo, hi];
  }
  const yb = bounds(D.estimated_positions);
  if (hasTruth) { const t = bounds(D.true_positions); yb[0] = Math.min(yb[0], t[0]); yb[1] = Math.max(yb[1], t[1]); }
  const floorY = isFinite(yb[0]) ? yb[0] - 20 : -1000;
  const centreY = isFinite(yb[1]) ? (yb[0] + yb[1]) / 2 : 0;
  const sctx = skeleton.getContext('2d');

  function project(x, y, z, out) {
    const ca = Math.cos(cam.az), sa = Math.sin(cam.az), ce = Math.cos(cam.el), se = Math.sin(cam.el);
    y -= centreY;
    const x1 = ca * x - sa * z, z1 = sa * x + ca * z;
    const y2 = ce * y - se * z1, z2 = se * y + ce * z1;
    const depth = cam.dist + z2, f = 1.6 * skeleton.height;
    out[0] = skeleton.width / 2 + f * x1 / depth;
    out[1] = skeleton.height / 2 - f * y2 / depth;
  }
  const pa = [0, 0], pb = [0, 0];
  function drawSkeleton(pos, frame, shift, colour) {
    const base = frame * 3 * K;
    sctx.strokeStyle = colour; sctx.fillStyle = colour; sctx.lineWidth = 3;
    sctx.beginPath();
    for (let k = 0; k < K; k++) {
      const p = D.parents[k];
      if (p < 0) continue;
      project(pos[base + 3 * p] + shift, pos[base + 3 * p + 1], pos[base + 3 * p + 2], pa);
      project(pos[base + 3 * k] + shift, pos[base + 3 * k + 1], pos[base + 3 * k + 2], pb);
      sctx.moveTo(pa[0], pa[1]); sctx.lineTo(pb[0], pb[1]);
    }
    sctx.stroke();
    for (let k = 0; k < K; k++) {
      project(pos[base + 3 * k] + shift, pos[base + 3 * k + 1], pos[base + 3 * k + 2], pa);
      sctx.fillRect(pa[0] - 2.5, pa[1] - 2.5, 5, 5);
    }
  }
  function drawFloor() {
    sctx.strokeStyle = '#e2e2e2'; sctx.lineWidth = 1; sctx.beginPath();
    for (let i = -5; i <= 5; i++) {
      project(i * 300, floorY, -1500, pa); project(i * 300, floorY, 1500, pb);
      sctx.moveTo(pa[0], pa[1]); sctx.lineTo(pb[0], pb[1]);
      project(-1500, floorY, i * 300, pa); project(1500, floorY, i * 300, pb);
      sctx.moveTo(pa[0], pa[1]); sctx.lineTo(pb[0], pb[1]);
    }
    sctx.stroke();
  }
  function renderSkeleton(frame) {
    sctx.fillStyle = '#fff'; sctx.fillRect(0, 0, skeleton.width, skeleton.height);
    drawFloor();
    const apart = sideBySide.checked ? 450 : 0;
    if (hasTruth) drawSkeleton(D.true_positions, frame, apart, TRUE_COLOUR);
    drawSkeleton(D.estimated_positions, frame, -apart, EST_COLOUR);
  }
  let dragging = null;
  skeleton.addEventListener('mousedown', function (e) { dragging = [e.clientX, e.clientY]; });
  window.addEventListener('mouseup', function () { dragging = null; });
  window.addEventListener('mousemove', function (e) {
    if (!dragging) return;
    cam.az += (e.clientX - dragging[0]) * 0.01;
    cam.el = Math.max(-1.4, Math.min(1.4, cam.el + (e.clientY - dragging[1]) * 0.01));
    dragging = [e.clientX, e.clientY];
    renderSkeleton(state.frame);
  });
  skeleton.addEventListener('wheel', function (e) {
    e.preventDefault();
    cam.dist = Math.max(1200, Math.min(15000, cam.dist * (e.deltaY > 0 ? 1.1 : 1 / 1.1)));
    renderSkeleton(state.frame);
  }, { passive: false });
  sideBySide.addEventListener('change', function () { renderSkeleton(state.frame); });

  // ---------------------------------------------------------------- static plots + cursor
  // Each plot is drawn once into an offscreen canvas; a frame change copies it back and
  // draws the cursor, which keeps playback cheap.
  function offscreen(canvas, draw) {
    const bg = document.createElement('canvas');
    bg.width = canvas.width; bg.height = canvas.height;
    draw(bg.getContext('2d'), bg.width, bg.height);
    return bg;
  }
  const PAD = 56;
  function frameX(f, w) { return PAD + (w - 2 * PAD) * (N > 1 ? f / (N - 1) : 0); }
  function xFrame(x, w) { return Math.round(Math.max(0, Math.min(N - 1, (x - PAD) / (w - 2 * PAD) * (N - 1)))); }

  const timelineBg = offscreen(timeline, function (g, w, h) {
    const bandW = (w - 2 * PAD) / N + 0.5;
    g.font = '11px sans-serif'; g.fillStyle = '#444';
    let top = 8;
    if (hasTruth) {
      g.fillText('truth', 2, top + 18);
      for (let f = 0; f < N; f++) { g.fillStyle = activityColour(D.truth[f]); g.fillRect(frameX(f, w), top, bandW, 30); }
      top += 40;
    }
    g.fillStyle = '#444'; g.fillText('estimate', 2, top + 28);
    for (let f = 0; f < N; f++) {
      const c = Math.max(0, Math.min(1, D.confidence[f])), bh = 40 * c;
      g.fillStyle = activityColour(D.estimated[f], 0.25); g.fillRect(frameX(f, w), top, bandW, 40);
      g.fillStyle = activityColour(D.estimated[f]); g.fillRect(frameX(f, w), top + 40 - bh, bandW, bh);
    }
    g.fillStyle = '#d00';
    for (const r of D.reinitialised) g.fillRect(frameX(r, w) - 1, top + 42, 2, 10);
    g.fillStyle = '#444'; g.fillText('frame ' + D.frame[0], PAD, h - 2);
    const last = 'frame ' + D.frame[N - 1]; g.fillText(last, w - PAD - g.measureText(last).width, h - 2);
  });

  let errorsBg = null;
  if (hasTruth) {
    errorsBg = offscreen(errorsCanvas, function (g, w, h) {
      function maxOf(a) { let m = 0; for (const v of a) if (v !== null && v > m) m = v; return m > 0 ? m : 1; }
      const ma = maxOf(D.e_ang_deg), md = maxOf(D.e_dist_mm), top = 10, bottom = h - 20;
      g.strokeStyle = '#ddd'; g.beginPath(); g.moveTo(PAD, bottom); g.lineTo(w - PAD, bottom); g.stroke();
      function curve(a, m, colour) {
        g.strokeStyle = colour; g.lineWidth = 1.2; g.beginPath();
        for (let f = 0; f < N; f++) {
          const y = bottom - (bottom - top) * (a[f] === null ? 0 : a[f]) / m;
          if (f === 0) g.moveTo(frameX(f, w), y); else g.lineTo(frameX(f, w), y);
        }
        g.stroke();
      }
      curve(D.e_ang_deg, ma, EST_COLOUR); curve(D.e_dist_mm, md, TRUE_COLOUR);
      g.font = '11px sans-serif';
      g.fillStyle = EST_COLOUR; g.fillText(ma.toFixed(1) + '°', 2, top + 8); g.fillText('0', 2, bottom);
      g.fillStyle = TRUE_COLOUR; g.fillText(md.toFixed(0) + ' mm', w - PAD + 2, top + 8); g.fillText('0', w - PAD + 2, bottom);
    });
  }
  let massBg = null;
  if (massCanvas) {
    massBg = offscreen(massCanvas, function (g, w, h) {
      const M = D.particle_mass_activity.length, bandW = (w - 2 * PAD) / N + 0.5, top = 6, bottom = h - 16;
      for (let f = 0; f < N; f++) {
        let y = bottom;
        for (let c = 0; c < M; c++) {
          const v = D.particle_mass[f * M + c] || 0, bh = (bottom - top) * v;
          g.fillStyle = activityColour(D.particle_mass_activity[c]);
          g.fillRect(frameX(f, w), y - bh, bandW, bh);
          y -= bh;
        }
      }
      g.font = '11px sans-serif'; g.fillStyle = '#444'; g.fillText('1', 2, top + 8); g.fillText('0', 2, bottom);
    });
  }
  function drawWithCursor(canvas, bg, frame) {
    const g = canvas.getContext('2d');
    g.clearRect(0, 0, canvas.width, canvas.height);
    g.drawImage(bg, 0, 0);
    const x = frameX(frame, canvas.width);
    g.strokeStyle = '#000'; g.lineWidth = 1; g.beginPath(); g.moveTo(x, 0); g.lineTo(x, canvas.height); g.stroke();
  }
  for (const c of [timeline, errorsCanvas, massCanvas]) {
    if (c) c.addEventListener('click', function (e) {
      const r = c.getBoundingClientRect();
      seek(xFrame((e.clientX - r.left) * c.width / r.width, c.width));
    });
  }

  // Manifolds: training points and the tracked path in the background, the current point on top.
  for (const v of manifoldViews) {
    const pts = v.m.points, n = pts.length / 2;
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (let i = 0; i < n; i++) {
      x0 = Math.min(x0, pts[2 * i]); x1 = Math.max(x1, pts[2 * i]); y0 = Math.min(y0, pts[2 * i + 1]); y1 = Math.max(y1, pts[2 * i + 1]);
    }
    if (!(x1 > x0)) { x0 -= 1; x1 += 1; }
    if (!(y1 > y0)) { y0 -= 1; y1 += 1; }
    const mx = (x1 - x0) * 0.08, my = (y1 - y0) * 0.08;
    v.sx = function (x) { return 6 + (v.canvas.width - 12) * (x - x0 + mx) / (x1 - x0 + 2 * mx); };
    v.sy = function (y) { return v.canvas.height - 6 - (v.canvas.height - 12) * (y - y0 + my) / (y1 - y0 + 2 * my); };
    v.bg = offscreen(v.canvas, function (g) {
      for (let i = 0; i < n; i++) {
        g.fillStyle = 'hsl(210,60%,' + (85 - 50 * i / Math.max(1, n - 1)).toFixed(0) + '%)';
        g.fillRect(v.sx(pts[2 * i]) - 1.5, v.sy(pts[2 * i + 1]) - 1.5, 3, 3);
      }
      // Over the points: a tight prior (walk: many frames, a narrow bandwidth) follows the
      // dense point cloud closely and would be hidden under it.
      if (v.m.density) drawContours(g, v);
      if (!D.latent) return;
      g.strokeStyle = 'rgba(0,0,0,0.7)'; g.lineWidth = 1; g.beginPath();
      let open = false;
      for (let f = 0; f < N; f++) {
        const on = D.estimated[f] === v.index && D.latent[2 * f] !== null;
        if (!on) { open = false; continue; }
        const X = v.sx(D.latent[2 * f]), Y = v.sy(D.latent[2 * f + 1]);
        if (open) g.lineTo(X, Y); else g.moveTo(X, Y);
        open = true;
      }
      g.stroke();
    });
  }
  // Iso-lines of the prior density (marching squares on the grid of cell centres).
  function drawContours(g, v) {
    const n = v.m.grid, P = v.m.density, lo = v.m.lo, hi = v.m.hi;
    function X(j) { return v.sx(lo[0] + (j + 0.5) / n * (hi[0] - lo[0])); }
    function Y(i) { return v.sy(lo[1] + (i + 0.5) / n * (hi[1] - lo[1])); }
    g.lineWidth = 1;
    [0.1, 0.3, 0.6, 0.9].forEach(function (level, li) {
      g.strokeStyle = 'rgba(214,120,0,' + (0.35 + 0.15 * li) + ')';
      g.beginPath();
      for (let i = 0; i + 1 < n; i++) {
        for (let j = 0; j + 1 < n; j++) {
          const c = [P[i * n + j], P[i * n + j + 1], P[(i + 1) * n + j + 1], P[(i + 1) * n + j]];
          const corner = [[i, j], [i, j + 1], [i + 1, j + 1], [i + 1, j]];
          const pts = [];
          for (let e = 0; e < 4; e++) {
            const a = c[e], b = c[(e + 1) % 4];
            if ((a < level) !== (b < level)) {
              const t = (level - a) / (b - a), p = corner[e], q = corner[(e + 1) % 4];
              pts.push([X(p[1] + t * (q[1] - p[1])), Y(p[0] + t * (q[0] - p[0]))]);
            }
          }
          for (let k = 0; k + 1 < pts.length; k += 2) { g.moveTo(pts[k][0], pts[k][1]); g.lineTo(pts[k + 1][0], pts[k + 1][1]); }
        }
      }
      g.stroke();
    });
  }
  function renderManifolds(frame) {
    for (const v of manifoldViews) {
      const g = v.canvas.getContext('2d');
      g.clearRect(0, 0, v.canvas.width, v.canvas.height);
      g.drawImage(v.bg, 0, 0);
      if (D.latent && D.estimated[frame] === v.index && D.latent[2 * frame] !== null) {
        g.fillStyle = '#d00';
        g.beginPath(); g.arc(v.sx(D.latent[2 * frame]), v.sy(D.latent[2 * frame + 1]), 4, 0, 2 * Math.PI); g.fill();
      }
      v.canvas.style.borderColor = D.estimated[frame] === v.index ? '#d00' : '#ccc';
    }
  }

  // ---------------------------------------------------------------- evaluation
  if (E && E.methods && E.methods.length) {
    document.body.appendChild(el('h2', { text: 'Evaluation: ' + (E.split || '') + (E.sensors ? ' (' + E.sensors + ' sensors)' : '') }));
    const metrics = [['e_ang_deg', 'e_ang (°/joint)', 1], ['e_dist_mm', 'e_dist (mm/joint)', 1],
      ['class_nonidle', 'classification, non-idle (%)', 100]];
    const metricSelect = el('select', { id: 'metric' }, metrics.map(function (m) { return el('option', { value: m[0], text: m[1] }); }));
    const bars = el('canvas', { id: 'bars', width: Math.max(900, 80 + E.activities.length * (E.methods.length * 12 + 16)), height: 260 });
    const legend = el('div', { class: 'legend' }, E.methods.map(function (m, i) {
      return el('span', {}, [el('span', { class: 'swatch', style: 'background:' + methodColour(i) }), m.label]);
    }));
    document.body.appendChild(el('div', { class: 'controls' }, [el('label', {}, ['per activity: ', metricSelect])]));
    document.body.appendChild(el('div', { id: 'evaluation-bars' }, [legend, bars]));
    const methodSelect = el('select', { id: 'confusion-method' }, E.methods.map(function (m, i) { return el('option', { value: i, text: m.label }); }));
    const confusionBox = el('div');
    document.body.appendChild(el('h2', { text: 'Confusion matrix (non-idle frames, % of each true activity)' }));
    document.body.appendChild(el('div', { class: 'controls' }, [el('label', {}, ['method: ', methodSelect])]));
    document.body.appendChild(confusionBox);
    function methodColour(i) { return 'hsl(' + ((i * 97 + 200) % 360) + ',55%,50%)'; }
    function drawBars() {
      const m = metrics[metricSelect.selectedIndex], g = bars.getContext('2d'), w = bars.width, h = bars.height;
      g.fillStyle = '#fff'; g.fillRect(0, 0, w, h);
      let max = 0;
      for (const meth of E.methods) for (const a of meth.per_activity) if (a[m[0]] !== null) max = Math.max(max, a[m[0]] * m[2]);
      if (!(max > 0)) max = 1;
      const top = 22, bottom = h - 70, groupW = (w - 60) / E.activities.length, barW = Math.min(14, (groupW - 8) / E.methods.length);
      g.font = '11px sans-serif'; g.fillStyle = '#444'; g.fillText(max.toFixed(1), 2, top + 8); g.fillText('0', 2, bottom);
      g.fillText(m[1] + ', per activity (all folds of the evaluation)', 50, top + 8);
      E.activities.forEach(function (name, ai) {
        const gx = 50 + ai * groupW;
        E.methods.forEach(function (meth, mi) {
          const a = meth.per_activity.find(function (p) { return p.activity === name; });
          if (!a || a[m[0]] === null) return;
          const v = a[m[0]] * m[2], bh = (bottom - top) * v / max;
          g.fillStyle = methodColour(mi); g.fillRect(gx + mi * barW, bottom - bh, barW - 1, bh);
        });
        g.save(); g.translate(gx + 2, bottom + 6); g.rotate(Math.PI / 5); g.fillStyle = '#333'; g.fillText(name, 0, 0); g.restore();
      });
    }
    function drawConfusion() {
      const meth = E.methods[methodSelect.selectedIndex], M = meth.confusion_nonidle, names = E.activities;
      const t = el('table', { class: 'confusion', id: 'confusion' });
      const head = el('tr', {}, [el('th', { text: 'true \\ estimated' })]);
      for (let j = 0; j < M[0].length; j++) head.appendChild(el('th', { text: j < names.length ? names[j] : 'none' }));
      t.appendChild(head);
      M.forEach(function (row, i) {
        const total = row.reduce(function (s, v) { return s + v; }, 0);
        const tr = el('tr', {}, [el('th', { text: names[i] })]);
        row.forEach(function (v) {
          const p = total > 0 ? 100 * v / total : 0;
          tr.appendChild(el('td', { text: total > 0 ? p.toFixed(0) : '', style: 'background:rgba(31,119,180,' + (p / 100).toFixed(3) + ');color:' + (p > 55 ? '#fff' : '#222') }));
        });
        t.appendChild(tr);
      });
      confusionBox.replaceChildren(t);
    }
    metricSelect.addEventListener('change', drawBars);
    methodSelect.addEventListener('change', drawConfusion);
    drawBars(); drawConfusion();
  }

  // ---------------------------------------------------------------- state and playback
  const state = { frame: 0, playing: false, position: 0, last: 0 };
  function fmt(v, digits, unit) { return v === null || v === undefined ? '–' : v.toFixed(digits) + unit; }
  function render(frame) {
    renderSkeleton(frame);
    drawWithCursor(timeline, timelineBg, frame);
    if (errorsCanvas) drawWithCursor(errorsCanvas, errorsBg, frame);
    if (massCanvas) drawWithCursor(massCanvas, massBg, frame);
    renderManifolds(frame);
    info['frame-number'].textContent = D.frame[frame] + ' (' + (frame + 1) + ' of ' + N + ')';
    info['current-activity'].textContent = activityName(D.estimated[frame]);
    info['current-activity'].style.color = activityColour(D.estimated[frame]);
    info['current-confidence'].textContent = (100 * D.confidence[frame]).toFixed(0) + ' %';
    info['true-activity'].textContent = hasTruth ? activityName(D.truth[frame]) : '(no ground truth given)';
    info['current-e-ang'].textContent = hasTruth ? fmt(D.e_ang_deg[frame], 2, '°') : '–';
    info['current-e-dist'].textContent = hasTruth ? fmt(D.e_dist_mm[frame], 1, ' mm') : '–';
    info['current-reinit'].textContent = D.reinitialised.indexOf(frame) >= 0 ? 'yes' : 'no';
  }
  function seek(k) {
    k = Math.max(0, Math.min(N - 1, Math.round(k)));
    state.frame = k; state.position = k;
    scrub.value = k;
    render(k);
  }
  function tick(now) {
    if (!state.playing) return;
    const dt = Math.min(0.25, (now - state.last) / 1000);
    state.last = now;
    state.position += dt * D.fps * parseFloat(speed.value);
    if (state.position >= N - 1) { state.position = N - 1; setPlaying(false); }
    const k = Math.floor(state.position);
    if (k !== state.frame) { state.frame = k; scrub.value = k; render(k); }
    if (state.playing) requestAnimationFrame(tick);
  }
  function setPlaying(on) {
    state.playing = on;
    playButton.textContent = on ? 'Pause' : 'Play';
    if (on) {
      if (state.position >= N - 1) state.position = 0;
      state.last = performance.now();
      requestAnimationFrame(tick);
    }
  }
  playButton.addEventListener('click', function () { setPlaying(!state.playing); });
  scrub.addEventListener('input', function () { setPlaying(false); seek(parseInt(scrub.value, 10)); });
  window.addEventListener('keydown', function (e) {
    if (e.key === ' ') { e.preventDefault(); setPlaying(!state.playing); }
    if (e.key === 'ArrowRight') seek(state.frame + 1);
    if (e.key === 'ArrowLeft') seek(state.frame - 1);
  });

  // Plays `count` frames, one per animation frame (every one fully drawn), and reports the
  // intervals between animation frames and the time spent drawing, in milliseconds.
  function benchmark(count) {
    setPlaying(false);
    count = Math.min(count || N, N);
    return new Promise(function (resolve) {
      const intervals = [], draws = [];
      let k = 0, last = null;
      function step(now) {
        if (last !== null) intervals.push(now - last);
        last = now;
        const t0 = performance.now();
        seek(k);
        draws.push(performance.now() - t0);
        k += 1;
        if (k < count) { requestAnimationFrame(step); return; }
        function q(a, p) { const s = a.slice().sort(function (x, y) { return x - y; }); return s.length ? s[Math.min(s.length - 1, Math.floor(p * (s.length - 1) + 0.5))] : null; }
        const total = intervals.reduce(function (s, v) { return s + v; }, 0);
        resolve({ frames: k, last_frame: state.frame, fps: total > 0 ? intervals.length / (total / 1000) : null,
          interval_p50_ms: q(intervals, 0.5), interval_p95_ms: q(intervals, 0.95), interval_max_ms: q(intervals, 1),
          draw_p50_ms: q(draws, 0.5), draw_p95_ms: q(draws, 0.95), draw_max_ms: q(draws, 1) });
      }
      requestAnimationFrame(step);
    });
  }

  window.manitrackReport = {
    frames: N,
    seek: seek,
    frame: function () { return state.frame; },
    play: function () { setPlaying(true); },
    pause: function () { setPlaying(false); },
    activityOf: function (k) { return activityName(D.estimated[k]); },
    benchmark: benchmark
  };
  const m = /frame=(\d+)/.exec(location.hash);
  seek(m ? parseInt(m[1], 10) : 0);
})();
