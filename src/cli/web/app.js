// app.js - the page of `prism serve`: polls /api/status, shows the render as
// it refines, and on a click fetches /api/tree for that pixel and draws its
// rays over the scene (three.js from Debian's libjs-three) and as a table.
'use strict';

const KIND_COLOURS = {
  eye: 0xffffff, shadow: 0xffd400, reflected: 0x3fa9ff, refracted: 0x3dff6e, tir: 0xff3df2,
  medium: 0x00e5d0, photon: 0xff8a00,
};
// Rays drawn in their kind's colour even without a hit.
const ALWAYS_COLOURED = new Set(['shadow', 'medium', 'photon']);
const MISS_COLOUR = 0x777777;
const MAX_DRAWN_RAYS = 3000;

const $ = (id) => document.getElementById(id);
const state = {
  status: null, imageKey: '', sceneVersion: -1, scene: null, tree: null,
  pixel: null, sample: 0, formFilled: false,
};

// ---- numbers ---------------------------------------------------------------

function fmt(v, digits = 4) {
  if (v === null || v === undefined) return '∞';
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  if (Math.abs(v) >= 1e5 || (Math.abs(v) < 1e-3 && v !== 0)) return v.toExponential(2);
  return Number(v.toFixed(digits)).toString();
}
function fmtColour(c) {
  if (!c) return '';
  if (c[0] === c[1] && c[1] === c[2]) return fmt(c[0]);
  return '(' + c.map((x) => fmt(x)).join(', ') + ')';
}
function maxOf(c) { return c ? Math.max(c[0], c[1], c[2]) : 0; }
function colourOfRay(ray) { return ray.hit || ALWAYS_COLOURED.has(ray.kind) ? KIND_COLOURS[ray.kind] : MISS_COLOUR; }

// ---- status and image ------------------------------------------------------

async function poll() {
  try {
    const r = await fetch('/api/status', { cache: 'no-store' });
    const s = await r.json();
    state.status = s;
    showStatus(s);
    if (s.scene_version !== state.sceneVersion && s.scene_version > 0) {
      state.sceneVersion = s.scene_version;
      await loadScene();
      if (state.pixel) await loadTree();
    }
    const key = s.image_generation + '.' + s.image_pass;
    if (s.image_pass >= 0 && key !== state.imageKey) {
      state.imageKey = key;
      const img = $('render');
      img.onload = () => { img.dataset.ready = '1'; img.dataset.key = key; };
      img.src = '/api/image.png?g=' + s.image_generation + '&p=' + s.image_pass;
    }
  } catch (e) {
    $('status-text').textContent = 'server unreachable (' + e.message + ')';
  }
  setTimeout(poll, 300);
}

function showStatus(s) {
  $('scene-name').textContent = s.scene;
  const err = $('error');
  if (s.error) { err.textContent = s.error; err.hidden = false; } else { err.hidden = true; }
  const o = s.options;
  let text;
  if (!o) text = 'no scene loaded';
  else if (s.done) text = 'done: ' + o.width + '×' + o.height + ', ' + o.samples + ' spp';
  else text = 'pass ' + (s.pass + 1) + '/' + s.passes + ': ' + s.pass_width + '×' + s.pass_height + ', ' +
    s.pass_spp + ' spp, ' + Math.round(100 * s.progress) + '%';
  $('status-text').textContent = text;
  const frac = s.done ? 1 : s.passes ? (s.pass + s.progress) / s.passes : 0;
  $('progress-bar').style.width = (100 * frac).toFixed(1) + '%';
  if (o && !state.formFilled) fillForm(o);
}

function fillForm(o) {
  const f = $('options');
  f.width.value = o.width; f.height.value = o.height; f.spp.value = o.spp; f.depth.value = o.depth;
  f.compat.checked = o.compat; f.spectral.checked = o.spectral;
  f.dataset.width = o.width; f.dataset.height = o.height;
  state.formFilled = true;
}

