#!/usr/bin/env bash
# The coordinator's load benchmark, with nginx serving the same bytes as the peer in the same run.
#
# 1. Starts membrane-coordinator on a fresh --data directory, creates a session from
#    scenes/sphere.json, joins one actor, and reads GET /api/v1/sessions/{id} (the body under load).
# 2. wrk, closed-loop and paced by bench/coordinator_load.lua (each connection waits
#    connections * 1000 / rate ms between its requests), GETs that route for --duration seconds.
# 3. nginx (our own instance, config in the temp dir) serves the same body as a static file at the
#    same path with Content-Type application/json; the same wrk settings run against it.
# 4. bench/coordinator_ws_clients.py: --ws-clients observers of the session's event stream each
#    receive all of --ws-events heartbeat stats events, exactly once and in order.
# Output: JSON lines on stdout (one per measured thing, then the comparison); progress on stderr.
# Everything started here is stopped on exit, failure or interrupt included.
set -euo pipefail

script_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo_root=$(cd "$script_dir/.." && pwd)
python=${PYTHON:-/usr/bin/python3}  # Debian's: python3-websockets lives there
nginx_binary=${NGINX:-/usr/sbin/nginx}
route='GET /api/v1/sessions/{id}'

usage() {
  cat <<EOF
usage: $0 [options]

Load benchmark of membrane-coordinator: p50/p90/p99 latency of $route under a
paced wrk load, the same load against nginx serving the same body as a static file, and
WebSocket observers that must each receive every event of a session. JSON lines on stdout.

options:
  --coordinator PATH    membrane-coordinator binary (default: build/ci/server/cli/membrane-coordinator
                        under the repository root)
  --duration S          seconds of measured load per server (default 20)
  --warmup S            seconds of unmeasured load per server first (default 2)
  --connections N       wrk connections (default 200)
  --rate R              total offered requests/s over all connections (default 2000)
  --threads T           wrk threads (default 2)
  --server-threads N    coordinator --threads and nginx worker_processes, the same for both (default 1)
  --ws-clients N        WebSocket observers (default 100)
  --ws-events N         heartbeat stats events each observer must receive (default 500)
  --ws-rate R           heartbeats per second, 0: as fast as the sender can (default 50)
  --ws-processes N      client processes the observers are spread over (default 2)
  --quick               3 s, 1 s warm-up, 50 connections, 20 observers, 100 events (for the CI check);
                        options given explicitly still win
  --check               exit 1 unless every line has its fields, no request failed (errors,
                        non_2xx, wrong_length all 0), received_all is true and the coordinator
                        stopped with status 0 (latency targets are reported, never checked)
  --keep                keep the temp directory (logs, configs, wrk output) and print its path
  -h, --help            this text

Targets (reported in the comparison line): coordinator p99 under 5 ms and within 2x of nginx's.
Requires wrk, nginx ($nginx_binary), $python with websockets.
Exit status: 0 it ran (targets met or not), 1 a malfunction (a server failed to start, died or did
not stop with status 0, the WebSocket check could not run) or a failed --check, 2 bad options,
77 a required program is missing.
EOF
}

die() { echo "coordinator_load: $*" >&2; exit 1; }
note() { echo "coordinator_load: $*" >&2; }

coordinator=
duration='' warmup='' connections='' rate='' threads='' server_threads=''
ws_clients='' ws_events='' ws_rate='' ws_processes=''
quick=0 check=0 keep=0
need_value() { if (($# < 2)) || [[ -z $2 ]]; then echo "coordinator_load: $1 needs a value" >&2; exit 2; fi; }
while (($#)); do
  case $1 in
    --coordinator) need_value "$@"; coordinator=$2; shift 2 ;;
    --duration) need_value "$@"; duration=$2; shift 2 ;;
    --warmup) need_value "$@"; warmup=$2; shift 2 ;;
    --connections) need_value "$@"; connections=$2; shift 2 ;;
    --rate) need_value "$@"; rate=$2; shift 2 ;;
    --threads) need_value "$@"; threads=$2; shift 2 ;;
    --server-threads) need_value "$@"; server_threads=$2; shift 2 ;;
    --ws-clients) need_value "$@"; ws_clients=$2; shift 2 ;;
    --ws-events) need_value "$@"; ws_events=$2; shift 2 ;;
    --ws-rate) need_value "$@"; ws_rate=$2; shift 2 ;;
    --ws-processes) need_value "$@"; ws_processes=$2; shift 2 ;;
    --quick) quick=1; shift ;;
    --check) check=1; shift ;;
    --keep) keep=1; shift ;;
    -h | --help) usage; exit 0 ;;
    *) echo "coordinator_load: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if ((quick)); then
  : "${duration:=3}" "${warmup:=1}" "${connections:=50}" "${ws_clients:=20}" "${ws_events:=100}"
