// The live viewer's page: frames from the Python process over a websocket, commands
// back as JSON (libparticle/viewer/__init__.py). window.lpViewer is for tests and tools.
(function () {
  "use strict";
  var canvas = document.getElementById("view");
  var view = new LPView.View(canvas);
  var st = { view: view, frames: 0, last: null, hello: null, errors: [], socket: null,
             project: function (i) { var q = view.project(view.particle(i)); return [q.x, q.y]; } };
  window.lpViewer = st;
  var stats = document.getElementById("stats"), msg = document.getElementById("msg");
  var playBtn = document.getElementById("play");
  var pending = false, times = [];

  function send(obj) {
    if (st.socket && st.socket.readyState === 1) st.socket.send(JSON.stringify(obj));
  }
  st.send = send;

  function slider(parent, label, spec, get, set) {
    var l = document.createElement("label"), inp = document.createElement("input");
    var out = document.createElement("span");
    inp.type = "range"; inp.min = spec.min; inp.max = spec.max;
    inp.step = (spec.max - spec.min) / 200 || 0.01; inp.value = get();
    out.textContent = " " + (+get()).toPrecision(3);
    inp.addEventListener("input", function () { set(+inp.value); out.textContent = " " + (+inp.value).toPrecision(3); });
    l.textContent = label + " ";
    l.appendChild(inp); l.appendChild(out);
    l.title = spec.doc || "";
    parent.appendChild(l);
  }

  function panel(hello) {
    var p = document.getElementById("panel");
    p.innerHTML = "";
    hello.systems.forEach(function (sys) {
      if (!sys.params.length) return;
      var h = document.createElement("h4");
      h.textContent = sys.name;
      p.appendChild(h);
      sys.params.forEach(function (spec) {
        if (spec.vec3) {
          var v = spec.value.slice();
          ["x", "y", "z"].forEach(function (ax, k) {
            slider(p, spec.name + "." + ax, spec, function () { return v[k]; }, function (x) {
              v[k] = x; send({ cmd: "param", system: sys.index, name: spec.name, value: v });
            });
          });
        } else {
          var val = spec.value;
          slider(p, spec.name, spec, function () { return val; }, function (x) {
            val = x; send({ cmd: "param", system: sys.index, name: spec.name, value: x });
          });
        }
      });
    });
    document.title = hello.title + " - libparticle viewer";
  }

  function render() {
    pending = false;
    view.draw();
  }

  function connect() {
    var s = new WebSocket("ws://" + location.host + "/ws");
    s.binaryType = "arraybuffer";
    st.socket = s;
    s.onmessage = function (ev) {
      if (typeof ev.data === "string") {
        var m = JSON.parse(ev.data);
        if (m.type === "hello") {
          st.hello = m; view.setStyle(m); panel(m); view.fitted = false;
          var sel = document.getElementById("color");
          sel.innerHTML = "";
          (m.colors || ["speed", "group"]).forEach(function (c) {
            var o = document.createElement("option");
            o.textContent = c;
            sel.appendChild(o);
          });
          sel.value = m.color;
        }
        else if (m.type === "error") { st.errors.push(m.message); msg.textContent = m.message; }
        return;
      }
      var f = LPView.parseFrame(ev.data);
      st.frames++;
      st.last = f;
      view.show(f);
      var now = performance.now();
      times.push(now);
      while (times.length && times[0] < now - 1000) times.shift();
      stats.textContent = "t " + f.time.toFixed(3) + " s   steps " + f.steps + "   " + f.n +
        " particles   " + f.rate.toFixed(0) + " steps/s   " + times.length + " frames/s";
      playBtn.textContent = f.playing ? "pause" : "play";
      if (!pending) { pending = true; requestAnimationFrame(render); }
    };
    s.onclose = function () { stats.textContent = "disconnected"; };
  }

  view.onGrab = function (ray) { send({ cmd: "grab", origin: ray.origin, dir: ray.dir, tol0: ray.tol0, tol1: ray.tol1 }); };
  view.onMove = function (p) { send({ cmd: "move", point: p }); };
  view.onRelease = function () { send({ cmd: "release" }); };
  playBtn.addEventListener("click", function () {
    send({ cmd: st.last && st.last.playing ? "pause" : "play" });
  });
  document.getElementById("step").addEventListener("click", function () { send({ cmd: "step" }); });
  document.getElementById("reset").addEventListener("click", function () { send({ cmd: "reset" }); });
  document.getElementById("color").addEventListener("change", function (ev) {
    send({ cmd: "color", name: ev.target.value });
  });
  document.addEventListener("keydown", function (ev) {
    if (ev.key === " ") { playBtn.click(); ev.preventDefault(); }
    else if (ev.key === "s") send({ cmd: "step" });
    else if (ev.key === "r") send({ cmd: "reset" });
  });
  connect();
})();
