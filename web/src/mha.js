// MetaImage (.mha, one file) reader: the header's keys, then raw or zlib-compressed voxels.
const TYPES = {
  MET_UCHAR: Uint8Array, MET_CHAR: Int8Array, MET_USHORT: Uint16Array, MET_SHORT: Int16Array,
  MET_UINT: Uint32Array, MET_INT: Int32Array, MET_FLOAT: Float32Array, MET_DOUBLE: Float64Array,
};

function parseHeader(bytes) {
  const text = new TextDecoder('latin1').decode(bytes.subarray(0, Math.min(bytes.length, 8192)));
  const marker = text.search(/ElementDataFile\s*=\s*LOCAL\s*\r?\n/);
  if (marker < 0) throw new Error('volume.mha: no "ElementDataFile = LOCAL" line; only single-file MetaImage is read');
  const headerEnd = marker + text.slice(marker).indexOf('\n') + 1;
  const fields = {};
  for (const line of text.slice(0, headerEnd).split(/\r?\n/)) {
    const eq = line.indexOf('=');
    if (eq > 0) fields[line.slice(0, eq).trim()] = line.slice(eq + 1).trim();
  }
  return { fields, headerEnd };
}

const nums = (s) => s.split(/\s+/).map(Number);

async function inflate(bytes) {
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('deflate'));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

export async function readMha(buffer) {
  const bytes = new Uint8Array(buffer);
  const { fields, headerEnd } = parseHeader(bytes);
  const dims = nums(fields.DimSize || '');
  if (dims.length !== 3 || dims.some((d) => !(d > 0))) throw new Error(`volume.mha: DimSize "${fields.DimSize}" is not three sizes`);
  const Type = TYPES[fields.ElementType];
  if (!Type) throw new Error(`volume.mha: ElementType ${fields.ElementType} is not supported`);
  if ((fields.ElementNumberOfChannels || '1') !== '1') throw new Error('volume.mha: only one channel is supported');
  let raw = bytes.subarray(headerEnd);
  if (/^true$/i.test(fields.CompressedData || '')) raw = await inflate(raw);
  const count = dims[0] * dims[1] * dims[2];
  if (raw.byteLength < count * Type.BYTES_PER_ELEMENT) throw new Error(`volume.mha: ${raw.byteLength} bytes of voxels, ${count * Type.BYTES_PER_ELEMENT} expected`);
  const copy = raw.slice(0, count * Type.BYTES_PER_ELEMENT);
  return {
    dims,
    spacing: nums(fields.ElementSpacing || '1 1 1'),
    origin: nums(fields.Offset || fields.Origin || '0 0 0'),
    direction: nums(fields.TransformMatrix || '1 0 0 0 1 0 0 0 1'),
    data: new Type(copy.buffer),
  };
}

// Every f-th voxel along each axis (f chosen so no side exceeds maxSide): keeps volume
// rendering interactive on laptops and software WebGL.
export function downsample(vol, maxSide = 160) {
  const f = Math.max(1, Math.ceil(Math.max(...vol.dims) / maxSide));
  if (f === 1) return vol;
  const [nx, ny, nz] = vol.dims;
  const d = [Math.ceil(nx / f), Math.ceil(ny / f), Math.ceil(nz / f)];
  const out = new vol.data.constructor(d[0] * d[1] * d[2]);
  let o = 0;
  for (let z = 0; z < nz; z += f) for (let y = 0; y < ny; y += f) {
    const row = (z * ny + y) * nx;
    for (let x = 0; x < nx; x += f) out[o++] = vol.data[row + x];
  }
  return { ...vol, dims: d, spacing: vol.spacing.map((s) => s * f), data: out };
}

// Geometry from the header alone (fetched with a Range request): centre and extent in mm.
// Voxel (i,j,k) lies at Offset + TransformMatrix (row-major) * (i sx, j sy, k sz), so a volume
// re-expressed in another visit's frame (first_visit_volume.mha) has a rotated matrix.
export function mhaGeometry(headerBuffer) {
  const { fields } = parseHeader(new Uint8Array(headerBuffer));
  const dims = nums(fields.DimSize || ''), spacing = nums(fields.ElementSpacing || '1 1 1'), origin = nums(fields.Offset || fields.Origin || '0 0 0');
  const d = nums(fields.TransformMatrix || '1 0 0 0 1 0 0 0 1');
  const size = dims.map((n, i) => (n - 1) * spacing[i]);
  const half = size.map((s) => s / 2);
  const center = [0, 1, 2].map((r) => origin[r] + d[3 * r] * half[0] + d[3 * r + 1] * half[1] + d[3 * r + 2] * half[2]);
  return { dims, spacing, origin, direction: d, size, center };
}
