// A reslice plane through a volume artifact, rendered by the server's reslice route, with
// keyboard/mouse plane control, distance measurement in mm and PNG export.
import { token } from './api.js';
import { h } from './dom.js';

const SIZE = 384;
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const add = (a, b, s = 1) => a.map((x, i) => x + s * b[i]);
const norm = (a) => { const l = Math.hypot(...a) || 1; return a.map((x) => x / l); };
// Rodrigues: v rotated by angle (deg) about unit axis k.
function rotate(v, k, deg) {
  const t = (deg * Math.PI) / 180, c = Math.cos(t), s = Math.sin(t);
  const kxv = cross(k, v), kdv = dot(k, v);
  return v.map((x, i) => x * c + kxv[i] * s + k[i] * kdv * (1 - c));
}
export const fmtVec = (v) => v.map((x) => x.toFixed(2)).join(',');

// Plane from a base frame (centre, in-plane u, v, normal n) and the user's offset and tilts.
export function planeFrom(base, { offset, tiltU, tiltV }) {
  const v1 = rotate(base.v, base.u, tiltU), n1 = rotate(base.n, base.u, tiltU);
  const u2 = norm(rotate(base.u, v1, tiltV)), n2 = norm(rotate(n1, v1, tiltV));
  return { center: add(base.center, n2, offset), normal: n2, xAxis: u2 };
}

export function createResliceView({ artifactId, base, pixelMm, label, onPlaneKey }) {
  const canvas = h('canvas', { width: SIZE, height: SIZE, tabindex: '0', 'aria-label': `${label}: arrow keys move and tilt the plane` });
  const status = h('p.state', { role: 'status', 'aria-live': 'polite' }, 'Waiting for the first reslice…');
  const g = canvas.getContext('2d');
  let image = null, inflight = false, pending = null, lastBlob = null, generation = 0;
  const measure = { on: false, points: [] };

  const draw = () => {
    g.fillStyle = '#000'; g.fillRect(0, 0, SIZE, SIZE);
    if (image) g.drawImage(image, 0, 0, SIZE, SIZE);
    const [a, b] = measure.points;
    if (a) {
      g.strokeStyle = '#ffdd00'; g.fillStyle = '#ffdd00'; g.lineWidth = 2;
      g.beginPath(); g.arc(a[0], a[1], 3, 0, 7); g.fill();
      if (b) {
        g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke();
        g.beginPath(); g.arc(b[0], b[1], 3, 0, 7); g.fill();
        g.font = 'bold 14px sans-serif'; g.fillText(`${distanceMm().toFixed(2)} mm`, (a[0] + b[0]) / 2 + 6, (a[1] + b[1]) / 2 - 6);
      }
    }
  };
  const distanceMm = () => {
    const [a, b] = measure.points;
    return Math.hypot(a[0] - b[0], a[1] - b[1]) * pixelMm;
  };

  async function fetchPlane(plane) {
    const q = new URLSearchParams({ center: fmtVec(plane.center), normal: fmtVec(plane.normal), x_axis: fmtVec(plane.xAxis), pixel_mm: pixelMm.toFixed(4), width: SIZE, height: SIZE });
    const t0 = performance.now();
    const res = await fetch(`api/v1/artifacts/${artifactId}/reslice?${q}`, { headers: { Authorization: `Bearer ${token.get()}` } });
    if (!res.ok) { let m = `HTTP ${res.status}`; try { m = (await res.json()).message; } catch { /* not JSON */ } throw new Error(m); }
    const blob = await res.blob();
    return { blob, bitmap: await createImageBitmap(blob), ms: performance.now() - t0, cache: res.headers.get('X-Reslice-Cache') };
  }

  // One request in flight; the newest plane wins so keyboard repeat stays responsive.
  async function setPlane(plane) {
    pending = plane;
    if (inflight) return;
    inflight = true;
    while (pending) {
      const p = pending; pending = null;
      status.textContent = 'Reslicing…';
      try {
        const r = await fetchPlane(p);
        image = r.bitmap; lastBlob = r.blob; generation++;
        measure.points = [];
        draw();
        status.textContent = `Plane through (${fmtVec(p.center)}) mm, normal (${fmtVec(p.normal)}): ${Math.round(r.ms)} ms${r.cache ? ` (cache ${r.cache})` : ''}`;
        canvas.dataset.generation = String(generation);
      } catch (e) {
        status.textContent = `Reslice failed: ${e.message}`; status.className = 'error';
      }
    }
    inflight = false;
  }

  canvas.addEventListener('keydown', (e) => { if (onPlaneKey && onPlaneKey(e)) e.preventDefault(); });
  const toCanvas = (e) => { const r = canvas.getBoundingClientRect(); return [((e.clientX - r.left) * SIZE) / r.width, ((e.clientY - r.top) * SIZE) / r.height]; };
  canvas.addEventListener('click', (e) => {
    if (!measure.on) return;
    if (measure.points.length >= 2) measure.points = [];
    measure.points.push(toCanvas(e));
    draw();
    if (measure.points.length === 2) status.textContent = `Distance: ${distanceMm().toFixed(2)} mm`;
  });

  return {
    canvas, status, setPlane, draw,
    setMeasuring(on) { measure.on = on; measure.points = []; draw(); canvas.style.cursor = on ? 'crosshair' : 'grab'; },
    measurement: () => (measure.points.length === 2 ? distanceMm() : null),
    pngBlob: () => new Promise((r) => canvas.toBlob(r, 'image/png')),
    rawBlob: () => lastBlob,
  };
}

