// Issue 9 §3 against the real server: CANopen frames written by this process to the server's
// descriptor 3 (joints.interface "fd:3", the way a gateway or a test hands it a bus) drive the
// arm pose in the status; a silent node makes the status and the arm's freshness say so, naming
// the joint, and the pose comes back when the node does; a candump log replays to the angles it
// encodes, and its end is reported.

import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { pollUntil } from './http_client.mjs';
import { startServer } from './server.mjs';

const repo = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');
const shipped = JSON.parse(readFileSync(path.join(repo, 'config', 'synthetic-dive.json'), 'utf8'));
const COUNTS = 16384;  // 14-bit single-turn encoders

// A struct can_frame as the kernel lays it out: id (LE u32), length, 3 pad bytes, 8 data bytes.
function canFrame(id, data) {
  const frame = Buffer.alloc(16);
  frame.writeUInt32LE(id, 0);
  frame[4] = data.length;
  Buffer.from(data).copy(frame, 8);
  return frame;
}
const countsOf = (deg) => ((Math.round((deg / 360) * COUNTS) % COUNTS) + COUNTS) % COUNTS;
const degOf = (counts) => {
  const wrapped = counts >= COUNTS / 2 ? counts - COUNTS : counts;
  return (wrapped * 360) / COUNTS;
};
const le32 = (v) => [v & 0xff, (v >>> 8) & 0xff, (v >>> 16) & 0xff, (v >>> 24) & 0xff];

function configWith(joints, folder) {
  const config = structuredClone(shipped);
  config.name = 'can joints test';
  config.arm = path.join(repo, 'config', 'comas-arm.json');
  config.joints = joints;
  const file = path.join(folder, 'config.json');
  writeFileSync(file, JSON.stringify(config, null, 2));
  return file;
}

const encoders = (extra = {}) => [1, 2, 3, 4, 5].map((node) => ({
  node_id: node, counts_per_revolution: COUNTS, read_resolution_by_sdo: false, ...extra,
}));

async function status(server) {
  const answer = await fetch(new URL('api/v1/status', server.baseUrl + '/'));
  assert.equal(answer.status, 200);
  return answer.json();
}

// Polls the status until `predicate` holds; returns that status and when it first held.
const statusWhen = (server, predicate, what, timeoutMs = 30000) =>
  pollUntil(() => status(server), predicate, what, {
    timeoutMs,
    describe: (s) => `status inputs ${JSON.stringify(s?.inputs)}, joints ${
        JSON.stringify(s?.joints_deg)}, fresh ${JSON.stringify(s?.fresh)}`,
  });

const poseIs = (pose) => (s) => Array.isArray(s.joints_deg) &&
    s.joints_deg.every((q, i) => Math.abs(q - degOf(countsOf(pose[i]))) < 0.002);

describe('CANopen encoders on fd:3 drive the arm pose', () => {
  let server, folder, sender;
  let pose = [-5, 50, 40, 170, 80];
  let silentNode = 0;
  const fromServer = [];
  before(async () => {
    folder = mkdtempSync(path.join(tmpdir(), 'rovdepth-can-'));
    const config = configWith({
      type: 'canopen', interface: 'fd:3', nmt_start: true,
      heartbeat_timeout_ms: 500, position_timeout_ms: 200, joints: encoders(),
    }, folder);
    server = await startServer({ config, fd3: true, extraArgs: ['--state-dir', folder] });
    server.fd3.on('data', (chunk) => fromServer.push(chunk));
    server.fd3.on('error', () => {});  // the server's end closes at stop
    // 100 Hz positions (a SYNC cycle), a heartbeat every 100 ms.
    let tick = 0;
    sender = setInterval(() => {
      for (let node = 1; node <= 5; ++node) {
        if (node === silentNode) continue;
        server.fd3.write(canFrame(0x180 + node, le32(countsOf(pose[node - 1]))));
        if (tick % 10 === 0) server.fd3.write(canFrame(0x700 + node, [0x05]));
      }
      ++tick;
    }, 10);
  });
  after(async () => {
    clearInterval(sender);
    if (server) await server.stop();
    rmSync(folder, { recursive: true, force: true });
  });

  it('the status shows the encoded angles, fresh, and the server sent NMT start', async () => {
    const { status: s } = await statusWhen(
        server, (st) => poseIs(pose)(st) && st.inputs.joints.state === 'ok' && st.fresh.arm,
        'the encoded pose, fresh');
    assert.equal(s.inputs.joints.type, 'canopen');
    assert.equal(s.inputs.joints.name, 'CANopen on fd:3');
    assert.deepEqual(s.inputs.joints.channels.map((c) => c.name),
                     [1, 2, 3, 4, 5].map((n) => `q${n} (node ${n})`));
    assert.ok(s.inputs.joints.counters.positions > 0);
    const sent = Buffer.concat(fromServer);
    assert.ok(sent.length >= 16, 'the server wrote a frame');
    assert.equal(sent.readUInt32LE(0), 0x000, 'NMT');
    assert.deepEqual([...sent.subarray(8, 10)], [0x01, 0x00], 'start all nodes');
  });

  it('a changed position reaches the status', async () => {
    const start = Date.now();
    pose = [0, 45, 30, 160, 70];
    const { atMs } = await statusWhen(server, poseIs(pose), 'the new pose');
    console.log(`FIGURE CAN position written -> status shows it: ${atMs - start} ms ` +
                '(status polled every 50 ms; a frame must be processed with the new sample)');
  });

  it('a silent node: the status names it, the arm goes stale, and both come back', async () => {
    silentNode = 3;
    const silenced = Date.now();
    const { status: s, atMs } = await statusWhen(
        server, (st) => st.inputs.joints.state === 'timed out' && st.fresh.arm === false,
        'the silent node reported');
    assert.match(s.inputs.joints.reason, /^q3 \(node 3\): no (position|heartbeat) for /);
    assert.equal(s.inputs.joints.channels[2].ok, false);
    assert.equal(s.inputs.joints.channels[1].ok, true);
    console.log(`FIGURE CAN node silent -> status says so: ${atMs - silenced} ms ` +
                '(position_timeout_ms 200, arm_limit_ms ' + s.fresh.arm_limit_ms + ')');
    await statusWhen(server, (st) => /no heartbeat/.test(st.inputs.joints.reason),
                     'the heartbeat loss');
    silentNode = 0;
    const back = Date.now();
    const { atMs: recovered } = await statusWhen(
        server, (st) => st.inputs.joints.state === 'ok' && st.fresh.arm === true, 'recovered');
    console.log(`FIGURE CAN node back -> status ok: ${recovered - back} ms`);
  });
});

