#!/bin/sh
# Runs a command in a network namespace of its own whose loopback also has 127.0.0.2, so that two
# arv-fake-gv-camera-0.8 (which both listen on the GigE Vision port) can run side by side: the
# host's network is never touched. Exits with $GIGE_SKIP_CODE (default 77, CTest's
# SKIP_RETURN_CODE) when the fake camera, unshare or ip is missing or no namespace can be made
# (not root).
skip=${GIGE_SKIP_CODE:-77}
for tool in arv-fake-gv-camera-0.8 unshare ip; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "SKIPPED: $tool is not installed (Debian: aravis-tools, util-linux, iproute2)"
    exit "$skip"
  fi
done
if ! unshare --net true 2>/dev/null; then
  echo "SKIPPED: cannot create a network namespace (unshare --net needs root or user namespaces)"
  exit "$skip"
fi
exec unshare --net sh -c 'ip link set lo up && ip addr add 127.0.0.2/8 dev lo && exec "$@"' sh "$@"
