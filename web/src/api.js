// Thin client for the REST API under /api/v1 (api/openapi.yaml). Errors carry the
// server's code, message and, for rejected uploads, the validator's problems.
export class ApiError extends Error {
  constructor(status, body) {
    super((body && body.message) || `HTTP ${status}`);
    this.status = status;
    this.code = body && body.error;
    this.problems = (body && body.problems) || [];
  }
}

const TOKEN_KEY = 'skinmap.token';
export const token = {
  get: () => sessionStorage.getItem(TOKEN_KEY),
  set: (t) => sessionStorage.setItem(TOKEN_KEY, t),
  clear: () => sessionStorage.removeItem(TOKEN_KEY),
};

export async function request(method, path, { json, body, headers = {}, as = 'json', bearer = token.get() } = {}) {
  const h = { ...headers };
  if (bearer) h.Authorization = `Bearer ${bearer}`;
  if (json !== undefined) { h['Content-Type'] = 'application/json'; body = JSON.stringify(json); }
  let res;
  try {
    res = await fetch(`api/v1${path}`, { method, headers: h, body });
  } catch (e) {
    throw new ApiError(0, { error: 'network', message: `the server could not be reached (${e.message})` });
  }
  if (!res.ok) {
    let b = null;
    try { b = await res.json(); } catch { /* not JSON */ }
    throw new ApiError(res.status, b);
  }
  if (as === 'json') return res.json();
  if (as === 'blob') return res.blob();
  return res.arrayBuffer();
}

export const api = {
  get: (p, o) => request('GET', p, o),
  post: (p, json) => request('POST', p, { json }),
};

// Artifacts of a job by file name, e.g. {"volume.mha": {...}}.
export async function artifactsByName(jobId) {
  const { artifacts } = await api.get(`/jobs/${jobId}/artifacts`);
  return Object.fromEntries(artifacts.map((a) => [a.name, a]));
}