fi
: "${coordinator:=$repo_root/build/ci/server/cli/membrane-coordinator}"
: "${duration:=20}" "${warmup:=2}" "${connections:=200}" "${rate:=2000}" "${threads:=2}" "${server_threads:=1}"
: "${ws_clients:=100}" "${ws_events:=500}" "${ws_rate:=50}" "${ws_processes:=2}"

positive_int() { [[ $2 =~ ^[1-9][0-9]*$ ]] || { echo "coordinator_load: $1 must be a positive integer, got '$2'" >&2; exit 2; }; }
positive_int --duration "$duration"
[[ $warmup =~ ^[0-9]+$ ]] || { echo "coordinator_load: --warmup must be an integer >= 0, got '$warmup'" >&2; exit 2; }
positive_int --connections "$connections"
positive_int --rate "$rate"
positive_int --threads "$threads"
positive_int --server-threads "$server_threads"
positive_int --ws-clients "$ws_clients"
positive_int --ws-events "$ws_events"
positive_int --ws-processes "$ws_processes"
[[ $ws_rate =~ ^[0-9]+([.][0-9]+)?$ ]] || { echo "coordinator_load: --ws-rate must be a number >= 0, got '$ws_rate'" >&2; exit 2; }
((connections >= threads)) || { echo "coordinator_load: --connections ($connections) must be >= --threads ($threads)" >&2; exit 2; }
((connections % threads == 0)) || note "warning: wrk gives each thread connections/threads = $((connections / threads)) connections, $((connections / threads * threads)) in all"

missing=
command -v wrk >/dev/null || missing+=" wrk"
[[ -x $nginx_binary ]] || missing+=" nginx($nginx_binary)"
"$python" -c 'import websockets' 2>/dev/null || missing+=" $python-websockets"
if [[ -n $missing ]]; then
  echo "coordinator_load: missing:$missing (Debian: apt-get install wrk nginx-light python3-websockets)" >&2
  exit 77
fi
[[ -x $coordinator ]] || die "--coordinator: '$coordinator' is not an executable (build it: cmake --build build/ci --target membrane-coordinator)"
scene_file=$repo_root/scenes/sphere.json
[[ -f $scene_file ]] || die "no scene file at $scene_file"

work=$(mktemp -d "${TMPDIR:-/tmp}/coordinator-load.XXXXXX")
chmod 755 "$work"  # nginx's workers drop to 'nobody' when run as root and must read www/
coordinator_pid='' nginx_pid='' coordinator_status=''
out_lines=$work/results.jsonl
: >"$out_lines"

stop_status=
stop_process() {  # stop_process PID NAME: SIGTERM, up to 10 s, then SIGKILL; the exit status in $stop_status
  local pid=$1 name=$2 status=0
  kill -TERM "$pid" 2>/dev/null || true
  for _ in $(seq 100); do
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  if kill -0 "$pid" 2>/dev/null; then
    note "$name (pid $pid) ignored SIGTERM for 10 s: SIGKILL"
    kill -KILL "$pid" 2>/dev/null || true
  fi
  wait "$pid" 2>/dev/null || status=$?
  stop_status=$status
}

# run_child OUT CMD...: CMD's stdout (and stderr, unless OUT is ws.out) in OUT, its status in $child_status.
# In the background, so that a signal to this script interrupts `wait` and the trap stops CMD at once.
child_pid='' child_status=''
run_child() {
  local out=$1
  shift
  if [[ $out == */ws.out ]]; then "$@" >"$out" & else "$@" >"$out" 2>&1 & fi
  child_pid=$!
  child_status=0
  wait "$child_pid" || child_status=$?
  child_pid=
}

cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  if [[ -n $child_pid ]]; then stop_process "$child_pid" "$(ps -o comm= -p "$child_pid" 2>/dev/null || echo child)"; child_pid=; fi
  if [[ -n $nginx_pid ]]; then stop_process "$nginx_pid" nginx; nginx_pid=; fi
  if [[ -n $coordinator_pid ]]; then stop_process "$coordinator_pid" membrane-coordinator; coordinator_pid=; fi
  if ((rc != 0)); then
    for log in "$work/coordinator.err" "$work/nginx-error.log"; do
      [[ -s $log ]] && { note "tail of $log:"; tail -n 15 "$log" >&2; }
    done
  fi
  if ((keep)); then note "kept $work"; else rm -rf "$work"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# wait_port HOST PORT PID NAME: until a TCP connect succeeds (10 s), the process still alive.
