// persimon report: fills the margin figure and the animation player from the embedded data.
// Everything the page shows beyond static tables is built here, so a browser that ran the
// scripts can be told apart from one that did not (data-ready="true").
(function () {
  "use strict";
  var data = JSON.parse(document.getElementById("persimon-data").textContent);

  function fmt(x) {
    if (x === null || x === undefined || !isFinite(x)) { return "n/a"; }
    return Number(x).toPrecision(4);
  }

  function svgEl(name, attrs) {
    var el = document.createElementNS("http://www.w3.org/2000/svg", name);
    Object.keys(attrs).forEach(function (k) { el.setAttribute(k, attrs[k]); });
    return el;
  }

  function marginFigure() {
    var fig = document.getElementById("stability-margin");
    if (!fig) { return; }
    var m = data.margin;
    var value = document.createElement("div");
    value.className = "value" + (m.optimal < 0 ? " negative" : "");
    value.textContent = "Stability margin B = " + fmt(m.optimal) + " " + m.unit;
    fig.appendChild(value);
    var bars = [{label: "optimal speeds", v: m.optimal, color: "#1f77b4"}];
    if (m.constant !== null && m.constant !== undefined) {
      bars.push({label: "constant max speed", v: m.constant, color: "#d62728"});
    }
    if (m.synchronised !== null && m.synchronised !== undefined) {
      bars.push({label: "synchronised", v: m.synchronised, color: "#2ca02c"});
    }
    // Columns: bar label | value label | bars (zero in the middle if any bar is negative) |
    // value label, so no text overlaps a bar whatever the signs.
    var W = 560, rowH = 34, labelW = 150, valueW = 60, H = rowH * bars.length + 26;
    var lo = labelW + valueW, hi = W - valueW;
    var span = Math.max.apply(null, bars.map(function (b) { return Math.abs(b.v); })) || 1;
    var hasNeg = bars.some(function (b) { return b.v < 0; });
    var zero = hasNeg ? (lo + hi) / 2 : lo;
    var scale = (hi - zero) / span;
    var svg = svgEl("svg", {width: W, height: H, role: "img",
                            "aria-label": "stability margin, optimal against constant speed"});
    bars.forEach(function (b, i) {
      var y = 6 + i * rowH, w = Math.abs(b.v) * scale;
      var x = b.v >= 0 ? zero : zero - w;
      var t = svgEl("text", {x: 4, y: y + 18, "font-size": 13});
      t.textContent = b.label;
      svg.appendChild(t);
      svg.appendChild(svgEl("rect", {x: x, y: y, width: Math.max(w, 1), height: 24,
                                      fill: b.color}));
      var lab = svgEl("text", {x: b.v >= 0 ? x + w + 4 : x - 4, y: y + 17, "font-size": 12,
                               "text-anchor": b.v >= 0 ? "start" : "end"});
      lab.textContent = fmt(b.v);
      svg.appendChild(lab);
    });
    svg.appendChild(svgEl("line", {x1: zero, x2: zero, y1: 0, y2: H - 20, stroke: "#1d2430"}));
    var cap = svgEl("text", {x: zero, y: H - 4, "font-size": 11, "text-anchor": "middle"});
    cap.textContent = "0 " + m.unit;
    svg.appendChild(cap);
    fig.appendChild(svg);
    fig.setAttribute("data-ready", "true");
  }

  function player() {
    var root = document.getElementById("animation-player");
    if (!root) { return; }
    var frames = data.animation.frames, times = data.animation.times;
    if (!frames.length) {
      root.appendChild(document.createTextNode("No animation frames in this report."));
      root.setAttribute("data-ready", "true");
      root.setAttribute("data-frames", "0");
      return;
    }
    var img = document.createElement("img");
    img.className = "frame";
    img.alt = "simulation frame";
    var controls = document.createElement("div");
    controls.className = "controls";
    var button = document.createElement("button");
    button.type = "button";
    var slider = document.createElement("input");
    slider.type = "range"; slider.min = 0; slider.max = frames.length - 1; slider.value = 0;
    slider.setAttribute("aria-label", "frame");
    var label = document.createElement("span");
    label.className = "muted";
    controls.appendChild(button); controls.appendChild(slider); controls.appendChild(label);
    root.appendChild(img); root.appendChild(controls);

    var k = 0, timer = null, delay = 1000 / (data.animation.fps || 10);
    function show(i) {
      k = (i + frames.length) % frames.length;
      img.src = "data:image/png;base64," + frames[k];
      slider.value = k;
      label.textContent = "frame " + (k + 1) + "/" + frames.length +
        (times.length ? ", t = " + Number(times[k]).toFixed(1) + " s" : "");
      root.setAttribute("data-frame", String(k));
    }
    function play() {
      if (timer) { return; }
      button.textContent = "Pause";
      timer = setInterval(function () { show(k + 1); }, delay);
    }
    function pause() {
      if (timer) { clearInterval(timer); timer = null; }
      button.textContent = "Play";
    }
    button.addEventListener("click", function () { if (timer) { pause(); } else { play(); } });
    slider.addEventListener("input", function () { pause(); show(parseInt(slider.value, 10)); });
    show(0);
    pause();
    root.setAttribute("data-frames", String(frames.length));
    root.setAttribute("data-ready", "true");
  }

  marginFigure();
  player();
  document.body.setAttribute("data-ready", "true");
})();