$('options').addEventListener('submit', async (ev) => {
  ev.preventDefault();
  const f = ev.target;
  const q = new URLSearchParams();
  q.set('width', f.width.value);
  // A changed width alone keeps the scene's aspect ratio.
  if (f.height.value !== f.dataset.height || f.width.value === f.dataset.width) q.set('height', f.height.value);
  q.set('spp', f.spp.value); q.set('depth', f.depth.value);
  q.set('compat', f.compat.checked ? 1 : 0); q.set('spectral', f.spectral.checked ? 1 : 0);
  const r = await fetch('/api/options?' + q.toString(), { method: 'POST' });
  const s = await r.json();
  if (!r.ok) { alert(s.error); return; }
  state.formFilled = false;
  showStatus(s);
  state.sample = 0;
  if (state.pixel && s.options) {
    state.pixel.x = Math.min(state.pixel.x, s.options.width - 1);
    state.pixel.y = Math.min(state.pixel.y, s.options.height - 1);
    await loadTree();
  }
});

$('render').addEventListener('click', async (ev) => {
  const s = state.status;
  if (!s || !s.options) return;
  const img = ev.currentTarget, rect = img.getBoundingClientRect();
  const x = Math.floor((ev.clientX - rect.left) / rect.width * s.options.width);
  const y = Math.floor((ev.clientY - rect.top) / rect.height * s.options.height);
  if (x < 0 || y < 0 || x >= s.options.width || y >= s.options.height) return;
  state.pixel = { x, y };
  state.sample = 0;
  await loadTree();
});

$('sample').addEventListener('change', async (ev) => {
  const k = Number(ev.target.value);
  if (!state.pixel || !state.tree || !(k >= 0 && k < state.tree.pixel.samples)) return;
  state.sample = k;
  await loadTree();
});

function placeMarker() {
  const m = $('marker'), s = state.status;
  if (!state.pixel || !s || !s.options) { m.hidden = true; return; }
  m.style.left = (100 * (state.pixel.x + 0.5) / s.options.width) + '%';
  m.style.top = (100 * (state.pixel.y + 0.5) / s.options.height) + '%';
  m.hidden = false;
}

// ---- the tree --------------------------------------------------------------

async function loadTree() {
  const p = state.pixel;
  const r = await fetch('/api/tree?x=' + p.x + '&y=' + p.y + '&k=' + state.sample, { cache: 'no-store' });
  const t = await r.json();
  if (!r.ok) { $('tree-summary').textContent = t.error; return; }
  state.tree = t;
  placeMarker();
  showTable(t);
  view.showRays(t);
}

function vec(v) { return v ? '(' + v.map((x) => fmt(x)).join(', ') + ')' : ''; }

function rowCells(ray) {
  const hit = ray.hit, iface = ray.interface, light = ray.light, med = ray.medium, ph = ray.photon;
  let hits;
  if (ray.kind === 'shadow') hits = hit ? 'blocked by ' + hit.object_kind + ' #' + hit.object : 'light ' + light.index;
  else if (ray.kind === 'medium') hits = 'rain';
  else if (ph && ph.role === 'gather') hits = 'caustic gather';
  else hits = hit ? hit.object_kind + ' #' + hit.object : 'background';
  if (hit && hit.object_line) hits += '\nline ' + hit.object_line + (hit.material_line ? ', mat ' + hit.material_line : '');
  if (hit && ray.kind !== 'shadow' && ray.kind !== 'photon') hits += hit.entering ? ', outside' : ', inside';
  let terms = '';
  if (light) {
    terms = 'S ' + fmtColour(light.transmittance) + ' N·L ' + fmt(light.n_dot_l) + '\ndiff ' +
      fmtColour(light.diffuse) + ' spec ' + fmtColour(light.specular);
  } else if (ray.kind === 'medium') {
    terms = 'τ ' + fmt(med.optical_depth) + ' T ' + fmt(med.transmittance) + '\n' + med.samples + ' samples';
  } else if (ph && ph.role === 'gather') {
    terms = 'R ' + fmt(ph.radius) + ' N ' + fmt(ph.photons, 1) + '\nflux ' + fmtColour(ph.flux) +
      '\nlast pass ' + ph.last_found + ' in R ' + fmt(ph.last_radius);
  } else if (ph) {
    terms = 'photon ' + ph.index + ' bounce ' + ph.bounce + '\npower ' + fmtColour(ph.power);
  } else if (ray.emission) {
    terms = 'ke ' + fmtColour(ray.emission) + ' amb ' + fmtColour(ray.ambient);
    if (med) terms += '\nrain T ' + fmt(med.transmittance);
  }
  let kind = ray.kind + (ray.wavelength ? ' ' + fmt(ray.wavelength, 1) + ' nm' : '');
  if (ray.kind !== 'eye') kind += '\nfrom #' + ray.parent;
  const fw = ray.kind === 'eye' || ray.kind === 'shadow' || ray.kind === 'medium' || ray.kind === 'photon'
    ? 'w ' + fmtColour(ray.weight) : 'f ' + fmtColour(ray.factor) + '\nw ' + fmtColour(ray.weight);
  return [
    ray.id, kind, hits, fmt(ray.t),
    iface ? fmt(iface.n1) + ' → ' + fmt(iface.n2) + (iface.tir ? ' TIR' : '') + '\nR ' + fmtColour(iface.fresnel_r) +
      ' T ' + fmtColour(iface.fresnel_t) : '',
    fw, terms, fmtColour(ray.radiance), fmtColour(ray.contribution),
  ];
}

