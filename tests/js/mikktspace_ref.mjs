// Reference MikkTSpace tangents (mikktspace-wasm, the build glTF-Transform uses).
// Usage: node mikktspace_ref.mjs DIR
// DIR holds positions.f32, normals.f32 (3 floats per corner) and uvs.f32 (2 per
// corner, the UVs MikkTSpace is given); writes tangents.f32 (4 floats per corner).
import { readFile, writeFile } from "node:fs/promises";
import path from "node:path";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
const { generateTangents } = require("mikktspace");

const dir = process.argv[2];
const load = async (name) => {
  const b = await readFile(path.join(dir, name));
  return new Float32Array(b.buffer, b.byteOffset, b.byteLength / 4);
};
const tangents = generateTangents(await load("positions.f32"), await load("normals.f32"), await load("uvs.f32"));
await writeFile(path.join(dir, "tangents.f32"), Buffer.from(tangents.buffer));
