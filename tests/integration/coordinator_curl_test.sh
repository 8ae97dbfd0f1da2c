#!/usr/bin/env bash
# A user's walk-through of the coordinator's API with curl only (server/api/openapi.yaml):
# start it, create a session from scenes/sphere.json, list, get, upload the geometry (when
# membrane-peer is given), join two peers, heartbeat, poke, read the partition, leave, delete.
# Every status is checked with curl -w '%{http_code}'; python3 (stdlib) only builds and reads JSON.
#
# Usage: coordinator_curl_test.sh COORDINATOR SOURCE_DIR WORKDIR [PEER]
set -euo pipefail

if (($# < 3 || $# > 4)); then
  echo "usage: $0 COORDINATOR SOURCE_DIR WORKDIR [PEER]" >&2
  exit 2
fi
coordinator=$1
source_dir=$2
workdir=$3
peer_binary=${4:-}
python=/usr/bin/python3  # Debian's; a python3 earlier on PATH may be a slow shim
[[ -x $python ]] || python=python3

rm -rf "$workdir/data"
mkdir -p "$workdir"
body=$workdir/body.json
stdout=$workdir/coordinator.out
stderr=$workdir/coordinator.err

fail() {
  echo "FAIL: $*" >&2
  echo "coordinator stderr ($stderr):" >&2
  tail -n 20 "$stderr" >&2 || true
  exit 1
}

"$coordinator" --listen 127.0.0.1:0 --data "$workdir/data" >"$stdout" 2>"$stderr" &
pid=$!
# Whatever happens, the server does not outlive the test.
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true' EXIT

port=
for _ in $(seq 150); do
  port=$(sed -n 's/^listening on 127\.0\.0\.1:\([0-9][0-9]*\)$/\1/p' "$stdout")
  [[ -n $port ]] && break
  kill -0 "$pid" 2>/dev/null || fail "the coordinator exited before listening"
  sleep 0.1
done
[[ -n $port ]] || fail "no 'listening on 127.0.0.1:PORT' line within 15 s"
base=http://127.0.0.1:$port
echo "ok   coordinator listening on 127.0.0.1:$port"

# request METHOD PATH EXPECTED_STATUS [curl options...]: the body lands in $body.
request() {
  local method=$1 path=$2 expected=$3
  shift 3
  local status
  status=$(curl -sS --max-time 20 -o "$body" -w '%{http_code}' -X "$method" "$@" "$base$path") ||
    fail "$method $path: curl failed"
  [[ $status == "$expected" ]] || fail "$method $path: expected $expected, got $status: $(head -c 600 "$body")"
  echo "ok   $method $path -> $status"
}

# field PATH: a value of the last response's JSON body by dotted path (numbers index lists).
field() {
  "$python" - "$body" "$1" <<'EOF'
import json, sys
value = json.load(open(sys.argv[1]))
for key in sys.argv[2].split("."):
    value = value[int(key)] if isinstance(value, list) else value[key]
print(value if isinstance(value, str) else json.dumps(value))
EOF
}

expect_equal() {  # expect_equal WHAT GOT WANTED
  [[ $2 == "$3" ]] || fail "$1: got $2, expected $3"
}

json=(-H 'Content-Type: application/json')

request GET /healthz 200
expect_equal "healthz status" "$(field status)" ok

# Create a session from the scene file, wrapped as {"scene": ...}; peers that stay silent for a
# minute are dropped (the default is 2 s, shorter than a walk-through between heartbeats).
"$python" -c 'import json, sys; print(json.dumps({"scene": json.load(open(sys.argv[1])), "heartbeat_timeout_s": 60}))' \
  "$source_dir/scenes/sphere.json" >"$workdir/create.json"
request POST /api/v1/sessions 201 "${json[@]}" --data-binary "@$workdir/create.json"
sid=$(field session.id)
owner=$(field owner_token)
[[ $sid =~ ^[0-9a-f]{16}$ ]] || fail "session id $sid"
[[ $owner =~ ^[0-9a-f]{64}$ ]] || fail "owner token $owner"
owner_auth=(-H "Authorization: Bearer $owner")

request GET /api/v1/sessions 200
expect_equal "listed session" "$(field sessions.0.id)" "$sid"
request GET "/api/v1/sessions/$sid" 200
expect_equal "session name" "$(field name)" sphere
expect_equal "has_geometry" "$(field has_geometry)" false

if [[ -n $peer_binary ]]; then
  "$peer_binary" sphere --level 6 --to 6 -o "$workdir/sphere.mgrid" >/dev/null
  request PUT "/api/v1/sessions/$sid/geometry" 204 "${owner_auth[@]}" -H 'Content-Type: application/octet-stream' \
    --data-binary "@$workdir/sphere.mgrid"
  request GET "/api/v1/sessions/$sid/geometry" 200
  cmp -s "$body" "$workdir/sphere.mgrid" || fail "GET geometry is not the uploaded file"
  echo "ok   geometry reads back byte for byte"
fi

# Join two actors; the second one's join splits the tiles between them.
request POST "/api/v1/sessions/$sid/peers" 401 "${json[@]}" -d '{"role": "actor", "endpoint": "127.0.0.1:40001"}'
request POST "/api/v1/sessions/$sid/peers" 201 "${owner_auth[@]}" "${json[@]}" \
  -d '{"role": "actor", "endpoint": "127.0.0.1:40001", "point_of_interest": {"level": 6, "face": 100}}'
peer1=$(field peer.id)
token1=$(field peer_token)
request POST "/api/v1/sessions/$sid/peers" 201 "${owner_auth[@]}" "${json[@]}" \
  -d '{"role": "actor", "endpoint": "127.0.0.1:40002"}'
peer2=$(field peer.id)
token2=$(field peer_token)
expect_equal "second peer's actors" "$(field partition.actors)" "[$peer1, $peer2]"

request POST "/api/v1/sessions/$sid/peers/$peer1/heartbeat" 200 -H "Authorization: Bearer $token1" "${json[@]}" \
  -d '{"stats": {"fps": 60}}'
request POST "/api/v1/sessions/$sid/peers/$peer1/heartbeat" 403 -H "Authorization: Bearer $token2" "${json[@]}" -d '{}'

request POST "/api/v1/sessions/$sid/pokes" 202 "${owner_auth[@]}" "${json[@]}" \
  -d '{"level": 6, "face": 2080, "barycentric": [0.25, 0.25, 0.5], "force_n": 2.0, "duration_s": 0.25}'
routed=$(field routed_to)
[[ $routed == "$peer1" || $routed == "$peer2" ]] || fail "poke routed to $routed, not an actor"

request GET "/api/v1/sessions/$sid/partition" 200
expect_equal "partition actors" "$(field actors)" "[$peer1, $peer2]"
version=$(field version)

request DELETE "/api/v1/sessions/$sid/peers/$peer2" 204 -H "Authorization: Bearer $token2"
request GET "/api/v1/sessions/$sid/partition" 200
expect_equal "actors after one left" "$(field actors)" "[$peer1]"
(($(field version) > version)) || fail "the partition was not re-planned when an actor left"

request GET "/api/v1/sessions/$sid/events" 200
expect_equal "first event" "$(field events.0.type)" session_created

request DELETE "/api/v1/sessions/$sid" 403 -H "Authorization: Bearer $token1"
request DELETE "/api/v1/sessions/$sid" 204 "${owner_auth[@]}"
request GET "/api/v1/sessions/$sid" 404
expect_equal "error code" "$(field error.code)" not_found

request GET /metrics 200
grep -q '^membrane_sessions ' "$body" || fail "/metrics has no membrane_sessions"

# A clean stop: SIGTERM, exit status 0.
kill -TERM "$pid"
for _ in $(seq 50); do
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.1
done
kill -0 "$pid" 2>/dev/null && fail "the coordinator still runs 5 s after SIGTERM"
status=0
wait "$pid" || status=$?
trap - EXIT
expect_equal "exit status on SIGTERM" "$status" 0
echo "ok   SIGTERM: the coordinator exits 0"
echo "curl walk-through passed"
