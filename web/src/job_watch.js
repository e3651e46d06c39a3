// Live job state: the WebSocket at /api/v1/ws when the server accepts it from a browser,
// else polling GET /jobs/{id}. Browsers cannot set an Authorization header on a WebSocket
// upgrade, and the server authenticates the upgrade only by that header, so today the
// socket is refused and polling carries the updates.
import { api } from './api.js';

const FINAL = new Set(['succeeded', 'failed', 'cancelled']);

export function watchJob(jobId, onJob, onTransport = () => {}) {
  let stopped = false;
  let timer = null;
  let ws = null;
  const poll = async () => {
    if (stopped) return;
    try {
      const job = await api.get(`/jobs/${jobId}`);
      onJob(job);
      timer = setTimeout(poll, FINAL.has(job.state) ? 3000 : 500);
    } catch (e) {
      onTransport(`polling failed: ${e.message}; retrying`);
      timer = setTimeout(poll, 2000);
    }
  };
  try {
    const url = new URL('api/v1/ws', location.href);
    url.protocol = url.protocol === 'https:' ? 'wss:' : 'ws:';
    ws = new WebSocket(url);
    let live = false;
    ws.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      if (msg.type === 'hello') { live = true; onTransport('live over WebSocket'); ws.send(JSON.stringify({ type: 'subscribe', job_id: jobId })); }
      if (msg.job && msg.job.id === jobId) onJob(msg.job);
    };
    ws.onclose = () => { if (!stopped) { onTransport(live ? 'WebSocket closed; polling' : 'live by polling (WebSocket refused)'); poll(); } };
  } catch {
    poll();
  }
  return () => { stopped = true; clearTimeout(timer); if (ws) ws.close(); };
}

export const isFinal = (state) => FINAL.has(state);
