// Loads a .glb the way a web viewer does (three.js GLTFLoader + AnimationMixer) and checks
// it with the Khronos glTF-Validator. Prints one JSON line; exit status 1 on a load failure
// or a validation error. The modules come from setup.sh (npm, pinned):
//   node tools/check_gltf.mjs MODULES_DIR FILE.glb
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [modules, file] = process.argv.slice(2);
if (!modules || !file) {
  console.error('usage: node tools/check_gltf.mjs MODULES_DIR FILE.glb');
  process.exit(2);
}
const load = (p) => import(pathToFileURL(path.join(modules, p)).href);
const { GLTFLoader } = await load('three/examples/jsm/loaders/GLTFLoader.js');
const THREE = await load('three/build/three.module.js');
const validator = (await load('gltf-validator/index.js')).default;

const bytes = fs.readFileSync(file);
const report = await validator.validateBytes(new Uint8Array(bytes));
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
new GLTFLoader().parse(buffer, '', (gltf) => {
  let vertices = 0, morphTargets = 0, skinned = false;
  gltf.scene.traverse((o) => {
    if (!o.isMesh) return;
    vertices += o.geometry.attributes.position.count;
    morphTargets += (o.geometry.morphAttributes.position || []).length;
    skinned = skinned || o.isSkinnedMesh === true;
  });
  const clip = gltf.animations[0];
  const mixer = new THREE.AnimationMixer(gltf.scene);
  if (clip) {
    mixer.clipAction(clip).play();
    mixer.update(clip.duration / 2);
  }
  const result = {
    vertices, morphTargets, skinned,
    animations: gltf.animations.length,
    duration: clip ? clip.duration : 0,
    tracks: clip ? clip.tracks.length : 0,
    validatorErrors: report.issues.numErrors,
    validatorWarnings: report.issues.numWarnings,
    messages: report.issues.messages.slice(0, 5).map((m) => `${m.code}: ${m.message}`),
  };
  console.log(JSON.stringify(result));
  process.exit(report.issues.numErrors > 0 ? 1 : 0);
}, (error) => {
  console.error(`three.js could not load ${file}: ${error}`);
  process.exit(1);
});