// Every number of one ray, for the box under the table.
function detailOf(ray) {
  const lines = ['#' + ray.id + ' ' + ray.kind + (ray.parent >= 0 ? ' (from #' + ray.parent + ')' : '') +
    ', depth ' + ray.depth + (ray.wavelength ? ', ' + fmt(ray.wavelength, 1) + ' nm' : '')];
  lines.push('origin ' + vec(ray.origin) + '  direction ' + vec(ray.direction) + '  t ' + fmt(ray.t));
  if (ray.hit) {
    const h = ray.hit;
    lines.push(h.object_kind + ' #' + h.object + ' (line ' + h.object_line + '), material #' + h.material + ' (line ' +
      h.material_line + '), ' + (h.entering ? 'from outside' : 'from inside'));
    lines.push('point ' + vec(h.point) + '  Ng ' + vec(h.geometric_normal) + '  N ' + vec(h.shading_normal));
  }
  if (ray.interface) {
    const i = ray.interface;
    lines.push('n1 ' + fmt(i.n1) + ' → n2 ' + fmt(i.n2) + '  Fresnel R ' + fmtColour(i.fresnel_r) + ' T ' +
      fmtColour(i.fresnel_t) + (i.tir ? '  total internal reflection' : ''));
  }
  if (ray.light) {
    const l = ray.light;
    lines.push('light ' + l.index + ': transmittance ' + fmtColour(l.transmittance) + ', N·L ' + fmt(l.n_dot_l) +
      ', R·V ' + fmt(l.r_dot_v) + ', attenuation ' + fmt(l.attenuation) + ', diffuse ' + fmtColour(l.diffuse) +
      ', specular ' + fmtColour(l.specular));
  }
  if (ray.medium) {
    const m = ray.medium;
    lines.push('rain: transmittance ' + fmt(m.transmittance) + (m.optical_depth !== undefined ? ', optical depth ' +
      fmt(m.optical_depth) + ', ' + m.samples + ' samples, scattered in ' + fmtColour(m.inscatter) : ''));
  }
  if (ray.photon) {
    const p = ray.photon;
    if (p.role === 'gather') {
      lines.push('caustic: ' + p.passes + ' passes of ' + p.photons_per_pass + ' photons; radius ' + fmt(p.radius) +
        ', photons N ' + fmt(p.photons, 2) + ', flux ' + fmtColour(p.flux) + ' → adds ' + fmtColour(p.value));
      lines.push('last pass: ' + p.last_found + ' photons within ' + fmt(p.last_radius) + ', flux ' +
        fmtColour(p.last_flux) + '; ' + p.paths + ' of their paths shown');
    } else {
      lines.push('photon ' + p.index + ' of pass ' + p.pass + ', bounce ' + p.bounce + ', power ' + fmtColour(p.power));
    }
  }
  if (ray.emission) lines.push('emission ' + fmtColour(ray.emission) + ', ambient ' + fmtColour(ray.ambient));
  lines.push('weight ' + fmtColour(ray.weight) + ', factor ' + fmtColour(ray.factor) + ', radiance ' +
    fmtColour(ray.radiance) + ', throughput ' + fmtColour(ray.throughput) + ', contributes ' +
    fmtColour(ray.contribution));
  return lines.join('\n');
}

