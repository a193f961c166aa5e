// The 3-D particle view: spheres at their radius drawn with one call for any
// number of particles, the periodic box
// as a wire frame, orbit controls (rotate, zoom, pan).  It renders on demand
// (a control change, a new frame) rather than in a loop, so an idle page costs
// nothing; measureFps() renders continuously while turning the camera.
//
// Each sphere is an impostor: a camera-facing polygon around its centre whose
// fragment shader shades it as a sphere (normal from the position in the
// disc, Lambert + a specular highlight).  All the discs are one merged
// geometry drawn with one call.  Measured in headless Chromium (SwiftShader,
// 3204 particles, a loaded 2-core machine): a tessellated icosphere
// InstancedMesh 1.7 frames/s, an instanced impostor quad 1.3, points 1.6,
// merged quads with discard 7.9, merged polygons without discard 13: a
// software renderer pays per instance and per discarded fragment, so the view
// uses merged polygons whose shader never discards (the polygon circumscribes
// the circle; the corner slivers, 5 % of the area of a 12-gon, take the rim
// colour; fewer particles get more sides).
// While the camera moves (a drag, a scroll) the view renders at half the
// resolution, and at full resolution again once it stops: a software
// renderer is bound by the pixels it fills.

import * as THREE from '../vendor/three.esm.js';

/** Polygon sides of a disc: smooth outlines for a few large spheres, 12 for thousands. */
export function discSides(n) { return n > 500 ? 12 : n > 50 ? 24 : 48; }

const VERT = `
attribute vec3 centre;
attribute float radius;
attribute vec3 color;
varying vec2 vUv;
varying vec3 vColor;
void main() {
  vec4 mv = modelViewMatrix * vec4(centre, 1.0);
  mv.xy += position.xy * radius;
  vUv = position.xy;
  vColor = color;
  gl_Position = projectionMatrix * mv;
}`;

const FRAG = `
varying vec2 vUv;
varying vec3 vColor;
void main() {
  float d2 = min(dot(vUv, vUv), 1.0);
  vec3 n = vec3(vUv, sqrt(1.0 - d2));
  vec3 l = normalize(vec3(0.45, 0.65, 0.62));
  float diff = max(dot(n, l), 0.0);
  float spec = pow(max(dot(reflect(-l, n), vec3(0.0, 0.0, 1.0)), 0.0), 28.0);
  gl_FragColor = vec4(vColor * (0.30 + 0.80 * diff) + 0.22 * spec, 1.0);
}`;

/** Discs for n particles: corner offsets (unit circle circumscribed by the polygon) and triangles. */
function discGeometry(n) {
  const SIDES = discSides(n), VERTS = SIDES + 1;      // centre + rim
  const g = new THREE.BufferGeometry();
  const corner = new Float32Array(3 * VERTS * n);
  const R = 1 / Math.cos(Math.PI / SIDES);
  for (let k = 0; k < n; k++) {
    for (let v = 1; v < VERTS; v++) {
      const a = (2 * Math.PI * (v - 1)) / SIDES;
      corner[3 * (k * VERTS + v)] = R * Math.cos(a);
      corner[3 * (k * VERTS + v) + 1] = R * Math.sin(a);
    }
  }
  const index = new Uint32Array(3 * SIDES * n);
  for (let k = 0, i = 0; k < n; k++) {
    const o = k * VERTS;
    for (let v = 1; v <= SIDES; v++) { index[i++] = o; index[i++] = o + v; index[i++] = o + (v % SIDES) + 1; }
  }
  g.setAttribute('position', new THREE.Float32BufferAttribute(corner, 3));
  for (const [name, size] of [['centre', 3], ['radius', 1], ['color', 3]]) {
    const attr = new THREE.Float32BufferAttribute(new Float32Array(size * VERTS * n), size);
    attr.setUsage(THREE.DynamicDrawUsage);
    g.setAttribute(name, attr);
  }
  g.setIndex(new THREE.Uint32BufferAttribute(index, 1));
  return g;
}

/** Copy one value per particle into every vertex of its disc. */
function spread(attr, values, size, n) {
  const VERTS = discSides(n) + 1;
  const out = attr.array;
  for (let k = 0; k < n; k++) {
    for (let v = 0; v < VERTS; v++) {
      const o = size * (k * VERTS + v);
      for (let d = 0; d < size; d++) out[o + d] = values[size * k + d];
    }
  }
  attr.needsUpdate = true;
}

