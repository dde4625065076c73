// The WebAssembly page: the bundled scenes run by the C core in the browser (make wasm).
// Frames come from lpw_frame (web/lp_wasm.c) in the live viewer's layout and are drawn
// by view.js; the mouse goes to the world's mouse system through lpw_grab / lpw_move /
// lpw_release. window.lpWasm is for tests and tools.
(function () {
  "use strict";
  var canvas = document.getElementById("view");
  var view = new LPView.View(canvas);
  var stats = document.getElementById("stats"), msg = document.getElementById("msg");
  var playBtn = document.getElementById("play"), select = document.getElementById("scene");
  var M = null, api = null, scenes = [], current = null, bytes = null;
  var playing = true, due = 0, times = [];
  var st = { view: view, ready: false, frames: 0, last: null,
             project: function (i) { var q = view.project(view.particle(i)); return [q.x, q.y]; } };
  window.lpWasm = st;

  function fail(text) { msg.textContent = text; st.error = text; }

  function frame() {
    var lenp = M._malloc(4);
    var p = api.frame(lenp, playing ? 1 : 0, times.length);
    var len = M.HEAPU32[lenp >> 2];
    M._free(lenp);
    if (!p) { fail("out of memory"); return; }
    var f = LPView.parseFrame(M.HEAPU8.slice(p, p + len).buffer);
    st.frames++;
    st.last = f;
    view.show(f);
    view.draw();
    stats.textContent = "t " + f.time.toFixed(3) + " s   steps " + f.steps + "   " + f.n +
      " particles   " + times.length + " steps/s";
    playBtn.textContent = playing ? "pause" : "play";
  }

  function step() {
    var s = api.step(current.dt, current.substeps);
    if (s !== 0) { playing = false; fail("step: " + M.UTF8ToString(api.error())); return false; }
    var now = performance.now();
    times.push(now);
    while (times.length && times[0] < now - 1000) times.shift();
    return true;
  }

  function load(sc, data) {
    current = sc; bytes = new Uint8Array(data);
    var p = M._malloc(bytes.length);
    M.HEAPU8.set(bytes, p);
    var s = api.load(p, bytes.length, 20.0, 0.5);
    M._free(p);
    if (s !== 0) { fail("cannot load " + sc.name + ": " + M.UTF8ToString(api.error())); return; }
    msg.textContent = "";
    document.getElementById("about").textContent = sc.title + ": " + sc.description;
    view.fitted = false;
    due = performance.now();
    frame();
  }
  // opens a bundled scene; paused: do not start playing (tests step it themselves)
  function open(name, paused) {
    var sc = scenes.filter(function (s) { return s.name === name; })[0];
    if (!sc) return Promise.reject(new Error("no bundled scene " + name));
    return fetch(sc.file).then(function (r) { return r.arrayBuffer(); }).then(function (d) {
      if (paused) playing = false;
      load(sc, d);
    });
  }
  st.open = open;
  // runs n steps now (for tests), returns the state hash as 16 hex digits
  st.run = function (n) {
    playing = false;
    for (var i = 0; i < n; i++) if (!step()) break;
    frame();
    return st.hash();
  };
  st.hash = function () {
    var hi = api.hash(1) >>> 0, lo = api.hash(0) >>> 0;
    return ("00000000" + hi.toString(16)).slice(-8) + ("00000000" + lo.toString(16)).slice(-8);
  };
  st.steps = function () { return api.steps(); };
  // the state in double precision: [positions, velocities] as flat arrays
  st.state = function () {
    var n = st.last ? st.last.n : 0, p = api.positions() >> 3, v = api.velocities() >> 3;
    return [Array.from(M.HEAPF64.subarray(p, p + 3 * n)), Array.from(M.HEAPF64.subarray(v, v + 3 * n))];
  };
  st.pause = function () { playing = false; frame(); };

  function tick() {
    if (playing && current) {
      var now = performance.now(), k = 0;
      if (due < now - 250) due = now;  // slower than real time: do not catch up
      while (due <= now && k < 8 && playing) { if (!step()) break; due += current.dt * 1000; k++; }
      if (k) frame();
    }
    requestAnimationFrame(tick);
  }

  view.onGrab = function (ray) {
    api.grab(ray.origin[0], ray.origin[1], ray.origin[2], ray.dir[0], ray.dir[1], ray.dir[2], ray.tol0, ray.tol1);
    frame();
  };
  view.onMove = function (p) { api.move(p[0], p[1], p[2]); if (!playing) frame(); };
  view.onRelease = function () { api.release(); if (!playing) frame(); };
  playBtn.addEventListener("click", function () { playing = !playing; due = performance.now(); frame(); });
  document.getElementById("step").addEventListener("click", function () { playing = false; step(); frame(); });
  document.getElementById("reset").addEventListener("click", function () {
    if (current) { load(current, bytes.buffer); playing = false; frame(); }
  });
  select.addEventListener("change", function () { open(select.value); });
  document.addEventListener("keydown", function (ev) {
    if (ev.key === " ") { playBtn.click(); ev.preventDefault(); }
    else if (ev.key === "s") document.getElementById("step").click();
    else if (ev.key === "r") document.getElementById("reset").click();
  });

  createLibparticle().then(function (mod) {
    M = mod;
    api = {
      load: M.cwrap("lpw_load", "number", ["number", "number", "number", "number"]),
      step: M.cwrap("lpw_step", "number", ["number", "number"]),
      frame: M.cwrap("lpw_frame", "number", ["number", "number", "number"]),
      grab: M.cwrap("lpw_grab", "number", ["number", "number", "number", "number", "number", "number", "number", "number"]),
      move: M.cwrap("lpw_move", "number", ["number", "number", "number"]),
      release: M.cwrap("lpw_release", "number", []),
      hash: M.cwrap("lpw_hash_part", "number", ["number"]),
      steps: M.cwrap("lpw_steps", "number", []),
      error: M.cwrap("lpw_error", "number", []),
      positions: M.cwrap("lpw_positions", "number", []),
      velocities: M.cwrap("lpw_velocities", "number", [])
    };
    return fetch("scenes.json");
  }).then(function (r) { return r.json(); }).then(function (list) {
    scenes = list;
    list.forEach(function (s) {
      var o = document.createElement("option");
      o.value = s.name; o.textContent = s.title;
      select.appendChild(o);
    });
    var want = (location.hash || "").slice(1) || "cloth";
    if (!list.some(function (s) { return s.name === want; })) want = list[0].name;
    select.value = want;
    return open(want);
  }).then(function () {
    st.ready = true;
    requestAnimationFrame(tick);
  }).catch(function (e) { fail(String(e)); });
})();
