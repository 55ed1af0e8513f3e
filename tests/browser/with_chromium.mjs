// Runs node with the given arguments when headless Chromium is installed; otherwise says why
// and exits 77, which CTest counts as skipped (SKIP_RETURN_CODE) rather than passed or failed.
import {spawnSync} from 'node:child_process';
import {existsSync} from 'node:fs';

const chromium = process.env.CHROMIUM_BIN || '/usr/bin/chromium';
if (!existsSync(chromium)) {
  console.log(`SKIP: ${
      chromium} not found; install it (apt-get install -y chromium) to run the browser tests`);
  process.exit(77);
}
const run = spawnSync(process.execPath, process.argv.slice(2), {stdio: 'inherit'});
process.exit(run.status ?? 1);
