// A picture of an exported .glb as three.js's own glTF loader shows it (for the README): writes
// a page that loads the file with GLTFLoader, plays its animation to a time and draws one frame;
// then `chromium --headless --allow-file-access-from-files --screenshot=PNG PAGE` takes it.
// Usage: node gltf_snapshot.mjs FILE.glb SECONDS PAGE.html   (after `npm ci` here)
import { readFileSync, writeFileSync } from 'node:fs';
import { pathToFileURL } from 'node:url';
import { resolve } from 'node:path';

const [glb, seconds, page] = process.argv.slice(2);
const three = pathToFileURL(resolve('node_modules/three')).href;
const bytes = readFileSync(glb).toString('base64');
writeFileSync(page, `<!doctype html><html><body style="margin:0;background:#20232a">
<script type="importmap">{"imports":{"three":"${three}/build/three.module.js","three/addons/":"${three}/examples/jsm/"}}</script>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
const renderer = new THREE.WebGLRenderer({ antialias: true });
renderer.setClearColor(0x20232a);
renderer.setSize(innerWidth, innerHeight);
document.body.appendChild(renderer.domElement);
const bytes = Uint8Array.from(atob('${bytes}'), (c) => c.charCodeAt(0));
new GLTFLoader().parse(bytes.buffer, '', (gltf) => {
  const scene = gltf.scene;
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 2.2));
  const mixer = new THREE.AnimationMixer(scene);
  mixer.clipAction(gltf.animations[0]).play();
  mixer.setTime(${Number(seconds)});
  const box = new THREE.Box3().setFromObject(scene);
  const centre = box.getCenter(new THREE.Vector3());
  const camera = new THREE.PerspectiveCamera(40, innerWidth / innerHeight, 0.01, 20);
  // The export's piano frame has the player at +X (the black keys' side is −X).
  camera.position.set(box.max.x + 0.7, centre.y + 0.6, centre.z);
  camera.lookAt(centre.x + 0.1, centre.y, centre.z);
  renderer.render(scene, camera);
});
</script></body></html>`);
