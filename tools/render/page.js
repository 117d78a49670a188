// In-browser half of tools/render/render-pair.mjs: loads an original glTF
// asset and its marked copy with three.js (GLTFLoader, DRACOLoader), renders
// both from one fixed camera with fixed lights, and returns a side-by-side
// PNG (original | marked | amplified difference) with pixel statistics and
// a per-mesh position comparison of the two files as three.js decoded them.
//
// Nothing here depends on time: no animation loop, no mixer, the skinned
// meshes stay in the pose their nodes store, the canvas has a fixed size and
// pixel ratio 1, and the frame is read from a preserved drawing buffer.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { RoomEnvironment } from 'three/addons/environments/RoomEnvironment.js';

const BACKGROUND = [244, 244, 240];   // sRGB, behind the model in the first two panels
const LABEL_HEIGHT = 22;
const FOV = 30;

async function loadAsset(url) {
  const draco = new DRACOLoader();
  draco.setDecoderPath('/three/examples/jsm/libs/draco/gltf/');
  const loader = new GLTFLoader();
  loader.setDRACOLoader(draco);
  let gltf;
  try {
    gltf = await loader.loadAsync(url);
  } finally {
    draco.dispose();
  }
  const root = gltf.scene;
  root.updateMatrixWorld(true);
  // Skinned meshes keep the bounding sphere of their bind pose; never cull.
  root.traverse((o) => { if (o.isMesh) o.frustumCulled = false; });
  return { root, parser: gltf.parser };
}

/** Camera on a sphere around the original's bounds, looking at its centre. */
function makeCamera(root, { azimuth, elevation, zoom }) {
  const box = new THREE.Box3().setFromObject(root, true);
  if (box.isEmpty()) throw new Error('the original asset has no visible geometry');
  const sphere = box.getBoundingSphere(new THREE.Sphere());
  const half = THREE.MathUtils.degToRad(FOV / 2);
  const dist = sphere.radius / Math.sin(half) / zoom;
  const az = THREE.MathUtils.degToRad(azimuth);
  const el = THREE.MathUtils.degToRad(elevation);
  const dir = new THREE.Vector3(Math.sin(az) * Math.cos(el), Math.sin(el), Math.cos(az) * Math.cos(el));
  const camera = new THREE.PerspectiveCamera(FOV, 1,
    Math.max(dist - 1.5 * sphere.radius, dist * 1e-3), dist + 1.5 * sphere.radius);
  camera.position.copy(sphere.center).addScaledVector(dir, dist);
  camera.lookAt(sphere.center);
  camera.updateMatrixWorld(true);

  // Lights ride with the camera, so every view is lit from its upper left.
  const target = new THREE.Object3D();
  target.position.set(0, 0, -1);
  camera.add(target);
  const key = new THREE.DirectionalLight(0xffffff, 2.0);
  key.position.set(-0.7, 0.8, 0.5);
  key.target = target;
  const fill = new THREE.DirectionalLight(0xffffff, 0.5);
  fill.position.set(0.9, -0.2, 0.4);
  fill.target = target;
  camera.add(key, fill);
  return { camera, box };
}

/** The WebGL frame composed over the panel background, and its coverage mask. */
function grab(renderer, size) {
  const canvas = document.createElement('canvas');
  canvas.width = canvas.height = size;
  const ctx = canvas.getContext('2d', { willReadFrequently: true });
  ctx.drawImage(renderer.domElement, 0, 0);
  const alpha = ctx.getImageData(0, 0, size, size).data;
  const cover = new Uint8Array(size * size);
  for (let i = 0; i < cover.length; ++i) cover[i] = alpha[4 * i + 3] > 0 ? 1 : 0;
  ctx.globalCompositeOperation = 'destination-over';
  ctx.fillStyle = `rgb(${BACKGROUND.join(',')})`;
  ctx.fillRect(0, 0, size, size);
  ctx.globalCompositeOperation = 'source-over';
  return { canvas, pixels: ctx.getImageData(0, 0, size, size).data, cover };
}