wait_port() {
  for _ in $(seq 100); do
    kill -0 "$3" 2>/dev/null || die "$4 exited before listening on $1:$2"
    if "$python" -c 'import socket, sys; socket.create_connection((sys.argv[1], int(sys.argv[2])), 0.2).close()' \
      "$1" "$2" 2>/dev/null; then
      return 0
    fi
    sleep 0.1
  done
  die "$4 does not accept connections on $1:$2 after 10 s"
}

# cpu_seconds PID...: user+system CPU seconds of these processes and their children (threads included).
cpu_seconds() {
  "$python" - "$@" <<'EOF'
import os, sys
tick = os.sysconf("SC_CLK_TCK")
roots = {int(p) for p in sys.argv[1:]}
total = 0
for name in os.listdir("/proc"):
    if not name.isdigit():
        continue
    try:
        fields = open(f"/proc/{name}/stat").read().rsplit(")", 1)[1].split()
    except OSError:
        continue
    pid, ppid = int(name), int(fields[1])
    if pid in roots or ppid in roots:
        total += int(fields[11]) + int(fields[12])  # utime, stime
print(total / tick)
EOF
}

# machine_cpu: "busy total" jiffies of all CPUs from /proc/stat (busy: all but idle and iowait;
# steal counts as busy: on a VM it is time someone else had our core).
machine_cpu() {
  "$python" -c 'f = [int(x) for x in open("/proc/stat").readline().split()[1:]]; print(sum(f) - f[3] - f[4], sum(f))'
}

# --- 1. the coordinator, a session, a peer, the body -------------------------------------------
note "coordinator: $coordinator --threads $server_threads (data in $work/data)"
"$coordinator" --listen 127.0.0.1:0 --data "$work/data" --threads "$server_threads" \
  >"$work/coordinator.out" 2>"$work/coordinator.err" &
coordinator_pid=$!
port=
for _ in $(seq 150); do
  port=$(sed -n 's/^listening on 127\.0\.0\.1:\([0-9][0-9]*\)$/\1/p' "$work/coordinator.out")
  [[ -n $port ]] && break
  kill -0 "$coordinator_pid" 2>/dev/null || die "the coordinator exited before listening"
  sleep 0.1
done
[[ -n $port ]] || die "no 'listening on 127.0.0.1:PORT' line from the coordinator within 15 s"
base=http://127.0.0.1:$port

# Session (a heartbeat timeout long enough that the peer stays through the HTTP load), one actor,
# then the session's JSON as the bytes under load. Prints: session id, peer id, peer token, bytes.
read -r session_id peer_id peer_token body_bytes < <("$python" - "$base" "$scene_file" "$work/body.json" <<'EOF'
import json, sys, urllib.request
base, scene_file, body_file = sys.argv[1:]

def call(method, path, body=None, token=None, expect=200):
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(base + path, data=data, method=method)
    if data is not None:
        request.add_header("Content-Type", "application/json")
    if token:
        request.add_header("Authorization", "Bearer " + token)
    with urllib.request.urlopen(request, timeout=10) as response:
        if response.status != expect:
            sys.exit(f"{method} {path}: HTTP {response.status}, expected {expect}")
        return response.read()

created = json.loads(call("POST", "/api/v1/sessions",
                          {"scene": json.load(open(scene_file)), "heartbeat_timeout_s": 3600}, expect=201))
sid, owner = created["session"]["id"], created["owner_token"]
joined = json.loads(call("POST", f"/api/v1/sessions/{sid}/peers",
                         {"role": "actor", "endpoint": "127.0.0.1:40000"}, token=owner, expect=201))
body = call("GET", f"/api/v1/sessions/{sid}")
if len(json.loads(body)["peers"]) != 1:
    sys.exit("the session does not list the joined peer")
open(body_file, "wb").write(body)
print(sid, joined["peer"]["id"], joined["peer_token"], len(body))
EOF
)
[[ -n ${body_bytes:-} ]] || die "could not set up the session on $base"
path=/api/v1/sessions/$session_id
note "session $session_id with peer $peer_id; GET $path returns $body_bytes bytes"

