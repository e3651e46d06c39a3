// Reconstruction view: volume rendering, three orthogonal slices, the skin map's points and
// the probe trajectory in one vtk.js scene; the quality report as plots.
import '@kitware/vtk.js/Rendering/Profiles/All';
import vtkGenericRenderWindow from '@kitware/vtk.js/Rendering/Misc/GenericRenderWindow';
import vtkImageData from '@kitware/vtk.js/Common/DataModel/ImageData';
import vtkDataArray from '@kitware/vtk.js/Common/Core/DataArray';
import vtkVolume from '@kitware/vtk.js/Rendering/Core/Volume';
import vtkVolumeMapper from '@kitware/vtk.js/Rendering/Core/VolumeMapper';
import vtkColorTransferFunction from '@kitware/vtk.js/Rendering/Core/ColorTransferFunction';
import vtkPiecewiseFunction from '@kitware/vtk.js/Common/DataModel/PiecewiseFunction';
import vtkImageMapper from '@kitware/vtk.js/Rendering/Core/ImageMapper';
import vtkImageSlice from '@kitware/vtk.js/Rendering/Core/ImageSlice';
import vtkPolyData from '@kitware/vtk.js/Common/DataModel/PolyData';
import vtkMapper from '@kitware/vtk.js/Rendering/Core/Mapper';
import vtkActor from '@kitware/vtk.js/Rendering/Core/Actor';
import { h, stateLine } from '../dom.js';
import { downsample } from '../mha.js';
import { reportPlots } from '../plots.js';
import { column, loadReconstruction } from '../reconstruction.js';

function imageData(vol) {
  const img = vtkImageData.newInstance();
  img.setDimensions(vol.dims);
  img.setSpacing(vol.spacing);
  img.setOrigin(vol.origin);
  img.getPointData().setScalars(vtkDataArray.newInstance({ name: 'intensity', numberOfComponents: 1, values: vol.data }));
  return img;
}

function polyActor(points, { lines = false, color, size = 3 }) {
  const n = points.length / 3;
  const pd = vtkPolyData.newInstance();
  pd.getPoints().setData(points, 3);
  if (lines) {
    const cells = new Uint32Array(n + 1); cells[0] = n; for (let i = 0; i < n; i++) cells[i + 1] = i;
    pd.getLines().setData(cells);
  } else {
    const cells = new Uint32Array(2 * n); for (let i = 0; i < n; i++) { cells[2 * i] = 1; cells[2 * i + 1] = i; }
    pd.getVerts().setData(cells);
  }
  const mapper = vtkMapper.newInstance(); mapper.setInputData(pd);
  const actor = vtkActor.newInstance(); actor.setMapper(mapper);
  actor.getProperty().setColor(...color);
  actor.getProperty().setPointSize(size);
  actor.getProperty().setLineWidth(size);
  return actor;
}

