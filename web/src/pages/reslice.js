import { artifactsByName, request } from '../api.js';
import { h, stateLine } from '../dom.js';
import { mhaGeometry } from '../mha.js';
import { baseFrame, createResliceView, planeFrom, planeKeys, planeMouse } from '../reslice_view.js';

export async function volumeGeometry(artifact) {
  return mhaGeometry(await request('GET', `/artifacts/${artifact.id}/content`, { as: 'arraybuffer', headers: { Range: 'bytes=0-4095' } }));
}

export async function reslicePage(main, [jobId]) {
  main.replaceChildren(stateLine('Loading the volume geometry…'));
  const a = await artifactsByName(jobId);
  if (!a['volume.mha']) throw new Error(`job ${jobId} has no volume.mha`);
  const [geom, poses] = await Promise.all([volumeGeometry(a['volume.mha']),
    a['poses.json'] ? request('GET', `/artifacts/${a['poses.json'].id}/content`) : null]);
  const extent = Math.max(...geom.size);
  const pixelMm = Math.min(10, Math.max(0.01, extent / 384));
  const base = baseFrame(geom, poses);
  const state = { offset: 0, tiltU: 0, tiltV: 0 };
  const readout = h('p', { id: 'plane-readout' });
  const offsetInput = h('input', { type: 'range', id: 'plane-offset', min: (-extent / 2).toFixed(1), max: (extent / 2).toFixed(1), step: 0.1, value: 0 });
  const tiltUInput = h('input', { type: 'range', id: 'plane-tilt-u', min: -60, max: 60, step: 1, value: 0 });
  const tiltVInput = h('input', { type: 'range', id: 'plane-tilt-v', min: -60, max: 60, step: 1, value: 0 });
  let view = null;
  const apply = () => {
    offsetInput.value = state.offset; tiltUInput.value = state.tiltU; tiltVInput.value = state.tiltV;
    readout.textContent = `Offset ${state.offset.toFixed(1)} mm along the normal, tilt ${state.tiltU.toFixed(0)}° / ${state.tiltV.toFixed(0)}°`;
    view.setPlane(planeFrom(base, state));
  };
  view = createResliceView({ artifactId: a['volume.mha'].id, base, pixelMm, label: 'Reslice', onPlaneKey: planeKeys(state, () => apply()) });
  view.canvas.id = 'reslice-canvas';
  view.status.id = 'reslice-status';
  offsetInput.addEventListener('input', () => { state.offset = Number(offsetInput.value); apply(); });
  tiltUInput.addEventListener('input', () => { state.tiltU = Number(tiltUInput.value); apply(); });
  tiltVInput.addEventListener('input', () => { state.tiltV = Number(tiltVInput.value); apply(); });
  let measuring = false;
  planeMouse(view.canvas, state, apply, () => measuring);
  const measureBtn = h('button.secondary', { type: 'button', id: 'measure', 'aria-pressed': 'false', onclick: () => {
    measuring = !measuring; view.setMeasuring(measuring);
    measureBtn.setAttribute('aria-pressed', String(measuring));
    measureBtn.textContent = measuring ? 'Stop measuring' : 'Measure distance';
  } }, 'Measure distance');
  const exportBtn = h('button', { type: 'button', id: 'export-png', onclick: async () => {
    const blob = await view.pngBlob();
    const link = h('a', { href: URL.createObjectURL(blob), download: `reslice-job${jobId}-offset${state.offset.toFixed(1)}.png` });
    document.body.append(link); link.click(); link.remove();
  } }, 'Export PNG');
  main.replaceChildren(
    h('p', {}, h('a', { href: `#/jobs/${jobId}` }, '← Job'), ' · ', h('a', { href: `#/jobs/${jobId}/3d` }, '3D view')),
    h('h1', {}, `Reslice of job #${jobId}`),
    h('div.row', {},
      h('div', {}, h('div.reslice-wrap', {}, view.canvas), view.status),
      h('div.card.controls', {},
        h('h2', {}, 'Plane'), readout,
        h('label', {}, 'Offset (mm)', offsetInput), h('label', {}, 'Tilt up/down (°)', tiltUInput), h('label', {}, 'Tilt left/right (°)', tiltVInput),
        h('p', {}, measureBtn, ' ', exportBtn),
        h('p.state', {}, 'Keys on the image: ', h('span.kbd', {}, '↑ ↓'), ' move 0.5 mm (Shift: 5 mm), ', h('span.kbd', {}, '← →'), ' and ', h('span.kbd', {}, 'PgUp PgDn'),
          ' tilt 2° (Shift: 10°), ', h('span.kbd', {}, 'Home'), ' resets. Mouse: wheel moves, drag tilts; in measuring mode click two points.'),
        h('p.state', {}, `Volume ${geom.dims.join('×')} voxels, ${geom.size.map((s) => s.toFixed(1)).join(' × ')} mm; image ${pixelMm.toFixed(3)} mm per pixel.`))));
  apply();
}