# --- 2. nginx serving the same bytes at the same path --------------------------------------------
mkdir -p "$work/www/api/v1/sessions" "$work/nginx-temp"
cp "$work/body.json" "$work/www$path"
chmod -R a+rX "$work/www"
nginx_port=$("$python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.2", 0)); print(s.getsockname()[1]); s.close()')
# Fair setup: both servers get --server-threads workers (the coordinator's default is 1 thread;
# nginx gets as many worker processes), nothing logged per request, connections kept alive for
# the whole run. The machine's cores are shared with wrk in both runs.
cat >"$work/nginx.conf" <<EOF
daemon off;
master_process on;
worker_processes $server_threads;
pid $work/nginx.pid;
error_log $work/nginx-error.log warn;
events { worker_connections 4096; }
http {
  access_log off;
  types { }
  default_type application/json;
  keepalive_requests 100000000;
  keepalive_timeout 300s;
  client_body_temp_path $work/nginx-temp/body;
  proxy_temp_path $work/nginx-temp/proxy;
  fastcgi_temp_path $work/nginx-temp/fastcgi;
  uwsgi_temp_path $work/nginx-temp/uwsgi;
  scgi_temp_path $work/nginx-temp/scgi;
  server {
    listen 127.0.0.2:$nginx_port;
    root $work/www;
    location / { }
  }
}
EOF
"$nginx_binary" -p "$work" -e "$work/nginx-error.log" -c "$work/nginx.conf" >"$work/nginx.out" 2>&1 &
nginx_pid=$!
wait_port 127.0.0.2 "$nginx_port" "$nginx_pid" nginx
nginx_base=http://127.0.0.2:$nginx_port
"$python" - "$base$path" "$nginx_base$path" <<'EOF' || die "nginx does not serve the coordinator's bytes"
import sys, urllib.request
ours, theirs = (urllib.request.urlopen(u, timeout=10) for u in sys.argv[1:3])
a, b = ours.read(), theirs.read()
if a != b:
    sys.exit(f"bodies differ: {len(a)} vs {len(b)} bytes")
if theirs.headers.get("Content-Type") != "application/json":
    sys.exit(f"nginx's Content-Type is {theirs.headers.get('Content-Type')!r}")
EOF
note "nginx $("$nginx_binary" -v 2>&1 | sed 's/.*: //') on $nginx_base: worker_processes $server_threads, same bytes and Content-Type"

