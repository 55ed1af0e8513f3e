// Copies the third-party ES modules the page loads (through the import map in index.html) from
// node_modules into web/vendor/, so the server serves them without a bundler and a clone runs
// without npm. `node vendor.mjs --check` fails when web/vendor/ differs from what the lockfile
// installs (tests/web/vendor.test.mjs runs it after `npm ci`).
import {createHash} from 'node:crypto';
import {copyFileSync, existsSync, mkdirSync, readdirSync, readFileSync, rmSync, writeFileSync} from 'node:fs';
import path from 'node:path';
import {fileURLToPath} from 'node:url';

const WEB = path.dirname(fileURLToPath(import.meta.url));
const MODULES = path.join(WEB, 'node_modules');
const VENDOR = path.join(WEB, 'vendor');

// [package, file inside the package, file inside web/vendor/]
const FILES = [
  ['three', 'build/three.module.js', 'three/three.module.js'],
  ['three', 'build/three.core.js', 'three/three.core.js'],
  ['three', 'examples/jsm/controls/OrbitControls.js', 'three/addons/controls/OrbitControls.js'],
  ['three', 'LICENSE', 'three/LICENSE'],
  ['dockview-core', 'dist/package/main.esm.min.mjs', 'dockview-core/dockview-core.esm.min.mjs'],
  ['dockview-core', 'LICENCE.md', 'dockview-core/LICENCE.md'],
];

// Files made from a package's file: dockview-core's ES module injects no CSS (only its UMD
// build does, from a template literal), so its stylesheet is cut out of that build.
// [package, file inside the package, file inside web/vendor/, (text) => text]
const DERIVED = [
  ['dockview-core', 'dist/dockview-core.min.js', 'dockview-core/dockview.css', injectedStyle],
];

/** The CSS of the UMD build's `e.textContent=`…`` (its only escape is \`). */
function injectedStyle(text) {
  const marker = 'e.textContent=`';
  const start = text.indexOf(marker);
  if (start < 0) throw new Error('dockview-core: the UMD build injects no <style> any more');
  let end = start + marker.length;
  while (text[end] !== '`') end += text[end] === '\\' ? 2 : 1;
  return text.slice(start + marker.length, end).replace(/\\`/g, '`');
}

function derive([name, from, , make]) {
  return make(readFileSync(path.join(MODULES, name, from), 'utf8'));
}

function sha256(file) {
  return createHash('sha256').update(readFileSync(file)).digest('hex');
}

function manifest() {
  const packages = {};
  for (const [name] of FILES) {
    const json = JSON.parse(readFileSync(path.join(MODULES, name, 'package.json'), 'utf8'));
    packages[name] = json.version;
  }
  const files = {};
  for (const [name, from, to] of FILES) files[to] = sha256(path.join(MODULES, name, from));
  for (const entry of DERIVED)
    files[entry[2]] = createHash('sha256').update(derive(entry)).digest('hex');
  return {packages, files};
}

if (!existsSync(MODULES)) {
  console.error('web/node_modules is missing: run "npm ci" in web/ first');
  process.exit(2);
}
const wanted = manifest();
const manifestFile = path.join(VENDOR, 'manifest.json');
if (process.argv.includes('--check')) {
  const problems = [];
  for (const [to, hash] of Object.entries(wanted.files)) {
    const file = path.join(VENDOR, to);
    if (!existsSync(file))
      problems.push(`${to} is missing`);
    else if (sha256(file) !== hash)
      problems.push(`${to} differs from the locked package's file`);
  }
  const recorded = existsSync(manifestFile) ? JSON.parse(readFileSync(manifestFile, 'utf8')) : {};
  if (JSON.stringify(recorded) !== JSON.stringify(wanted))
    problems.push('vendor/manifest.json does not match the locked packages');
  if (problems.length) {
    console.error(`web/vendor/ is out of date (run "npm run vendor" in web/):\n  ${problems.join('\n  ')}`);
    process.exit(1);
  }
  console.log(`web/vendor/ matches ${Object.entries(wanted.packages).map(([n, v]) => `${n}@${v}`).join(', ')}`);
} else {
  rmSync(VENDOR, {recursive: true, force: true});
  for (const [name, from, to] of FILES) {
    mkdirSync(path.dirname(path.join(VENDOR, to)), {recursive: true});
    copyFileSync(path.join(MODULES, name, from), path.join(VENDOR, to));
  }
  for (const entry of DERIVED) writeFileSync(path.join(VENDOR, entry[2]), derive(entry));
  writeFileSync(manifestFile, JSON.stringify(wanted, null, 2) + '\n');
  console.log(`vendored ${readdirSync(VENDOR).join(', ')} into web/vendor/`);
}