function showTable(t) {
  const sum = [0, 0, 0];
  for (const r of t.rays) for (let c = 0; c < 3; c++) sum[c] += r.contribution[c];
  $('tree-summary').textContent = 'pixel (' + t.pixel.x + ', ' + t.pixel.y + ') sample ' + t.pixel.sample + ' of ' +
    t.pixel.samples + ': colour ' + fmtColour(t.radiance) + '; ' + t.rays.length + ' rays, contributions sum to ' +
    fmtColour(sum) + (t.truncated ? ' (truncated)' : '');
  $('pixel-info').textContent = 'Pixel (' + t.pixel.x + ', ' + t.pixel.y + ').';
  $('sample').max = t.pixel.samples - 1;
  $('sample').value = t.pixel.sample;
  $('sample-count').textContent = 'of ' + t.pixel.samples;
  const body = document.querySelector('#rays tbody');
  body.textContent = '';
  // Depth-first order: children under their parent.
  const children = new Map();
  for (const r of t.rays) {
    if (!children.has(r.parent)) children.set(r.parent, []);
    children.get(r.parent).push(r);
  }
  const order = [];
  const visit = (r, level) => { order.push([r, level]); for (const c of children.get(r.id) || []) visit(c, level + 1); };
  for (const r of children.get(-1) || []) visit(r, 0);
  for (const [ray, level] of order) {
    const tr = document.createElement('tr');
    tr.dataset.ray = ray.id;
    tr.dataset.kind = ray.kind;
    const cells = rowCells(ray);
    cells.forEach((text, i) => {
      const td = document.createElement('td');
      td.textContent = String(text);
      if (i === 1) {
        td.className = 'kind';
        td.style.borderLeftColor = '#' + colourOfRay(ray).toString(16).padStart(6, '0');
        td.style.paddingLeft = (6 + 12 * level) + 'px';
      }
      tr.appendChild(td);
    });
    tr.addEventListener('mouseenter', () => { view.highlight(ray.id); $('ray-detail').textContent = detailOf(ray); });
    tr.addEventListener('mouseleave', () => view.highlight(-1));
    body.appendChild(tr);
  }
}

// ---- the 3D view -----------------------------------------------------------