# --- 3. wrk against each -------------------------------------------------------------------------
# run_wrk NAME URL PIDS...: warm-up, then the measured run; appends its JSON line to $out_lines.
run_wrk() {
  local name=$1 url=$2
  shift 2
  local lua_args=("connections=$connections" "threads=$threads" "rate=$rate" "expect_bytes=$body_bytes"
                  "header=Accept: application/json")
  local wrk_args=(-t "$threads" -c "$connections" --timeout 2s -s "$script_dir/coordinator_load.lua")
  if ((warmup > 0)); then
    note "$name: ${warmup} s warm-up"
    run_child "$work/wrk-$name-warmup.out" wrk "${wrk_args[@]}" -d "${warmup}s" "$url" -- "${lua_args[@]}"
    ((child_status == 0)) || die "wrk (warm-up against $name) failed: $(tail -n 5 "$work/wrk-$name-warmup.out")"
  fi
  note "$name: ${duration} s, $connections connections, $rate req/s offered, $threads wrk threads"
  local cpu_before cpu_after machine_before machine_after
  machine_before=$(machine_cpu)
  cpu_before=$(cpu_seconds "$@")
  times >"$work/wrk-$name.times0"  # this shell's children's CPU: only wrk runs in between
  run_child "$work/wrk-$name.out" wrk "${wrk_args[@]}" -d "${duration}s" "$url" -- "${lua_args[@]}"
  times >"$work/wrk-$name.times1"
  ((child_status == 0)) || die "wrk against $name failed: $(tail -n 5 "$work/wrk-$name.out")"
  cpu_after=$(cpu_seconds "$@")
  machine_after=$(machine_cpu)
  for pid in "$@"; do kill -0 "$pid" 2>/dev/null || die "$name (pid $pid) died under load"; done
  sed 's/^/  wrk: /' "$work/wrk-$name.out" | grep -v WRK_RESULT >&2 || true
  "$python" - "$work/wrk-$name.out" "$work/wrk-$name.times0" "$work/wrk-$name.times1" "$name" "$route" "$connections" "$rate" "$duration" \
    "$threads" "$server_threads" "$body_bytes" "$cpu_before" "$cpu_after" "$machine_before" "$machine_after" >>"$out_lines" <<'EOF'
import json, os, sys
(out, times0, times1, name, route, connections, rate, duration, threads, server_threads, body_bytes, before, after,
 machine_before, machine_after) = sys.argv[1:]
lines = [l for l in open(out) if l.startswith("WRK_RESULT ")]
if len(lines) != 1:
    sys.exit(f"{out}: expected one WRK_RESULT line from coordinator_load.lua, found {len(lines)}")
r = json.loads(lines[0].split(" ", 1)[1])
def children_cpu(path):  # bash's `times`: line 2 is the children's "XmY.YYYs XmY.YYYs" (user, system)
    total = 0.0
    for field in open(path).read().splitlines()[1].split():
        minutes, seconds = field.rstrip("s").split("m")
        total += 60 * float(minutes) + float(seconds)
    return total
wrk_cpu = children_cpu(times1) - children_cpu(times0)
busy0, total0 = (int(x) for x in machine_before.split())
busy1, total1 = (int(x) for x in machine_after.split())
cpus = os.cpu_count()
machine_busy_pct = 100 * cpus * (busy1 - busy0) / max(total1 - total0, 1)  # in % of one core, as the others
server_cpu = float(after) - float(before)
measured = r["duration_s"]
line = {"bench": "coordinator_load", "server": name, "route": route, "connections": int(connections),
        "offered_rps": int(rate), "achieved_rps": r["achieved_rps"], "p50_ms": r["p50_ms"], "p90_ms": r["p90_ms"],
        "p99_ms": r["p99_ms"], "p999_ms": r["p999_ms"], "max_ms": r["max_ms"], "mean_ms": r["mean_ms"],
        "requests": r["requests"], "errors": r["errors"], "non_2xx": r["non_2xx"], "wrong_length": r["wrong_length"],
        "errors_detail": {k[7:]: r[k] for k in ("errors_connect", "errors_read", "errors_write", "errors_timeout", "errors_status")},
        "duration_s": int(duration), "measured_s": measured, "body_bytes": int(body_bytes),
        "wrk_threads": int(threads), "server_threads": int(server_threads), "cpus": cpus,
        "server_cpu_pct": round(100 * server_cpu / measured, 1) if measured else None,
        "wrk_cpu_pct": round(100 * wrk_cpu / measured, 1) if measured else None,
        # Everything else on the machine during the run (other jobs, the kernel's softirqs): a quiet
        # machine shows a few %; much more and the tail latencies measure the neighbours.
        "other_cpu_pct": round(max(0.0, machine_busy_pct - 100 * (server_cpu + wrk_cpu) / measured), 1) if measured else None,
        "loadavg_1m": round(os.getloadavg()[0], 2)}
print(json.dumps(line))
EOF
  tail -n 1 "$out_lines"
}

run_wrk membrane-coordinator "$base$path" "$coordinator_pid"
run_wrk nginx "$nginx_base$path" "$nginx_pid"
stop_process "$nginx_pid" nginx
nginx_pid=

"$python" - "$out_lines" >"$work/comparison.json" <<'EOF'
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
ours = next(l for l in lines if l["server"] == "membrane-coordinator")
peer = next(l for l in lines if l["server"] == "nginx")
def ratio(a, b):
    return round(a / b, 2) if b else None
p99 = ratio(ours["p99_ms"], peer["p99_ms"])
setup = (f"same for both: {ours['server_threads']} workers (coordinator --threads, nginx worker_processes), "
         f"keep-alive, no access log; wrk {ours['wrk_threads']} threads, {ours['connections']} connections, "
         f"{ours['offered_rps']} req/s offered, same path and {ours['body_bytes']} body bytes; "
         f"{ours['cpus']} CPUs shared by wrk and the server; servers run one after the other")
print(json.dumps({"bench": "coordinator_load", "p99_ratio_vs_nginx": p99,
                  "p50_ratio_vs_nginx": ratio(ours["p50_ms"], peer["p50_ms"]),
                  "achieved_rps_ratio_vs_nginx": ratio(ours["achieved_rps"], peer["achieved_rps"]),
                  "p99_under_5ms": ours["p99_ms"] < 5.0,
                  "p99_within_2x_nginx": p99 is not None and p99 <= 2.0,
                  # Targets are for a quiet machine: under 15 % of a core used by anything else.
                  "quiet_machine": all(l["other_cpu_pct"] is not None and l["other_cpu_pct"] < 15 for l in (ours, peer)),
                  "setup": setup}))