describe('a candump log replays to the angles it encodes', () => {
  let server, folder;
  const pose = [10, 30, 20, 90, 45];
  before(async () => {
    folder = mkdtempSync(path.join(tmpdir(), 'rovdepth-candump-'));
    // 6 s at 100 Hz, as `candump -l` writes it, with heartbeats every 100 ms: 3000 positions
    // and 300 heartbeats.
    const lines = [];
    for (let k = 0; k < 600; ++k) {
      const t = (1436509052 + k * 0.01).toFixed(6);
      for (let node = 1; node <= 5; ++node) {
        const data = le32(countsOf(pose[node - 1])).map((b) => b.toString(16).padStart(2, '0'));
        lines.push(`(${t}) can0 ${(0x180 + node).toString(16).toUpperCase()}#${data.join('').toUpperCase()}`);
        if (k % 10 === 0) lines.push(`(${t}) can0 ${(0x700 + node).toString(16).toUpperCase()}#05`);
      }
    }
    writeFileSync(path.join(folder, 'joints.log'), lines.join('\n') + '\n');
    const config = configWith({
      type: 'candump', file: 'joints.log', loop: false, speed: 1,
      heartbeat_timeout_ms: 500, position_timeout_ms: 200, joints: encoders(),
    }, folder);
    server = await startServer({ config, extraArgs: ['--state-dir', folder] });
  });
  after(async () => {
    if (server) await server.stop();
    rmSync(folder, { recursive: true, force: true });
  });

  it('shows the log\'s pose while it plays, then that the log ended', async () => {
    const { status: s } = await statusWhen(
        server, (st) => poseIs(pose)(st) && st.inputs.joints.state === 'ok' && st.fresh.arm,
        'the logged pose');
    assert.equal(s.inputs.joints.type, 'candump');
    assert.equal(s.inputs.joints.name, 'candump joints.log');
    const { status: ended } = await statusWhen(
        server, (st) => st.inputs.joints.state === 'timed out' && st.fresh.arm === false,
        'the end of the log', 20000);
    assert.match(ended.inputs.joints.reason, /^the log joints\.log ended \(3300 frames\); /);
  });
});

describe('a candump log the server cannot use is refused at start', () => {
  it('names the file, the line and what was expected', async () => {
    const folder = mkdtempSync(path.join(tmpdir(), 'rovdepth-candump-bad-'));
    try {
      writeFileSync(path.join(folder, 'joints.log'),
                    '(1.000000) can0 181#00000000\n(1.010000) can0 181#0000000\n');
      const config = configWith({ type: 'candump', file: 'joints.log', joints: encoders() }, folder);
      await assert.rejects(startServer({ config, extraArgs: ['--state-dir', folder] }),
                           (error) => {
                             assert.match(error.message, /joints\.log:2: "\(1\.010000\) can0 181#0000000": the data must be 0 to 8 bytes as pairs of hex digits/);
                             return true;
                           });
    } finally {
      rmSync(folder, { recursive: true, force: true });
    }
  });
});