const view = (() => {
  const canvas = $('view');
  const note = $('view-note');
  if (!window.THREE || !THREE.OrbitControls) {
    note.hidden = false;
    note.textContent = 'The 3D view needs three.js (Debian package libjs-three).';
    return { showScene() {}, showRays() {}, highlight() {}, raysDrawn: 0, highlighted: -1, rayPixelCount: () => 0,
      lineWidth: () => 0, lineColour: () => -1 };
  }
  const fat = !!(THREE.LineSegments2 && THREE.LineMaterial && THREE.LineSegmentsGeometry);
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x101215);
  scene.add(new THREE.AmbientLight(0xffffff, 0.6));
  const sun = new THREE.DirectionalLight(0xffffff, 0.6);
  sun.position.set(1, 2, 3);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 1e5);
  const controls = new THREE.OrbitControls(camera, canvas);
  const objects = new THREE.Group(), rays = new THREE.Group();
  scene.add(objects);
  scene.add(rays);
  let rayLines = new Map();
  let extent = 10;
  let highlighted = -1;

  function resize() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
      renderer.setSize(w, h, false);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    }
    for (const l of rayLines.values()) if (l.material.resolution) l.material.resolution.set(w, h);
  }
  function draw() { resize(); renderer.render(scene, camera); }
  controls.addEventListener('change', draw);
  window.addEventListener('resize', draw);

  function colourOf(o) {
    const d = o.diffuse, t = o.transmissive, r = o.reflective;
    if (maxOf(t) > 0) return new THREE.Color(0.6, 0.9, 1.0);
    if (maxOf(r) > maxOf(d)) return new THREE.Color(0.8, 0.8, 0.85);
    if (maxOf(d) > 0.02) return new THREE.Color(d[0], d[1], d[2]);
    return new THREE.Color(0.6, 0.6, 0.6);
  }

  function geometryOf(o) {
    switch (o.kind) {
      case 'sphere': return new THREE.SphereBufferGeometry(1, 24, 16);
      case 'box': return new THREE.BoxBufferGeometry(1, 1, 1);
      case 'square': return new THREE.PlaneBufferGeometry(1, 1);
      case 'plane': return new THREE.PlaneBufferGeometry(200, 200, 20, 20);
      case 'cylinder':
      case 'cone': {
        const cone = o.kind === 'cone';
        const h = cone ? o.height : 1;
        const g = new THREE.CylinderBufferGeometry(cone ? o.r_top : 1, cone ? o.r_bottom : 1, h, 24, 1, !o.capped);
        g.rotateX(Math.PI / 2); // three's axis is y, Prism's z
        g.translate(0, 0, h / 2);
        return g;
      }
      case 'mesh': {
        const g = new THREE.BufferGeometry();
        g.setAttribute('position', new THREE.Float32BufferAttribute(o.triangles || [], 3));
        g.computeVertexNormals();
        return g;
      }
    }
    return null;
  }

  function showScene(sc) {
    objects.clear ? objects.clear() : objects.children.slice().forEach((c) => objects.remove(c));
    const box = new THREE.Box3();
    for (const o of sc.objects) {
      const g = geometryOf(o);
      if (!g) continue;
      const m = o.to_world;
      const mat4 = new THREE.Matrix4().set(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8], m[9], m[10], m[11],
        0, 0, 0, 1);
      const colour = colourOf(o);
      const surface = new THREE.Mesh(g, new THREE.MeshLambertMaterial({
        color: colour, transparent: true, opacity: 0.22, side: THREE.DoubleSide, depthWrite: false,
      }));
      const wire = new THREE.LineSegments(new THREE.WireframeGeometry(g), new THREE.LineBasicMaterial({
        color: colour, transparent: true, opacity: 0.35,
      }));
      for (const obj of [surface, wire]) {
        obj.matrixAutoUpdate = false;
        obj.matrix.copy(mat4);
        obj.userData.object = o.id;
        objects.add(obj);
      }
      if (o.kind !== 'plane') {
        g.computeBoundingBox();
        box.union(g.boundingBox.clone().applyMatrix4(mat4));
      }
    }
    for (const l of sc.lights) {
      if (l.kind !== 'point') continue;
      const s = new THREE.Mesh(new THREE.SphereBufferGeometry(0.08, 12, 8), new THREE.MeshBasicMaterial({ color: 0xffd400 }));
      s.position.set(l.position[0], l.position[1], l.position[2]);
      objects.add(s);
    }
    const c = sc.camera;
    if (!box.isEmpty()) {
      const size = new THREE.Vector3();
      box.getSize(size);
      extent = Math.max(size.length(), 1);
    }
    // Start from Prism's own camera, a step back so that the eye ray shows.
    const eye = new THREE.Vector3(c.position[0], c.position[1], c.position[2]);
    const look = new THREE.Vector3(c.look[0], c.look[1], c.look[2]).normalize();
    camera.up.set(c.up[0], c.up[1], c.up[2]);
    camera.fov = c.fov > 0 ? Math.min(c.fov * 1.3, 120) : 50;
    camera.near = extent * 1e-3;
    camera.far = extent * 100;
    camera.position.copy(eye).addScaledVector(look, -0.3 * extent).addScaledVector(camera.up, 0.15 * extent);
    controls.target.copy(box.isEmpty() ? eye.clone().add(look) : box.getCenter(new THREE.Vector3()));
    camera.updateProjectionMatrix();
    controls.update();
    draw();
  }

  function clearRays() {
    for (const l of rayLines.values()) { rays.remove(l); l.geometry.dispose(); l.material.dispose(); }
    rayLines = new Map();
  }

  function endOf(ray) {
    const o = ray.origin, d = ray.direction;
    const t = ray.t === null ? (ray.kind === 'photon' ? 0.02 * extent : extent * 1.5) : ray.t;
    return [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
  }

  function baseWidth(ray) {
    if (ray.kind === 'photon') return ray.photon && ray.photon.role === 'gather' ? 4 : 1.2;
    if (ray.kind === 'medium') return 3;
    return (ray.kind === 'shadow' ? 1.2 : 1.5) + 4 * Math.min(1, maxOf(ray.weight));
  }

  function makeLine(ray) {
    const colour = colourOfRay(ray);
    const a = ray.origin, b = endOf(ray);
    let line;
    if (fat) {
      const g = new THREE.LineSegmentsGeometry();
      g.setPositions([a[0], a[1], a[2], b[0], b[1], b[2]]);
      const m = new THREE.LineMaterial({ color: colour, linewidth: baseWidth(ray), transparent: true, opacity: 1 });
      m.resolution.set(canvas.clientWidth, canvas.clientHeight);
      line = new THREE.LineSegments2(g, m);
    } else {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute([a[0], a[1], a[2], b[0], b[1], b[2]], 3));
      line = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: colour, transparent: true }));
    }
    line.userData.ray = ray;
    return line;
  }

  function showRays(t) {
    clearRays();
    for (const ray of t.rays.slice(0, MAX_DRAWN_RAYS)) {
      const l = makeLine(ray);
      rayLines.set(ray.id, l);
      rays.add(l);
    }
    api.raysDrawn = rayLines.size;
    highlighted = api.highlighted = -1;
    frame(t);
    draw();
  }

  // Looks at the tree: its hit points and the eye, from the current side.
  function frame(t) {
    const box = new THREE.Box3();
    // The hit points: the eye ray comes in from outside the view.
    for (const ray of t.rays)
      if (ray.kind !== 'shadow' && ray.kind !== 'photon' && ray.hit)
        box.expandByPoint(new THREE.Vector3(ray.hit.point[0], ray.hit.point[1], ray.hit.point[2]));
    if (box.isEmpty()) return;
    const centre = box.getCenter(new THREE.Vector3());
    const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 0.08 * extent);
    const dir = camera.position.clone().sub(controls.target).normalize();
    const dist = radius / Math.sin(THREE.MathUtils ? THREE.MathUtils.degToRad(camera.fov / 2) : camera.fov * Math.PI / 360);
    controls.target.copy(centre);
    camera.position.copy(centre).addScaledVector(dir, 1.1 * dist);
    camera.near = dist * 1e-3;
    camera.updateProjectionMatrix();
    controls.update();
  }

  function highlight(id) {
    highlighted = id;
    api.highlighted = id;
    for (const [rid, l] of rayLines) {
      const on = rid === id;
      const opacity = id < 0 || on ? 1 : 0.25;
      l.material.opacity = opacity;
      if (l.material.uniforms && l.material.uniforms.opacity) l.material.uniforms.opacity.value = opacity;
      if (fat) l.material.linewidth = on ? baseWidth(l.userData.ray) * 2.5 + 2 : baseWidth(l.userData.ray);
    }
    for (const tr of document.querySelectorAll('#rays tbody tr'))
      tr.classList.toggle('hover', Number(tr.dataset.ray) === id);
    draw();
  }

  // Pixels of the canvas that the rays change: drawn with and without them.
  function rayPixelCount() {
    const gl = renderer.getContext();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const read = () => { draw(); const p = new Uint8Array(4 * w * h); gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, p); return p; };
    rays.visible = false;
    const without = read();
    rays.visible = true;
    const withRays = read();
    let n = 0;
    for (let i = 0; i < without.length; i += 4)
      if (Math.abs(without[i] - withRays[i]) + Math.abs(without[i + 1] - withRays[i + 1]) +
          Math.abs(without[i + 2] - withRays[i + 2]) > 30) n++;
    return n;
  }

  const api = { showScene, showRays, highlight, raysDrawn: 0, highlighted: -1, rayPixelCount, lineWidth, lineColour };
  // The colour of a ray's line, as 0xRRGGBB (-1 when not drawn).
  function lineColour(id) { const l = rayLines.get(id); return l ? l.material.color.getHex() : -1; }
  // The drawn width of a ray's line (the highlighted one is wider).
  function lineWidth(id) { const l = rayLines.get(id); return l ? l.material.linewidth : 0; }
  draw();
  return api;
})();

async function loadScene() {
  const r = await fetch('/api/scene', { cache: 'no-store' });
  if (!r.ok) return;
  state.scene = await r.json();
  view.showScene(state.scene);
}

window.prismInspector = { state, view };
poll();
