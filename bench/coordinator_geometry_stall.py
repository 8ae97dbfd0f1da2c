#!/usr/bin/python3
"""How long a large geometry transfer holds up everybody else, against nginx serving the same file.

For each level, membrane-peer writes the grid's sphere as a .mgrid (level 9: 12.6 MB, level 10:
50.4 MB). One coordinator (a fresh --data, its default one I/O thread) gets a session of that
geometry level; nginx (our own instance, one worker, no access log) serves the same .mgrid as a
static file next to a small one. While one client uploads (PUT, ours only: nginx has no upload)
or downloads (GET, both) the geometry, a second client asks for something small over its own
keep-alive connection in a loop (GET /healthz of ours, a 15-byte file of nginx's) and times each
answer. The longest answer during the transfer is how long one transfer stalls every other
client: heartbeats, pokes, partitions.

One JSON line per (server, operation, level, repeat):
  {"bench":"coordinator_geometry_stall","server":"membrane"|"nginx","op":"PUT"|"GET","level",
   "bytes","transfer_ms","probe_max_ms","probe_p50_ms","probes"}
then one line per (op, level) with medians over the repeats and the ratio of our median
probe_max_ms to nginx's (GET only):
  {"bench":"coordinator_geometry_stall_summary","op","level","membrane_probe_max_ms",
   "nginx_probe_max_ms","ratio"}
Exit status: 0 when it ran, 1 when a transfer or a probe failed, or (--check) a line lacks a field,
2 on bad arguments, 77 without nginx. Nothing is checked against a target: the numbers are the report.
"""

import argparse
import http.client
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def free_port(host):
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def wait_port(host, port, proc, what, seconds=15):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            sys.exit(f"coordinator_geometry_stall: {what} exited with status {proc.returncode} at start")
        try:
            socket.create_connection((host, port), timeout=0.2).close()
            return
        except OSError:
            time.sleep(0.05)
    sys.exit(f"coordinator_geometry_stall: {what} did not listen on {host}:{port} within {seconds} s")


def request(host, port, method, path, body=None, headers=None):
    c = http.client.HTTPConnection(host, port, timeout=120)
    try:
        c.request(method, path, body=body, headers=headers or {})
        r = c.getresponse()
        return r.status, r.read()
    finally:
        c.close()


def measure(host, port, probe_path, transfer):
    """Runs transfer() while a second client probes probe_path; returns (transfer s, probe times)."""
    stop, times, errors = threading.Event(), [], []

    def probe():
        c = http.client.HTTPConnection(host, port, timeout=120)
        while not stop.is_set():
            t = time.monotonic()
            c.request("GET", probe_path)
            r = c.getresponse()
            r.read()
            times.append(time.monotonic() - t)
            if r.status != 200:
                errors.append(r.status)
            time.sleep(0.002)
        c.close()

    thread = threading.Thread(target=probe)
    thread.start()
    time.sleep(0.2)  # probes before the transfer: the baseline is in the median
    started = time.monotonic()
    try:
        transfer()
    finally:
        took = time.monotonic() - started
        time.sleep(0.2)
        stop.set()
        thread.join()
    if errors:
        sys.exit(f"coordinator_geometry_stall: a probe got status {errors[0]}")
    return took, times


