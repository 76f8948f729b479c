// OpenMoCap take viewer: the solved skeleton and the markers of one take,
// from the data block that `openmocap view` inlines into a self-contained
// page. Works from file:// with no network (everything is in the page).
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { Category, classifyFrame, loadTake, takeBounds } from './data.js';
import { startLive } from './live.js';
import { buildUi, COLORS } from './ui.js';

const MARKER_RADIUS = 0.015; // m: a 14 mm marker, drawn a little larger to be seen
const JOINT_RADIUS = 0.018;
const BONE_RADIUS = 0.009;

function showError(message) {
  const div = document.createElement('div');
  div.id = 'omc-error';
  div.textContent = `OpenMoCap viewer: ${message}`;
  div.style.cssText = 'position:fixed;top:40%;left:0;right:0;text-align:center;color:#ff8a80;font:16px sans-serif';
  document.body.appendChild(div);
  window.omcViewer = { error: message, frames: 0, frame: () => -1, playing: () => false };
}

function cameraGlyph(position, lookAt) {
  // A small pyramid whose apex is the camera centre, opening towards look_at.
  const p = new THREE.Vector3(...position), t = new THREE.Vector3(...lookAt);
  const fwd = t.clone().sub(p);
  if (fwd.lengthSq() < 1e-12) fwd.set(0, 1, 0);
  fwd.normalize();
  let side = new THREE.Vector3().crossVectors(fwd, new THREE.Vector3(0, 0, 1));
  if (side.lengthSq() < 1e-8) side.set(1, 0, 0);
  side.normalize();
  const up = new THREE.Vector3().crossVectors(side, fwd).normalize();
  const depth = 0.25, half = 0.14;
  const c = p.clone().addScaledVector(fwd, depth);
  const corners = [[1, 1], [-1, 1], [-1, -1], [1, -1]].map(([a, b]) =>
    c.clone().addScaledVector(side, a * half).addScaledVector(up, b * half * 0.75));
  const pts = [];
  for (let i = 0; i < 4; i++) {
    pts.push(p, corners[i], corners[i], corners[(i + 1) % 4]);
  }
  pts.push(c.clone().addScaledVector(up, half * 0.75), c.clone().addScaledVector(up, half * 1.2)); // "up" tick
  const g = new THREE.BufferGeometry().setFromPoints(pts);
  const lines = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: COLORS.camera }));
  const ray = new THREE.BufferGeometry().setFromPoints([p, t]);
  const rayLine = new THREE.Line(ray, new THREE.LineDashedMaterial({
    color: COLORS.camera, dashSize: 0.1, gapSize: 0.1, transparent: true, opacity: 0.35 }));
  rayLine.computeLineDistances();
  const group = new THREE.Group();
  group.add(lines, rayLine);
  return group;
}

// The body mesh of `solve --mesh`: a three.js SkinnedMesh whose bones are
// flat (each bone's world transform is the solved joint's world rotation and
// position, set per frame) with inverse bind = translation by -bind, so a
// vertex goes to sum_j w_j (R_j (v - bind_j) + p_j): the LBS of the body
// module and of the glTF export.
function buildBody(mesh, J) {
  const geom = new THREE.BufferGeometry();
  geom.setAttribute('position', new THREE.BufferAttribute(mesh.positions, 3));
  geom.setAttribute('skinIndex', new THREE.Uint16BufferAttribute(mesh.joints, 4));
  geom.setAttribute('skinWeight', new THREE.BufferAttribute(mesh.weights, 4));
  geom.setIndex(new THREE.BufferAttribute(mesh.indices, 1));
  geom.computeVertexNormals();
  const material = new THREE.MeshLambertMaterial({
    color: COLORS.body, transparent: true, opacity: 0.5, depthWrite: false, side: THREE.DoubleSide });
  const skinned = new THREE.SkinnedMesh(geom, material);
  skinned.frustumCulled = false;
  const group = new THREE.Group();
  const bones = [], inverses = [];
  for (let j = 0; j < J; j++) {
    const b = new THREE.Bone();
    const p = mesh.bind[j];
    bones.push(b);
    group.add(b);
    inverses.push(new THREE.Matrix4().makeTranslation(p ? -p[0] : 0, p ? -p[1] : 0, p ? -p[2] : 0));
  }
  group.add(skinned);
  skinned.bind(new THREE.Skeleton(bones, inverses), new THREE.Matrix4());
  skinned.visible = false;
  return {
    group,
    mesh: skinned,
    // Frame f of the take; hidden when off, unsolved, or a weighted joint is missing.
    pose(take, f, show) {
      let ok = show;
      for (let j = 0; ok && j < J; j++) {
        const o = (f * J + j) * 3, r = (f * J + j) * 4;
        const R = take.rotations;
        const px = take.joints[o], py = take.joints[o + 1], pz = take.joints[o + 2];
        const w = R[r], x = R[r + 1], y = R[r + 2], z = R[r + 3];
        if (!Number.isFinite(px + py + pz + w + x + y + z)) {
          if (mesh.bind[j]) ok = false;
          continue;
        }
        bones[j].position.set(px, py, pz);
        bones[j].quaternion.set(x, y, z, w).normalize();
      }
      skinned.visible = ok;
    },
  };
}

