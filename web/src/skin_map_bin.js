// skin_map.bin reader (engine/slam/skin_map_file.h, version 1): only the valid map points
// are needed for display; keyframes are skipped by their fixed per-keypoint size.
const KEYPOINT_BYTES = 4 * 5 + 4 + 8 * 2 + 128 + 4;

export function readSkinMapPoints(buffer) {
  const v = new DataView(buffer);
  const magic = new TextDecoder().decode(new Uint8Array(buffer, 0, 7));
  if (magic !== 'SKINMAP') throw new Error('skin_map.bin: wrong magic');
  const version = v.getUint32(8, true);
  if (version !== 1) throw new Error(`skin_map.bin: version ${version} is not read by this client`);
  const metric = (v.getUint32(12, true) & 1) === 1;
  let p = 16 + 8 + 8 * 9 + 8 * 5;
  const keyframes = v.getUint32(p, true); p += 4;
  for (let k = 0; k < keyframes; k++) {
    p += 8 + 8 * 16;
    const kps = v.getUint32(p, true); p += 4 + kps * KEYPOINT_BYTES;
  }
  const count = v.getUint32(p, true); p += 4;
  const xyz = [];
  for (let i = 0; i < count; i++) {
    const valid = v.getUint8(p); p += 1;
    const x = v.getFloat64(p, true), y = v.getFloat64(p + 8, true), z = v.getFloat64(p + 16, true); p += 24;
    const obs = v.getUint32(p, true); p += 4 + obs * 8;
    if (valid) xyz.push(x, y, z);
  }
  return { points: new Float32Array(xyz), keyframes, metric };
}
