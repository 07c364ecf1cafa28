// The replay viewer of a ctograph run: plays the run stored in #ctograph-data on a canvas.
// Written for ctograph.viz.html, which inlines it into one self-contained HTML file.
"use strict";
(function () {
  const data = JSON.parse(document.getElementById("ctograph-data").textContent);
  const meta = data.meta;
  const T = meta.n_steps, N = meta.n_observers, M = meta.n_targets;
  const W = meta.width, H = meta.height, SR = meta.sensor_range;
  const BASE_STEPS_PER_SECOND = 30;
  const TRAIL_STEPS = 40;

  function decode(field) {
    const f = data[field];
    if (!f) return null;
    const bin = atob(f.base64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const types = {uint8: Uint8Array, uint16: Uint16Array, int32: Int32Array, float32: Float32Array};
    return new types[f.dtype](bytes.buffer);
  }

  // positions are stored as uint16 fractions of the field: x = q / 65535 * W
  const obsQ = decode("observers"), tgtQ = decode("targets"), destQ = decode("destinations");
  const observed = decode("observed"), edgesOf = decode("target_edges");
  const counts = data.counts;
  const vertices = data.vertices, roads = data.edges;
  const QX = W / 65535, QY = H / 65535;

  const el = (id) => document.getElementById(id);
  const map = el("map"), cov = el("coverage"), slider = el("step"), status = el("status");
  const tip = el("tip"), playBtn = el("play"), speedSel = el("speed");
  const showDisks = el("disks"), showDest = el("destinations"), showTrails = el("trails");
  if (!destQ) { showDest.checked = false; showDest.disabled = true; }
  slider.max = String(T);

  let step = 0, playing = false, lastTime = null, carry = 0;
  let scale = 1, pad = 8, dpr = 1, mapW = 0, mapH = 0, covW = 0, covH = 0;
  let roadLayer = null, covLayer = null;
  const frameTimes = [];

  const sx = (x) => pad + x * scale;
  const sy = (y) => pad + (H - y) * scale;

  const cumulative = new Float64Array(T + 1);
  for (let t = 0; t < T; t++) cumulative[t + 1] = cumulative[t] + counts[t];

  function layout() {
    dpr = window.devicePixelRatio || 1;
    // the map and the coverage curve under it fit the window
    const availW = Math.min(el("stage").clientWidth || 760, 900);
    const availH = Math.max(280, (window.innerHeight || 900) - 330);
    scale = Math.max(0.1, Math.min((availW - 2 * pad) / W, (availH - 2 * pad) / H));
    mapW = Math.round(W * scale + 2 * pad);
    mapH = Math.round(H * scale + 2 * pad);
    map.width = Math.round(mapW * dpr); map.height = Math.round(mapH * dpr);
    map.style.width = mapW + "px"; map.style.height = mapH + "px";
    covW = Math.max(mapW, Math.min(availW, 640)); covH = 150;
    cov.width = Math.round(covW * dpr); cov.height = Math.round(covH * dpr);
    cov.style.width = covW + "px"; cov.style.height = covH + "px";
    roadLayer = drawRoads();
    covLayer = drawCoverageCurve();
  }

  function layer(w, h) {
    const c = document.createElement("canvas");
    c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
    const g = c.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    return [c, g];
  }

  function drawRoads() {
    const [c, g] = layer(mapW, mapH);
    g.fillStyle = "#ffffff"; g.fillRect(0, 0, mapW, mapH);
    g.strokeStyle = "#cccccc"; g.lineWidth = 1; g.strokeRect(sx(0), sy(H), W * scale, H * scale);
    g.strokeStyle = "#9a9a9a"; g.lineWidth = 1.2; g.beginPath();
    for (const [u, v] of roads) {
      g.moveTo(sx(vertices[u][0]), sy(vertices[u][1]));
      g.lineTo(sx(vertices[v][0]), sy(vertices[v][1]));
    }
    g.stroke();
    g.fillStyle = "#707070"; g.beginPath();
    for (const [x, y] of vertices) { g.moveTo(sx(x) + 2, sy(y)); g.arc(sx(x), sy(y), 2, 0, 6.2832); }
    g.fill();
    return c;
  }

  const cx = (t) => 40 + (t / T) * (covW - 50);
  const cy = (f) => 10 + (1 - f) * (covH - 34);

  function drawCoverageCurve() {
    const [c, g] = layer(covW, covH);
    g.fillStyle = "#ffffff"; g.fillRect(0, 0, covW, covH);
    g.strokeStyle = "#e2e2e2"; g.lineWidth = 1; g.fillStyle = "#555"; g.font = "11px sans-serif";
    for (const f of [0, 0.25, 0.5, 0.75, 1]) {
      g.beginPath(); g.moveTo(cx(0), cy(f)); g.lineTo(cx(T), cy(f)); g.stroke();
      g.fillText(f.toFixed(2), 4, cy(f) + 4);
    }
    g.fillText("step " + T, cx(T) - 48, covH - 6);
    g.fillText("0", cx(0), covH - 6);
    g.strokeStyle = "#9a9a9a"; g.lineWidth = 0.8; g.beginPath();
    for (let t = 0; t < T; t++) {
      const x = cx(t + 1), y = cy(counts[t] / M);
      if (t === 0) g.moveTo(x, y); else g.lineTo(x, y);
    }
    g.stroke();
    g.strokeStyle = "#1f77b4"; g.lineWidth = 2; g.beginPath();
    for (let t = 1; t <= T; t++) {
      const x = cx(t), y = cy(cumulative[t] / (t * M));
      if (t === 1) g.moveTo(x, y); else g.lineTo(x, y);
    }
    g.stroke();
    g.fillStyle = "#1f77b4"; g.fillText("running rho", covW - 160, 22);
    g.fillStyle = "#777"; g.fillText("count / M", covW - 80, 22);
    return c;
  }

  const ox = (s, k) => obsQ[(s * N + k) * 2] * QX;
  const oy = (s, k) => obsQ[(s * N + k) * 2 + 1] * QY;
  const tx = (s, j) => tgtQ[(s * M + j) * 2] * QX;
  const ty = (s, j) => tgtQ[(s * M + j) * 2 + 1] * QY;
  const seenBy = (s, j) => (observed ? observed[s * M + j] : 0);

  function draw() {
    const t0 = performance.now();
    const g = map.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.drawImage(roadLayer, 0, 0, mapW, mapH);
    const s = step;
    g.save();
    g.beginPath(); g.rect(sx(0), sy(H), W * scale, H * scale); g.clip();
    if (showTrails.checked && s > 0) {
      const from = Math.max(0, s - TRAIL_STEPS);
      g.lineWidth = 1;
      g.strokeStyle = "rgba(31,119,180,0.45)"; g.beginPath();
      for (let k = 0; k < N; k++) {
        g.moveTo(sx(ox(from, k)), sy(oy(from, k)));
        for (let r = from + 1; r <= s; r++) g.lineTo(sx(ox(r, k)), sy(oy(r, k)));
      }
      g.stroke();
      g.strokeStyle = "rgba(120,120,120,0.45)"; g.beginPath();
      for (let j = 0; j < M; j++) {
        g.moveTo(sx(tx(from, j)), sy(ty(from, j)));
        for (let r = from + 1; r <= s; r++) g.lineTo(sx(tx(r, j)), sy(ty(r, j)));
      }
      g.stroke();
    }
    if (showDisks.checked) {
      g.fillStyle = "rgba(31,119,180,0.12)"; g.strokeStyle = "rgba(31,119,180,0.6)";
      g.lineWidth = 0.8; g.beginPath();
      const r = SR * scale;
      for (let k = 0; k < N; k++) {
        const x = sx(ox(s, k)), y = sy(oy(s, k));
        g.moveTo(x + r, y); g.arc(x, y, r, 0, 6.2832);
      }
      g.fill(); g.stroke();
    }
    if (showDest.checked && destQ) {
      g.strokeStyle = "rgba(31,119,180,0.9)"; g.lineWidth = 1; g.setLineDash([4, 3]);
      g.beginPath();
      for (let k = 0; k < N; k++) {
        g.moveTo(sx(ox(s, k)), sy(oy(s, k)));
        g.lineTo(sx(destQ[(s * N + k) * 2] * QX), sy(destQ[(s * N + k) * 2 + 1] * QY));
      }
      g.stroke(); g.setLineDash([]);
    }
    let seen = 0;
    g.fillStyle = "#2ca02c"; g.beginPath();
    for (let j = 0; j < M; j++) {
      if (seenBy(s, j) > 0) { seen++; g.rect(sx(tx(s, j)) - 2.5, sy(ty(s, j)) - 2.5, 5, 5); }
    }
    g.fill();
    g.strokeStyle = "#d62728"; g.lineWidth = 1.4; g.beginPath();
    for (let j = 0; j < M; j++) {
      if (seenBy(s, j) === 0) {
        const x = sx(tx(s, j)), y = sy(ty(s, j));
        g.moveTo(x - 3, y - 3); g.lineTo(x + 3, y + 3); g.moveTo(x - 3, y + 3); g.lineTo(x + 3, y - 3);
      }
    }
    g.stroke();
    g.fillStyle = "#1f77b4"; g.beginPath();
    for (let k = 0; k < N; k++) {
      const x = sx(ox(s, k)), y = sy(oy(s, k));
      g.moveTo(x, y - 6); g.lineTo(x + 5, y + 4); g.lineTo(x - 5, y + 4); g.closePath();
    }
    g.fill();
    g.restore();
    const c = cov.getContext("2d");
    c.setTransform(dpr, 0, 0, dpr, 0, 0);
    c.drawImage(covLayer, 0, 0, covW, covH);
    c.strokeStyle = "#d62728"; c.lineWidth = 1; c.beginPath();
    c.moveTo(cx(s), cy(1.02)); c.lineTo(cx(s), cy(0)); c.stroke();
    const count = s > 0 ? counts[s - 1] : seen;
    el("count").textContent = String(count);
    el("shown-step").textContent = String(s);
    el("rho").textContent = s > 0 ? (cumulative[s] / (s * M)).toFixed(4) : "-";
    status.dataset.step = String(s);
    frameTimes.push(performance.now() - t0);
    if (frameTimes.length > 5000) frameTimes.splice(0, 1000);
  }

  function setStep(s) {
    step = Math.max(0, Math.min(T, Math.round(s)));
    slider.value = String(step);
    draw();
  }

  function tick(now) {
    if (!playing) { lastTime = null; return; }
    if (lastTime !== null) {
      carry += ((now - lastTime) / 1000) * BASE_STEPS_PER_SECOND * Number(speedSel.value);
      const whole = Math.floor(carry);
      if (whole > 0) {
        carry -= whole;
        if (step + whole >= T) { setStep(T); setPlaying(false); return; }
        setStep(step + whole);
      }
    }
    lastTime = now;
    requestAnimationFrame(tick);
  }

  function setPlaying(on) {
    if (on && step >= T) setStep(0);
    playing = on;
    playBtn.textContent = on ? "Pause" : "Play";
    if (on) { carry = 0; requestAnimationFrame(tick); }
  }

  function nearest(px, py) {
    // the agent drawn nearest the mouse, within 8 pixels; observers first on a tie
    let best = null, bestD = 64;
    for (let k = 0; k < N; k++) {
      const dx = sx(ox(step, k)) - px, dy = sy(oy(step, k)) - py, d = dx * dx + dy * dy;
      if (d <= bestD) { best = ["observer", k]; bestD = d - 1e-9; }
    }
    for (let j = 0; j < M; j++) {
      const dx = sx(tx(step, j)) - px, dy = sy(ty(step, j)) - py, d = dx * dx + dy * dy;
      if (d < bestD) { best = ["target", j]; bestD = d; }
    }
    return best;
  }

  function describe(kind, i) {
    const s = step;
    if (kind === "observer") {
      let text = `observer ${i} at (${ox(s, i).toFixed(2)}, ${oy(s, i).toFixed(2)})`;
      if (destQ) {
        const dx = destQ[(s * N + i) * 2] * QX, dy = destQ[(s * N + i) * 2 + 1] * QY;
        text += `, heading to (${dx.toFixed(2)}, ${dy.toFixed(2)})`;
      }
      let sees = 0;
      for (let j = 0; j < M; j++) {
        const ddx = ox(s, i) - tx(s, j), ddy = oy(s, i) - ty(s, j);
        if (ddx * ddx + ddy * ddy <= SR * SR) sees++;
      }
      return text + `, ${sees} target${sees === 1 ? "" : "s"} in range (approx.)`;
    }
    const k = seenBy(s, i);
    let text = `target ${i} at (${tx(s, i).toFixed(2)}, ${ty(s, i).toFixed(2)}): `;
    text += k > 0 ? `observed by ${k} observer${k === 1 ? "" : "s"}` : "unobserved";
    if (edgesOf) text += `, on road ${edgesOf[(s * M + i) * 2]} \u2192 ${edgesOf[(s * M + i) * 2 + 1]}`;
    return text;
  }

  map.addEventListener("mousemove", (ev) => {
    const box = map.getBoundingClientRect();
    const hit = nearest(ev.clientX - box.left, ev.clientY - box.top);
    if (!hit) { tip.hidden = true; return; }
    tip.textContent = describe(hit[0], hit[1]);
    tip.hidden = false;
    tip.style.left = ev.pageX + 12 + "px";
    tip.style.top = ev.pageY + 12 + "px";
  });
  map.addEventListener("mouseleave", () => { tip.hidden = true; });
  slider.addEventListener("input", () => setStep(Number(slider.value)));
  playBtn.addEventListener("click", () => setPlaying(!playing));
  for (const box of [showDisks, showDest, showTrails]) box.addEventListener("change", draw);
  cov.addEventListener("click", (ev) => {
    const box = cov.getBoundingClientRect();
    setStep(((ev.clientX - box.left - 40) / (covW - 50)) * T);
  });
  document.addEventListener("keydown", (ev) => {
    if (ev.target === slider) return;
    if (ev.key === " ") { ev.preventDefault(); setPlaying(!playing); }
    else if (ev.key === "ArrowRight") setStep(step + 1);
    else if (ev.key === "ArrowLeft") setStep(step - 1);
  });
  window.addEventListener("resize", () => { layout(); draw(); });

  // For tests and benchmarks: the state, and frame times of a replay of n steps.
  window.ctograph = {
    T: T, N: N, M: M, counts: counts,
    setStep: setStep,
    step: () => step,
    // where an agent is drawn at the current step, CSS pixels from the map's top-left corner
    screen: (kind, i) => (kind === "observer" ? [sx(ox(step, i)), sy(oy(step, i))]
                                              : [sx(tx(step, i)), sy(ty(step, i))]),
    drawMs: () => frameTimes.slice(),
    bench: (n, from) => new Promise((resolve) => {
      const times = [], gaps = [];
      let s = from || 0, last = null, k = 0;
      function frame(now) {
        if (last !== null) gaps.push(now - last);
        last = now;
        const t0 = performance.now();
        setStep(s);
        times.push(performance.now() - t0);
        s = s >= T ? 0 : s + 1;
        if (++k < n) requestAnimationFrame(frame);
        else resolve({draw_ms: times, frame_interval_ms: gaps});
      }
      requestAnimationFrame(frame);
    }),
  };
  el("summary").textContent = `${meta.algorithm}, seed ${meta.seed}: N = ${N} observers, ` +
    `M = ${M} targets, T = ${T} steps, SR = ${SR}, rho = ${meta.rho.toFixed(4)}`;
  el("total").textContent = String(M);
  el("steps").textContent = String(T);
  layout();
  setStep(0);
  document.body.dataset.ready = "1";
})();
