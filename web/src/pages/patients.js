import { api } from '../api.js';
import { h, stateLine } from '../dom.js';

export async function patientsPage(main) {
  const { patients } = await api.get('/patients');
  const search = h('input', { id: 'patient-search', type: 'search', placeholder: 'Search by identifier', 'aria-label': 'Search patients' });
  const tbody = h('tbody');
  const draw = () => {
    const q = search.value.trim().toLowerCase();
    const rows = patients.filter((p) => p.external_id.toLowerCase().includes(q));
    tbody.replaceChildren(...(rows.length ? rows.map((p) => h('tr', {},
      h('td', {}, h('a', { href: `#/patients/${p.id}` }, p.external_id)),
      h('td', {}, p.created_at))) : [h('tr', {}, h('td', { colspan: 2 }, patients.length ? 'No patient matches.' : 'No patients yet: add one below.'))]));
  };
  search.addEventListener('input', draw);
  const idInput = h('input', { id: 'new-patient', required: true, maxlength: 200 });
  const msg = h('div', { 'aria-live': 'polite' });
  const form = h('form.card', {
    onsubmit: async (ev) => {
      ev.preventDefault();
      msg.replaceChildren(stateLine('Adding…'));
      try {
        const p = await api.post('/patients', { external_id: idInput.value.trim() });
        location.hash = `#/patients/${p.id}`;
      } catch (e) { msg.replaceChildren(stateLine(e.message, 'error')); }
    },
  }, h('label', { for: 'new-patient' }, 'New patient identifier'), ' ', idInput, ' ', h('button', { type: 'submit' }, 'Add patient'), msg);
  draw();
  main.replaceChildren(h('h1', {}, 'Patients'), h('div.card', {}, search,
    h('table', {}, h('thead', {}, h('tr', {}, h('th', {}, 'Patient'), h('th', {}, 'Added'))), tbody)), form);
}

// The longitudinal view: every visit of the patient with its sessions and latest jobs.
export async function patientPage(main, [patientId]) {
  const [patient, { visits }] = await Promise.all([api.get(`/patients/${patientId}`), api.get(`/patients/${patientId}/visits`)]);
  const list = h('tbody');
  for (const v of visits) {
    const cell = h('td', {}, 'loading…');
    list.append(h('tr', {}, h('td', {}, h('a', { href: `#/visits/${v.id}` }, `Visit ${v.visit_number}`)),
      h('td', {}, v.label || '—'), h('td', {}, v.scanned_at || v.created_at), cell));
    api.get(`/visits/${v.id}/sessions`).then(({ sessions }) => {
      cell.textContent = sessions.length ? `${sessions.length} session(s), ${sessions.reduce((n, s) => n + s.frames, 0)} frames` : 'no session yet';
    }).catch((e) => { cell.textContent = e.message; });
  }
  if (!visits.length) list.append(h('tr', {}, h('td', { colspan: 4 }, 'No visits yet: add the first below.')));
  const label = h('input', { id: 'visit-label', maxlength: 200, placeholder: 'e.g. baseline' });
  const msg = h('div', { 'aria-live': 'polite' });
  const form = h('form.card', {
    onsubmit: async (ev) => {
      ev.preventDefault();
      msg.replaceChildren(stateLine('Adding…'));
      try {
        const v = await api.post(`/patients/${patientId}/visits`, { label: label.value.trim(), scanned_at: new Date().toISOString() });
        location.hash = `#/visits/${v.id}`;
      } catch (e) { msg.replaceChildren(stateLine(e.message, 'error')); }
    },
  }, h('label', { for: 'visit-label' }, 'New visit label'), ' ', label, ' ', h('button', { type: 'submit' }, 'Add visit'), msg);
  main.replaceChildren(
    h('p', {}, h('a', { href: '#/patients' }, '← Patients')),
    h('h1', {}, `Patient ${patient.external_id}`),
    h('div.card', {}, h('h2', {}, 'Visits over time'),
      h('table', {}, h('thead', {}, h('tr', {}, h('th', {}, 'Visit'), h('th', {}, 'Label'), h('th', {}, 'Scanned'), h('th', {}, 'Sessions'))), list),
      visits.length >= 2 ? h('p', {}, h('a', { href: `#/patients/${patientId}/compare` }, 'Compare two visits')) : h('p.state', {}, 'Comparison needs two visits.')),
    form);
}
