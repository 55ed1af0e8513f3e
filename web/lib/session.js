// Who this browser is to the server, as the windows need it: the role, whether changes will be
// accepted, and if not, why (shown in the top bar and by windows beside disabled controls).
// Pure: app code does the requests. GET api/v1/session answers the role of the cookie (or the
// bearer token) when the server has that route; older servers only say it to our own sign-in.

import {Access} from '../access.js';

export const SESSION_PATH = 'api/v1/session';

/** The session before anything is known: nothing may be changed yet. */
export const UNKNOWN_SESSION =
    Object.freeze({role: null, canWrite: false, readOnlyReason: 'connecting to the server'});

function reasonFor(role, openReads) {
  if (role === 'pilot') return null;
  if (role === 'observer') return 'Observer: you may watch; changes need the pilot\'s token';
  return openReads ? 'Not signed in: anyone may watch here; changes need the pilot\'s token' :
                     'Not signed in: sign in to watch; changes need the pilot\'s token';
}

/**
 * The ctx.session of a GET api/v1/session answer (HTTP status and parsed body), or null when
 * the answer is not one (route missing on an older server, bad JSON): then sessionFromAccess.
 */
export function sessionFromRoute(httpStatus, body) {
  if (httpStatus !== 200 || !body || typeof body !== 'object') return null;
  const role = body.role === 'pilot' || body.role === 'observer' ? body.role : null;
  if (body.role !== null && role === null) return null;
  const canWrite = body.can_write === true && role === 'pilot';
  return {
    role,
    canWrite,
    readOnlyReason: canWrite ? null : reasonFor(role, body.open_reads === true),
    via: typeof body.via === 'string' ? body.via : null,
    openReads: body.open_reads === true,
  };
}

/**
 * The ctx.session from what the page learnt without the route: access.js's state and the role
 * our own sign-in answered (null after a reload).
 */
export function sessionFromAccess(access, role) {
  switch (access) {
    case Access.SIGNED_IN:
      if (role === 'pilot' || role === 'observer')
        return {role, canWrite: role === 'pilot', readOnlyReason: reasonFor(role, false)};
      return {
        role: null,
        canWrite: false,
        readOnlyReason: 'Role unknown: this server cannot tell the page its session\'s role; ' +
            'sign in again to change settings',
      };
    case Access.OPEN:
      return {role: null, canWrite: false, readOnlyReason: reasonFor(null, true)};
    case Access.NEEDED:
      return {role: null, canWrite: false, readOnlyReason: reasonFor(null, false)};
    default:
      return UNKNOWN_SESSION;
  }
}

/** Equal as far as a window can tell (so 'session' is emitted on a change only). */
export function sameSession(a, b) {
  return a?.role === b?.role && a?.canWrite === b?.canWrite &&
      a?.readOnlyReason === b?.readOnlyReason;
}

/**
 * access.js's {access, role} from a GET api/v1/session answer (sessionFromRoute's result): a
 * role means our cookie lets us in; none, reads open or closed.
 */
export function accessFromSession(session) {
  if (session.role) return {access: Access.SIGNED_IN, role: session.role};
  return {access: session.openReads ? Access.OPEN : Access.NEEDED, role: null};
}
