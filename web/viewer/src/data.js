// Decodes the data block that `openmocap view` inlines into the page
// (docs/FORMATS.md "Viewer page"): names as JSON, per-frame arrays as
// base64 little-endian float32 (NaN where a value is missing), so that a long
// take stays a few MB and parses in milliseconds.

export function decodeF32(b64, expected, what) {
  if (typeof b64 !== 'string') throw new Error(`${what}: missing`);
  const bin = atob(b64);
  if (bin.length !== expected * 4) {
    throw new Error(`${what}: ${bin.length} bytes, expected ${expected * 4}`);
  }
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  // DataView keeps the little-endian contract on any host.
  const view = new DataView(bytes.buffer);
  const out = new Float32Array(expected);
  for (let i = 0; i < expected; i++) out[i] = view.getFloat32(i * 4, true);
  return out;
}

export function decodeU8(b64, expected, what) {
  if (typeof b64 !== 'string') throw new Error(`${what}: missing`);
  const bin = atob(b64);
  if (bin.length !== expected) throw new Error(`${what}: ${bin.length} bytes, expected ${expected}`);
  const out = new Uint8Array(expected);
  for (let i = 0; i < expected; i++) out[i] = bin.charCodeAt(i);
  return out;
}

/** Reads the page's <script id="omc-data"> block into typed arrays. */
export function loadTake(raw) {
  if (!raw || raw.format !== 'openmocap-viewer-data') throw new Error('no openmocap viewer data in this page');
  const F = raw.frames | 0, J = raw.joint_names.length, K = raw.marker_names.length;
  if (F < 1) throw new Error('the take has no frames');
  const take = {
    title: raw.title || 'OpenMoCap take',
    source: raw.source || '',
    fps: raw.fps > 0 ? raw.fps : 30,
    frames: F,
    jointNames: raw.joint_names,
    parents: raw.parents,
    markerNames: raw.marker_names,
    J,
    K,
    shiftThreshold: raw.shift_threshold > 0 ? raw.shift_threshold : 0.03,
    valid: decodeU8(raw.valid, F, 'valid'),
    joints: decodeF32(raw.joints, F * J * 3, 'joints'),
    markers: decodeF32(raw.markers, F * K * 3, 'markers'),
    input: raw.input_markers ? decodeF32(raw.input_markers, F * K * 3, 'input_markers') : null,
    cameras: Array.isArray(raw.cameras) ? raw.cameras : [],
    mesh: raw.mesh ? loadMesh(raw.mesh, J) : null,
  };
  if (take.mesh) take.rotations = decodeF32(raw.rotations, F * J * 4, 'rotations');
  return take;
}

function decodeBytes(b64, expected, what) {
  const bin = atob(b64);
  if (bin.length !== expected) throw new Error(`${what}: ${bin.length} bytes, expected ${expected}`);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return new DataView(bytes.buffer);
}

/**
 * The body mesh of `solve --mesh` (docs/FORMATS.md "Viewer page"): rest
 * positions (world Z up), triangles, per vertex 4 skeleton joints + weights,
 * and each joint's bind position (null: no weight on it).
 */
export function loadMesh(m, J) {
  const V = m.vertices | 0, T = m.triangles | 0;
  if (V < 1 || T < 1) throw new Error('mesh: no vertices or triangles');
  if (!Array.isArray(m.bind) || m.bind.length !== J) throw new Error(`mesh.bind: expected ${J} entries`);
  const positions = decodeF32(m.positions, V * 3, 'mesh.positions');
  const iv = decodeBytes(m.indices, T * 12, 'mesh.indices');
  const indices = new Uint32Array(T * 3);
  for (let i = 0; i < T * 3; i++) indices[i] = iv.getUint32(i * 4, true);
  const jv = decodeBytes(m.skin_joints, V * 8, 'mesh.skin_joints');
  const joints = new Uint16Array(V * 4);
  for (let i = 0; i < V * 4; i++) joints[i] = jv.getUint16(i * 2, true);
  const weights = decodeF32(m.skin_weights, V * 4, 'mesh.skin_weights');
  return { kind: m.kind || 'body', V, T, positions, indices, joints, weights, bind: m.bind };
}

/** Categories of a marker sample (the legend's order). */
export const Category = Object.freeze({
  VISIBLE: 0, // input present and within the threshold of the reconstruction
  FILLED: 1, // input missing: the solver's filled position
  SHIFTED: 2, // input present but farther than the threshold: the input point
  CORRECTED: 3, // ... and the solver's corrected point
  SOLVED: 4, // no input in the file: the reconstruction only
});

/**
 * Classifies the K markers of frame f. Returns the points to draw as
 * {x, y, z, cat, k}, and the (input, corrected) pairs of shifted markers.
 */
export function classifyFrame(take, f, threshold, points, links) {
  points.length = 0;
  links.length = 0;
  const K = take.K, M = take.markers, I = take.input;
  const counts = { visible: 0, filled: 0, shifted: 0, solved: 0 };
  for (let k = 0; k < K; k++) {
    const o = (f * K + k) * 3;
    const mx = M[o], my = M[o + 1], mz = M[o + 2];
    const haveM = Number.isFinite(mx) && Number.isFinite(my) && Number.isFinite(mz);
    if (!I) {
      if (haveM) { points.push({ x: mx, y: my, z: mz, cat: Category.SOLVED, k }); counts.solved++; }
      continue;
    }
    const ix = I[o], iy = I[o + 1], iz = I[o + 2];
    const haveI = Number.isFinite(ix) && Number.isFinite(iy) && Number.isFinite(iz);
    if (!haveI) {
      if (haveM) { points.push({ x: mx, y: my, z: mz, cat: Category.FILLED, k }); counts.filled++; }
      continue;
    }
    const d = haveM ? Math.hypot(ix - mx, iy - my, iz - mz) : 0;
    if (haveM && d > threshold) {
      points.push({ x: ix, y: iy, z: iz, cat: Category.SHIFTED, k, d });
      points.push({ x: mx, y: my, z: mz, cat: Category.CORRECTED, k, d });
      links.push(ix, iy, iz, mx, my, mz);
      counts.shifted++;
    } else {
      points.push({ x: ix, y: iy, z: iz, cat: Category.VISIBLE, k, d });
      counts.visible++;
    }
  }
  return counts;
}

/** Bounding box of every finite joint and marker of the take. */
export function takeBounds(take) {
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  const add = (arr) => {
    if (!arr) return;
    for (let i = 0; i + 2 < arr.length; i += 3) {
      const x = arr[i], y = arr[i + 1], z = arr[i + 2];
      if (!(Number.isFinite(x) && Number.isFinite(y) && Number.isFinite(z))) continue;
      if (x < lo[0]) lo[0] = x; if (y < lo[1]) lo[1] = y; if (z < lo[2]) lo[2] = z;
      if (x > hi[0]) hi[0] = x; if (y > hi[1]) hi[1] = y; if (z > hi[2]) hi[2] = z;
    }
  };
  add(take.joints);
  add(take.markers);
  add(take.input);
  if (!Number.isFinite(lo[0])) return { lo: [-1, -1, 0], hi: [1, 1, 2] };
  return { lo, hi };
}