function compare(a, b, threshold, amplify, size) {
  const diff = new ImageData(size, size);
  let differing = 0, any = 0, covered = 0, maxDiff = 0, se = 0, seCovered = 0;
  for (let i = 0; i < size * size; ++i) {
    let m = 0;
    for (let k = 0; k < 3; ++k) {
      const d = Math.abs(a.pixels[4 * i + k] - b.pixels[4 * i + k]);
      diff.data[4 * i + k] = Math.min(255, d * amplify);
      if (d > m) m = d;
      se += d * d;
      if (a.cover[i] || b.cover[i]) seCovered += d * d;
    }
    diff.data[4 * i + 3] = 255;
    if (a.cover[i] || b.cover[i]) ++covered;
    if (m > 0) ++any;
    if (m > threshold) ++differing;
    if (m > maxDiff) maxDiff = m;
  }
  const db = (sum, n) => (sum === 0 ? null : 20 * Math.log10(255 / Math.sqrt(sum / n)));
  return {
    diff,
    stats: {
      pixels: size * size,
      covered,
      differing,
      differing_fraction_of_covered: covered ? differing / covered : 0,
      any_difference: any,
      max_channel_difference: maxDiff,
      image_psnr_db: db(se, 3 * size * size),
      image_psnr_covered_db: covered ? db(seCovered, 3 * covered) : null,
    },
  };
}

/**
 * Positions of the two files as three.js decoded them, grouped by glTF mesh
 * (every distinct POSITION attribute of its primitives once): stored vertices,
 * how many moved, and PSNR over the stored vertices (20 log10(diag / RMSE),
 * diag of the original mesh's local bounding box), and the largest distance
 * in pixels that a moved vertex travels on screen in this view (as drawn:
 * node transforms and skinning applied). meshmark's own PSNR is over welded
 * vertices, so seam copies weigh more here.
 */
function comparePositions(a, b, camera, size) {
  const group = (asset) => {
    const byMesh = new Map();
    asset.root.traverse((o) => {
      if (!o.isMesh) return;
      const assoc = asset.parser.associations.get(o);
      const index = assoc && assoc.meshes !== undefined ? assoc.meshes : -1;
      if (!byMesh.has(index)) byMesh.set(index, { name: '', attributes: [], objects: [] });
      const entry = byMesh.get(index);
      entry.name = entry.name || o.name;
      const pos = o.geometry.attributes.position;
      if (!entry.attributes.includes(pos)) {
        entry.attributes.push(pos);
        entry.objects.push(o);
      }
    });
    return byMesh;
  };
  const ga = group(a), gb = group(b);
  const out = [];
  for (const [index, ea] of [...ga.entries()].sort((x, y) => x[0] - y[0])) {
    const eb = gb.get(index);
    const row = { mesh: index, name: ea.name, stored_vertices: ea.attributes.reduce((s, p) => s + p.count, 0) };
    if (!eb || eb.attributes.length !== ea.attributes.length ||
        eb.attributes.some((p, k) => p.count !== ea.attributes[k].count)) {
      row.note = 'vertex counts differ between the files; not compared';
      out.push(row);
      continue;
    }
    const pa = flatten(ea.attributes), pb = flatten(eb.attributes);
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (let i = 0; i < pa.length; ++i) {
      lo[i % 3] = Math.min(lo[i % 3], pa[i]);
      hi[i % 3] = Math.max(hi[i % 3], pa[i]);
    }
    const diag = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
    let d2 = byIndex(pa, pb);
    let pairOf = (j) => j;
    row.matching = 'index';
    // A Draco re-encode may store the points in another order: then almost
    // every index "moves" far. Pair each marked vertex with its nearest
    // original vertex instead when that explains the data much better (the
    // mark moves vertices far less than their spacing).
    const sum = (v) => v.reduce((s, d) => s + d, 0);
    if (d2.filter((d) => d > 0).length > d2.length / 2) {
      const near = nearest(pa, pb, lo, diag);
      if (sum(d2) > 100 * sum(near.d2)) {
        d2 = near.d2;
        pairOf = (j) => near.index[j];
        row.matching = 'nearest original vertex (the file stores its vertices in another order)';
      }
    }
    const se = sum(d2);
    row.moved = d2.filter((d) => d > 0).length;
    row.psnr_stored_db = se === 0 ? null : 20 * Math.log10(diag / Math.sqrt(se / row.stored_vertices));
    let px = 0;
    for (let j = 0; j < d2.length; ++j) {
      if (d2[j] === 0) continue;
      const p = screen(ea, pairOf(j), camera, size), q = screen(eb, j, camera, size);
      px = Math.max(px, Math.hypot(p.x - q.x, p.y - q.y));
    }
    row.max_screen_move_px = px;
    row.max_move_of_diagonal = Math.sqrt(d2.reduce((m, d) => Math.max(m, d), 0)) / diag;
    out.push(row);
  }
  return out;
}

