// Fetches a reconstruct job's artifacts for display, reporting each step.
import { artifactsByName, request } from './api.js';
import { fmtBytes } from './dom.js';
import { readMha } from './mha.js';
import { readSkinMapPoints } from './skin_map_bin.js';

export async function loadReconstruction(jobId, onState, { volume = true } = {}) {
  onState('Listing the results…');
  const a = await artifactsByName(jobId);
  if (!a['volume.mha']) throw new Error(`job ${jobId} has no volume.mha (has: ${Object.keys(a).join(', ') || 'nothing'})`);
  const get = (name, as) => request('GET', `/artifacts/${a[name].id}/content`, { as });
  onState('Downloading poses and report…');
  const [poses, report] = await Promise.all([a['poses.json'] ? get('poses.json', 'json') : null, a['report.json'] ? get('report.json', 'json') : null]);
  let skin = null;
  if (a['skin_map.bin']) {
    onState(`Downloading the skin map (${fmtBytes(a['skin_map.bin'].size)})…`);
    skin = readSkinMapPoints(await get('skin_map.bin', 'arraybuffer'));
  }
  let vol = null;
  if (volume) {
    onState(`Downloading the volume (${fmtBytes(a['volume.mha'].size)})…`);
    const buf = await get('volume.mha', 'arraybuffer');
    onState('Decoding the volume…');
    vol = await readMha(buf);
  }
  return { artifacts: a, poses, report, skin, volume: vol };
}

// Column k of a row-major 4x4.
export const column = (m, k) => [m[k], m[4 + k], m[8 + k]];