def line(server, op, level, size, took, times):
    return {"bench": "coordinator_geometry_stall", "server": server, "op": op, "level": level, "bytes": size,
            "transfer_ms": round(took * 1e3, 1), "probe_max_ms": round(max(times) * 1e3, 2),
            "probe_p50_ms": round(statistics.median(times) * 1e3, 3), "probes": len(times)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--coordinator", default=os.path.join(ROOT, "build/release/server/cli/membrane-coordinator"))
    parser.add_argument("--peer", default=os.path.join(ROOT, "build/release/peer/cli/membrane-peer"))
    parser.add_argument("--nginx", default="/usr/sbin/nginx")
    parser.add_argument("--levels", default="9,10", help="geometry levels, comma-separated (default 9,10)")
    parser.add_argument("--repeats", type=int, default=3, help="transfers per (server, op, level) (default 3)")
    parser.add_argument("--quick", action="store_true", help="level 8, one repeat (what ctest runs)")
    parser.add_argument("--check", action="store_true", help="exit 1 unless every line has its fields")
    args = parser.parse_args()
    try:
        levels = [8] if args.quick else [int(x) for x in args.levels.split(",")]
    except ValueError:
        parser.error(f"--levels: expected levels like 9,10, got {args.levels!r}")
    if any(not 1 <= level <= 10 for level in levels):
        parser.error("--levels: each level must be 1..10 (a level-11 .mgrid is over the 64 MiB upload limit)")
    repeats = 1 if args.quick else args.repeats
    if repeats < 1:
        parser.error("--repeats must be at least 1")
    for what, path in (("--coordinator", args.coordinator), ("--peer", args.peer)):
        if not os.access(path, os.X_OK):
            parser.error(f"{what}: {path} is not an executable (cmake --preset release && cmake --build --preset release)")
    if not os.access(args.nginx, os.X_OK):
        print(f"coordinator_geometry_stall: missing nginx ({args.nginx}; Debian: apt-get install nginx-light)", file=sys.stderr)
        return 77

    work = tempfile.mkdtemp(prefix="geometry-stall-")
    os.chmod(work, 0o755)  # nginx's workers drop to 'nobody' when run as root
    procs, lines = [], []
    try:
        host = "127.0.0.1"
        port = free_port(host)
        coordinator = subprocess.Popen([args.coordinator, "--listen", f"{host}:{port}", "--data", os.path.join(work, "data")],
                                       stdout=subprocess.DEVNULL, stderr=open(os.path.join(work, "coordinator.err"), "wb"))
        procs.append(coordinator)
        www = os.path.join(work, "www")
        os.makedirs(www)
        with open(os.path.join(www, "small"), "w") as f:
            f.write('{"status":"ok"}')
        nginx_port = free_port("127.0.0.2")
        with open(os.path.join(work, "nginx.conf"), "w") as f:
            f.write(f"""daemon off; master_process on; worker_processes 1; pid {work}/nginx.pid;
error_log {work}/nginx-error.log warn;
events {{ worker_connections 64; }}
http {{ access_log off; types {{ }} default_type application/octet-stream; keepalive_timeout 300s;
  client_body_temp_path {work}/t1; proxy_temp_path {work}/t2; fastcgi_temp_path {work}/t3;
  uwsgi_temp_path {work}/t4; scgi_temp_path {work}/t5;
  server {{ listen 127.0.0.2:{nginx_port}; root {www}; location / {{ }} }} }}
""")
        nginx = subprocess.Popen([args.nginx, "-p", work, "-e", os.path.join(work, "nginx-error.log"), "-c",
                                  os.path.join(work, "nginx.conf")], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.append(nginx)
        wait_port(host, port, coordinator, "the coordinator")
        wait_port("127.0.0.2", nginx_port, nginx, "nginx")

        with open(os.path.join(ROOT, "scenes/sphere.json")) as f:
            sphere = json.load(f)
        for level in levels:
            mgrid_path = os.path.join(www, f"sphere-l{level}.mgrid")
            subprocess.run([args.peer, "sphere", "--level", str(level), "--to", str(level), "-o", mgrid_path],
                           check=True, stdout=subprocess.DEVNULL)
            os.chmod(mgrid_path, 0o644)
            with open(mgrid_path, "rb") as f:
                mgrid = f.read()
            scene = dict(sphere, name=f"stall-l{level}", geometry=dict(sphere["geometry"], level=level))
            status, body = request(host, port, "POST", "/api/v1/sessions", json.dumps({"scene": scene}),
                                   {"Content-Type": "application/json"})
            if status != 201:
                sys.exit(f"coordinator_geometry_stall: POST /api/v1/sessions: {status} {body[:300]!r}")
            created = json.loads(body)
            target = f"/api/v1/sessions/{created['session']['id']}/geometry"
            auth = {"Authorization": "Bearer " + created["owner_token"], "Content-Type": "application/octet-stream"}

            def put():
                status, body = request(host, port, "PUT", target, mgrid, auth)
                if status != 204:
                    sys.exit(f"coordinator_geometry_stall: PUT geometry: {status} {body[:300]!r}")

            def get(h, p, path):
                status, body = request(h, p, "GET", path)
                if status != 200 or body != mgrid:
                    sys.exit(f"coordinator_geometry_stall: GET {path}: status {status}, {len(body)} bytes, not the .mgrid")

            runs = (("membrane", "PUT", host, port, "/healthz", put),
                    ("membrane", "GET", host, port, "/healthz", lambda: get(host, port, target)),
                    ("nginx", "GET", "127.0.0.2", nginx_port, "/small",
                     lambda: get("127.0.0.2", nginx_port, f"/sphere-l{level}.mgrid")))
            for server, op, h, p, probe_path, transfer in runs:
                for _ in range(repeats):
                    took, times = measure(h, p, probe_path, transfer)
                    lines.append(line(server, op, level, len(mgrid), took, times))
                    print(json.dumps(lines[-1]), flush=True)
            runs_of = lambda server, op: [x["probe_max_ms"] for x in lines if x["bench"] == "coordinator_geometry_stall"
                                          and (x["server"], x["op"], x["level"]) == (server, op, level)]
            for op in ("PUT", "GET"):
                ours = statistics.median(runs_of("membrane", op))
                theirs = runs_of("nginx", op)
                summary = {"bench": "coordinator_geometry_stall_summary", "op": op, "level": level,
                           "membrane_probe_max_ms": round(ours, 2),
                           "nginx_probe_max_ms": round(statistics.median(theirs), 2) if theirs else None,
                           "ratio": round(ours / statistics.median(theirs), 1) if theirs else None}
                lines.append(summary)
                print(json.dumps(summary), flush=True)
        if coordinator.poll() is not None:
            sys.exit(f"coordinator_geometry_stall: the coordinator died (status {coordinator.returncode})")
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
        shutil.rmtree(work, ignore_errors=True)
    if args.check:
        fields = {"coordinator_geometry_stall": ("server", "op", "level", "bytes", "transfer_ms", "probe_max_ms",
                                                 "probe_p50_ms", "probes"),
                  "coordinator_geometry_stall_summary": ("op", "level", "membrane_probe_max_ms", "nginx_probe_max_ms", "ratio")}
        expected = len(levels) * (3 * repeats + 2)
        bad = [x for x in lines if any(k not in x for k in fields[x["bench"]])]
        if bad or len(lines) != expected or any(x.get("probes", 1) < 1 for x in lines):
            print(f"coordinator_geometry_stall --check: FAIL: {len(lines)} lines (expected {expected}), bad: {bad[:2]}",
                  file=sys.stderr)
            return 1
        print(f"coordinator_geometry_stall --check: {len(lines)} lines, every field present", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
