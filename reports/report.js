/* flume pipeline report: sortable and filterable tables, zoomable trace views, collapsed run
   sections opened by links. No library and no network: everything the page shows is in it.
   Without this script the page still reads: static figures, plain tables, <details> sections.
   The one global is window.flumeReport (the views and tables, for tests and the console). */
(function () {
  "use strict";

  var MISSING = "\u2014";  // the report's "not determined"
  var LIST_SEPARATOR = ", ";  // list cells (flags), as pipeline/report/html.py splits them

  /* ---------- tables: sort by any column, filter bars ---------- */

  // Leading number of a cell ("2.499 ± 0.014" -> 2.499); null for "—" or empty; NaN for text.
  function cellNumber(text) {
    var t = text.trim().replace(/\u2212/g, "-");
    if (t === "" || t === MISSING) { return null; }
    var m = /^[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?(?=\s|$)/i.exec(t);
    return m ? parseFloat(m[0]) : NaN;
  }

  function cellText(row, column) {
    var cell = row.cells[column];
    return cell ? cell.textContent.trim() : "";
  }

  function SortableTable(table) {
    this.table = table;
    this.body = table.tBodies[0];
    this.rows = Array.prototype.slice.call(this.body.rows);
    this.rows.forEach(function (row, i) { row.dataset.order = String(i); });
    this.headers = Array.prototype.slice.call(table.tHead.rows[0].cells);
    this.column = -1;
    this.descending = false;
    var self = this;
    this.headers.forEach(function (th, i) {
      var button = document.createElement("button");
      button.type = "button";
      button.className = "sort";
      while (th.firstChild) { button.appendChild(th.firstChild); }
      th.appendChild(button);
      th.setAttribute("aria-sort", "none");
      button.title = "sort by this column";
      button.addEventListener("click", function () { self.sortBy(i); });
    });
  }

  SortableTable.prototype.isNumeric = function (column) {
    var seen = false;
    for (var i = 0; i < this.rows.length; i++) {
      var v = cellNumber(cellText(this.rows[i], column));
      if (v === null) { continue; }
      if (isNaN(v)) { return false; }
      seen = true;
    }
    return seen;
  };

  // Sort by a column: ascending, or reversed on a second click; "—" rows last either way.
  SortableTable.prototype.sortBy = function (column, descending) {
    if (descending === undefined) {
      descending = column === this.column ? !this.descending : false;
    }
    var numeric = this.isNumeric(column);
    var sign = descending ? -1 : 1;
    var keyed = this.rows.map(function (row) {
      var text = cellText(row, column);
      var key = numeric ? cellNumber(text) : (text === MISSING || text === "" ? null : text);
      return {row: row, key: key, order: Number(row.dataset.order)};
    });
    keyed.sort(function (a, b) {
      if (a.key === null || b.key === null) {
        return a.key === b.key ? a.order - b.order : (a.key === null ? 1 : -1);
      }
      var c = numeric ? a.key - b.key : a.key.localeCompare(b.key, undefined, {numeric: true, sensitivity: "base"});
      return c !== 0 ? sign * c : a.order - b.order;
    });
    var body = this.body;
    keyed.forEach(function (k) { body.appendChild(k.row); });
    this.column = column;
    this.descending = descending;
    this.headers.forEach(function (th, i) {
      th.setAttribute("aria-sort", i === column ? (descending ? "descending" : "ascending") : "none");
    });
  };

  SortableTable.prototype.columnValues = function (column) {
    return this.rows.map(function (row) { return cellText(row, column); });
  };

  function FilterBar(bar, sortable) {
    this.bar = bar;
    this.table = sortable;
    this.selects = Array.prototype.slice.call(bar.querySelectorAll("select[data-column]"));
    this.search = bar.querySelector("input.filter-text");
    this.count = bar.querySelector("output.filter-count");
    var self = this;
    var update = function () { self.apply(); };
    this.selects.forEach(function (s) { s.addEventListener("change", update); });
    this.search.addEventListener("input", update);
    bar.querySelector("button.filter-clear").addEventListener("click", function () {
      self.selects.forEach(function (s) { s.value = ""; });
      self.search.value = "";
      self.apply();
    });
    bar.hidden = false;
    this.apply();
  }

  // A row shows when each chosen value is in its cell (an item of a list cell) and the search
  // text is anywhere in the row.
  FilterBar.prototype.apply = function () {
    var wanted = this.selects.map(function (s) { return {column: Number(s.dataset.column), value: s.value}; });
    var text = this.search.value.trim().toLowerCase();
    var shown = 0;
    this.table.rows.forEach(function (row) {
      var ok = wanted.every(function (w) {
        return w.value === "" || cellText(row, w.column).split(LIST_SEPARATOR).some(function (item) {
          return item.trim() === w.value;
        });
      });
      if (ok && text) { ok = row.textContent.toLowerCase().indexOf(text) >= 0; }
      row.hidden = !ok;
      if (ok) { shown += 1; }
    });
    this.shown = shown;
    this.count.value = shown + " of " + this.table.rows.length + " " + this.count.dataset.noun + " shown";
  };

  /* ---------- trace views: canvas plots with zoom and pan ---------- */

  var MARGIN = {left: 66, right: 14, top: 22, bottom: 40};
  var WHEEL_RATE = 0.0015;  // zoom factor per wheel pixel: exp(rate * deltaY)

  function niceStep(span, count) {
    var raw = span / Math.max(count, 1);
    var mag = Math.pow(10, Math.floor(Math.log10(raw)));
    var r = raw / mag;
    return (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag;
  }

  function ticks(lo, hi, count) {
    var step = niceStep(hi - lo, count);
    var decimals = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    var out = [];
    for (var v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) {
      out.push({value: v, label: tickLabel(v, step, decimals)});
    }
    return out;
  }

  function tickLabel(v, step, decimals) {
    if (Math.abs(v) < step * 1e-6) { v = 0; }
    var big = Math.max(Math.abs(v), step);
    if (big >= 1e6 || decimals > 6) { return v.toExponential(Math.max(0, Math.min(6, Math.round(Math.log10(big / step))))); }
    return v.toFixed(decimals);
  }

  function readout(v, span) {
    var decimals = Math.max(0, 2 - Math.floor(Math.log10(span / 100)));
    return Math.abs(v) >= 1e6 ? v.toExponential(4) : v.toFixed(Math.min(decimals, 9));
  }

  // Index of the first x >= value in a sorted array (nulls never appear in x).
  function lowerBound(xs, value) {
    var lo = 0, hi = xs.length;
    while (lo < hi) {
      var mid = (lo + hi) >> 1;
      if (xs[mid] < value) { lo = mid + 1; } else { hi = mid; }
    }
    return lo;
  }

  function isSorted(xs) {
    for (var i = 1; i < xs.length; i++) { if (!(xs[i] >= xs[i - 1])) { return false; } }
    return true;
  }

  function extent(values, into) {
    for (var i = 0; i < values.length; i++) {
      var v = values[i];
      if (v !== null && isFinite(v)) {
        if (v < into[0]) { into[0] = v; }
        if (v > into[1]) { into[1] = v; }
      }
    }
    return into;
  }

  function padded(range, share) {
    var lo = range[0], hi = range[1];
    if (!(hi > lo)) {
      var d = isFinite(lo) && lo !== 0 ? Math.abs(lo) * 0.05 : 1;
      if (!isFinite(lo)) { lo = 0; hi = 1; } else { lo -= d; hi += d; }
      return [lo, hi];
    }
    var pad = (hi - lo) * share;
    return [lo - pad, hi + pad];
  }

  function el(tag, cls, text) {
    var node = document.createElement(tag);
    if (cls) { node.className = cls; }
    if (text !== undefined) { node.textContent = text; }
    return node;
  }

  function Panel(view, spec) {
    this.view = view;
    this.spec = spec;
    this.lines = spec.lines.map(function (line) {
      var x = typeof line.x === "number" ? spec.xs[line.x] : line.x;
      return {name: line.name, colour: line.colour || "#333", width: line.width || 1, x: x, y: line.y,
              sorted: isSorted(x), visible: true};
    });
    this.markers = spec.markers || [];
    this.vlines = spec.vlines || [];
    var xr = [Infinity, -Infinity], yr = [Infinity, -Infinity];
    this.lines.forEach(function (line) { extent(line.x, xr); extent(line.y, yr); });
    this.markers.forEach(function (m) { extent([m.x], xr); extent([m.y], yr); });
    this.vlines.forEach(function (v) { extent([v.x], xr); });
    this.fullX = padded(xr, 0);
    this.fullY = padded(yr, 0.05);
    this.x = this.fullX.slice();
    this.y = this.fullY.slice();
    this.yAuto = true;  // y follows the data in view until the user zooms or pans y

    this.box = el("div", "trace-panel");
    this.canvas = el("canvas", "trace-canvas");
    this.canvas.tabIndex = 0;
    this.canvas.setAttribute("role", "img");
    this.canvas.setAttribute("aria-label", (spec.title || "traces") + ": " + spec.y_label + " against " +
                             spec.x_label + " (zoomable; keys + - arrows 0)");
    this.box.appendChild(this.canvas);
    this.box.appendChild(this.legend());
    this.drag = null;
    this.bind();
  }

  Panel.prototype.legend = function () {
    var list = el("ul", "legend");
    var self = this;
    this.lines.forEach(function (line) {
      var item = el("li");
      var button = el("button", "legend-line");
      button.type = "button";
      button.setAttribute("aria-pressed", "true");
      button.title = "show or hide this line";
      var swatch = el("span", "swatch");
      swatch.style.borderTopColor = line.colour;
      swatch.style.borderTopWidth = Math.max(1, Math.round(line.width * 1.5)) + "px";
      button.appendChild(swatch);
      button.appendChild(document.createTextNode(line.name));
      button.addEventListener("click", function () {
        line.visible = !line.visible;
        button.setAttribute("aria-pressed", String(line.visible));
        self.draw();
      });
      item.appendChild(button);
      list.appendChild(item);
    });
    this.markers.forEach(function (m) { list.appendChild(el("li", "legend-marker", "\u25bc " + m.name)); });
    this.vlines.forEach(function (v) {
      var item = el("li", "legend-vline");
      item.appendChild(el("span", "swatch dashed"));
      item.appendChild(document.createTextNode(v.name));
      list.appendChild(item);
    });
    return list;
  };

  Panel.prototype.plotRect = function () {
    var w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    return {left: MARGIN.left, top: MARGIN.top, right: w - MARGIN.right, bottom: h - MARGIN.bottom, w: w, h: h};
  };

  Panel.prototype.toData = function (px, py) {
    var r = this.plotRect();
    return [this.x[0] + (px - r.left) / (r.right - r.left) * (this.x[1] - this.x[0]),
            this.y[1] - (py - r.top) / (r.bottom - r.top) * (this.y[1] - this.y[0])];
  };

  // The y range of the data inside the current x range (markers included).
  Panel.prototype.autoY = function () {
    var x0 = this.x[0], x1 = this.x[1], yr = [Infinity, -Infinity];
    this.lines.forEach(function (line) {
      if (!line.visible) { return; }
      var i0 = line.sorted ? Math.max(0, lowerBound(line.x, x0) - 1) : 0;
      var i1 = line.sorted ? Math.min(line.x.length, lowerBound(line.x, x1) + 1) : line.x.length;
      for (var i = i0; i < i1; i++) {
        var v = line.y[i];
        if (v !== null && (line.sorted || (line.x[i] >= x0 && line.x[i] <= x1))) {
          if (v < yr[0]) { yr[0] = v; }
          if (v > yr[1]) { yr[1] = v; }
        }
      }
    });
    this.markers.forEach(function (m) { if (m.x >= x0 && m.x <= x1) { extent([m.y], yr); } });
    return isFinite(yr[0]) ? padded(yr, 0.05) : this.fullY.slice();
  };

  Panel.prototype.draw = function () {
    var c = this.canvas, r = this.plotRect();
    if (r.w < 2 * (MARGIN.left + MARGIN.right) || r.h < MARGIN.top + MARGIN.bottom + 10) { return; }
    var dpr = window.devicePixelRatio || 1;
    if (c.width !== Math.round(r.w * dpr) || c.height !== Math.round(r.h * dpr)) {
      c.width = Math.round(r.w * dpr);
      c.height = Math.round(r.h * dpr);
    }
    if (this.yAuto) { this.y = this.autoY(); }
    var ctx = c.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, r.w, r.h);
    var x0 = this.x[0], x1 = this.x[1], y0 = this.y[0], y1 = this.y[1];
    var sx = (r.right - r.left) / (x1 - x0), sy = (r.bottom - r.top) / (y1 - y0);
    var X = function (v) { return r.left + (v - x0) * sx; };
    var Y = function (v) { return r.bottom - (v - y0) * sy; };

    ctx.font = "11px 'DejaVu Sans', Arial, sans-serif";
    ctx.lineWidth = 1;
    ctx.strokeStyle = "#e3e7ec";
    ctx.fillStyle = "#1d2733";
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    ticks(x0, x1, Math.floor((r.right - r.left) / 90)).forEach(function (t) {
      var px = Math.round(X(t.value)) + 0.5;
      ctx.beginPath(); ctx.moveTo(px, r.top); ctx.lineTo(px, r.bottom); ctx.stroke();
      ctx.fillText(t.label, px, r.bottom + 4);
    });
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    ticks(y0, y1, Math.floor((r.bottom - r.top) / 40)).forEach(function (t) {
      var py = Math.round(Y(t.value)) + 0.5;
      ctx.beginPath(); ctx.moveTo(r.left, py); ctx.lineTo(r.right, py); ctx.stroke();
      ctx.fillText(t.label, r.left - 4, py);
    });
    ctx.textAlign = "center";
    ctx.textBaseline = "bottom";
    ctx.fillText(this.spec.x_label || "", (r.left + r.right) / 2, r.h - 2);
    ctx.save();
    ctx.translate(12, (r.top + r.bottom) / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.textBaseline = "middle";
    ctx.fillText(this.spec.y_label || "", 0, 0);
    ctx.restore();
    ctx.textAlign = "left";
    ctx.textBaseline = "top";
    ctx.font = "bold 12px 'DejaVu Sans', Arial, sans-serif";
    ctx.fillText(this.spec.title || "", r.left, 4);

    ctx.save();
    ctx.beginPath();
    ctx.rect(r.left, r.top, r.right - r.left, r.bottom - r.top);
    ctx.clip();
    ctx.lineJoin = "round";
    this.lines.forEach(function (line) {
      if (!line.visible) { return; }
      var xs = line.x, ys = line.y;
      var i0 = line.sorted ? Math.max(0, lowerBound(xs, x0) - 1) : 0;
      var i1 = line.sorted ? Math.min(xs.length, lowerBound(xs, x1) + 1) : xs.length;
      ctx.strokeStyle = line.colour;
      ctx.lineWidth = Math.max(0.75, line.width * 1.2);
      ctx.beginPath();
      var pen = false;
      for (var i = i0; i < i1; i++) {
        if (ys[i] === null) { pen = false; continue; }
        var px = X(xs[i]), py = Y(ys[i]);
        if (pen) { ctx.lineTo(px, py); } else { ctx.moveTo(px, py); pen = true; }
      }
      ctx.stroke();
    });
    ctx.strokeStyle = "#000";
    ctx.lineWidth = 1;
    ctx.setLineDash([5, 4]);
    this.vlines.forEach(function (v) {
      var px = X(v.x);
      ctx.beginPath(); ctx.moveTo(px, r.top); ctx.lineTo(px, r.bottom); ctx.stroke();
    });
    ctx.setLineDash([]);
    ctx.fillStyle = "#000";
    this.markers.forEach(function (m) {
      var px = X(m.x), py = Y(m.y);
      ctx.beginPath(); ctx.moveTo(px - 5, py - 9); ctx.lineTo(px + 5, py - 9); ctx.lineTo(px, py - 1);
      ctx.closePath(); ctx.fill();
    });
    ctx.restore();
    ctx.strokeStyle = "#5b6675";
    ctx.strokeRect(r.left + 0.5, r.top + 0.5, r.right - r.left, r.bottom - r.top);
    if (this.drag && this.drag.box) {
      var b = this.drag;
      ctx.fillStyle = "rgba(31, 95, 158, 0.15)";
      ctx.strokeStyle = "#1f5f9e";
      var bx = Math.min(b.startX, b.nowX), by = Math.min(b.startY, b.nowY);
      ctx.fillRect(bx, by, Math.abs(b.nowX - b.startX), Math.abs(b.nowY - b.startY));
      ctx.strokeRect(bx + 0.5, by + 0.5, Math.abs(b.nowX - b.startX), Math.abs(b.nowY - b.startY));
    }
  };

  Panel.prototype.local = function (event) {
    var rect = this.canvas.getBoundingClientRect();
    return [event.clientX - rect.left, event.clientY - rect.top];
  };

  Panel.prototype.bind = function () {
    var self = this, c = this.canvas;
    c.addEventListener("wheel", function (event) {
      event.preventDefault();
      var delta = event.deltaY || event.deltaX;  // shift+wheel arrives as deltaX in some browsers
      if (event.deltaMode === 1) { delta *= 16; } else if (event.deltaMode === 2) { delta *= 400; }
      var p = self.local(event), at = self.toData(p[0], p[1]);
      var factor = Math.exp(WHEEL_RATE * delta);
      if (event.shiftKey) { self.zoomY(factor, at[1]); } else { self.view.zoomX(factor, at[0]); }
    }, {passive: false});
    c.addEventListener("pointerdown", function (event) {
      if (event.button !== 0) { return; }
      var p = self.local(event);
      self.drag = {startX: p[0], startY: p[1], nowX: p[0], nowY: p[1], x: self.x.slice(), y: self.y.slice(),
                   box: self.view.boxMode || event.shiftKey, id: event.pointerId};
      c.setPointerCapture(event.pointerId);
      c.focus({preventScroll: true});
      event.preventDefault();
    });
    c.addEventListener("pointermove", function (event) {
      var p = self.local(event);
      var at = self.toData(p[0], p[1]);
      self.view.status.value = (self.spec.x_label || "x") + ": " + readout(at[0], self.x[1] - self.x[0]) +
        "   " + (self.spec.y_label || "y") + ": " + readout(at[1], self.y[1] - self.y[0]);
      var d = self.drag;
      if (!d) { return; }
      d.nowX = p[0];
      d.nowY = p[1];
      if (d.box) { self.draw(); return; }
      var r = self.plotRect();
      var dx = (p[0] - d.startX) / (r.right - r.left) * (d.x[1] - d.x[0]);
      self.view.setX([d.x[0] - dx, d.x[1] - dx]);
      if (!self.yAuto) {
        var dy = (p[1] - d.startY) / (r.bottom - r.top) * (d.y[1] - d.y[0]);
        self.y = [d.y[0] + dy, d.y[1] + dy];
        self.draw();
      }
    });
    var finish = function (event) {
      var d = self.drag;
      if (!d) { return; }
      self.drag = null;
      if (c.hasPointerCapture(event.pointerId)) { c.releasePointerCapture(event.pointerId); }
      if (d.box && event.type === "pointerup" && Math.abs(d.nowX - d.startX) > 4) {
        var a = self.toData(Math.min(d.startX, d.nowX), Math.max(d.startY, d.nowY));
        var b = self.toData(Math.max(d.startX, d.nowX), Math.min(d.startY, d.nowY));
        if (Math.abs(d.nowY - d.startY) > 4) { self.yAuto = false; self.y = [a[1], b[1]]; }
        self.view.setX([a[0], b[0]]);
      }
      self.draw();
    };
    c.addEventListener("pointerup", finish);
    c.addEventListener("pointercancel", finish);
    c.addEventListener("dblclick", function () { self.view.reset(); });
    c.addEventListener("keydown", function (event) {
      var span = self.x[1] - self.x[0], mid = (self.x[0] + self.x[1]) / 2;
      var keys = {"+": function () { self.view.zoomX(0.5, mid); }, "=": function () { self.view.zoomX(0.5, mid); },
                  "-": function () { self.view.zoomX(2, mid); }, "0": function () { self.view.reset(); },
                  ArrowLeft: function () { self.view.setX([self.x[0] - span / 10, self.x[1] - span / 10]); },
                  ArrowRight: function () { self.view.setX([self.x[0] + span / 10, self.x[1] + span / 10]); }};
      if (keys[event.key]) { keys[event.key](); event.preventDefault(); }
    });
  };

  Panel.prototype.zoomY = function (factor, centre) {
    var y = this.y;
    this.yAuto = false;
    this.y = [centre - (centre - y[0]) * factor, centre + (y[1] - centre) * factor];
    this.draw();
  };

  // One figure's view: its panels, a toolbar and a readout. Panels on the same x quantity share
  // the x range (the pressure and F' panels both show time after the trigger).
  function TraceView(id, host, data) {
    this.id = id;
    this.boxMode = false;
    var self = this;
    var bar = el("div", "trace-toolbar");
    var buttons = [["zoom in", function () { self.zoomX(0.5); }], ["zoom out", function () { self.zoomX(2); }],
                   ["box zoom", null], ["reset", function () { self.reset(); }]];
    buttons.forEach(function (spec) {
      var b = el("button", "", spec[0]);
      b.type = "button";
      if (spec[1]) {
        b.addEventListener("click", spec[1]);
      } else {
        b.setAttribute("aria-pressed", "false");
        b.title = "drag a box on the plot to zoom to it (or shift+drag)";
        b.addEventListener("click", function () {
          self.boxMode = !self.boxMode;
          b.setAttribute("aria-pressed", String(self.boxMode));
        });
      }
      bar.appendChild(b);
    });
    bar.appendChild(el("span", "trace-hint", "wheel: zoom time · shift+wheel: zoom y · drag: pan · " +
                       "shift+drag: box zoom · double-click: reset"));
    this.status = el("output", "trace-readout");
    bar.appendChild(this.status);
    host.appendChild(bar);
    this.panels = data.panels.map(function (spec) { return new Panel(self, spec); });
    this.panels.forEach(function (p) { host.appendChild(p.box); });
    var linked = this.panels.every(function (p) { return p.spec.x_label === self.panels[0].spec.x_label; });
    if (linked && this.panels.length > 1) {
      var lo = Math.min.apply(null, this.panels.map(function (p) { return p.fullX[0]; }));
      var hi = Math.max.apply(null, this.panels.map(function (p) { return p.fullX[1]; }));
      this.panels.forEach(function (p) { p.fullX = [lo, hi]; p.x = [lo, hi]; });
    }
    this.linked = linked;
    if (window.ResizeObserver) {
      new ResizeObserver(function () { self.draw(); }).observe(host);
    }
    this.draw();
  }

  TraceView.prototype.draw = function () { this.panels.forEach(function (p) { p.draw(); }); };

  // Set the x range (of every panel when linked), kept within a useful span.
  TraceView.prototype.setX = function (range, panel) {
    var ref = panel || this.panels[0];
    var full = ref.fullX[1] - ref.fullX[0];
    var span = range[1] - range[0];
    if (!(span > full * 1e-7) || span > full * 20) { return; }
    (this.linked ? this.panels : [ref]).forEach(function (p) { p.x = [range[0], range[1]]; p.draw(); });
  };

  TraceView.prototype.zoomX = function (factor, centre) {
    var x = this.panels[0].x;
    if (centre === undefined) { centre = (x[0] + x[1]) / 2; }
    this.setX([centre - (centre - x[0]) * factor, centre + (x[1] - centre) * factor]);
  };

  TraceView.prototype.reset = function () {
    this.panels.forEach(function (p) { p.x = p.fullX.slice(); p.yAuto = true; p.draw(); });
  };

  TraceView.prototype.xRange = function (i) { return this.panels[i || 0].x.slice(); };
  TraceView.prototype.yRange = function (i) { return this.panels[i || 0].y.slice(); };

  var views = {};

  // The view of a zoom <details>, built the first time it opens (the data is parsed then).
  function viewOf(details) {
    var id = details.dataset.traces;
    if (!views[id]) {
      var data = JSON.parse(document.getElementById(id).textContent);
      views[id] = new TraceView(id, details.querySelector(".trace-view"), data);
    }
    return views[id];
  }

  /* ---------- collapsed sections, links, print ---------- */

  // Open every <details> that hides the element with this id (and its own section's).
  function reveal(id) {
    var target = id && document.getElementById(id);
    if (!target) { return null; }
    for (var node = target; node; node = node.parentElement) {
      if (node.tagName === "DETAILS") { node.open = true; }
    }
    var own = target.querySelector(":scope > details.section");
    if (own) { own.open = true; }
    return target;
  }

  function hashId() {
    try { return decodeURIComponent(location.hash.slice(1)); } catch (e) { return location.hash.slice(1); }
  }

  var printOpened = [];
  window.addEventListener("beforeprint", function () {
    printOpened = Array.prototype.filter.call(document.querySelectorAll("details:not(.zoom)"),
                                              function (d) { return !d.open; });
    printOpened.forEach(function (d) { d.open = true; });
  });
  window.addEventListener("afterprint", function () {
    printOpened.forEach(function (d) { d.open = false; });
    printOpened = [];
  });

  function addSectionTools() {
    var parents = [];
    Array.prototype.forEach.call(document.querySelectorAll("section.collapsible"), function (s) {
      if (parents.indexOf(s.parentElement) < 0) { parents.push(s.parentElement); }
    });
    parents.forEach(function (parent) {
      var tools = el("p", "section-tools");
      [["expand all", true], ["collapse all", false]].forEach(function (spec) {
        var b = el("button", "", spec[0]);
        b.type = "button";
        b.addEventListener("click", function () {
          Array.prototype.forEach.call(parent.querySelectorAll(":scope > section.collapsible > details.section"),
                                       function (d) { d.open = spec[1]; });
        });
        tools.appendChild(b);
      });
      var heading = parent.querySelector(":scope > h2, :scope > h3");
      if (heading) { heading.insertAdjacentElement("afterend", tools); }
    });
  }

  function init() {
    document.documentElement.classList.add("js");
    var tables = [];
    Array.prototype.forEach.call(document.querySelectorAll("main table.data"), function (table) {
      if (!table.tHead || !table.tBodies.length) { return; }
      var sortable = new SortableTable(table);
      var block = table.closest(".table-block");
      var bar = block && block.querySelector(".filter-bar");
      sortable.filter = bar ? new FilterBar(bar, sortable) : null;
      tables.push(sortable);
    });
    Array.prototype.forEach.call(document.querySelectorAll("details.zoom"), function (details) {
      details.hidden = false;
      details.addEventListener("toggle", function () { if (details.open) { viewOf(details).draw(); } });
    });
    addSectionTools();
    document.addEventListener("click", function (event) {
      var link = event.target.closest && event.target.closest("a[href^='#']");
      if (link) { reveal(decodeURIComponent(link.getAttribute("href").slice(1))); }
    });
    window.addEventListener("hashchange", function () {
      var target = reveal(hashId());
      if (target) { target.scrollIntoView(); }
    });
    if (location.hash) {
      var target = reveal(hashId());
      if (target) { target.scrollIntoView(); }
    }
    window.flumeReport = {
      tables: tables,
      // The view of the zoom <details> with this data id ("traces-1", ...), opened and built.
      view: function (id) {
        var details = document.querySelector("details.zoom[data-traces='" + id + "']");
        if (!details) { return null; }
        for (var node = details; node; node = node.parentElement) {
          if (node.tagName === "DETAILS") { node.open = true; }
        }
        return viewOf(details);
      },
      viewIds: function () {
        return Array.prototype.map.call(document.querySelectorAll("details.zoom"), function (d) { return d.dataset.traces; });
      },
      reveal: reveal
    };
  }

  if (document.readyState === "loading") { document.addEventListener("DOMContentLoaded", init); } else { init(); }
}());
