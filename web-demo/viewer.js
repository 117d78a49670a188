// 3D view of the suspect model with its significant patches coloured in
// embedding order (red → yellow). three.js is served from ./vendor/three/,
// copied there from npm by build.sh.
import * as THREE from './vendor/three/three.module.js';
import { OrbitControls } from './vendor/three/OrbitControls.js';
import { patchColor } from './lib.js';

// Colours are chosen in sRGB (like the CSS legend); three.js wants vertex
// colours in its linear working space.
function linear(rgb) {
  const c = new THREE.Color().setRGB(rgb[0], rgb[1], rgb[2], THREE.SRGBColorSpace);
  return [c.r, c.g, c.b];
}
const GREY_LINEAR = linear([0.72, 0.72, 0.70]);

export class PatchViewer {
  constructor(container) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.renderer.setClearColor(0x20232a);
    container.appendChild(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01, 1000);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x404048, 1.6));
    const key = new THREE.DirectionalLight(0xffffff, 1.8);
    key.position.set(1, 1.5, 2);
    this.camera.add(key);
    this.scene.add(this.camera);

    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.render());
    this.group = null;

    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
    this.resize();
  }

  resize() {
    const w = this.container.clientWidth || 1;
    const h = this.container.clientHeight || 1;
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = `${w}px`;
    this.renderer.domElement.style.height = `${h}px`;
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  /**
   * meshes: [{ positions: Float32Array, faces: Uint32Array, labels: Int32Array }]
   * colourCount: the number of colours of the ramp (patch k gets patchColor(k, colourCount)).
   * Returns { vertices, faces, patches } shown.
   */
  show(meshes, colourCount) {
    if (this.group) {
      this.scene.remove(this.group);
      this.group.traverse((o) => { if (o.geometry) o.geometry.dispose(); if (o.material) o.material.dispose(); });
    }
    this.group = new THREE.Group();
    let vertices = 0, faces = 0;
    const patchIds = new Set();
    for (const m of meshes) {
      const positions = m.positions instanceof Float32Array ? m.positions : Float32Array.from(m.positions);
      const index = m.faces instanceof Uint32Array ? m.faces : Uint32Array.from(m.faces);
      const n = positions.length / 3;
      const colors = new Float32Array(n * 3);
      for (let v = 0; v < n; v++) {
        const l = m.labels ? m.labels[v] : -1;
        const c = l >= 0 ? linear(patchColor(l, colourCount)) : GREY_LINEAR;
        if (l >= 0) patchIds.add(`${meshes.indexOf(m)}:${l}`);
        colors[3 * v] = c[0]; colors[3 * v + 1] = c[1]; colors[3 * v + 2] = c[2];
      }
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(positions, 3));
      g.setAttribute('color', new THREE.BufferAttribute(colors, 3));
      g.setIndex(new THREE.BufferAttribute(index, 1));
      g.computeVertexNormals();
      const mat = new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.75, metalness: 0.0, side: THREE.DoubleSide });
      this.group.add(new THREE.Mesh(g, mat));
      vertices += n;
      faces += index.length / 3;
    }
    this.scene.add(this.group);
    this.frame();
    return { vertices, faces, patches: patchIds.size };
  }

  frame() {
    const box = new THREE.Box3().setFromObject(this.group);
    const sphere = box.getBoundingSphere(new THREE.Sphere());
    const r = sphere.radius > 0 ? sphere.radius : 1;
    const dist = r / Math.sin(THREE.MathUtils.degToRad(this.camera.fov / 2)) * 0.85;
    this.camera.near = dist / 100;
    this.camera.far = dist * 100;
    this.camera.position.copy(sphere.center).add(new THREE.Vector3(0, r * 0.15, dist));
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(sphere.center);
    this.controls.update();
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }
}
