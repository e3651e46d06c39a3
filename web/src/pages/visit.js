import { api } from '../api.js';
import { fmtBytes, h, stateLine } from '../dom.js';
import { uploadBundle } from '../upload.js';

function problemList(problems) {
  return h('ul.problems', { 'aria-label': 'Validator problems' },
    ...problems.map((p) => h('li', {}, h('code', {}, p.location), ': ', p.message)));
}

export async function visitPage(main, [visitId]) {
  const visit = await api.get(`/visits/${visitId}`);
  const { sessions } = await api.get(`/visits/${visitId}/sessions`);
  const sessionRows = h('tbody');
  for (const s of sessions) {
    const jobsCell = h('td', {}, 'loading…');
    sessionRows.append(h('tr', {}, h('td', {}, `#${s.id}`), h('td', {}, String(s.frames)), h('td', {}, fmtBytes(s.bundle_size)), jobsCell));
    api.get(`/jobs?session_id=${s.id}`).then(({ jobs }) => {
      jobsCell.replaceChildren(...(jobs.length ? jobs.map((j) => h('span', {}, h('a', { href: `#/jobs/${j.id}` }, `${j.kind} #${j.id}: ${j.state}`), ' ')) : ['no job']));
    }).catch((e) => { jobsCell.textContent = e.message; });
  }
  if (!sessions.length) sessionRows.append(h('tr', {}, h('td', { colspan: 4 }, 'No session uploaded yet.')));

  const file = h('input', { id: 'bundle', type: 'file', accept: '.tar,.gz,.tgz,.zip', required: true });
  const bar = h('progress', { id: 'upload-progress', max: 1, value: 0, 'aria-label': 'Upload progress' });
  const pct = h('span', { id: 'upload-percent' }, '');
  const status = h('div', { id: 'upload-status', 'aria-live': 'polite' });
  const button = h('button', { type: 'submit' }, 'Upload and reconstruct');
  const form = h('form.card', {
    onsubmit: async (ev) => {
      ev.preventDefault();
      const f = file.files[0];
      if (!f) return;
      button.disabled = true;
      try {
        const accepted = await uploadBundle(visitId, f, {
          onProgress: (done, total) => { bar.max = total; bar.value = done; pct.textContent = `${Math.floor((100 * done) / total)} % (${fmtBytes(done)} of ${fmtBytes(total)})`; },
          onState: (text) => status.replaceChildren(stateLine(text)),
        });
        const job = accepted.job;
        status.replaceChildren(h('p.ok', { role: 'status' }, `Accepted: session #${accepted.session ? accepted.session.id : '?'}`,
          job ? h('span', {}, ', ', h('a', { href: `#/jobs/${job.id}` }, `reconstruction job #${job.id}`)) : ''));
        if (job) location.hash = `#/jobs/${job.id}`;
      } catch (e) {
        status.replaceChildren(stateLine(e.problems.length ? `${f.name} was rejected:` : `Upload failed: ${e.message}`, 'error'),
          e.problems.length ? problemList(e.problems) : '');
      } finally { button.disabled = false; }
    },
  }, h('h2', {}, 'Upload a session bundle'), h('label', { for: 'bundle' }, 'Bundle (.tar, .tar.gz or .zip)'), ' ', file, ' ', button,
  h('div', {}, bar, pct), status);

  main.replaceChildren(
    h('p', {}, h('a', { href: `#/patients/${visit.patient_id}` }, '← Patient')),
    h('h1', {}, `Visit ${visit.visit_number}${visit.label ? ` — ${visit.label}` : ''}`),
    h('div.card', {}, h('h2', {}, 'Sessions'), h('table', {}, h('thead', {}, h('tr', {}, h('th', {}, 'Session'), h('th', {}, 'Frames'), h('th', {}, 'Bundle'), h('th', {}, 'Jobs'))), sessionRows)),
    form);
}
