// The Calibrate window's decisions: what GET api/v1/calibration says, in words, and which of the
// flow's buttons this session may press now. Pure (no DOM), tested in tests/browser.

/** The board's four outer corners, in outline order, from its corners (row by row). */
export function boardOutline(corners, board) {
  const {cols, rows} = board ?? {};
  if (!Array.isArray(corners) || !(cols >= 2) || !(rows >= 2) || corners.length !== cols * rows)
    return [];
  return [corners[0], corners[cols - 1], corners[cols * rows - 1], corners[cols * (rows - 1)]];
}

function px(value) {
  return Number.isFinite(value) ? `${value.toFixed(3)} px` : '—';
}

function detectionText(detection) {
  if (!detection) return 'Looking for the board…';
  const seen = (camera) => (camera?.found ? 'seen' : 'not seen');
  const still = detection.still_s > 0 ? `, still ${detection.still_s.toFixed(1)} s` : '';
  return `Board ${seen(detection.left)} in the left camera, ${seen(detection.right)} in the right ` +
         `(frame ${detection.sequence}${still})`;
}

/**
 * @param {object|null} state  the GET api/v1/calibration body (null: not known yet)
 * @param {{canWrite: boolean, readOnlyReason?: string}|null} session
 * @param {{busy?: boolean}} [o]  a request of this window is under way
 */
export function calibrationView(state, session, {busy = false} = {}) {
  const known = state !== null && state !== undefined;
  const mayWrite = Boolean(session?.canWrite);
  const reason = mayWrite ? '' : (session?.readOnlyReason || 'Only the pilot may calibrate.');
  const running = state?.run?.state === 'running';
  const views = Array.isArray(state?.views) ? state.views : [];
  const detection = state?.detection ?? null;
  const seenInBoth = detection?.left?.found === true && detection?.right?.found === true;
  const result = state?.result ?? null;
  const locked = !mayWrite || !known || busy;
  const why = (ok, otherwise) => (mayWrite ? (ok ? '' : otherwise) : reason);

  let progress = '';
  if (running)
    progress = `${Math.round(100 * (state.run.progress ?? 0))} % — ${state.run.stage || 'running'}`;
  else if (state?.run?.state === 'failed')
    progress = `Refused: ${state.run.error}`;
  else if (state?.run?.state === 'done' && result)
    progress = `${state.run.method}: rms ${px(result.rms_px)} over ${views.length} views`;

  return {
    known,
    mayWrite,
    reason,
    running,
    detection: detectionText(detection),
    seenInBoth,
    capture: {disabled: locked || running || !seenInBoth,
              title: why(seenInBoth && !running,
                         running ? 'A calibration runs.' : 'The board must be seen whole in both cameras.')},
    auto: {on: state?.auto?.on === true, disabled: locked,
           text: state?.auto?.on ? 'Auto capture: on' : 'Auto capture: off', title: reason},
    run: {disabled: locked || running || views.length < 3,
          title: why(!running && views.length >= 3,
                     running ? 'A calibration runs.' : `Capture at least 3 views (${views.length} so far).`)},
    apply: {disabled: locked || running || !result, title: why(Boolean(result), 'Run a calibration first.')},
    save: {disabled: locked || running || !result, title: why(Boolean(result), 'Run a calibration first.')},
    drop: {disabled: locked || running, title: reason},
    progress,
    progressValue: running ? (state.run.progress ?? 0) : (result ? 1 : 0),
    views: views.map((view) => ({
      name: view.name,
      left: px(view.rms_left_px),
      right: px(view.rms_right_px),
      note: view.used === null || view.used === undefined ? 'not in the result' :
          view.outlier ? 'outlier, left out' : view.used ? 'used' : 'left out',
      bad: view.outlier === true,
    })),
    applied: state?.applied ? `Applied to the running rig from frame ${state.applied.applies_from_frame}` : '',
    saved: state?.saved ? `Saved to ${state.saved.file} (previous file: ${state.saved.backup})` : '',
    coverage: (side) => {
      const c = state?.coverage;
      return c ? {cols: c.cols, rows: c.rows, counts: c[side]?.counts ?? [],
                  fraction: c[side]?.fraction ?? 0} : null;
    },
  };
}
