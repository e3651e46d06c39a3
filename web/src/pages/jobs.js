import { api } from '../api.js';
import { h, stateLine } from '../dom.js';
import { isFinal, isOlderView, watchJob } from '../job_watch.js';

export async function jobsPage(main) {
  const body = h('tbody');
  const draw = (jobs) => body.replaceChildren(...(jobs.length ? jobs.map((j) => h('tr', {},
    h('td', {}, h('a', { href: `#/jobs/${j.id}` }, `#${j.id}`)), h('td', {}, j.kind), h('td', {}, `session #${j.session_id}`),
    h('td', {}, j.state), h('td', {}, progressText(j)))) : [h('tr', {}, h('td', { colspan: 5 }, 'No jobs yet.'))]));
  draw((await api.get('/jobs')).jobs);
  const timer = setInterval(() => api.get('/jobs').then(({ jobs }) => draw(jobs)).catch(() => {}), 2000);
  main.replaceChildren(h('h1', {}, 'Jobs'), h('div.card', {}, h('table', {},
    h('thead', {}, h('tr', {}, h('th', {}, 'Job'), h('th', {}, 'Kind'), h('th', {}, 'Session'), h('th', {}, 'State'), h('th', {}, 'Progress'))), body)));
  return () => clearInterval(timer);
}

function progressText(j) {
  const p = j.progress || {};
  if (j.state === 'succeeded') return 'done';
  if (!p.stage) return j.state;
  return p.total ? `${p.stage} ${p.done}/${p.total}` : p.stage;
}

export async function jobPage(main, [jobId]) {
  const state = h('p', { id: 'job-state', role: 'status', 'aria-live': 'polite' }, 'Loading the job…');
  const bar = h('progress', { id: 'job-progress', max: 1, 'aria-label': 'Job progress' });
  const stage = h('p', { id: 'job-stage' });
  const transport = h('p.state', { id: 'job-transport' }, 'connecting…');
  const error = h('div', { id: 'job-error', 'aria-live': 'assertive' });
  const actions = h('div', {});
  const links = h('div', { id: 'job-links' });
  let current = null;

  const act = async (what) => {
    actions.querySelectorAll('button').forEach((b) => { b.disabled = true; });
    try { render(await api.post(`/jobs/${jobId}/${what}`, {})); } catch (e) { error.replaceChildren(stateLine(`${what} failed: ${e.message}`, 'error')); }
  };
  const render = (job) => {
    if (isOlderView(job, current)) return;
    current = job;
    state.textContent = `${job.kind} job #${job.id} on session #${job.session_id}: ${job.state}${job.cancel_requested && job.state === 'running' ? ' (cancel requested)' : ''}`;
    state.className = job.state === 'failed' ? 'error' : job.state === 'succeeded' ? 'ok' : '';
    const p = job.progress || {};
    if (job.state === 'succeeded') { bar.max = 1; bar.value = 1; } else if (p.total > 0) { bar.max = p.total; bar.value = p.done; } else bar.removeAttribute('value');
    stage.textContent = p.stage ? `Stage: ${p.stage}${p.total ? ` (${p.done} of ${p.total})` : ''}` : (job.state === 'queued' ? 'Waiting for a worker…' : '');
    error.replaceChildren(...(job.error ? [h('p.error', { role: 'alert' }, `Failed: ${job.error}`)] : []));
    actions.replaceChildren(
      ...(isFinal(job.state) ? [] : [h('button.secondary', { type: 'button', id: 'job-cancel', onclick: () => act('cancel') }, 'Cancel')]),
      ...(job.state === 'failed' || job.state === 'cancelled' ? [h('button', { type: 'button', id: 'job-retry', onclick: () => act('retry') }, 'Retry')] : []));
    if (job.state === 'succeeded' && !links.childElementCount) {
      links.replaceChildren(h('h2', {}, 'Results'), h('p', {},
        h('a', { href: `#/jobs/${job.id}/3d` }, '3D view and quality report'), ' · ',
        h('a', { href: `#/jobs/${job.id}/reslice` }, 'Reslice view')));
    }
  };
  render(await api.get(`/jobs/${jobId}`));
  main.replaceChildren(h('p', {}, h('a', { href: '#/jobs' }, '← Jobs')), h('h1', {}, `Job #${jobId}`),
    h('div.card', {}, state, bar, stage, error, actions, transport), links);
  const stop = watchJob(jobId, render, (t, mode, counts) => {
    transport.textContent = t;
    transport.dataset.mode = mode;
    transport.dataset.wsUpdates = counts.ws;
    transport.dataset.polls = counts.polls;
  });
  return () => { stop(); void current; };
}
