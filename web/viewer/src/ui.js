// The page's controls: title, legend with per-frame counts, timeline,
// play/pause, frame counter, speed, follow and the shift threshold.

export const COLORS = Object.freeze({
  background: 0x1b1f2a,
  visible: 0x4cd964, // green: input present, close to the reconstruction
  filled: 0xffa31a, // orange: input missing, filled by the solver
  shifted: 0xff3b5c, // red: input present but far from the reconstruction
  corrected: 0x3fa9ff, // blue: where the solver puts a shifted marker
  solved: 0xc8c8c8, // grey: reconstruction only (the file has no input markers)
  bone: 0xf2f2f2,
  joint: 0xffe14d,
  camera: 0xa0a8c0,
  body: 0xe8b48e, // the skinned body mesh (semi-transparent)
});

const hex = (c) => `#${c.toString(16).padStart(6, '0')}`;

const CSS = `
html,body{margin:0;height:100%;overflow:hidden;background:${hex(COLORS.background)};color:#e8eaf0;font:13px/1.35 system-ui,sans-serif}
#omc-viewport{position:absolute;left:0;right:0;top:0;bottom:46px}
#omc-viewport canvas{display:block}
#omc-title{position:absolute;left:12px;top:10px;pointer-events:none}
#omc-title b{font-size:15px}
#omc-title div{color:#9aa3b8;font-size:12px}
#omc-legend{position:absolute;right:10px;top:10px;background:rgba(15,18,26,.82);border:1px solid #2f3547;border-radius:6px;padding:8px 10px;min-width:190px}
#omc-legend .row{display:flex;align-items:center;gap:7px;margin:2px 0}
#omc-legend .sw{width:11px;height:11px;border-radius:50%;flex:none}
#omc-legend .bar{width:14px;height:4px;border-radius:2px;flex:none}
#omc-legend .n{margin-left:auto;color:#9aa3b8;font-variant-numeric:tabular-nums;padding-left:10px}
#omc-legend .hint{color:#7d869b;font-size:11px;margin-top:6px}
#omc-bar{position:absolute;left:0;right:0;bottom:0;height:46px;display:flex;align-items:center;gap:10px;padding:0 12px;background:#12151d;border-top:1px solid #2f3547;box-sizing:border-box}
#omc-bar button{background:#2b3246;color:#e8eaf0;border:1px solid #414a63;border-radius:4px;min-width:64px;height:28px;cursor:pointer}
#omc-tl{flex:1;min-width:80px;display:flex;flex-direction:column;gap:1px}
#omc-strip{width:100%;height:6px;display:block}
#timeline{width:100%;margin:0}
#omc-counter{font-variant-numeric:tabular-nums;white-space:nowrap}
#omc-bar label{white-space:nowrap;color:#b9c0d0}
#omc-bar input[type=number]{width:52px;background:#1e2433;color:#e8eaf0;border:1px solid #414a63;border-radius:3px}
#omc-bar select{background:#1e2433;color:#e8eaf0;border:1px solid #414a63;border-radius:3px}
#omc-unsolved{position:absolute;left:12px;top:52px;color:#ffb74d;display:none;pointer-events:none}
#omc-tip{position:fixed;pointer-events:none;background:rgba(10,12,18,.9);border:1px solid #414a63;padding:3px 6px;border-radius:4px;display:none;white-space:nowrap}
`;

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'style') e.style.cssText = v;
    else if (k === 'text') e.textContent = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

