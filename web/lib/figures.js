// The status window's figures from a status document, the safety verdict's age, the session
// and the meter: [{key, label, value, bad}] in display order. Pure.

import {formatRate} from './meter.js';

const dash = '—';
const ms = (value) => (Number.isFinite(value) ? `${Math.round(value)} ms` : dash);

export function statusFigures({status, sinceStatusMs = 0, session, rates, telemetryState, thin}) {
  const s = status ?? {};
  const fresh = s.fresh ?? {};
  const latency = s.latency_ms ?? {};
  const drops = s.drops && typeof s.drops === 'object' ? s.drops : null;
  const since = Number.isFinite(sinceStatusMs) ? Math.max(0, sinceStatusMs) : 0;
  const dropsTotal =
      drops ? Object.values(drops).reduce((sum, n) => sum + (Number.isFinite(n) ? n : 0), 0) : null;
  const failures = Array.isArray(s.stage_failures) ? s.stage_failures : [];
  const failing = failures.filter((f) => f?.state === 'failing' || f?.state === 'down');
  const joints = s.inputs?.joints;
  const jointChannels = Array.isArray(joints?.channels) ? joints.channels : [];
  const figures = [
    {key: 'fps', label: 'fps', value: Number.isFinite(s.fps) ? s.fps.toFixed(1) : dash},
    {key: 'latency', label: 'latency', value: ms(latency.last)},
    {key: 'latency-p95', label: 'latency p95', value: ms(latency.p95)},
    {
      key: 'drops',
      label: 'drops',
      value: dropsTotal === null ? dash : String(dropsTotal),
      detail: drops ? Object.entries(drops).map(([stage, n]) => `${stage} ${n}`).join(', ') : '',
    },
    {
      key: 'valid',
      label: 'valid pixels',
      value: Number.isFinite(s.valid_pixel_fraction) ?
          `${Math.round(s.valid_pixel_fraction * 100)} %` :
          dash,
    },
    {
      key: 'stereo-age',
      label: 'stereo age',
      // The status ages while it travels and waits: add the time since it arrived.
      value: Number.isFinite(fresh.stereo_age_ms) ? ms(fresh.stereo_age_ms + since) : dash,
      bad: status !== null && status !== undefined && fresh.stereo !== true,
    },
    {
      key: 'arm-age',
      label: 'arm age',
      value: ms(fresh.arm_age_ms),
      bad: status !== null && status !== undefined && fresh.arm !== true,
    },
    {key: 'arm-offset', label: 'arm offset', value: ms(fresh.arm_offset_ms)},
    {
      key: 'stage-failures',
      label: 'stage failures',
      value: status ? (failing.length === 0 ? 'none' :
                                              failing.map((f) => `${f.stage} ${f.state}`).join(', ')) :
                      dash,
      detail: failing.map((f) => `${f.stage}: ${f.last_error ?? ''} (${f.consecutive ?? '?'}×)`)
                  .join('; '),
      bad: failing.length > 0,
    },
    {key: 'source', label: 'source', value: typeof s.source === 'string' ? s.source : dash},
    {
      // The joint feed: a silent encoder is named here, with its own detail per joint.
      key: 'joints-input',
      label: 'joints',
      value: joints ? `${joints.name ?? joints.type ?? '?'}: ${joints.state ?? '?'}` : dash,
      // Every failing joint (the reason names only the first), else the reason itself.
      detail: !joints || joints.state === 'ok' ? '' :
          jointChannels.filter((c) => c?.ok === false).map((c) => `${c.name}: ${c.detail}`)
              .join('; ') || (joints.reason ?? ''),
      bad: joints !== undefined && joints !== null && joints.state !== 'ok',
    },
    {key: 'matcher', label: 'matcher', value: typeof s.matcher === 'string' ? s.matcher : dash},
    {
      key: 'session',
      label: 'session',
      value: session?.role ? `${session.role}${session.canWrite ? ' (may change)' : ''}` :
                             'not signed in',
      detail: session?.readOnlyReason ?? '',
    },
    {key: 'telemetry', label: 'telemetry', value: telemetryState ?? dash},
    {
      key: 'bandwidth',
      label: thin ? 'bandwidth (thin link)' : 'bandwidth',
      value: formatRate(rates?.total),
      detail: rates ? ['video', 'cloud', 'telemetry', 'api']
                          .map((kind) => `${kind} ${formatRate(rates[kind])}`)
                          .join(', ') :
                      '',
    },
  ];
  return figures;
}
