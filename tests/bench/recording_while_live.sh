#!/usr/bin/env bash
# The cost of recording beside the live pipeline: starts the server on the full-size synthetic
# dive, reads its fps for 10 s, records 10 s over REST (PNG, or uncompressed TIFF with
# --uncompressed), reads its fps again, and prints what the recording kept and dropped.
# Usage: tests/bench/recording_while_live.sh [BUILD_DIR] [--uncompressed]
set -euo pipefail
build=${1:-build}
extra=""
[[ "${2:-}" == "--uncompressed" ]] && extra=',"compress":false'
state=$(mktemp -d)
port=$((20000 + RANDOM % 20000))
export ROVDEPTH_PILOT_TOKEN=pilot-recording-bench-0123456789abcdef
"$build/rovdepth" --config "$(dirname "$0")/../../config/synthetic-dive.json" --port "$port" \
  --bind 127.0.0.1 --state-dir "$state" >/dev/null 2>"$state.log" &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null; rm -rf "$state" "$state.log"' EXIT
url=http://127.0.0.1:$port
for _ in $(seq 60); do curl -sf "$url/api/v1/status" >/dev/null && break; sleep 0.5; done
fps() { curl -s "$url/api/v1/status" | python3 -c 'import json,sys; print(json.load(sys.stdin)["fps"])'; }
post() {
  curl -s -o /dev/null -w '%{http_code} in %{time_total} s' -X POST \
    -H "authorization: Bearer $ROVDEPTH_PILOT_TOKEN" -H 'content-type: application/json' \
    -d "$1" "$url/api/v1/recording"
}
sleep 5
echo "live alone: fps $(fps), $(sleep 5; fps)"
echo "start: $(post "{\"action\":\"start\",\"name\":\"bench\"$extra}")"
sleep 5
echo "recording: fps $(fps), $(sleep 5; fps)"
echo "stop: $(post '{"action":"stop"}')"
for _ in $(seq 200); do
  answer=$(curl -s "$url/api/v1/recording")
  grep -q '"state":"complete"' <<<"$answer" && break
  sleep 0.2
done
python3 -c 'import json,sys; d=json.loads(sys.argv[1])["last"]; print("recorded %d pairs, %d dropped, %.0f MB in %.1f s (state %s)" % (d["frames"], d["dropped_frames"], d["bytes"]/1e6, d["seconds"], d["state"]))' "$answer"