/** Pixel position of vertex i (over the entry's attributes, in order) as drawn. */
function screen(entry, i, camera, size) {
  let k = 0;
  while (i >= entry.attributes[k].count) i -= entry.attributes[k++].count;
  const o = entry.objects[k];
  const v = o.getVertexPosition(i, new THREE.Vector3()).applyMatrix4(o.matrixWorld).project(camera);
  return { x: (v.x + 1) / 2 * size, y: (1 - v.y) / 2 * size };
}

/** x, y, z of every vertex of the attributes, one after another, as decoded (normalized ints scaled). */
function flatten(attributes) {
  const n = attributes.reduce((s, p) => s + p.count, 0);
  const out = new Float64Array(3 * n);
  let o = 0;
  for (const p of attributes) {
    for (let i = 0; i < p.count; ++i, o += 3) {
      out[o] = p.getX(i);
      out[o + 1] = p.getY(i);
      out[o + 2] = p.getZ(i);
    }
  }
  return out;
}

/** Squared distance of vertex i of b to vertex i of a. */
function byIndex(a, b) {
  const d2 = new Float64Array(a.length / 3);
  for (let i = 0; i < d2.length; ++i) {
    d2[i] = (a[3 * i] - b[3 * i]) ** 2 + (a[3 * i + 1] - b[3 * i + 1]) ** 2 + (a[3 * i + 2] - b[3 * i + 2]) ** 2;
  }
  return d2;
}

/** Squared distance of each vertex of b to its nearest vertex of a, and which one (uniform grid, growing search). */
function nearest(a, b, lo, diag) {
  const n = a.length / 3;
  const cell = Math.max(diag / Math.cbrt(n), 1e-12);
  const key = (x, y, z) => `${x},${y},${z}`;
  const cellOf = (v, k) => Math.floor((v - lo[k]) / cell);
  const grid = new Map();
  for (let i = 0; i < n; ++i) {
    const k = key(cellOf(a[3 * i], 0), cellOf(a[3 * i + 1], 1), cellOf(a[3 * i + 2], 2));
    if (!grid.has(k)) grid.set(k, []);
    grid.get(k).push(i);
  }
  const d2 = new Float64Array(b.length / 3);
  const index = new Int32Array(b.length / 3);
  for (let j = 0; j < d2.length; ++j) {
    const p = [b[3 * j], b[3 * j + 1], b[3 * j + 2]];
    const c = [cellOf(p[0], 0), cellOf(p[1], 1), cellOf(p[2], 2)];
    let best = Infinity;
    // ring r holds every vertex within r cells; once something is found,
    // one more ring makes sure nothing nearer lies just across a cell wall
    for (let r = 0, stop = Infinity; r <= stop && r < 64; ++r) {
      for (let x = c[0] - r; x <= c[0] + r; ++x) {
        for (let y = c[1] - r; y <= c[1] + r; ++y) {
          for (let z = c[2] - r; z <= c[2] + r; ++z) {
            if (Math.max(Math.abs(x - c[0]), Math.abs(y - c[1]), Math.abs(z - c[2])) !== r) continue;
            for (const i of grid.get(key(x, y, z)) || []) {
              const d = (a[3 * i] - p[0]) ** 2 + (a[3 * i + 1] - p[1]) ** 2 + (a[3 * i + 2] - p[2]) ** 2;
              if (d < best) { best = d; index[j] = i; }
            }
          }
        }
      }
      if (best < Infinity && stop === Infinity) stop = r + 1;
    }
    d2[j] = best;
  }
  return { d2, index };
}

