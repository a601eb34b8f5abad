// Arm animations of report.html: the links from the nodal positions of nodes_<name>.csv, bending
// magnified by a labelled factor, the straight line A-B and the tip trace.
// Animations of one group (the testbed runs A, B, C) share one time slider, one play button,
// one bending selector and one drawing scale; nothing plays until asked.
// URL fragment: #t=SECONDS sets every slider to that time (paused), e.g. report.html#t=0.4;
// #f=FACTOR sets the magnification. After drawing, each <svg class="arm"> carries
// data-t, data-frame, data-tip-x and data-tip-y (the true tip position, m), and each group's
// controls carry data-t.
(function () {
  "use strict";
  var NS = "http://www.w3.org/2000/svg";
  var el = document.getElementById("anim-data");
  if (!el) { return; }
  var data = JSON.parse(el.textContent);
  var params = new URLSearchParams(location.hash.replace(/^#/, ""));
  var tHash = params.has("t") ? parseFloat(params.get("t")) : null;
  var fHash = params.has("f") ? parseFloat(params.get("f")) : null;
  var W = 640, H = 440;
  var groups = {};
  data.forEach(function (a) {
    var g = a.group || a.id;
    (groups[g] = groups[g] || []).push(a);
  });
  var ready = 0;
  Object.keys(groups).forEach(function (g) {
    var views = [];
    var box = bounds(groups[g]);
    groups[g].forEach(function (a) {
      try { views.push(setup(a, box)); ready += 1; } catch (e) {
        var r = document.getElementById("anim-" + a.id);
        if (r) { r.setAttribute("data-error", String(e)); }
      }
    });
    try { controls(g, views); } catch (e) {
      var c = document.getElementById("controls-" + g);
      if (c) { c.setAttribute("data-error", String(e)); }
    }
  });
  document.body.setAttribute("data-anim-ready", String(ready));

  function mk(parent, tag, attrs) {
    var n = document.createElementNS(NS, tag);
    Object.keys(attrs).forEach(function (k) { n.setAttribute(k, attrs[k]); });
    parent.appendChild(n);
    return n;
  }

  // One scale for every animation of a group: the box holding all their nodes and lines.
  function bounds(list) {
    var x0 = 0, x1 = 0, y0 = 0, y1 = 0;
    list.forEach(function (a) {
      var nn = a.frames[0].length / 2;
      var pts = [[a.line[0][0], a.line[0][1]], [a.line[1][0], a.line[1][1]]];
      pts.forEach(function (p) { x0 = Math.min(x0, p[0]); x1 = Math.max(x1, p[0]); y0 = Math.min(y0, p[1]); y1 = Math.max(y1, p[1]); });
      a.frames.forEach(function (f) {
        for (var i = 0; i < nn; i++) {
          x0 = Math.min(x0, f[2 * i]); x1 = Math.max(x1, f[2 * i]);
          y0 = Math.min(y0, f[2 * i + 1]); y1 = Math.max(y1, f[2 * i + 1]);
        }
      });
    });
    var pad = 0.1 * Math.max(x1 - x0, y1 - y0, 0.1);
    return [x0 - pad, x1 + pad, y0 - pad, y1 + pad, pad];
  }

  function setup(a, box) {
    var root = document.getElementById("anim-" + a.id);
    var svg = root.querySelector("svg.arm");
    var nf = a.t.length, nn = a.frames[0].length / 2;
    var x0 = box[0], x1 = box[1], y0 = box[2], y1 = box[3], pad = box[4];
    var s = Math.min(W / (x1 - x0), H / (y1 - y0));
    var cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    function P(x, y) { return [(x - cx) * s + W / 2, H / 2 - (y - cy) * s]; }
    function pts(list) {
      return list.map(function (p) { var q = P(p[0], p[1]); return q[0].toFixed(1) + "," + q[1].toFixed(1); }).join(" ");
    }
    svg.setAttribute("viewBox", "0 0 " + W + " " + H);
    mk(svg, "rect", { x: 0, y: 0, width: W, height: H, fill: "#fbfbfd" });
    // grid every 0.1 m
    for (var gx = Math.ceil(x0 * 10) / 10; gx <= x1; gx += 0.1) {
      var g = P(gx, 0); mk(svg, "line", { x1: g[0], y1: 0, x2: g[0], y2: H, stroke: "#ececf2" });
    }
    for (var gy = Math.ceil(y0 * 10) / 10; gy <= y1; gy += 0.1) {
      var h = P(0, gy); mk(svg, "line", { x1: 0, y1: h[1], x2: W, y2: h[1], stroke: "#ececf2" });
    }
    var A = P(a.line[0][0], a.line[0][1]), B = P(a.line[1][0], a.line[1][1]);
    mk(svg, "line", { x1: A[0], y1: A[1], x2: B[0], y2: B[1], stroke: "#777", "stroke-width": 1.5, "stroke-dasharray": "6 4", "class": "path-line" });
    [[A, "A"], [B, "B"]].forEach(function (q) {
      mk(svg, "circle", { cx: q[0][0], cy: q[0][1], r: 3.5, fill: "#777" });
      mk(svg, "text", { x: q[0][0] + 8, y: q[0][1] + 4, "font-size": 14, fill: "#444" }).textContent = q[1];
    });
    var sb = P(x0 + 0.4 * pad, y0 + 0.4 * pad), sb2 = P(x0 + 0.4 * pad + 0.1, y0 + 0.4 * pad);
    mk(svg, "line", { x1: sb[0], y1: sb[1], x2: sb2[0], y2: sb2[1], stroke: "#333", "stroke-width": 2 });
    mk(svg, "text", { x: sb[0], y: sb[1] - 6, "font-size": 12, fill: "#333" }).textContent = "0.1 m";
    var trace = mk(svg, "polyline", { fill: "none", stroke: "#d55e00", "stroke-width": 1.6, "class": "trace" });
    var ghost = mk(svg, "polyline", { fill: "none", stroke: "#aab", "stroke-width": 2, "class": "arm-true" });
    var arm = mk(svg, "polyline", { fill: "none", stroke: "#0072b2", "stroke-width": 5, "stroke-linejoin": "round", "stroke-linecap": "round", "class": "arm-links" });
    var hub = P(0, 0);
    mk(svg, "rect", { x: hub[0] - 9, y: hub[1] - 9, width: 18, height: 18, fill: "#333", rx: 3 });
    var elbow = mk(svg, "circle", { r: 7, fill: "#333" });
    var tip = mk(svg, "circle", { r: 5, fill: "#d55e00", stroke: "#333" });
    var info = mk(svg, "text", { x: 12, y: 22, "font-size": 15, fill: "#222" });

    function node(f, i) { return [f[2 * i], f[2 * i + 1]]; }
    function chord(p, a0, b0) {
      var dx = b0[0] - a0[0], dy = b0[1] - a0[1], L2 = dx * dx + dy * dy;
      if (L2 === 0) { return a0; }
      var u = ((p[0] - a0[0]) * dx + (p[1] - a0[1]) * dy) / L2;
      return [a0[0] + u * dx, a0[1] + u * dy];
    }
    function shape(f, k) {
      var out = [], prevEnd = -1;
      var parts = (a.parts && a.parts.length) ? a.parts : [[0, nn - 1]];
      parts.forEach(function (r) {
        var p0 = node(f, r[0]), p1 = node(f, r[1]);
        for (var i = r[0]; i <= r[1]; i++) {
          if (i === prevEnd) { continue; }
          var p = node(f, i), c = chord(p, p0, p1);
          out.push([c[0] + k * (p[0] - c[0]), c[1] + k * (p[1] - c[1])]);
        }
        prevEnd = r[1];
      });
      return out;
    }
    function dev(p) {
      var L = a.line, dx = L[1][0] - L[0][0], dy = L[1][1] - L[0][1], n = Math.hypot(dx, dy) || 1;
      return (dx * (p[1] - L[0][1]) - dy * (p[0] - L[0][0])) / n;
    }
    // The frame nearest to time t (held at the ends).
    function frameAt(t) {
      var lo = 0, hi = nf - 1;
      while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (a.t[mid] <= t) { lo = mid; } else { hi = mid; } }
      return Math.abs(a.t[hi] - t) < Math.abs(a.t[lo] - t) ? hi : lo;
    }
    function draw(time, factor) {
      var frame = frameAt(time);
      var f = a.frames[frame];
      var all = [];
      for (var i = 0; i < nn; i++) { all.push(node(f, i)); }
      arm.setAttribute("points", pts(shape(f, factor)));
      ghost.setAttribute("points", factor === 1 ? "" : pts(all));
      var tr = [];
      for (var q = 0; q <= frame; q++) { tr.push(node(a.frames[q], nn - 1)); }
      trace.setAttribute("points", pts(tr));
      var e = P.apply(null, node(f, a.elbow === null ? Math.floor(nn / 2) : a.elbow));
      elbow.setAttribute("cx", e[0]); elbow.setAttribute("cy", e[1]);
      var tp = node(f, nn - 1), T = P(tp[0], tp[1]);
      tip.setAttribute("cx", T[0]); tip.setAttribute("cy", T[1]);
      var t = a.t[frame];
      var after = (a.tf !== null && t > a.tf + 1e-9) ? " (after t_f)" : "";
      info.textContent = "t = " + t.toFixed(3) + " s" + after + "   tip deviation " + (1000 * dev(tp)).toFixed(1) + " mm";
      svg.setAttribute("data-frame", String(frame));
      svg.setAttribute("data-t", t.toFixed(4));
      svg.setAttribute("data-tip-x", tp[0].toFixed(6));
      svg.setAttribute("data-tip-y", tp[1].toFixed(6));
      svg.setAttribute("data-factor", String(factor));
    }
    return { a: a, draw: draw, t0: a.t[0], t1: a.t[nf - 1], dt: nf > 1 ? (a.t[nf - 1] - a.t[0]) / (nf - 1) : 0.01 };
  }

  // The shared controls of a group: one slider over the union of the runs' times.
  function controls(g, views) {
    var root = document.getElementById("controls-" + g);
    if (!root || !views.length) { return; }
    var slider = root.querySelector("input.slider");
    var btn = root.querySelector("button.play");
    var sel = root.querySelector("select.factor");
    var label = root.querySelector(".tlabel");
    var t0 = Math.min.apply(null, views.map(function (v) { return v.t0; }));
    var t1 = Math.max.apply(null, views.map(function (v) { return v.t1; }));
    var dt = Math.min.apply(null, views.map(function (v) { return v.dt; }));
    var steps = Math.max(1, Math.round((t1 - t0) / dt));
    slider.min = "0"; slider.max = String(steps); slider.step = "1";
    var factor = fHash || views[0].a.factor;
    if (sel) {
      var have = false;
      Array.prototype.forEach.call(sel.options, function (o) { if (parseFloat(o.value) === factor) { o.selected = true; have = true; } });
      if (!have) { var o = document.createElement("option"); o.value = factor; o.textContent = "\u00d7" + factor; o.selected = true; sel.appendChild(o); }
    }
    var time = t0;
    function show(t) {
      time = Math.max(t0, Math.min(t1, t));
      views.forEach(function (v) { v.draw(time, factor); });
      slider.value = String(Math.round((time - t0) / (t1 - t0 || 1) * steps));
      label.textContent = "t = " + time.toFixed(3) + " s";
      root.setAttribute("data-t", time.toFixed(4));
    }
    var playing = false, last = null;
    function tick(now) {
      if (!playing) { return; }
      if (last !== null) { time += (now - last) / 1000; }
      last = now;
      if (time > t1) { show(t1); pause(); return; }
      show(time);
      requestAnimationFrame(tick);
    }
    function play() { playing = true; last = null; btn.textContent = "\u275a\u275a Pause"; requestAnimationFrame(tick); }
    function pause() { playing = false; btn.textContent = "\u25b6 Play"; }
    btn.addEventListener("click", function () { if (playing) { pause(); } else { if (time >= t1) { show(t0); } play(); } });
    slider.addEventListener("input", function () { pause(); show(t0 + (t1 - t0) * parseInt(slider.value, 10) / steps); });
    if (sel) { sel.addEventListener("change", function () { factor = parseFloat(sel.value); show(time); }); }
    show(tHash !== null && isFinite(tHash) ? tHash : t0);
  }
})();