// Keyboard mapping shared by the reslice and comparison pages; returns true when handled.
export function planeKeys(state, apply) {
  return (e) => {
    const step = e.shiftKey ? 5 : 0.5, deg = e.shiftKey ? 10 : 2;
    if (e.key === 'ArrowUp') state.offset += step; else if (e.key === 'ArrowDown') state.offset -= step;
    else if (e.key === 'ArrowLeft') state.tiltV -= deg; else if (e.key === 'ArrowRight') state.tiltV += deg;
    else if (e.key === 'PageUp') state.tiltU += deg; else if (e.key === 'PageDown') state.tiltU -= deg;
    else if (e.key === 'Home') { state.offset = 0; state.tiltU = 0; state.tiltV = 0; } else return false;
    apply();
    return true;
  };
}

// Mouse: wheel moves along the normal, dragging tilts.
export function planeMouse(canvas, state, apply, isMeasuring) {
  canvas.addEventListener('wheel', (e) => { e.preventDefault(); state.offset += (e.deltaY < 0 ? 1 : -1) * (e.shiftKey ? 2 : 0.25); apply(); }, { passive: false });
  let drag = null;
  canvas.addEventListener('pointerdown', (e) => { if (!isMeasuring()) { drag = [e.clientX, e.clientY, state.tiltU, state.tiltV]; canvas.setPointerCapture(e.pointerId); } });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    state.tiltV = drag[3] + (e.clientX - drag[0]) * 0.25; state.tiltU = drag[2] - (e.clientY - drag[1]) * 0.25; apply();
  });
  canvas.addEventListener('pointerup', () => { drag = null; });
}

// Base frame: the plane of the middle tracked ultrasound image (what the sonographer saw),
// through the point of that plane nearest the volume's centre.
export function baseFrame(volumeInfo, poses) {
  const tracked = poses ? poses.frames.filter((x) => x.tracked && x.T_world_image) : [];
  const f = tracked[Math.floor(tracked.length / 2)];
  const col = (m, k) => [m[k], m[4 + k], m[8 + k]];
  if (!f) return { center: volumeInfo.center, u: [1, 0, 0], v: [0, 1, 0], n: [0, 0, 1] };
  const u = norm(col(f.T_world_image, 0)), n = norm(col(f.T_world_image, 2)), t = col(f.T_world_image, 3);
  const c = volumeInfo.center;
  const center = add(c, n, -dot(add(c, t, -1), n));
  return { center, u, v: norm(cross(n, u)), n };
}
