// Hash router: each page renders into <main> and may return a cleanup function.
import { token } from './api.js';
import { h, stateLine } from './dom.js';
import { signinPage } from './pages/signin.js';
import { patientsPage, patientPage } from './pages/patients.js';
import { visitPage } from './pages/visit.js';
import { jobsPage, jobPage } from './pages/jobs.js';
import { view3dPage } from './pages/view3d.js';
import { reslicePage } from './pages/reslice.js';
import { comparePage } from './pages/compare.js';

const routes = [
  [/^\/signin$/, signinPage],
  [/^\/patients$/, patientsPage],
  [/^\/patients\/(\d+)$/, patientPage],
  [/^\/visits\/(\d+)$/, visitPage],
  [/^\/jobs$/, jobsPage],
  [/^\/jobs\/(\d+)$/, jobPage],
  [/^\/jobs\/(\d+)\/3d$/, view3dPage],
  [/^\/jobs\/(\d+)\/reslice$/, reslicePage],
  [/^\/patients\/(\d+)\/compare$/, comparePage],
];

const main = document.getElementById('main');
let cleanup = null;

function renderNav() {
  const nav = document.getElementById('nav');
  if (!token.get()) { nav.replaceChildren(); return; }
  nav.replaceChildren(
    h('a', { href: '#/patients' }, 'Patients'),
    h('a', { href: '#/jobs' }, 'Jobs'),
    h('button', { type: 'button', onclick: () => { token.clear(); location.hash = '#/signin'; } }, 'Sign out'),
  );
}

async function route() {
  if (cleanup) { try { cleanup(); } catch { /* page already gone */ } cleanup = null; }
  const [path, query = ''] = (location.hash.slice(1) || '/patients').split('?');
  if (!token.get() && path !== '/signin') { location.hash = '#/signin'; return; }
  renderNav();
  for (const [re, page] of routes) {
    const m = path.match(re);
    if (!m) continue;
    main.replaceChildren(stateLine('Loading…'));
    try {
      cleanup = (await page(main, m.slice(1).map(Number), new URLSearchParams(query))) || null;
    } catch (e) {
      if (e.status === 401) { token.clear(); location.hash = '#/signin'; return; }
      main.replaceChildren(h('h1', {}, 'Something went wrong'), stateLine(e.message, 'error'));
    }
    // Keyboard users land on the new page, unless the page focused a field itself.
    if (!main.contains(document.activeElement)) main.focus({ preventScroll: true });
    return;
  }
  main.replaceChildren(h('h1', {}, 'Not found'), stateLine(`No page ${path}.`, 'error'), h('a', { href: '#/patients' }, 'Back to patients'));
}

window.addEventListener('hashchange', route);
route();
