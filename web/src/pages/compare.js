// Visit comparison: one plane, resliced in two visits side by side. When the second visit was
// relocalized into the first, the server keeps its volume in the first visit's frame too
// (first_visit_volume.mha) and both are resliced on the very same plane; with only a stored
// transform the plane is carried into the second visit's frame; otherwise each visit is
// resliced in its own frame and the page says so.
import { api, artifactsByName, request } from '../api.js';
import { h, stateLine } from '../dom.js';
import { baseFrame, createResliceView, planeFrom, planeKeys } from '../reslice_view.js';
import { volumeGeometry } from './reslice.js';

async function reconstructionOfVisit(visit) {
  const { sessions } = await api.get(`/visits/${visit.id}/sessions`);
  for (const s of sessions.slice().reverse()) {
    const { jobs } = await api.get(`/jobs?session_id=${s.id}&state=succeeded`);
    const job = jobs.find((j) => j.kind === 'reconstruct');
    if (job) return job;
  }
  return null;
}

const apply4 = (m, p, w) => [0, 1, 2].map((r) => m[4 * r] * p[0] + m[4 * r + 1] * p[1] + m[4 * r + 2] * p[2] + w * m[4 * r + 3]);
function invertRigid(m) {
  const R = [[m[0], m[1], m[2]], [m[4], m[5], m[6]], [m[8], m[9], m[10]]], t = [m[3], m[7], m[11]];
  const out = new Array(16).fill(0); out[15] = 1;
  for (let r = 0; r < 3; r++) { for (let c = 0; c < 3; c++) out[4 * r + c] = R[c][r]; out[4 * r + 3] = -(R[0][r] * t[0] + R[1][r] * t[1] + R[2][r] * t[2]); }
  return out;
}

export async function comparePage(main, [patientId], query) {
  const [patient, { visits }, maps] = await Promise.all([api.get(`/patients/${patientId}`), api.get(`/patients/${patientId}/visits`), api.get(`/patients/${patientId}/skin-maps`)]);
  main.replaceChildren(stateLine('Finding each visit’s reconstruction…'));
  const withJobs = [];
  for (const v of visits) { const job = await reconstructionOfVisit(v); if (job) withJobs.push({ visit: v, job }); }
  if (withJobs.length < 2) {
    main.replaceChildren(h('h1', {}, `Compare visits of ${patient.external_id}`), stateLine(`Comparison needs two visits with a finished reconstruction; this patient has ${withJobs.length}.`, 'error'));
    return;
  }
  const pick = (name, idx) => h('select', { id: `visit-${name}`, 'aria-label': `Visit ${name}` }, ...withJobs.map((x, i) => h('option', { value: i, selected: i === idx }, `Visit ${x.visit.visit_number} (job #${x.job.id})`)));
  const selA = pick('a', Number(query.get('a') || 0)), selB = pick('b', Number(query.get('b') || 1));
  const panes = h('div.row', { id: 'compare-panes' }, stateLine('Loading both volumes…'));
  const note = h('p', { id: 'compare-note', role: 'status' });
  const state = { offset: 0, tiltU: 0, tiltV: 0 };
  const readout = h('p', { id: 'compare-readout' });
  let views = [];

  const build = async () => {
    panes.replaceChildren(stateLine('Loading both volumes…'));
    const chosen = [withJobs[Number(selA.value)], withJobs[Number(selB.value)]];
    const infos = await Promise.all(chosen.map(async ({ job }) => {
      const a = await artifactsByName(job.id);
      const [geom, poses] = await Promise.all([volumeGeometry(a['volume.mha']), a['poses.json'] ? request('GET', `/artifacts/${a['poses.json'].id}/content`) : null]);
      return { a, geom, poses };
    }));
    const baseA = baseFrame(infos[0].geom, infos[0].poses);
    const t = maps.visit_transforms.find((x) => x.from_visit_id === chosen[0].visit.id && x.to_visit_id === chosen[1].visit.id);
    const tBack = maps.visit_transforms.find((x) => x.from_visit_id === chosen[1].visit.id && x.to_visit_id === chosen[0].visit.id);
    const m = t ? t.transform : tBack ? invertRigid(tBack.transform) : null;
    const residual = (x) => (x && x.residual_mm != null ? ` (residual ${x.residual_mm.toFixed(2)} mm)` : '');
    let baseB;
    let volumeB = infos[1].a['volume.mha'];
    if (tBack && infos[1].a['first_visit_volume.mha']) {
      baseB = baseA;
      volumeB = infos[1].a['first_visit_volume.mha'];
      note.textContent = `Visit ${chosen[1].visit.visit_number}'s volume is shown in visit ${chosen[0].visit.visit_number}'s frame, placed by the relocalization transform${residual(tBack)}: one plane through both.`;
      note.className = 'ok';
    } else if (m) {
      baseB = { center: apply4(m, baseA.center, 1), u: apply4(m, baseA.u, 0), v: apply4(m, baseA.v, 0), n: apply4(m, baseA.n, 0) };
      note.textContent = `The plane is carried into visit ${chosen[1].visit.visit_number} by the relocalization transform${residual(t || tBack)}.`;
      note.className = 'ok';
    } else {
      baseB = baseFrame(infos[1].geom, infos[1].poses);
      note.textContent = 'No relocalization between these visits yet: each is resliced in its own frame through its middle ultrasound image, so anatomy may not line up.';
      note.className = 'error';
    }
    const pixelMm = Math.min(10, Math.max(0.01, Math.max(...infos[0].geom.size, ...infos[1].geom.size) / 384));
    const apply = () => {
      readout.textContent = `Offset ${state.offset.toFixed(1)} mm, tilt ${state.tiltU.toFixed(0)}° / ${state.tiltV.toFixed(0)}° (same in both)`;
      views[0].setPlane(planeFrom(baseA, state)); views[1].setPlane(planeFrom(baseB, state));
    };
    const volumes = [infos[0].a['volume.mha'], volumeB];
    views = infos.map((info, i) => createResliceView({ artifactId: volumes[i].id, pixelMm, label: `Visit ${chosen[i].visit.visit_number}`, onPlaneKey: planeKeys(state, () => apply()) }));
    views.forEach((v, i) => { v.canvas.id = `compare-canvas-${i}`; });
    panes.replaceChildren(...views.map((v, i) => h('figure', {}, h('figcaption', {}, `Visit ${chosen[i].visit.visit_number}${chosen[i].visit.label ? ` — ${chosen[i].visit.label}` : ''}`), h('div.reslice-wrap', {}, v.canvas), v.status)));
    apply();
  };
  selA.addEventListener('change', build); selB.addEventListener('change', build);
  main.replaceChildren(h('p', {}, h('a', { href: `#/patients/${patientId}` }, '← Patient')), h('h1', {}, `Compare visits of ${patient.external_id}`),
    h('div.card.controls', {}, selA, ' vs ', selB, readout, note, h('p.state', {}, 'Focus either image: arrows move and tilt the shared plane.')), panes);
  await build();
}
