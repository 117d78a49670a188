// The top fifth (in x) of a .glb's meshes stretched by 25 % along x, in place
// of the stored positions (float32 VEC3 accessors); accessor min/max updated.
import fs from 'node:fs';
const [src, dst] = process.argv.slice(2);
const buf = fs.readFileSync(src);
if (buf.readUInt32LE(0) !== 0x46546c67) throw new Error(`${src}: not a .glb`);
const jsonLen = buf.readUInt32LE(12);
const gltf = JSON.parse(buf.subarray(20, 20 + jsonLen).toString('utf8'));
const binStart = 20 + jsonLen + 8;
const bin = Buffer.from(buf.subarray(binStart, binStart + buf.readUInt32LE(20 + jsonLen)));
const views = [];
for (const mesh of gltf.meshes || [])
  for (const prim of mesh.primitives || []) {
    if (prim.extensions && prim.extensions.KHR_draco_mesh_compression) throw new Error(`${src}: Draco primitives not supported`);
    const acc = gltf.accessors[prim.attributes.POSITION];
    if (acc.componentType !== 5126 || acc.type !== 'VEC3') throw new Error(`${src}: positions are not float32 VEC3`);
    const bv = gltf.bufferViews[acc.bufferView];
    views.push({ acc, off: (bv.byteOffset || 0) + (acc.byteOffset || 0), stride: bv.byteStride || 12 });
  }
const xs = [];
for (const v of views) for (let i = 0; i < v.acc.count; ++i) xs.push(bin.readFloatLE(v.off + i * v.stride));
xs.sort((a, b) => a - b);
const mid = xs[Math.floor(xs.length * 0.8)];
for (const v of views) {
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < v.acc.count; ++i) {
    const at = v.off + i * v.stride;
    let x = bin.readFloatLE(at);
    if (x > mid) bin.writeFloatLE(mid + 1.25 * (x - mid), at);
    for (let k = 0; k < 3; ++k) {
      const c = bin.readFloatLE(at + 4 * k);
      lo[k] = Math.min(lo[k], c); hi[k] = Math.max(hi[k], c);
    }
  }
  v.acc.min = lo; v.acc.max = hi;
}
let json = Buffer.from(JSON.stringify(gltf), 'utf8');
json = Buffer.concat([json, Buffer.alloc((4 - (json.length % 4)) % 4, 0x20)]);
const header = Buffer.alloc(12), jh = Buffer.alloc(8), bh = Buffer.alloc(8);
header.writeUInt32LE(0x46546c67, 0); header.writeUInt32LE(2, 4);
header.writeUInt32LE(12 + 8 + json.length + 8 + bin.length, 8);
jh.writeUInt32LE(json.length, 0); jh.writeUInt32LE(0x4e4f534a, 4);
bh.writeUInt32LE(bin.length, 0); bh.writeUInt32LE(0x004e4942, 4);
fs.writeFileSync(dst, Buffer.concat([header, jh, json, bh, bin]));