function validVec(a) {
  return Array.isArray(a) && a.length === 3 && a.every(Number.isFinite);
}

function main() {
  const el = document.getElementById('omc-data');
  let take;
  try {
    const raw = JSON.parse(el ? el.textContent : 'null');
    if (raw && raw.format === 'openmocap-viewer-live') {
      startLive(raw, startViewer, showError);
      return;
    }
    take = loadTake(raw);
  } catch (e) {
    showError(e.message);
    return;
  }
  startViewer(take);
}

// Builds the scene for `take`; a live take (live.js) has one frame that the
// caller overwrites and redraws with the returned update(frameNumber).
function startViewer(take) {
  const F = take.frames, J = take.J, K = take.K;
  document.title = take.title;

  THREE.Object3D.DEFAULT_UP.set(0, 0, 1); // the project's world is Z up
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    showError('WebGL is not available in this browser');
    return;
  }
  renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
  renderer.setClearColor(COLORS.background);
  const ui = buildUi(take);
  ui.viewport.appendChild(renderer.domElement);
  renderer.domElement.id = 'omc-canvas';

  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x303040, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.4);
  sun.position.set(3, -4, 6);
  scene.add(sun);

  const { lo, hi } = takeBounds(take);
  const center = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
  const size = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1);
  const floorZ = Math.min(0, lo[2]);

  // Floor grid in the XY plane (GridHelper is built in XZ), 0.5 m cells.
  let extent = Math.max(hi[0] - lo[0], hi[1] - lo[1]) + 2;
  for (const c of take.cameras) {
    if (validVec(c.position)) extent = Math.max(extent, 2 * Math.abs(c.position[0] - center.x) + 1, 2 * Math.abs(c.position[1] - center.y) + 1);
  }
  const gridSize = Math.ceil(extent / 2) * 2;
  const grid = new THREE.GridHelper(gridSize, gridSize * 2, 0x56607a, 0x2f3547);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(Math.round(center.x), Math.round(center.y), floorZ);
  scene.add(grid);
  const axes = new THREE.AxesHelper(0.5);
  axes.position.set(0, 0, floorZ + 0.001);
  scene.add(axes);

  for (const c of take.cameras) {
    if (validVec(c.position) && validVec(c.look_at)) scene.add(cameraGlyph(c.position, c.look_at));
  }

  // Markers: one instanced sphere per drawn point (a shifted marker draws two).
  const sphere = new THREE.SphereGeometry(1, 16, 12);
  const markerMesh = new THREE.InstancedMesh(sphere, new THREE.MeshLambertMaterial(), Math.max(1, 2 * K));
  markerMesh.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
  markerMesh.count = 0;
  markerMesh.frustumCulled = false;
  scene.add(markerMesh);
  const jointMesh = new THREE.InstancedMesh(sphere, new THREE.MeshLambertMaterial({ color: COLORS.joint }), J);
  jointMesh.frustumCulled = false;
  scene.add(jointMesh);
  const bones = [];
  for (let j = 0; j < J; j++) if (take.parents[j] >= 0 && take.parents[j] < J) bones.push([take.parents[j], j]);
  const cylinder = new THREE.CylinderGeometry(1, 1, 1, 8, 1);
  const boneMesh = new THREE.InstancedMesh(cylinder, new THREE.MeshLambertMaterial({ color: COLORS.bone }), Math.max(1, bones.length));
  boneMesh.frustumCulled = false;
  scene.add(boneMesh);
  const linkGeom = new THREE.BufferGeometry();
  linkGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(Math.max(1, K) * 6), 3));
  const linkLines = new THREE.LineSegments(linkGeom, new THREE.LineBasicMaterial({ color: COLORS.shifted }));
  linkLines.frustumCulled = false;
  scene.add(linkLines);

  const body = take.mesh ? buildBody(take.mesh, J) : null;
  if (body) scene.add(body.group);
  let bodyOn = !!body;

  const camera = new THREE.PerspectiveCamera(40, 1, 0.02, 500);
  camera.up.set(0, 0, 1);
  // Three-quarter view from the front-right, slightly above, the whole take in view.
  const dist = Math.max(2.6, 1.25 * size);
  const view = new THREE.Vector3(0.55, -1, 0.32).normalize().multiplyScalar(dist);
  camera.position.copy(center).add(view);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.copy(center);
  controls.enableDamping = true;
  controls.update();

  const m4 = new THREE.Matrix4(), q = new THREE.Quaternion(), s3 = new THREE.Vector3(), p3 = new THREE.Vector3();
  const yAxis = new THREE.Vector3(0, 1, 0), dir = new THREE.Vector3();
  const color = new THREE.Color();
  const catColor = [COLORS.visible, COLORS.filled, COLORS.shifted, COLORS.corrected, COLORS.solved];
  const points = [], links = [];
  let threshold = take.shiftThreshold;
  let shown = -1, counts = { visible: 0, filled: 0, shifted: 0, solved: 0 };
  let lastRoot = null;

  function joint(f, j, out) {
    const o = (f * J + j) * 3;
    return out.set(take.joints[o], take.joints[o + 1], take.joints[o + 2]);
  }

  function showFrame(f) {
    shown = f;
    counts = classifyFrame(take, f, threshold, points, links);
    for (let i = 0; i < points.length; i++) {
      const pt = points[i];
      m4.makeScale(MARKER_RADIUS, MARKER_RADIUS, MARKER_RADIUS).setPosition(pt.x, pt.y, pt.z);
      markerMesh.setMatrixAt(i, m4);
      markerMesh.setColorAt(i, color.setHex(catColor[pt.cat]));
    }
    markerMesh.count = points.length;
    markerMesh.instanceMatrix.needsUpdate = true;
    if (markerMesh.instanceColor) markerMesh.instanceColor.needsUpdate = true;
    const lp = linkGeom.attributes.position;
    lp.array.set(links);
    lp.needsUpdate = true;
    linkGeom.setDrawRange(0, links.length / 3);

    const solved = take.valid[f] !== 0;
    let nj = 0;
    if (solved) {
      for (let j = 0; j < J; j++) {
        joint(f, j, p3);
        if (!Number.isFinite(p3.x + p3.y + p3.z)) continue;
        m4.makeScale(JOINT_RADIUS, JOINT_RADIUS, JOINT_RADIUS).setPosition(p3);
        jointMesh.setMatrixAt(nj++, m4);
      }
    }
    jointMesh.count = nj;
    jointMesh.instanceMatrix.needsUpdate = true;
    let nb = 0;
    if (solved) {
      const a = new THREE.Vector3(), b = new THREE.Vector3();
      for (const [pj, cj] of bones) {
        joint(f, pj, a);
        joint(f, cj, b);
        dir.subVectors(b, a);
        const len = dir.length();
        if (!Number.isFinite(len) || len < 1e-6) continue;
        q.setFromUnitVectors(yAxis, dir.divideScalar(len));
        s3.set(BONE_RADIUS, len, BONE_RADIUS);
        p3.addVectors(a, b).multiplyScalar(0.5);
        m4.compose(p3, q, s3);
        boneMesh.setMatrixAt(nb++, m4);
      }
    }
    boneMesh.count = nb;
    boneMesh.instanceMatrix.needsUpdate = true;

    if (body) body.pose(take, f, bodyOn && solved);

    if (ui.follow.checked && solved) {
      const root = joint(f, 0, new THREE.Vector3());
      if (lastRoot && Number.isFinite(root.x + root.y + root.z)) {
        const d = root.clone().sub(lastRoot);
        d.z = 0;
        camera.position.add(d);
        controls.target.add(d);
      }
      if (Number.isFinite(root.x + root.y + root.z)) lastRoot = root;
    } else {
      lastRoot = null;
    }
    ui.setFrame(f, counts, solved);
  }

  // Playback: a cursor in frames, advanced by wall-clock time at the take's fps.
  let playing = true, cursor = 0, speed = 1, last = performance.now();
  const setPlaying = (p) => { playing = p; ui.setPlaying(p); last = performance.now(); };
  const seek = (f) => { cursor = Math.max(0, Math.min(F - 1, f)); showFrame(Math.floor(cursor)); };
  ui.onPlay(() => setPlaying(!playing));
  ui.onSeek((f) => seek(f));
  ui.onSpeed((v) => { speed = v; });
  function drawOverview() {
    const filled = new Float32Array(F), shifted = new Float32Array(F), pts = [], lk = [];
    for (let f = 0; f < F; f++) {
      const c = classifyFrame(take, f, threshold, pts, lk);
      filled[f] = K ? c.filled / K : 0;
      shifted[f] = K ? c.shifted / K : 0;
    }
    ui.drawStrip(filled, shifted, take.valid);
  }
  ui.onBody((on) => { bodyOn = on; showFrame(shown); });
  ui.onThreshold((m) => { threshold = m; showFrame(shown); drawOverview(); });
  window.addEventListener('keydown', (e) => {
    if (e.target && e.target.tagName === 'INPUT' && e.target.type !== 'range') return;
    if (e.code === 'Space') { setPlaying(!playing); e.preventDefault(); }
    else if (e.code === 'ArrowRight') { setPlaying(false); seek(Math.floor(cursor) + 1); }
    else if (e.code === 'ArrowLeft') { setPlaying(false); seek(Math.floor(cursor) - 1); }
    else if (e.code === 'Home') seek(0);
  });

  // Marker names on hover.
  const raycaster = new THREE.Raycaster();
  const ndc = new THREE.Vector2();
  renderer.domElement.addEventListener('pointermove', (e) => {
    const r = renderer.domElement.getBoundingClientRect();
    ndc.set(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1);
    raycaster.setFromCamera(ndc, camera);
    const hit = raycaster.intersectObject(markerMesh, false)[0];
    if (hit && hit.instanceId !== undefined && points[hit.instanceId]) {
      const pt = points[hit.instanceId];
      ui.tooltip(e.clientX, e.clientY, pt, take.markerNames[pt.k]);
    } else {
      ui.tooltip(null);
    }
  });

  function resize() {
    const w = ui.viewport.clientWidth || window.innerWidth, h = ui.viewport.clientHeight || window.innerHeight;
    renderer.setSize(w, h, false);
    renderer.domElement.style.width = `${w}px`;
    renderer.domElement.style.height = `${h}px`;
    camera.aspect = w / Math.max(1, h);
    camera.updateProjectionMatrix();
  }
  window.addEventListener('resize', () => { resize(); drawOverview(); });
  resize();
  drawOverview();
  showFrame(0);

  function tick() {
    // performance.now(), not rAF's timestamp: the same clock as setPlaying
    // (and as headless Chromium's virtual time). Clamped so that a tab coming
    // back from the background does not jump.
    const now = performance.now();
    const dt = Math.min(0.5, Math.max(0, (now - last) / 1000));
    last = now;
    if (playing && F > 1) {
      cursor += dt * take.fps * speed;
      if (cursor >= F) cursor %= F;
    }
    const f = Math.floor(cursor);
    if (f !== shown) showFrame(f);
    controls.update();
    renderer.render(scene, camera);
    requestAnimationFrame(tick);
  }
  last = performance.now();
  requestAnimationFrame(tick);

  // A tiny hook for the browser test and for scripting from the console.
  window.omcViewer = {
    frames: F,
    fps: take.fps,
    frame: () => shown,
    playing: () => playing,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    setFrame: (f) => seek(f),
    counts: () => ({ ...counts }),
    threshold: () => threshold,
    categories: Category,
    hasBody: !!body,
    bodyShown: () => !!body && body.mesh.visible,
    setBody: (on) => { if (ui.body) { ui.body.checked = !!on; bodyOn = !!on; showFrame(shown); } },
    // Skinned world positions of body vertices in the shown frame (three.js's
    // CPU path of the shader's skinning), for the test.
    bodyVertices: (indices) => {
      if (!body) return null;
      body.group.updateMatrixWorld(true);
      body.mesh.skeleton.update();
      const v = new THREE.Vector3();
      return indices.map((i) => { body.mesh.getVertexPosition(i, v); return [v.x, v.y, v.z]; });
    },
  };
  if (!take.live) return null;
  // Live: no timeline; the counter shows the stream's frame number.
  for (const id of ['play', 'omc-tl', 'speed']) document.getElementById(id).style.display = 'none';
  const liveFrame = document.createElement('span');
  liveFrame.id = 'frame';
  const liveState = document.createElement('span');
  liveState.id = 'omc-live';
  const counterEl = document.getElementById('omc-counter');
  counterEl.replaceChildren('live · frame ', liveFrame, ' · ', liveState);
  return {
    update(frameNumber) {
      showFrame(0);
      liveFrame.textContent = `${frameNumber}`;
    },
    setState(text) { liveState.textContent = text; },
  };
}

if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', main);
else main();