export class ParticleView {
  constructor(container) {
    this.container = container;
    const w = Math.max(320, container.clientWidth || 640), h = Math.max(240, container.clientHeight || 420);
    // No MSAA (the discs' edges are shaded, and multisampling quadruples the fragment work
    // of a software renderer); preserveDrawingBuffer so that the canvas can be read back.
    this.renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
    this.basePixelRatio = Math.min(2, window.devicePixelRatio || 1);
    this.interactive = false;
    this.renderer.setPixelRatio(this.basePixelRatio);
    this.renderer.setSize(w, h);
    this.renderer.setClearColor(0xf4f6f9, 1);
    container.replaceChildren(this.renderer.domElement);
    this.canvas = this.renderer.domElement;
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(40, w / h, 0.1, 1e5);
    this.controls = new THREE.OrbitControls(this.camera, this.canvas);
    this.controls.enableDamping = false;
    this.controls.addEventListener('change', () => this.requestRender());
    this.controls.addEventListener('start', () => { clearTimeout(this.idleTimer); this.setInteractive(true); });
    this.controls.addEventListener('end', () => {
      clearTimeout(this.idleTimer);
      this.idleTimer = setTimeout(() => this.setInteractive(false), 200);
    });
    this.mesh = null;
    this.count = 0;
    this.boxLines = null;
    this.box = null;
    this.pending = 0;
    this.frames = 0;          // frames rendered, for the tests
  }

  /** The periodic box [Lx, Ly, Lz] as a wire frame; the camera looks at its centre. */
  setBox(box) {
    if (this.box && box && this.box.every((v, k) => v === box[k])) return;
    this.box = box.slice();
    if (this.boxLines) { this.scene.remove(this.boxLines); this.boxLines.geometry.dispose(); }
    const g = new THREE.EdgesGeometry(new THREE.BoxGeometry(box[0], box[1], box[2]));
    this.boxLines = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0x333a48 }));
    this.boxLines.position.set(box[0] / 2, box[1] / 2, box[2] / 2);
    this.scene.add(this.boxLines);
    const c = new THREE.Vector3(box[0] / 2, box[1] / 2, box[2] / 2);
    const d = Math.max(...box) * 2.5;
    this.camera.position.set(c.x + d * 0.55, c.y + d * 0.45, c.z + d * 0.75);
    this.camera.near = d / 200; this.camera.far = d * 20;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(c);
    this.controls.update();
    this.requestRender();
  }

  /** One frame: packed positions/radii (particles3d.packFrame) and colours (Float32Array 3n). */
  setFrame(frame, colors) {
    const n = frame.n;
    if (!this.mesh || this.count !== n) {
      if (this.mesh) { this.scene.remove(this.mesh); this.mesh.geometry.dispose(); this.mesh.material.dispose(); }
      this.mesh = new THREE.Mesh(discGeometry(n), new THREE.ShaderMaterial({ vertexShader: VERT, fragmentShader: FRAG }));
      this.mesh.frustumCulled = false;
      this.count = n;
      this.scene.add(this.mesh);
    }
    const g = this.mesh.geometry;
    spread(g.getAttribute('centre'), frame.pos, 3, n);
    spread(g.getAttribute('radius'), frame.radius, 1, n);
    this.setColors(colors);
  }

  setColors(colors) {
    if (!this.mesh) return;
    spread(this.mesh.geometry.getAttribute('color'), colors, 3, this.count);
    this.requestRender();
  }

  /** Spheres drawn (one disc each). */
  get instances() { return this.mesh ? this.count : 0; }

  requestRender() {
    if (this.pending) return;
    this.pending = requestAnimationFrame(() => { this.pending = 0; this.render(); });
  }

  render() {
    this.renderer.render(this.scene, this.camera);
    this.frames++;
  }

  /** Half resolution while the view moves, full when it rests. */
  setInteractive(on) {
    if (on === this.interactive) return;
    this.interactive = on;
    this.renderer.setPixelRatio(on ? this.basePixelRatio / 2 : this.basePixelRatio);
    this.canvas.dataset.resolution = on ? 'half' : 'full';
    this.requestRender();
  }

  resize() {
    const w = Math.max(320, this.container.clientWidth || 640), h = Math.max(240, this.container.clientHeight || 420);
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  /**
   * Frames per second while the camera turns about the box centre for `ms`
   * milliseconds, one render per animation frame (what a user dragging the view
   * gets).  Resolves {fps, frames, ms}.
   */
  measureFps(ms = 3000, { interactive = false } = {}) {
    clearTimeout(this.idleTimer);
    this.setInteractive(interactive);
    // Warm up first: the first render compiles the shaders (seconds on a software renderer).
    this.render();
    this.renderer.getContext().finish();
    return new Promise((resolve) => {
      const t0 = performance.now();
      let frames = 0;
      const c = this.controls.target.clone();
      const off = this.camera.position.clone().sub(c);
      const tick = (t) => {
        const a = ((t - t0) / 1000) * 0.8;
        const p = off.clone().applyAxisAngle(new THREE.Vector3(0, 1, 0), a);
        this.camera.position.copy(c).add(p);
        this.camera.lookAt(c);
        this.render();
        frames++;
        if (t - t0 < ms) requestAnimationFrame(tick);
        else {
          this.renderer.getContext().finish();
          const el = performance.now() - t0;
          this.setInteractive(false);
          resolve({ fps: (frames * 1000) / el, frames, ms: el, resolution: interactive ? 'half' : 'full' });
        }
      };
      requestAnimationFrame(tick);
    });
  }

  destroy() {
    if (this.pending) cancelAnimationFrame(this.pending);
    this.controls.dispose();
    if (this.mesh) { this.mesh.geometry.dispose(); this.mesh.material.dispose(); }
    this.renderer.dispose();
    this.canvas.remove();
  }
}
