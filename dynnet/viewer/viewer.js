// dynnet viewer: a small software renderer (z-buffer on a 2D canvas) of a saved run.
// Everything it needs is in the page: the data script (JSON with base64 gzip arrays).
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("dynnet-data").textContent);
  // the starting view: the page's own (viewer_html(view=...)), then the URL's query over it
  const START = Object.assign({}, JSON.parse(document.getElementById("dynnet-view").textContent),
    fromQuery(new URLSearchParams(window.location.search)));
  const TYPES = { float32: Float32Array, int32: Int32Array };
  const COLOURS = ["#d95f02", "#1b9e77", "#7570b3", "#e7298a", "#66a61e", "#e6ab02"];
  const VIRIDIS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
  const PICK_RADIUS = 10; // pixels
  const LIGHT = [-0.35, 0.5, 0.79]; // unit vector in screen coordinates (x right, y down, depth)

  async function unpack(packed) {
    const text = atob(packed.data);
    const bytes = new Uint8Array(text.length);
    for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
    return new TYPES[packed.dtype](await new Response(stream).arrayBuffer());
  }

  function fromQuery(query) {
    const view = {};
    if (query.has("hide")) view.hide = query.get("hide").split(",").filter((name) => name);
    const colour = query.get("colour") || query.get("color");
    if (colour) view.colour = colour;
    if (query.has("round")) {
      const r = query.get("round");
      view.round = r === "before" || r === "after" ? r : Number(r);
    }
    if (query.has("node")) view.node = Number(query.get("node"));
    if (query.has("network")) view.network = !["0", "false", "no", "off"].includes(query.get("network"));
    return view;
  }

  function hexColour(hex) {
    return [1, 3, 5].map((k) => parseInt(hex.slice(k, k + 2), 16));
  }

  function colourMap(t) {
    t = Math.min(Math.max(Number.isFinite(t) ? t : 0, 0), 1) * (VIRIDIS.length - 1);
    const k = Math.min(Math.floor(t), VIRIDIS.length - 2), u = t - k;
    return VIRIDIS[k].map((c, j) => c + u * (VIRIDIS[k + 1][j] - c));
  }

  function format(v) {
    return Number.isFinite(v) ? String(Number(v.toPrecision(6))) : "not recorded";
  }

  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d");
  const W = canvas.width, H = canvas.height;
  ctx.font = "18px system-ui, sans-serif";
  ctx.fillStyle = "#555";
  ctx.fillText("loading the run's data\u2026", 24, 40); // replaced by the first drawing
  const image = ctx.createImageData(W, H);
  const zbuf = new Float32Array(W * H);
  const idbuf = new Int32Array(W * H);
  const view = { yaw: -0.9, pitch: 0.2, zoom: 1.0 };
  const hidden = new Set();
  let A = null; // the unpacked arrays
  let S = 0, F = 0, frame = 0, selected = -1, colourMode = "object";
  let centre = [0, 0, 0], radius = 1, screen = null;
  let network = false, layerScreen = null, I = 0;
  const layer = { nodes: 0, internal: 0, external: 0 };
  const localOf = new Map();

  function position(s, f, k) {
    return A.chi1[(s * F + f) * 3 + k];
  }

  function projectInto(out, count, at) {
    // orthographic camera: turn by yaw about z, look along +y tilted down by pitch
    const cy = Math.cos(view.yaw), sy = Math.sin(view.yaw);
    const cp = Math.cos(view.pitch), sp = Math.sin(view.pitch);
    const scale = (view.zoom * 0.45 * Math.min(W, H)) / radius;
    for (let s = 0; s < count; s++) {
      const px = at(s, 0) - centre[0], py = at(s, 1) - centre[1], pz = at(s, 2) - centre[2];
      const x1 = cy * px + sy * py, y1 = -sy * px + cy * py;
      const up = sp * y1 + cp * pz, depth = cp * y1 - sp * pz;
      out[3 * s] = W / 2 + scale * x1;
      out[3 * s + 1] = H / 2 - scale * up;
      out[3 * s + 2] = depth;
    }
    return out;
  }

  function project() {
    screen = projectInto(new Float32Array(S * 3), S, (s, k) => position(s, frame, k));
  }

  function vertexValue(s, f) {
    if (colourMode === "depth") return A.depth[s * F + f];
    let d = 0;
    for (let k = 0; k < 3; k++) d += (position(s, f, k) - A.rest[3 * s + k]) ** 2;
    return Math.sqrt(d);
  }

  function scaleTop() {
    // the top of the colour scale: the largest value over the shown objects in this frame
    let top = 0;
    for (let s = 0; s < S; s++) {
      if (hidden.has(A.object[s])) continue;
      const v = vertexValue(s, frame);
      if (Number.isFinite(v) && v > top) top = v;
    }
    return top > 0 ? top : 1;
  }

  function render() {
    project();
    zbuf.fill(Infinity);
    idbuf.fill(-1);
    const pix = image.data;
    for (let i = 0; i < pix.length; i += 4) {
      pix[i] = pix[i + 1] = pix[i + 2] = 255;
      pix[i + 3] = 255;
    }
    const faces = A.faces, nf = faces.length / 3;
    const top = colourMode === "object" ? 1 : scaleTop();
    const scale = (view.zoom * 0.45 * Math.min(W, H)) / radius;
    const objectRGB = DATA.names.map((_, b) => hexColour(COLOURS[b % COLOURS.length]));
    for (let f = 0; f < nf; f++) {
      const a = faces[3 * f], b = faces[3 * f + 1], c = faces[3 * f + 2];
      if (hidden.has(A.object[a])) continue;
      const xa = screen[3 * a], ya = screen[3 * a + 1], za = screen[3 * a + 2];
      const xb = screen[3 * b], yb = screen[3 * b + 1], zb = screen[3 * b + 2];
      const xc = screen[3 * c], yc = screen[3 * c + 1], zc = screen[3 * c + 2];
      const area = (xb - xa) * (yc - ya) - (xc - xa) * (yb - ya);
      if (Math.abs(area) < 1e-9) continue;
      // shading: a light from the upper left of the camera, both sides lit; edges darkened
      const ux = xb - xa, uy = yb - ya, uz = zb - za, vx = xc - xa, vy = yc - ya, vz = zc - za;
      const nx = (uy * vz - uz * vy) / scale, ny = (uz * vx - ux * vz) / scale, nz = area;
      const shade = 0.3 + 0.7 * Math.abs(LIGHT[0] * nx + LIGHT[1] * ny + LIGHT[2] * nz) /
        (Math.hypot(nx, ny, nz) || 1);
      // the heights of the triangle over its sides, in pixels: w_i * h_i is a pixel's distance
      const ha = Math.abs(area) / (Math.hypot(xc - xb, yc - yb) || 1);
      const hb = Math.abs(area) / (Math.hypot(xa - xc, ya - yc) || 1);
      const hc = Math.abs(area) / (Math.hypot(xb - xa, yb - ya) || 1);
      let rgb;
      if (colourMode === "object") rgb = objectRGB[A.object[a]];
      else {
        const mean = (vertexValue(a, frame) + vertexValue(b, frame) + vertexValue(c, frame)) / 3;
        rgb = colourMap(mean / top);
      }
      const r = rgb[0] * shade, g = rgb[1] * shade, bl = rgb[2] * shade;
      const x0 = Math.max(0, Math.floor(Math.min(xa, xb, xc)));
      const x1 = Math.min(W - 1, Math.ceil(Math.max(xa, xb, xc)));
      const y0 = Math.max(0, Math.floor(Math.min(ya, yb, yc)));
      const y1 = Math.min(H - 1, Math.ceil(Math.max(ya, yb, yc)));
      for (let y = y0; y <= y1; y++) {
        const py = y + 0.5;
        for (let x = x0; x <= x1; x++) {
          const px = x + 0.5;
          const w0 = ((xb - px) * (yc - py) - (xc - px) * (yb - py)) / area;
          const w1 = ((xc - px) * (ya - py) - (xa - px) * (yc - py)) / area;
          const w2 = 1 - w0 - w1;
          if (w0 < -1e-6 || w1 < -1e-6 || w2 < -1e-6) continue;
          const z = w0 * za + w1 * zb + w2 * zc, k = y * W + x;
          if (z >= zbuf[k]) continue;
          zbuf[k] = z;
          idbuf[k] = f;
          const edge = Math.min(w0 * ha, w1 * hb, w2 * hc) < 0.6 ? 0.8 : 1.0;
          pix[4 * k] = r * edge;
          pix[4 * k + 1] = g * edge;
          pix[4 * k + 2] = bl * edge;
        }
      }
    }
    ctx.putImageData(image, 0, 0);
    drawNetwork();
    document.getElementById("scale").textContent = colourMode === "object" ? "" :
      `dark blue 0 to yellow ${format(top)} (the largest shown in this frame)`;
    if (selected >= 0) {
      ctx.beginPath();
      ctx.arc(screen[3 * selected], screen[3 * selected + 1], 6, 0, 2 * Math.PI);
      ctx.lineWidth = 2;
      ctx.strokeStyle = "#e41a1c";
      ctx.stroke();
    }
  }

  function layerObject(j) {
    return j < S ? A.object[j] : A.interior_object[j - S];
  }

  function drawNetwork() {
    // the network over the surfaces: internal edges in the object's colour, the active external
    // edges (the saved state's: last frame only) in black, nodes as dots (fixed grey, in contact
    // black, penetrating red)
    layer.nodes = layer.internal = layer.external = 0;
    if (!network) return;
    const all = new Float32Array((S + I) * 3);
    all.set(screen);
    projectInto(all.subarray(3 * S), I, (j, k) => A.interior_chi1[(j * F + frame) * 3 + k]);
    layerScreen = all;
    const edges = A.internal_edges, ne = edges.length / 2;
    DATA.names.forEach((_, b) => {
      if (hidden.has(b)) return;
      ctx.beginPath();
      for (let e = 0; e < ne; e++) {
        const a = edges[2 * e], c = edges[2 * e + 1];
        if (layerObject(a) !== b) continue;
        ctx.moveTo(all[3 * a], all[3 * a + 1]);
        ctx.lineTo(all[3 * c], all[3 * c + 1]);
        layer.internal++;
      }
      ctx.strokeStyle = COLOURS[b % COLOURS.length];
      ctx.globalAlpha = 0.45;
      ctx.lineWidth = 0.6;
      ctx.stroke();
    });
    ctx.globalAlpha = 1.0;
    if (frame === F - 1) {
      const ext = A.external_edges, nx = ext.length / 2;
      ctx.beginPath();
      for (let e = 0; e < nx; e++) {
        const a = ext[2 * e], c = ext[2 * e + 1];
        if (hidden.has(layerObject(a)) || hidden.has(layerObject(c))) continue;
        ctx.moveTo(all[3 * a], all[3 * a + 1]);
        ctx.lineTo(all[3 * c], all[3 * c + 1]);
        layer.external++;
      }
      ctx.strokeStyle = "#000";
      ctx.lineWidth = 1.2;
      ctx.stroke();
    }
    const eps1 = DATA.eps1;
    for (let j = 0; j < S + I; j++) {
      if (hidden.has(layerObject(j))) continue;
      const status = j < S ? A.status[j] : A.interior_status[j - S];
      let colour = status ? COLOURS[layerObject(j) % COLOURS.length] : "#9a9a9a";
      if (j < S && A.chi2_count[j * F + frame] > 0) colour = "#000";
      if (j < S && eps1 !== null && A.depth[j * F + frame] > eps1) colour = "#e41a1c";
      ctx.fillStyle = colour;
      ctx.fillRect(all[3 * j] - 1.5, all[3 * j + 1] - 1.5, 3, 3);
      layer.nodes++;
    }
    document.getElementById("network-key").textContent =
      `${layer.nodes} nodes, ${layer.internal} internal and ${layer.external} active external ` +
      "edges drawn (external: the saved state's, on the last frame); grey: fixed (Status 0, " +
      "held at P), black: in contact (chi2 non-empty), red: penetrating (deeper than eps1 " +
      "inside another object)";
  }

  function setNetwork(on) {
    network = Boolean(on);
    document.getElementById("network").checked = network;
    if (!network) document.getElementById("network-key").textContent = "";
    render();
  }

  function facesNear(x, y, r) {
    const found = new Set();
    for (let j = Math.max(0, Math.floor(y) - r); j <= Math.min(H - 1, Math.floor(y) + r); j++)
      for (let i = Math.max(0, Math.floor(x) - r); i <= Math.min(W - 1, Math.floor(x) + r); i++)
        if (idbuf[j * W + i] >= 0) found.add(idbuf[j * W + i]);
    return found;
  }

  function pick(x, y) {
    // the nearest corner of the faces drawn around the click: what is seen there
    let best = -1, bestDistance = PICK_RADIUS;
    for (const f of facesNear(x, y, 3))
      for (let k = 0; k < 3; k++) {
        const s = A.faces[3 * f + k];
        const d = Math.hypot(screen[3 * s] - x, screen[3 * s + 1] - y);
        if (d < bestDistance) [best, bestDistance] = [s, d];
      }
    return best;
  }

  function showState() {
    const set = (name, text) => (document.getElementById("state-" + name).textContent = text);
    if (selected < 0) {
      set("id", "none (click a vertex)");
      for (const name of ["object", "status", "chi1", "chi2", "chi3", "depth", "contact", "force"])
        set(name, "");
      return;
    }
    const s = selected, k = s * F + frame;
    set("id", String(A.ids[s]));
    set("object", DATA.names[A.object[s]]);
    set("status", A.status[s] ? "mobile (1)" : "fixed (0)");
    set("chi1", "(" + [0, 1, 2].map((j) => format(position(s, frame, j))).join(", ") + ")");
    set("chi2", A.chi2_count[k] >= 0 ? String(A.chi2_count[k]) : "not recorded");
    set("chi3", A.chi3[frame] >= 0 ? String(A.chi3[frame]) : "not recorded");
    set("depth", format(A.depth[k]));
    set("contact", format(A.contact_force[k]));
    const force = [0, 1, 2].map((j) => A.force[3 * k + j]);
    set("force", force.every(Number.isFinite)
      ? "(" + force.map(format).join(", ") + "), |f| = " + format(Math.hypot(...force))
      : "not recorded");
  }

  function setFrame(f) {
    frame = Math.min(Math.max(0, f | 0), F - 1);
    document.getElementById("frame").value = String(frame);
    document.getElementById("frame-label").textContent =
      `frame ${frame + 1} of ${F}: ${DATA.frames[frame].label}`;
    render();
    showState();
  }

  function select(nodeId) {
    selected = localOf.has(nodeId) ? localOf.get(nodeId) : -1;
    render();
    showState();
    return selected >= 0;
  }

  function canvasPoint(event) {
    // the canvas's own pixel under the event: the page may show it smaller than W x H
    const rect = canvas.getBoundingClientRect();
    return [(event.clientX - rect.left - canvas.clientLeft) * W / canvas.clientWidth,
            (event.clientY - rect.top - canvas.clientTop) * H / canvas.clientHeight];
  }

  function wire() {
    const slider = document.getElementById("frame");
    slider.max = String(F - 1);
    slider.addEventListener("input", () => setFrame(Number(slider.value)));
    let timer = null;
    const play = document.getElementById("play");
    play.addEventListener("click", () => {
      if (timer) {
        clearInterval(timer);
        timer = null;
        play.textContent = "play";
      } else {
        timer = setInterval(() => setFrame((frame + 1) % F), 150);
        play.textContent = "pause";
      }
    });
    document.getElementById("colour").addEventListener("change", (e) => {
      colourMode = e.target.value;
      render();
    });
    document.getElementById("network").addEventListener("change", (e) => setNetwork(e.target.checked));
    const boxes = document.getElementById("objects");
    DATA.names.forEach((name, b) => {
      const label = document.createElement("label");
      const box = document.createElement("input");
      box.type = "checkbox";
      box.checked = !hidden.has(b);
      box.id = "show-" + b;
      box.addEventListener("change", () => {
        if (box.checked) hidden.delete(b);
        else hidden.add(b);
        render();
      });
      label.append(box, " show " + name);
      boxes.append(label);
    });
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => {
      drag = { x: e.clientX, y: e.clientY, yaw: view.yaw, pitch: view.pitch, moved: false };
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      if (Math.hypot(dx, dy) > 3) drag.moved = true;
      if (!drag.moved) return;
      view.yaw = drag.yaw + dx * 0.01;
      view.pitch = Math.min(Math.max(drag.pitch + dy * 0.01, -1.55), 1.55);
      render();
    });
    canvas.addEventListener("pointerup", (e) => {
      if (drag && !drag.moved) {
        const [x, y] = canvasPoint(e);
        selected = pick(x, y);
        render();
        showState();
      }
      drag = null;
    });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      view.zoom *= Math.exp(-e.deltaY * 0.001);
      render();
    }, { passive: false });
  }

  function startingView() {
    // the view asked for (START), each part checked; what cannot be shown is said in the note
    const problems = [];
    let first = F - 1;
    for (const name of START.hide || []) {
      const b = DATA.names.indexOf(name);
      if (b < 0) problems.push(`hide=${name}: no such object`);
      else hidden.add(b);
    }
    if (START.colour !== undefined) {
      if (["object", "displacement", "depth"].includes(START.colour)) colourMode = START.colour;
      else problems.push(`colour=${START.colour}: not a colouring`);
    }
    document.getElementById("colour").value = colourMode;
    if (START.round !== undefined) {
      const k = START.round === "before" ? 0 : START.round === "after" ? F - 1
        : DATA.frames.findIndex((f) => f.round === START.round);
      if (k < 0) problems.push(`round=${START.round}: not recorded in this page`);
      else first = k;
    }
    if (START.node !== undefined) {
      if (localOf.has(START.node)) selected = localOf.get(START.node);
      else problems.push(`node=${START.node}: not a surface vertex`);
    }
    network = Boolean(START.network);
    document.getElementById("network").checked = network;
    if (problems.length)
      document.getElementById("note").textContent =
        (DATA.note ? DATA.note + " " : "") + "Not shown as asked: " + problems.join("; ") + ".";
    return first;
  }

  async function start() {
    A = {};
    for (const key of ["ids", "faces", "object", "status", "rest", "chi1", "force", "depth",
      "contact_force", "chi2_count", "chi3", "interior_ids", "interior_object",
      "interior_status", "interior_chi1", "internal_edges", "external_edges"])
      A[key] = await unpack(DATA[key]);
    S = A.ids.length;
    I = A.interior_ids.length;
    F = DATA.frames.length;
    A.ids.forEach((id, s) => localOf.set(id, s));
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (let s = 0; s < S; s++)
      for (let k = 0; k < 3; k++) {
        lo[k] = Math.min(lo[k], A.rest[3 * s + k]);
        hi[k] = Math.max(hi[k], A.rest[3 * s + k]);
      }
    centre = lo.map((v, k) => (v + hi[k]) / 2);
    radius = Math.max(Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2, 1e-12);
    document.getElementById("run").textContent =
      `${DATA.names.join(", ")}: ${DATA.status_of_run} after ${DATA.rounds_of_run} rounds`;
    document.getElementById("note").textContent = DATA.note;
    const first = startingView();
    wire();
    setFrame(first);
    document.body.dataset.ready = "true";
  }

  const ready = start().catch((error) => {
    document.body.dataset.ready = "error";
    document.getElementById("loading").textContent = "could not draw the run: " + error;
    throw error;
  });
  window.dynnetViewer = {
    ready,
    frames: DATA.frames,
    setFrame,
    select,
    setNetwork,
    get layer() { return Object.assign({ on: network }, layer); },
    get colour() { return colourMode; },
    get hidden() { return [...hidden].map((b) => DATA.names[b]); },
    get frame() { return frame; },
    get selected() { return selected >= 0 ? A.ids[selected] : null; },
    project(nodeId) {
      // page (viewport) coordinates of node nodeId in the current view, or null
      if (!localOf.has(nodeId)) return null;
      const s = localOf.get(nodeId), rect = canvas.getBoundingClientRect();
      return [rect.left + canvas.clientLeft + screen[3 * s] * canvas.clientWidth / W,
              rect.top + canvas.clientTop + screen[3 * s + 1] * canvas.clientHeight / H];
    },
    visible(nodeId) {
      // true when a face drawn at the node's pixel has it as a corner (it is not hidden)
      if (!localOf.has(nodeId)) return false;
      const s = localOf.get(nodeId);
      for (const f of facesNear(screen[3 * s], screen[3 * s + 1], 1))
        if (A.faces[3 * f] === s || A.faces[3 * f + 1] === s || A.faces[3 * f + 2] === s) return true;
      return false;
    },
  };
})();