EOF
cat "$work/comparison.json" >>"$out_lines"
if ! tail -n 1 "$out_lines" | grep -q '"quiet_machine": true'; then
  note "warning: other processes used the CPUs during the load (other_cpu_pct); the latencies measure them too"
fi
tail -n 1 "$out_lines"

# --- 4. WebSocket observers --------------------------------------------------------------------
note "WebSocket: $ws_clients observers in $ws_processes processes, $ws_events heartbeat events at ${ws_rate}/s"
ws_cpu_before=$(cpu_seconds "$coordinator_pid")
run_child "$work/ws.out" "$python" "$script_dir/coordinator_ws_clients.py" --base "$base" --session "$session_id" \
  --peer "$peer_id" --peer-token "$peer_token" --clients "$ws_clients" --events "$ws_events" --rate "$ws_rate" \
  --processes "$ws_processes"
ws_status=$child_status
ws_cpu_after=$(cpu_seconds "$coordinator_pid")
if [[ -s $work/ws.out ]]; then
  # The coordinator's CPU time over the whole check (connects and hellos included).
  "$python" - "$work/ws.out" "$ws_cpu_before" "$ws_cpu_after" >>"$out_lines" <<'EOF'
import json, sys
line = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
line["server_cpu_s"] = round(float(sys.argv[3]) - float(sys.argv[2]), 2)
print(json.dumps(line))
EOF
  tail -n 1 "$out_lines"
fi
kill -0 "$coordinator_pid" 2>/dev/null || die "the coordinator died during the WebSocket check"

# --- 5. stop: the coordinator must stop gracefully ---------------------------------------------
stop_process "$coordinator_pid" membrane-coordinator
coordinator_status=$stop_status
coordinator_pid=
((ws_status == 0)) || die "the WebSocket check malfunctioned (status $ws_status)"
[[ $coordinator_status == 0 ]] || die "the coordinator exited with status $coordinator_status on SIGTERM (expected 0)"

if ((check)); then
  "$python" - "$out_lines" "$coordinator_status" <<'EOF' || exit 1
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
problems = []
load = ["server", "route", "connections", "offered_rps", "achieved_rps", "p50_ms", "p90_ms", "p99_ms", "max_ms",
        "requests", "errors", "non_2xx", "duration_s"]
servers = {l.get("server"): l for l in lines if l.get("bench") == "coordinator_load" and "server" in l}
for name in ("membrane-coordinator", "nginx"):
    l = servers.get(name)
    if l is None:
        problems.append(f"no coordinator_load line for {name}")
        continue
    problems += [f"{name}: no '{f}'" for f in load if l.get(f) is None]
    for f in ("errors", "non_2xx", "wrong_length"):
        if l.get(f, 0) != 0:
            problems.append(f"{name}: {f} = {l[f]} ({l.get('errors_detail')})")
    if not l.get("requests"):
        problems.append(f"{name}: no requests completed")
compare = [l for l in lines if "p99_ratio_vs_nginx" in l]
if not compare:
    problems.append("no comparison line")
else:
    problems += [f"comparison: no '{f}'" for f in ("p99_ratio_vs_nginx", "p99_under_5ms", "p99_within_2x_nginx")
                 if f not in compare[0]]
ws = [l for l in lines if l.get("bench") == "coordinator_websocket"]
if not ws:
    problems.append("no coordinator_websocket line")
else:
    w = ws[0]
    problems += [f"websocket: no '{f}'" for f in ("clients", "events", "received_all", "missing", "duplicates",
                 "out_of_order", "p50_delivery_ms", "p99_delivery_ms", "dropped_messages") if f not in w]
    if w.get("received_all") is not True:
        problems.append(f"websocket: received_all is {w.get('received_all')} (missing {w.get('missing')}, duplicates "
                        f"{w.get('duplicates')}, out_of_order {w.get('out_of_order')}, dropped {w.get('dropped_messages')})")
if sys.argv[2] != "0":
    problems.append(f"the coordinator exited with status {sys.argv[2]} on SIGTERM")
for p in problems:
    print(f"coordinator_load --check: FAIL: {p}", file=sys.stderr)
if problems:
    sys.exit(1)
print("coordinator_load --check: all fields present, no failed request, every event received", file=sys.stderr)
EOF
fi
