// The Khronos glTF validator on one file: prints its issue counts and messages as JSON.
// Usage: node validate_gltf.mjs FILE.glb   (run by tests/gltf_cli.rs)
import { validateBytes } from 'gltf-validator';
import { readFileSync } from 'node:fs';

const bytes = new Uint8Array(readFileSync(process.argv[2]));
const report = await validateBytes(bytes, { maxIssues: 100 });
console.log(JSON.stringify(report.issues));