function label(ctx, text, x, width) {
  ctx.fillStyle = '#222';
  ctx.fillRect(x, 0, width, LABEL_HEIGHT);
  ctx.fillStyle = '#fff';
  ctx.font = '13px sans-serif';
  ctx.textBaseline = 'middle';
  ctx.fillText(text, x + 8, LABEL_HEIGHT / 2 + 1, width - 16);
}

/**
 * opts: { original, marked (URLs), size, threshold, amplify, azimuth,
 *         elevation, zoom, material ('asset' or 'clay'), labels: [three strings] }
 */
async function renderPair(opts) {
  const { size, threshold, amplify } = opts;
  const renderer = new THREE.WebGLRenderer({ antialias: true, alpha: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(size, size, false);
  renderer.setClearColor(0x000000, 0);
  renderer.toneMapping = THREE.NeutralToneMapping;
  renderer.outputColorSpace = THREE.SRGBColorSpace;

  const pmrem = new THREE.PMREMGenerator(renderer);
  const environment = pmrem.fromScene(new RoomEnvironment(), 0.04).texture;
  pmrem.dispose();

  const original = await loadAsset(opts.original);
  const marked = await loadAsset(opts.marked);
  const again = await loadAsset(opts.original);   // determinism check
  if (opts.material === 'clay') {
    // One matte grey for every mesh: shows the shape alone (assets without a
    // material get glTF's default, a white fully metallic surface).
    const clay = new THREE.MeshStandardMaterial({ color: 0xb8b4ac, metalness: 0, roughness: 0.6 });
    for (const asset of [original, marked, again]) {
      asset.root.traverse((o) => { if (o.isMesh) o.material = clay; });
    }
  }
  const { camera, box } = makeCamera(original.root, opts);

  const shoot = (asset) => {
    const scene = new THREE.Scene();
    scene.environment = environment;
    scene.environmentIntensity = 0.6;
    scene.add(new THREE.HemisphereLight(0xffffff, 0x606068, 0.6));
    scene.add(camera);
    scene.add(asset.root);
    renderer.render(scene, camera);
    const frame = grab(renderer, size);
    scene.remove(asset.root);
    scene.remove(camera);
    return frame;
  };
  const a = shoot(original);
  const b = shoot(marked);
  const c = shoot(again);

  const { diff, stats } = compare(a, b, threshold, amplify, size);
  const self = compare(a, c, threshold, amplify, size).stats;

  const out = document.createElement('canvas');
  out.width = 3 * size;
  out.height = size + LABEL_HEIGHT;
  const ctx = out.getContext('2d');
  ctx.drawImage(a.canvas, 0, LABEL_HEIGHT);
  ctx.drawImage(b.canvas, size, LABEL_HEIGHT);
  ctx.putImageData(diff, 2 * size, LABEL_HEIGHT);
  opts.labels.forEach((text, k) => label(ctx, text, k * size, size));
  ctx.fillStyle = '#888';
  ctx.fillRect(size, 0, 1, out.height);
  ctx.fillRect(2 * size, 0, 1, out.height);

  const result = {
    png: out.toDataURL('image/png'),
    renderer: rendererName(renderer),
    size, threshold, amplify,
    camera: { azimuth: opts.azimuth, elevation: opts.elevation, zoom: opts.zoom, fov: FOV },
    material: opts.material,
    bounds: { min: box.min.toArray(), max: box.max.toArray() },
    pixels: stats,
    self_check: { differing: self.differing, any_difference: self.any_difference },
    meshes: comparePositions(original, marked, camera, size),
  };
  environment.dispose();
  renderer.dispose();
  return result;
}

function rendererName(renderer) {
  const gl = renderer.getContext();
  const ext = gl.getExtension('WEBGL_debug_renderer_info');
  return gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER);
}

window.renderPair = renderPair;
document.body.dataset.state = 'ready';
