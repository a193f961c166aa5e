// Entry of web/vendor/three.esm.js (bundled by scripts/vendor.mjs): the parts
// of three.js the 3-D particle view uses, and its orbit controls (which import
// the bare specifier 'three', so they cannot be copied as they are).
export {
  WebGLRenderer, Scene, PerspectiveCamera, Color, AmbientLight, DirectionalLight, HemisphereLight,
  InstancedMesh, IcosahedronGeometry, SphereGeometry, MeshLambertMaterial, MeshPhongMaterial, Matrix4, Object3D,
  BoxGeometry, EdgesGeometry, LineSegments, LineBasicMaterial, Vector3, DynamicDrawUsage, InstancedBufferAttribute,
  BufferGeometry, Float32BufferAttribute, AxesHelper, Group, REVISION, ShaderMaterial, PlaneGeometry, Points, Mesh, BufferAttribute, Uint32BufferAttribute,
} from 'three';
export { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
