// Render frames of a glTF's animations with three.js (GLTFLoader + AnimationMixer) in headless Chromium.
// Usage: node render_frames.mjs IN.glb OUT.png [--times 0,0.5,1] [--size WxH] [--camera EX,EY,EZ,TX,TY,TZ,FOV] [--unlit]
// --camera: a perspective camera at E looking at T (vertical FOV degrees) instead of the framing one;
// --unlit: every mesh's material replaced by a MeshBasicMaterial with its base colour map (texture lookups only).
// OUT.png holds the frames side by side; stdout is JSON: the clips three.js found (name, duration,
// tracks) and, per frame, the world position of every named node and the mesh bounding box, so a
// test can check that the animation moves what it should. Needs THREE_DIR (or ~/.cache/render_glb,
// made by ../shared/tools/setup_render.sh) and chromium. Exit 0 ok, 1 load error, 2 usage/timeout.
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { spawn } from 'node:child_process';

const args = process.argv.slice(2);
let [inp, outp] = args;
let times = [0, 1], W = 320, H = 240, camera = null, unlit = false;
for (let i = 2; i < args.length; i++) {
  if (args[i] === '--times') times = args[++i].split(',').map(Number);
  else if (args[i] === '--size') [W, H] = args[++i].split('x').map(Number);
  else if (args[i] === '--camera') camera = args[++i].split(',').map(Number);
  else if (args[i] === '--unlit') unlit = true;
}
if (!inp || !outp) { console.error('usage: render_frames.mjs IN.glb OUT.png [--times 0,1] [--size WxH]'); process.exit(2); }
const threeDir = [process.env.THREE_DIR, path.join(os.homedir(), '.cache/render_glb/node_modules/three')]
  .filter(Boolean).find(p => fs.existsSync(path.join(p, 'build/three.module.js')));
const chrome = ['/usr/bin/chromium', '/usr/bin/chromium-browser', '/usr/bin/google-chrome'].find(p => fs.existsSync(p));
if (!threeDir || !chrome) { console.error('three.js or chromium missing (run ../shared/tools/setup_render.sh)'); process.exit(2); }
const model = path.resolve(inp);

const page = `<!doctype html><html><body style="margin:0"><script type="importmap">
{"imports":{"three":"/three/build/three.module.js","three/addons/":"/three/examples/jsm/"}}</script>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
const post = o => fetch('/result', {method: 'POST', body: JSON.stringify(o)});
try {
  const W = ${W}, H = ${H}, TIMES = ${JSON.stringify(times)}, CAMERA = ${JSON.stringify(camera)}, UNLIT = ${unlit};
  const renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
  renderer.setSize(W, H); renderer.outputColorSpace = THREE.SRGBColorSpace;
  const sheet = document.createElement('canvas'); sheet.width = W * TIMES.length; sheet.height = H;
  const ctx = sheet.getContext('2d');
  const scene = new THREE.Scene(); scene.background = new THREE.Color('#404040');
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.0));
  const dl = new THREE.DirectionalLight(0xffffff, 2.0); dl.position.set(3, 5, 4); scene.add(dl);
  const gltf = await new GLTFLoader().loadAsync('/model/' + ${JSON.stringify(encodeURIComponent(path.basename(model)))});
  scene.add(gltf.scene);
  if (UNLIT) gltf.scene.traverse(o => {
    if (o.isMesh) o.material = new THREE.MeshBasicMaterial({map: o.material.map, color: o.material.color, side: o.material.side});
  });
  const mixer = new THREE.AnimationMixer(gltf.scene);
  for (const clip of gltf.animations) mixer.clipAction(clip).play();
  const box0 = new THREE.Box3().setFromObject(gltf.scene);
  const r = Math.max(box0.getSize(new THREE.Vector3()).length() / 2, 1e-6), ctr = box0.getCenter(new THREE.Vector3());
  const cam = new THREE.PerspectiveCamera(CAMERA ? CAMERA[6] : 35, W / H, r / 100, r * 100);
  if (CAMERA) { cam.position.set(CAMERA[0], CAMERA[1], CAMERA[2]); cam.lookAt(CAMERA[3], CAMERA[4], CAMERA[5]); }
  else {
    cam.position.copy(ctr).add(new THREE.Vector3(1, 0.8, 1.3).normalize().multiplyScalar(r / Math.sin(0.3)));
    cam.lookAt(ctr);
  }
  const frames = [];
  TIMES.forEach((t, k) => {
    mixer.setTime(t);
    gltf.scene.updateMatrixWorld(true);
    const nodes = {};
    gltf.scene.traverse(o => { if (o.name) nodes[o.name] = o.getWorldPosition(new THREE.Vector3()).toArray(); });
    const box = new THREE.Box3().setFromObject(gltf.scene, true);
    renderer.render(scene, cam);
    ctx.drawImage(renderer.domElement, k * W, 0);
    frames.push({time: t, nodes, bbox: {min: box.min.toArray(), max: box.max.toArray()}});
  });
  const clips = gltf.animations.map(c => ({name: c.name, duration: c.duration, tracks: c.tracks.map(t => t.name)}));
  await post({png: sheet.toDataURL('image/png'), clips, frames});
} catch (e) { await post({error: String(e && (e.stack || e))}); }
</script></body></html>`;

const send = (res, file) => {
  if (!file || !fs.existsSync(file) || !fs.statSync(file).isFile()) { res.writeHead(404); res.end(); return; }
  const type = {'.js': 'text/javascript', '.png': 'image/png', '.jpg': 'image/jpeg'}[path.extname(file)] || 'application/octet-stream';
  res.writeHead(200, {'Content-Type': type}); fs.createReadStream(file).pipe(res);
};
const inside = (base, rel) => { const p = path.resolve(base, rel); return p.startsWith(path.resolve(base) + path.sep) ? p : null; };
let child = null;
const userDir = fs.mkdtempSync(path.join(os.tmpdir(), 'render-frames-'));
const finish = code => {
  if (child && child.exitCode === null) { try { process.kill(-child.pid, 'SIGKILL'); } catch (e) { /* gone */ } }
  fs.rmSync(userDir, {recursive: true, force: true});
  process.exit(code);
};
const server = http.createServer((req, res) => {
  const url = decodeURIComponent(req.url.split('?')[0]);
  if (url === '/') { res.writeHead(200, {'Content-Type': 'text/html'}); res.end(page); return; }
  if (url.startsWith('/three/')) return send(res, inside(threeDir, url.slice(7)));
  if (url.startsWith('/model/')) return send(res, inside(path.dirname(model), url.slice(7)));
  if (url === '/result') {
    const chunks = []; req.on('data', c => chunks.push(c));
    req.on('end', () => {
      res.end('ok');
      const r = JSON.parse(Buffer.concat(chunks).toString());
      if (r.error) { console.log(JSON.stringify({ok: false, error: r.error})); finish(1); return; }
      fs.writeFileSync(outp, Buffer.from(r.png.split(',')[1], 'base64'));
      console.log(JSON.stringify({ok: true, file: model, png: path.resolve(outp), clips: r.clips, frames: r.frames}));
      finish(0);
    });
    return;
  }
  res.writeHead(404); res.end();
});
server.listen(0, '127.0.0.1', () => {
  const flags = ['--headless', '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
    '--no-first-run', '--disable-extensions', `--user-data-dir=${userDir}`, `http://127.0.0.1:${server.address().port}/`];
  child = spawn(chrome, flags, {stdio: 'ignore', detached: true});
});
setTimeout(() => { console.log(JSON.stringify({ok: false, error: 'timeout'})); finish(2); }, 90000);
