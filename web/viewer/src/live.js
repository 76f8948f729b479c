// Live mode: the page written by `openmocap view --live URL` holds no take;
// it connects to `openmocap serve --ws` (docs/FORMATS.md "WebSocket
// messages"), builds the skeleton and markers from "hello" and redraws on
// every "result". It reconnects every second while the server is away.

function liveTake(raw, hello) {
  const J = hello.joint_names.length, K = hello.marker_names.length;
  const take = {
    title: raw.title || 'OpenMoCap live',
    source: raw.url,
    fps: hello.fps > 0 ? hello.fps : 60,
    frames: 1,
    jointNames: hello.joint_names,
    parents: hello.parents,
    markerNames: hello.marker_names,
    J,
    K,
    shiftThreshold: raw.shift_threshold > 0 ? raw.shift_threshold : 0.03,
    valid: new Uint8Array(1),
    joints: new Float32Array(J * 3).fill(NaN),
    markers: new Float32Array(K * 3).fill(NaN),
    input: new Float32Array(K * 3).fill(NaN),
    cameras: [],
    live: { url: raw.url },
  };
  return take;
}

// Copies rows of [x, y, z] (or null) into a flat array; NaN where missing.
function fill(dst, rows, width) {
  dst.fill(NaN);
  if (!Array.isArray(rows)) return;
  const n = Math.min(rows.length, dst.length / width);
  for (let i = 0; i < n; i++) {
    const r = rows[i];
    if (!Array.isArray(r)) continue;
    for (let c = 0; c < width; c++) dst[i * width + c] = Number.isFinite(r[c]) ? r[c] : NaN;
  }
}

export function startLive(raw, startViewer, showError) {
  const status = document.createElement('div');
  status.id = 'omc-connecting';
  status.style.cssText = 'position:fixed;top:40%;left:0;right:0;text-align:center;color:#c8d0e0;font:16px sans-serif';
  status.textContent = `connecting to ${raw.url} …`;
  document.body.appendChild(status);
  let take = null, viewer = null, messages = 0, lastFrame = -1, connected = false;
  const hook = {
    live: true,
    url: raw.url,
    connected: () => connected,
    messages: () => messages,
    liveFrame: () => lastFrame,
  };
  window.omcViewer = { ...hook, frames: 0, frame: () => -1, playing: () => false };
  function connect() {
    let ws;
    try {
      ws = new WebSocket(raw.url);
    } catch (e) {
      showError(`cannot open ${raw.url}: ${e.message}`);
      return;
    }
    ws.onopen = () => { connected = true; if (viewer) viewer.setState('connected'); };
    ws.onclose = () => {
      connected = false;
      if (viewer) viewer.setState('disconnected, retrying');
      else status.textContent = `waiting for ${raw.url} …`;
      setTimeout(connect, 1000);
    };
    ws.onmessage = (ev) => {
      let m;
      try { m = JSON.parse(ev.data); } catch (e) { return; }
      messages++;
      if (m.type === 'hello') {
        if (take) {
          // A different model mid-session: the scene is sized for the old one.
          if (m.joint_names.length !== take.J || m.marker_names.length !== take.K) window.location.reload();
          return;
        }
        take = liveTake(raw, m);
        status.remove();
        viewer = startViewer(take);
        Object.assign(window.omcViewer, hook);  // startViewer set its own hook; keep the live fields
        viewer.setState('connected');
      } else if (m.type === 'result' && viewer) {
        fill(take.joints, m.joints, 3);
        fill(take.markers, m.markers, 3);
        fill(take.input, m.input, 3);
        take.valid[0] = m.valid === false ? 0 : 1;
        lastFrame = m.frame;
        viewer.update(m.frame);
      }
    };
  }
  connect();
}