export function buildUi(take) {
  document.head.append(el('style', { text: CSS }));
  const viewport = el('div', { id: 'omc-viewport' });
  const title = el('div', { id: 'omc-title' }, el('b', { text: take.title }),
    el('div', { text: `${take.source ? `${take.source} · ` : ''}${take.frames} frames at ${take.fps} Hz · ${take.J} joints · ${take.K} markers` }));
  const unsolved = el('div', { id: 'omc-unsolved', text: 'frame not solved (no usable marker)' });

  const n = {};
  const row = (key, cls, color, label) => {
    n[key] = el('span', { class: 'n', text: '' });
    return el('div', { class: 'row' }, el('span', { class: cls, style: `background:${hex(color)}` }), el('span', { text: label }), n[key]);
  };
  const legendRows = take.input
    ? [row('visible', 'sw', COLORS.visible, 'visible'),
      row('filled', 'sw', COLORS.filled, 'occluded (filled)'),
      row('shifted', 'sw', COLORS.shifted, 'shifted (input)'),
      row('corrected', 'sw', COLORS.corrected, 'shifted (corrected)')]
    : [row('solved', 'sw', COLORS.solved, 'markers (reconstruction)')];
  const legend = el('div', { id: 'omc-legend' }, ...legendRows,
    row('skeleton', 'bar', COLORS.bone, 'solved skeleton'),
    ...(take.mesh ? [row('body', 'bar', COLORS.body, `body mesh (${take.mesh.kind})`)] : []),
    ...(take.cameras.length ? [row('cameras', 'bar', COLORS.camera, 'cameras')] : []),
    el('div', { class: 'hint', text: 'drag: orbit · right-drag: pan · wheel: zoom · space: play/pause · ←/→: step' }));
  n.skeleton.textContent = `${take.J}`;
  if (n.cameras) n.cameras.textContent = `${take.cameras.length}`;
  if (n.body) n.body.textContent = `${take.mesh.V}`;

  const play = el('button', { id: 'play', type: 'button', text: 'Pause' });
  const timeline = el('input', { id: 'timeline', type: 'range', min: '0', max: `${take.frames - 1}`, step: '1', value: '0' });
  const frame = el('span', { id: 'frame', text: '0' });
  const time = el('span', { id: 'time', text: '0.00' });
  const counter = el('span', { id: 'omc-counter' }, 'frame ', frame, ` / ${take.frames - 1} · `, time, ' s');
  const speed = el('select', { id: 'speed', title: 'playback speed' });
  for (const v of [0.1, 0.25, 0.5, 1, 2]) {
    const o = el('option', { value: `${v}`, text: `${v}×` });
    if (v === 1) o.selected = true;
    speed.append(o);
  }
  const follow = el('input', { id: 'follow', type: 'checkbox' });
  // Only a take with a body mesh has the toggle.
  const body = take.mesh ? el('input', { id: 'body', type: 'checkbox' }) : null;
  if (body) body.checked = true;
  const threshold = el('input', { id: 'threshold', type: 'number', min: '0.1', step: '0.5', value: `${+(take.shiftThreshold * 100).toFixed(2)}` });
  // Per-frame overview above the slider: how much of each frame was filled
  // (orange) or shifted (red), and frames the solver could not solve (grey).
  const strip = el('canvas', { id: 'omc-strip', height: '6', title: 'orange: filled · red: shifted · grey: not solved' });
  const tl = el('div', { id: 'omc-tl' }, strip, timeline);
  const bar = el('div', { id: 'omc-bar' }, play, tl, counter, speed,
    el('label', {}, follow, ' follow'),
    ...(body ? [el('label', { title: 'show the skinned body mesh' }, body, ' body')] : []),
    ...(take.input ? [el('label', { title: 'an input marker farther than this from its reconstruction is shown as shifted' }, 'shift > ', threshold, ' cm')] : []));
  const tip = el('div', { id: 'omc-tip' });
  document.body.append(viewport, title, unsolved, legend, bar, tip);

  return {
    viewport,
    follow,
    body,
    onBody: (cb) => { if (body) body.addEventListener('change', () => cb(body.checked)); },
    onPlay: (cb) => play.addEventListener('click', cb),
    onSeek: (cb) => timeline.addEventListener('input', () => cb(Number(timeline.value))),
    onSpeed: (cb) => speed.addEventListener('change', () => cb(Number(speed.value))),
    onThreshold: (cb) => threshold.addEventListener('change', () => {
      const cm = Number(threshold.value);
      if (Number.isFinite(cm) && cm > 0) cb(cm / 100);
    }),
    drawStrip(filled, shifted, valid) {
      const w = Math.max(1, Math.floor(strip.clientWidth || 300));
      strip.width = w;
      const g = strip.getContext('2d');
      const F = valid.length;
      for (let x = 0; x < w; x++) {
        const f0 = Math.floor((x * F) / w), f1 = Math.max(f0 + 1, Math.floor(((x + 1) * F) / w));
        let fi = 0, sh = 0, bad = false;
        for (let f = f0; f < f1 && f < F; f++) {
          fi = Math.max(fi, filled[f]);
          sh = Math.max(sh, shifted[f]);
          bad = bad || !valid[f];
        }
        if (bad) g.fillStyle = '#6b7080';
        else if (sh > 0) g.fillStyle = `rgba(255,59,92,${Math.min(1, 0.3 + 3 * sh)})`;
        else if (fi > 0) g.fillStyle = `rgba(255,163,26,${Math.min(1, 0.3 + 3 * fi)})`;
        else g.fillStyle = '#2c5e3a';
        g.clearRect(x, 0, 1, 6);
        g.fillRect(x, 0, 1, 6);
      }
    },
    setPlaying: (p) => { play.textContent = p ? 'Pause' : 'Play'; },
    setFrame(f, counts, solved) {
      frame.textContent = `${f}`;
      time.textContent = (f / take.fps).toFixed(2);
      timeline.value = `${f}`;
      for (const k of ['visible', 'filled', 'shifted', 'solved']) if (n[k]) n[k].textContent = `${counts[k]}`;
      if (n.corrected) n.corrected.textContent = `${counts.shifted}`;
      unsolved.style.display = solved ? 'none' : 'block';
    },
    tooltip(x, y, pt, name) {
      if (x === null) { tip.style.display = 'none'; return; }
      const what = ['visible', 'occluded, filled', 'shifted: input', 'shifted: corrected', 'reconstruction'][pt.cat];
      const d = pt.d !== undefined && pt.cat !== 1 ? ` · ${(pt.d * 100).toFixed(1)} cm from reconstruction` : '';
      tip.textContent = `${name} (${what})${d}`;
      tip.style.left = `${x + 12}px`;
      tip.style.top = `${y + 12}px`;
      tip.style.display = 'block';
    },
  };
}
