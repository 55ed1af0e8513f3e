// The status window's figures from a status document, the safety verdict's age, the session
// and the meter: [{key, label, value, bad}] in display order. Pure.

import {formatRate} from './meter.js';

const dash = '—';
const ms = (value) => (Number.isFinite(value) ? `${Math.round(value)} ms` : dash);

/** One input of status `inputs`: its name and state; when failing, every failing channel. */
function inputFigure(key, label, input) {
  const channels = Array.isArray(input?.channels) ? input.channels : [];
  return {
    key,
    label,
    value: input ? `${input.name ?? input.type ?? '?'}: ${input.state ?? '?'}` : dash,
    // Every failing channel (the reason names only the first), else the reason itself.
    detail: !input || input.state === 'ok' ? '' :
        channels.filter((c) => c?.ok === false).map((c) => `${c.name}: ${c.detail}`).join('; ') ||
            (input.reason ?? ''),
    bad: input !== undefined && input !== null && input.state !== 'ok',
  };
}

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
    // The camera pair (a lost camera named here) and the joint feed (a silent encoder).
    inputFigure('stereo-input', 'cameras', s.inputs?.stereo),
    inputFigure('joints-input', 'joints', s.inputs?.joints),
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