export async function view3dPage(main, [jobId]) {
  const status = h('p', { id: 'view3d-status', role: 'status', 'aria-live': 'polite' }, 'Loading…');
  const container = h('div.view3d', { id: 'view3d', tabindex: '0', 'aria-label': '3D view: drag to rotate, wheel to zoom, shift-drag to pan' });
  const controls = h('div.controls', {});
  const plots = h('div', {}, stateLine('The quality report loads with the scene…'));
  main.replaceChildren(h('p', {}, h('a', { href: `#/jobs/${jobId}` }, '← Job'), ' · ', h('a', { href: `#/jobs/${jobId}/reslice` }, 'Reslice view')),
    h('h1', {}, `Reconstruction of job #${jobId}`), status, container, controls, h('h2', {}, 'Quality report'), plots);

  // Without WebGL vtk.js fails deep inside; say so in words (the reslice view needs none).
  const probe = document.createElement('canvas');
  if (!(probe.getContext('webgl2') || probe.getContext('webgl'))) {
    status.replaceWith(stateLine('This browser cannot draw the 3D scene: WebGL is unavailable (turn on hardware acceleration or WebGL in its settings). The reslice view works without it.', 'error'));
    return;
  }
  const rec = await loadReconstruction(jobId, (t) => { status.textContent = t; });
  status.textContent = 'Building the scene…';
  const grw = vtkGenericRenderWindow.newInstance({ background: [0.06, 0.08, 0.11], listenWindowResize: true });
  grw.setContainer(container);
  grw.resize();
  const renderer = grw.getRenderer();
  const rw = grw.getRenderWindow();

  const small = downsample(rec.volume);
  const volActor = vtkVolume.newInstance();
  const volMapper = vtkVolumeMapper.newInstance();
  volMapper.setInputData(imageData(small));
  volMapper.setSampleDistance(Math.min(...small.spacing));
  volActor.setMapper(volMapper);
  const ctf = vtkColorTransferFunction.newInstance();
  ctf.addRGBPoint(0, 0, 0, 0); ctf.addRGBPoint(128, 0.9, 0.75, 0.6); ctf.addRGBPoint(255, 1, 1, 1);
  const otf = vtkPiecewiseFunction.newInstance();
  otf.addPoint(0, 0); otf.addPoint(30, 0); otf.addPoint(255, 0.5);
  volActor.getProperty().setRGBTransferFunction(0, ctf);
  volActor.getProperty().setScalarOpacity(0, otf);
  volActor.getProperty().setInterpolationTypeToLinear();
  renderer.addVolume(volActor);

  const full = imageData(rec.volume);
  const slices = ['I', 'J', 'K'].map((mode, axis) => {
    const m = vtkImageMapper.newInstance();
    m.setInputData(full);
    m.setSlicingMode(vtkImageMapper.SlicingMode[mode]);
    m.setSlice(Math.floor(rec.volume.dims[axis] / 2));
    const actor = vtkImageSlice.newInstance(); actor.setMapper(m);
    actor.getProperty().setColorWindow(255); actor.getProperty().setColorLevel(127);
    renderer.addActor(actor);
    return { m, actor, axis };
  });

  const extras = [];
  if (rec.skin && rec.skin.points.length) { const a = polyActor(rec.skin.points, { color: [0.2, 0.9, 0.4], size: 3 }); renderer.addActor(a); extras.push(['Skin map points', a]); }
  const tracked = (rec.poses ? rec.poses.frames : []).filter((f) => f.tracked && f.T_world_image);
  if (tracked.length > 1) {
    const pts = new Float32Array(tracked.flatMap((f) => column(f.T_world_image, 3)));
    const a = polyActor(pts, { lines: true, color: [1, 0.35, 0.1], size: 3 }); renderer.addActor(a); extras.push(['Probe trajectory', a]);
  }
  renderer.resetCamera();
  rw.render();

  const toggle = (label, set, id) => h('label', {}, h('input', { type: 'checkbox', checked: true, id, onchange: (e) => { set(e.target.checked); rw.render(); } }), label);
  controls.replaceChildren(
    toggle('Volume rendering', (v) => volActor.setVisibility(v), 'show-volume'),
    toggle('Orthogonal slices', (v) => slices.forEach((s) => s.actor.setVisibility(v)), 'show-slices'),
    ...extras.map(([label, a], i) => toggle(label, (v) => a.setVisibility(v), `show-extra-${i}`)),
    ...slices.map((s) => h('label', {}, `${'XYZ'[s.axis]} slice`, h('input', {
      type: 'range', min: 0, max: rec.volume.dims[s.axis] - 1, value: s.m.getSlice(), id: `slice-${'xyz'[s.axis]}`,
      oninput: (e) => { s.m.setSlice(Number(e.target.value)); rw.render(); },
    }))),
    ...[['Front', [0, -1, 0], [0, 0, 1]], ['Top', [0, 0, 1], [0, 1, 0]], ['Side', [1, 0, 0], [0, 0, 1]]].map(([name, dir, up]) => h('button.secondary', {
      type: 'button', onclick: () => {
        const cam = renderer.getActiveCamera(); const fp = cam.getFocalPoint();
        cam.setPosition(fp[0] + dir[0], fp[1] + dir[1], fp[2] + dir[2]); cam.setViewUp(...up); renderer.resetCamera(); rw.render();
      },
    }, name)),
    h('button.secondary', { type: 'button', id: 'reset-camera', onclick: () => { renderer.resetCamera(); rw.render(); } }, 'Reset camera'));
  // Arrow keys orbit, +/- zoom, for keyboard users of the canvas.
  container.addEventListener('keydown', (e) => {
    const cam = renderer.getActiveCamera();
    const step = e.shiftKey ? 15 : 5;
    if (e.key === 'ArrowLeft') cam.azimuth(-step); else if (e.key === 'ArrowRight') cam.azimuth(step);
    else if (e.key === 'ArrowUp') cam.elevation(step); else if (e.key === 'ArrowDown') cam.elevation(-step);
    else if (e.key === '+' || e.key === '=') cam.zoom(1.1); else if (e.key === '-') cam.zoom(1 / 1.1);
    else return;
    e.preventDefault(); cam.orthogonalizeViewUp(); renderer.resetCameraClippingRange(); rw.render();
  });

  const d = rec.volume.dims;
  status.textContent = `Ready: volume ${d.join('×')} voxels at ${rec.volume.spacing[0]} mm, ${rec.skin ? rec.skin.points.length / 3 : 0} skin map points, ${tracked.length} tracked poses.`;
  status.dataset.ready = 'true';
  plots.replaceChildren(rec.report ? reportPlots(rec.report) : stateLine('This job has no report.json.'));
  return () => grw.delete();
}
