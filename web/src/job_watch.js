// Live job state over the WebSocket at /api/v1/ws. A browser cannot set Authorization on
// a WebSocket, so the page first trades its token for a single-use ticket
// (POST /api/v1/ws-tickets) and opens /api/v1/ws?ticket=... . Only when that fails (or the
// socket drops) does it fall back to polling GET /jobs/{id}; onTransport says which one
// carries the updates, and the counts land on the transport element for the tests.
import { api } from './api.js';

const FINAL = new Set(['succeeded', 'failed', 'cancelled']);

export function watchJob(jobId, onJob, onTransport = () => {}) {
  let stopped = false;
  let timer = null;
  let ws = null;
  let polling = false;
  const counts = { ws: 0, polls: 0 };
  const report = (text, mode) => onTransport(text, mode, { ...counts });
  const poll = async () => {
    if (stopped) return;
    try {
      const job = await api.get(`/jobs/${jobId}`);
      counts.polls += 1;
      onJob(job);
      timer = setTimeout(poll, FINAL.has(job.state) ? 3000 : 500);
    } catch (e) {
      report(`polling failed: ${e.message}; retrying`, 'polling');
      timer = setTimeout(poll, 2000);
    }
  };
  const fallBack = (why) => {
    if (stopped || polling) return;
    polling = true;
    report(`live by polling (${why})`, 'polling');
    poll();
  };
  const open = async () => {
    let ticket;
    try {
      ticket = await api.post('/ws-tickets', {});
    } catch (e) {
      return fallBack(`no WebSocket ticket: ${e.message}`);
    }
    if (stopped) return;
    const url = new URL(ticket.url.replace(/^\//, ''), document.baseURI);
    url.protocol = url.protocol === 'https:' ? 'wss:' : 'ws:';
    let live = false;
    try {
      ws = new WebSocket(url);
    } catch (e) {
      return fallBack(`WebSocket not available: ${e.message}`);
    }
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch { return; }
      if (msg.type === 'hello') {
        live = true;
        ws.send(JSON.stringify({ type: 'subscribe', job_id: jobId }));
        report('live over WebSocket', 'websocket');
      } else if (msg.job && msg.job.id === jobId) {
        counts.ws += 1;
        onJob(msg.job);
        report(`live over WebSocket (${counts.ws} update${counts.ws === 1 ? '' : 's'})`, 'websocket');
      } else if (msg.type === 'error') {
        report(`WebSocket: ${msg.message}`, 'websocket');
      }
    };
    ws.onclose = (ev) => fallBack(live ? `WebSocket closed (code ${ev.code})` : 'WebSocket refused');
  };
  report('connecting…', 'connecting');
  open();
  return () => { stopped = true; clearTimeout(timer); if (ws) ws.close(); };
}

export const isFinal = (state) => FINAL.has(state);

// Views of one job can arrive out of order: an action's HTTP response can land after the
// WebSocket already delivered a later state (a cancel's "running, cancel requested" after
// "cancelled"), and drawing it would leave the page on a state no event will ever follow.
// updated_at (the database's clock, milliseconds) orders them; on a tie a final state wins.
export const isOlderView = (job, seen) => !!seen && (job.updated_at < seen.updated_at ||
  (job.updated_at === seen.updated_at && isFinal(seen.state) && !isFinal(job.state)));
