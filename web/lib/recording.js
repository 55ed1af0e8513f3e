// The recording control of the status window: what GET api/v1/recording says, in words, and
// whether this session may start or stop one. Pure.

const MB = 1024 * 1024;

function progressText(p) {
  if (!p) return '';
  const parts = [`${p.frames} frames`];
  if (p.dropped_frames > 0) parts.push(`${p.dropped_frames} dropped`);
  parts.push(`${(p.bytes / MB).toFixed(0)} MB`, `${Math.round(p.seconds)} s`);
  return `${p.name}: ${parts.join(', ')}`;
}

/**
 * @param {object|null} state  the GET api/v1/recording body (null: not known yet)
 * @param {{canWrite: boolean, readOnlyReason?: string}|null} session
 * @returns {{recording: boolean, value: string, detail: string, action: 'start'|'stop',
 *            button: string, disabled: boolean, reason: string, bad: boolean}}
 */
export function recordingView(state, session) {
  const recording = state?.recording === true;
  const last = state?.last ?? null;
  const stoppedByFault = !recording && last?.state === 'stopped';
  const mayWrite = Boolean(session?.canWrite);
  return {
    recording,
    value: state === null || state === undefined ? '—' : recording ? 'REC' : 'not recording',
    detail: recording ? progressText(state.current) :
        last ? `last: ${progressText(last)}${stoppedByFault ? ` — stopped: ${last.stop_reason}` :
                                               last.state === 'finishing' ? ' — writing its last pairs' : ''}` :
               '',
    action: recording ? 'stop' : 'start',
    button: recording ? 'Stop recording' : 'Record',
    disabled: !mayWrite || state === null || state === undefined,
    reason: mayWrite ? '' : (session?.readOnlyReason || 'Only the pilot may record.'),
    bad: stoppedByFault,
  };
}
