// scan-report's page script (embedded into every report.html by lib/report): one-section view
// (?only=ID or #only=ID), the 3D view of the mesh and the planned sweeps on a 2D canvas (software
// projection, painter's algorithm, Lambert shading; drag to rotate, wheel to zoom, double click to
// reset), and a self-check that the tests read from the DOM.
(function () {
  'use strict';
  var errors = [];
  window.addEventListener('error', function (e) { errors.push(String(e.message || e)); });

  function onlySection() {
    var q = /[?&]only=([\w-]+)/.exec(window.location.search) || /only=([\w-]+)/.exec(window.location.hash);
    return q ? q[1] : null;
  }

  function applyOnly() {
    var only = onlySection();
    if (!only) return;
    document.body.classList.add('only');
    var sections = document.querySelectorAll('section.rs');
    for (var i = 0; i < sections.length; ++i)
      sections[i].style.display = sections[i].id === only ? '' : 'none';
  }

  // ---- 3D view ---------------------------------------------------------------------------------
  function Viewer(canvas, data) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.v = data.v;
    this.f = data.f;
    this.lines = data.lines || [];
    this.yaw = -0.35;
    this.pitch = 0.45;
    this.zoom = 1.0;
    this.drawn = false;
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity], k, i;
    for (i = 0; i < this.v.length; i += 3)
      for (k = 0; k < 3; ++k) { lo[k] = Math.min(lo[k], this.v[i + k]); hi[k] = Math.max(hi[k], this.v[i + k]); }
    if (!isFinite(lo[0])) { lo = [0, 0, 0]; hi = [1, 1, 1]; }
    this.centre = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
    this.radius = Math.max(1, Math.sqrt(Math.pow(hi[0] - lo[0], 2) + Math.pow(hi[1] - lo[1], 2) +
                                        Math.pow(hi[2] - lo[2], 2)) / 2);
    var nt = this.f.length / 3;
    this.depth = new Float32Array(nt);
    this.order = new Uint32Array(nt);
    this.pv = new Float32Array(this.v.length);
    this.bindMouse();
  }

  // Phantom RAS (+x patient right, +y anterior, +z head) to view coordinates: the camera looks at
  // the patient from the front (anterior), head up, then yaw about the head axis and pitch.
  Viewer.prototype.project = function (x, y, z, out, o) {
    var c = this.centre, px = x - c[0], py = y - c[1], pz = z - c[2];
    var cy = Math.cos(this.yaw), sy = Math.sin(this.yaw), cp = Math.cos(this.pitch), sp = Math.sin(this.pitch);
    // yaw about +z (head axis)
    var ax = cy * px - sy * py, ay = sy * px + cy * py, az = pz;
    // view: right = -x (the patient's right on the viewer's left), up = +z, towards viewer = +y
    var vx = -ax, vy = az, vz = ay;
    // pitch about the view's right axis
    var wy = cp * vy - sp * vz, wz = sp * vy + cp * vz;
    var s = this.scale();
    out[o] = this.canvas.width / 2 + vx * s;
    out[o + 1] = this.canvas.height / 2 - wy * s;
    out[o + 2] = wz;
  };

  Viewer.prototype.scale = function () {
    return 0.46 * Math.min(this.canvas.width, this.canvas.height) / this.radius * this.zoom;
  };

  Viewer.prototype.draw = function () {
    var ctx = this.ctx, W = this.canvas.width, H = this.canvas.height, v = this.v, f = this.f, pv = this.pv;
    ctx.fillStyle = '#f4f6f9';
    ctx.fillRect(0, 0, W, H);
    var i, n = f.length / 3;
    for (i = 0; i < v.length; i += 3) this.project(v[i], v[i + 1], v[i + 2], pv, i);
    for (i = 0; i < n; ++i) {
      this.order[i] = i;
      this.depth[i] = pv[3 * f[3 * i] + 2] + pv[3 * f[3 * i + 1] + 2] + pv[3 * f[3 * i + 2] + 2];
    }
    var depth = this.depth;
    var order = Array.prototype.slice.call(this.order);
    order.sort(function (a, b) { return depth[a] - depth[b]; });
    for (var j = 0; j < n; ++j) {
      var t = order[j], a = 3 * f[3 * t], b = 3 * f[3 * t + 1], c = 3 * f[3 * t + 2];
      var ux = pv[b] - pv[a], uy = pv[b + 1] - pv[a + 1], uz = pv[b + 2] - pv[a + 2];
      var wx = pv[c] - pv[a], wy = pv[c + 1] - pv[a + 1], wz = pv[c + 2] - pv[a + 2];
      // normal in screen space (y down): z component tells facing, length normalises
      var nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
      var len = Math.sqrt(nx * nx + ny * ny + nz * nz) || 1;
      var lambert = Math.abs(nz) / len * 0.75 + Math.abs(ny) / len * -0.1 + 0.3;
      lambert = Math.max(0.18, Math.min(1, lambert));
      var r = Math.round(232 * lambert), g = Math.round(190 * lambert), bl = Math.round(160 * lambert);
      ctx.fillStyle = ctx.strokeStyle = 'rgb(' + r + ',' + g + ',' + bl + ')';
      ctx.beginPath();
      ctx.moveTo(pv[a], pv[a + 1]);
      ctx.lineTo(pv[b], pv[b + 1]);
      ctx.lineTo(pv[c], pv[c + 1]);
      ctx.closePath();
      ctx.fill();
      ctx.lineWidth = 0.6;
      ctx.stroke();
    }
    var q = [0, 0, 0];
    for (var l = 0; l < this.lines.length; ++l) {
      var line = this.lines[l], p = line.p;
      ctx.strokeStyle = ctx.fillStyle = line.color;
      ctx.lineWidth = 2;
      if (line.dots) {
        for (i = 0; i < p.length; i += 3) {
          this.project(p[i], p[i + 1], p[i + 2], q, 0);
          ctx.beginPath();
          ctx.arc(q[0], q[1], 4, 0, 2 * Math.PI);
          ctx.fill();
        }
        continue;
      }
      ctx.beginPath();
      for (i = 0; i < p.length; i += 3) {
        this.project(p[i], p[i + 1], p[i + 2], q, 0);
        if (i === 0) ctx.moveTo(q[0], q[1]); else ctx.lineTo(q[0], q[1]);
      }
      ctx.stroke();
    }
    this.drawn = true;
  };

  Viewer.prototype.request = function () {
    var self = this;
    if (this.pending) return;
    this.pending = true;
    window.requestAnimationFrame(function () { self.pending = false; self.draw(); });
  };

  Viewer.prototype.bindMouse = function () {
    var self = this, drag = null, c = this.canvas;
    c.addEventListener('mousedown', function (e) { drag = [e.clientX, e.clientY]; e.preventDefault(); });
    window.addEventListener('mouseup', function () { drag = null; });
    window.addEventListener('mousemove', function (e) {
      if (!drag) return;
      self.yaw += (e.clientX - drag[0]) * 0.01;
      self.pitch = Math.max(-1.5, Math.min(1.5, self.pitch + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
      self.request();
    });
    c.addEventListener('wheel', function (e) {
      self.zoom = Math.max(0.2, Math.min(8, self.zoom * Math.exp(-e.deltaY * 0.001)));
      e.preventDefault();
      self.request();
    }, { passive: false });
    c.addEventListener('dblclick', function () { self.yaw = -0.35; self.pitch = 0.45; self.zoom = 1; self.request(); });
  };

  // Share of pixels that differ from the background (the self-check's "the 3D view draws").
  function drawnShare(canvas) {
    var d = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data, n = 0;
    for (var i = 0; i < d.length; i += 4)
      if (Math.abs(d[i] - 0xf4) + Math.abs(d[i + 1] - 0xf6) + Math.abs(d[i + 2] - 0xf9) > 12) ++n;
    return n / (d.length / 4);
  }

  function selfCheck(viewer) {
    var problems = [];
    var wanted = (document.body.getAttribute('data-sections') || '').split(' ');
    for (var i = 0; i < wanted.length; ++i)
      if (wanted[i] && !document.getElementById(wanted[i])) problems.push('section #' + wanted[i] + ' absent');
    var view = 'none';
    if (viewer) {
      var share = drawnShare(viewer.canvas);
      view = share.toFixed(3);
      if (!viewer.drawn || share < 0.02) problems.push('3D view drew ' + view + ' of its pixels');
    }
    for (var e = 0; e < errors.length; ++e) problems.push('script error: ' + errors[e]);
    var out = document.getElementById('selfcheck');
    if (!out) return;
    out.setAttribute('data-status', problems.length ? 'fail' : 'ok');
    out.setAttribute('data-view', view);
    out.textContent = problems.length ? 'self-check failed: ' + problems.join('; ') : 'self-check ok (3D view ' + view + ')';
  }

  function start() {
    var viewer = null;
    try {
      applyOnly();
      var canvas = document.getElementById('view3d'), data = document.getElementById('mesh-data');
      if (canvas && data) {
        viewer = new Viewer(canvas, JSON.parse(data.textContent));
        viewer.draw();
      }
    } catch (e) {
      errors.push(String(e && e.message ? e.message : e));
    }
    selfCheck(viewer);
  }

  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start);
  else start();
})();
