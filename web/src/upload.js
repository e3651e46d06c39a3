// Resumable chunked upload (POST /visits/{id}/uploads, then PUT chunks at Upload-Offset).
// The upload id is remembered per visit and checksum, so picking the same file again after
// a dropped connection or a reload resumes from the offset the server holds.
import { ApiError, api, token } from './api.js';

const CHUNK = 1 << 20;  // small enough for a smooth progress bar, large enough to be cheap
const MAX_RETRIES = 8;

async function sha256Hex(file) {
  const digest = await crypto.subtle.digest('SHA-256', await file.arrayBuffer());
  return [...new Uint8Array(digest)].map((b) => b.toString(16).padStart(2, '0')).join('');
}

function putChunk(uploadId, offset, blob, onLoaded) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open('PUT', `api/v1/uploads/${uploadId}`);
    xhr.setRequestHeader('Authorization', `Bearer ${token.get()}`);
    xhr.setRequestHeader('Upload-Offset', String(offset));
    xhr.setRequestHeader('Content-Type', 'application/octet-stream');
    xhr.upload.onprogress = (e) => onLoaded(e.loaded);
    xhr.onerror = () => reject(new ApiError(0, { error: 'network', message: 'the connection dropped' }));
    xhr.ontimeout = xhr.onerror;
    xhr.onload = () => {
      let body = null;
      try { body = JSON.parse(xhr.responseText); } catch { /* empty */ }
      if (xhr.status >= 200 && xhr.status < 300) resolve({ status: xhr.status, body });
      else reject(new ApiError(xhr.status, body));
    };
    xhr.send(blob);
  });
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Returns the UploadAccepted body ({upload, session, job}); throws ApiError (with problems
// when the validator rejected the bundle).
export async function uploadBundle(visitId, file, { onProgress = () => {}, onState = () => {}, thenQueue = 'reconstruct' } = {}) {
  onState('Computing the checksum…');
  const sha256 = await sha256Hex(file);
  const key = `skinmap.upload.${visitId}.${sha256}`;
  let upload = null;
  const remembered = localStorage.getItem(key);
  if (remembered) {
    try {
      upload = await api.get(`/uploads/${remembered}`);
      if (upload.state === 'ready') {
        localStorage.removeItem(key);
        onProgress(file.size, file.size);
        return { upload, session: upload.session_id ? await api.get(`/sessions/${upload.session_id}`) : null, job: null };
      }
      if (upload.state !== 'receiving') upload = null;
      else onState(`Resuming at ${upload.offset} of ${file.size} bytes…`);
    } catch { upload = null; }
  }
  if (!upload) {
    upload = await api.post(`/visits/${visitId}/uploads`, { size: file.size, sha256, filename: file.name, then_queue: thenQueue });
    localStorage.setItem(key, String(upload.id));
  }
  const chunk = Math.max(1, Math.min(CHUNK, upload.max_chunk_bytes || CHUNK));
  let offset = upload.offset;
  let retries = 0;
  onProgress(offset, file.size);
  for (;;) {
    const end = Math.min(file.size, offset + chunk);
    onState(end === file.size ? 'Sending the last part; the server then validates the bundle…' : 'Uploading…');
    try {
      const { status, body } = await putChunk(upload.id, offset, file.slice(offset, end), (n) => onProgress(offset + n, file.size));
      retries = 0;
      if (status === 201) {
        localStorage.removeItem(key);
        onProgress(file.size, file.size);
        return body;
      }
      offset = body.offset;
      onProgress(offset, file.size);
    } catch (e) {
      if (e.status === 422) { localStorage.removeItem(key); throw e; }
      if (e.status !== 0 && e.status !== 409 && e.status < 500) throw e;
      if (++retries > MAX_RETRIES) throw e;
      onState(`Connection problem (${e.message}); resuming in ${retries} s…`);
      await sleep(1000 * retries);
      try { offset = (await api.get(`/uploads/${upload.id}`)).offset; } catch { /* retry the same offset */ }
    }
  }
}
