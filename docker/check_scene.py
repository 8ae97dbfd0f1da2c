#!/usr/bin/python3
"""The compose scene driven as a user drives it (docker/test.sh runs this once the images are
built). Every service runs in its own container on host networking, bound to its own loopback
address; this script talks to them over REST and WebSockets from outside, and uses compose only
to start, kill and restart containers.

 1. The coordinator's container comes up and answers /healthz; it runs as a user other than root.
 2. A session is created through REST from the bundled scene (scenes/observed-sphere.json).
 3. Two actors and a viewer start with its id and owner token; all three join and connect their
    control sockets; the first actor makes and uploads the scene's sphere.
 4. The partition gives every tile to one of the two actors, both hold some, the viewer none.
 5. Pokes: each actor's --poke, and one through REST that reaches both actors.
 6. An observer receives frames over /api/v1/sessions/ID/frames, and they change (picture and
    simulated time).
 7. One actor's container is SIGKILLed: within 2 s the partition gives its tiles to the other,
    whose steps go on, the frames keep changing, and whose summary counts the tiles it resumed
    from its replica.
 8. The coordinator's container is restarted: the session (state volume) and both remaining
    peers are back, their control sockets connected again, and frames flow again.
 9. The peers stop on SIGINT and print their summaries (steps, pokes, takeovers).

Exit status 0 only when every check held; a failure prints what was expected and what was seen.
Usage: check_scene.py COMPOSE_FILE PROJECT SCENE   (MEMBRANE_NET, MEMBRANE_PORT, MEMBRANE_IMAGE
from the environment, as the compose file reads them)
"""
import asyncio
import json
import os
import struct
import subprocess
import sys
import time
import urllib.error
import urllib.request

import websockets

compose_file, project, scene_file = sys.argv[1:4] if len(sys.argv) == 4 else (None, None, None)
NET = os.environ.get("MEMBRANE_NET", "127.77.0")
PORT = os.environ.get("MEMBRANE_PORT", "8080")
URL = "http://%s.2:%s" % (NET, PORT)
FAILURES = []


def fail(what, expected, seen):
    print("FAIL: %s\n  expected: %s\n  seen:     %s" % (what, expected, seen), flush=True)
    FAILURES.append(what)
    raise SystemExit(1)


def step(text):
    print("container: " + text, flush=True)


def compose(*args, env=None, check=True):
    command = ["docker-compose", "--ansi", "never", "-f", compose_file, "-p", project] + list(args)
    done = subprocess.run(command, capture_output=True, text=True, env={**os.environ, **(env or {})})
    if check and done.returncode != 0:
        fail("docker-compose %s" % " ".join(args), "exit status 0", "%d: %s" % (done.returncode, done.stderr.strip()[-2000:]))
    return done


def container(service):
    ids = compose("ps", "-q", service).stdout.split()
    if len(ids) != 1:
        fail("the container of %s" % service, "one container", ids)
    return ids[0]


def docker(*args):
    done = subprocess.run(["docker"] + list(args), capture_output=True, text=True)
    if done.returncode != 0:
        fail("docker %s" % " ".join(args), "exit status 0", "%d: %s" % (done.returncode, done.stderr.strip()))
    return done.stdout


def request(method, path, body=None, token=None, timeout=5):
    headers = {}
    data = None
    if body is not None:
        data = json.dumps(body).encode()
        headers["Content-Type"] = "application/json"
    if token:
        headers["Authorization"] = "Bearer " + token
    with urllib.request.urlopen(urllib.request.Request(URL + path, data=data, method=method, headers=headers), timeout=timeout) as r:
        return json.loads(r.read() or b"null")


def wait_for(what, expected, probe, seconds, interval=0.05):
    """Calls probe() until it returns something true; fails after `seconds`, printing its last answer."""
    deadline, seen = time.monotonic() + seconds, None
    while True:
        try:
            seen = probe()
            if seen and seen[0]:
                return seen[1]
        except (urllib.error.URLError, ConnectionError, TimeoutError, ValueError) as e:
            seen = (False, repr(e))
        if time.monotonic() > deadline:
            fail(what, expected + " within %g s" % seconds, seen[1] if seen else None)
        time.sleep(interval)


def healthy():
    with urllib.request.urlopen(URL + "/healthz", timeout=2) as r:
        return r.status == 200, r.status


def peers_of(session):
    return request("GET", "/api/v1/sessions/%s" % session)["peers"]


async def frames(session, count, seconds, spacing=0.25):
    """COUNT frames of one observer's view, at least SPACING s of wall time apart (the surface
    moves only once a poke acts): [(metadata, jpeg bytes)]."""
    uri = URL.replace("http://", "ws://") + "/api/v1/sessions/%s/frames" % session
    got, last = [], 0.0
    async with websockets.connect(uri, max_size=8 << 20, open_timeout=10) as ws:
        await ws.send(json.dumps({"type": "view", "view": {"width": 320, "height": 240, "tint": True}}))
        deadline = time.monotonic() + seconds
        while len(got) < count:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            try:
                message = await asyncio.wait_for(ws.recv(), left)
            except asyncio.TimeoutError:
                break
            if isinstance(message, str):
                if json.loads(message).get("type") == "error":
                    fail("the observer's view", "frames", message)
                continue
            if got and time.monotonic() - last < spacing:
                continue
            last = time.monotonic()
            n = struct.unpack("<I", message[4:8])[0]
            got.append((json.loads(message[8:8 + n]), message[8 + n:]))
    return got


def check_frames(session, what):
    got = asyncio.run(frames(session, 8, 30))
    if len(got) < 8:
        fail("frames for an observer (%s)" % what, "8 frames within 30 s", "%d frames" % len(got))
    times = [meta["time"] for meta, _ in got]
    pictures = {jpeg for _, jpeg in got}
    if not all(jpeg[:2] == b"\xff\xd8" for _, jpeg in got):
        fail("frames (%s)" % what, "JPEG pictures", [jpeg[:4] for _, jpeg in got])
    if times[-1] <= times[0] or len(pictures) < 2:
        fail("frames change (%s)" % what, "simulated time advancing and the picture changing",
             "times %s, %d distinct pictures of %d" % (times, len(pictures), len(got)))
    step("%s: %d frames, simulated time %.2f -> %.2f s, %d distinct pictures, level %d drawn" %
         (what, len(got), times[0], times[-1], len(pictures), got[-1][0]["level_drawn"]))
    return got


def summary(service):
    lines = subprocess.run(["docker", "logs", container(service)], capture_output=True, text=True).stdout.splitlines()
    found = [json.loads(l) for l in lines if l.startswith("{") and '"type":"summary"' in l]
    if len(found) != 1:
        fail("the summary of %s" % service, "one JSON summary on its standard output", lines[-5:])
    return found[0]


def main():
    if compose_file is None:
        print(__doc__)
        return 2
    step("coordinator up at " + URL)
    compose("up", "-d", "coordinator", env={"MEMBRANE_SESSION": "", "MEMBRANE_TOKEN": ""})
    wait_for("the coordinator's /healthz", "200", healthy, 30, 0.2)
    uid = docker("exec", container("coordinator"), "id", "-u").strip()
    if uid == "0":
        fail("the coordinator's user", "not root", "uid " + uid)
    with open(scene_file) as f:
        scene = json.load(f)
    # A heartbeat timeout longer than a coordinator restart takes: the peers it knew are kept.
    created = request("POST", "/api/v1/sessions", {"scene": scene, "heartbeat_timeout_s": 6})
    session, token = created["session"]["id"], created["owner_token"]
    step("session %s of %s created through REST (coordinator runs as uid %s)" % (session, os.path.basename(scene_file), uid))

    env = {"MEMBRANE_SESSION": session, "MEMBRANE_TOKEN": token}
    compose("up", "-d", "actor-a", "actor-b", "viewer", env=env)
    started = time.monotonic()

    def all_joined():
        peers = peers_of(session)
        roles = sorted(p["role"] for p in peers if p["connected"])
        return roles == ["actor", "actor", "viewer"], peers
    peers = wait_for("the peers join", "two actors and a viewer, connected", all_joined, 90, 0.2)
    if not request("GET", "/api/v1/sessions/%s" % session)["has_geometry"]:
        fail("the session's geometry", "uploaded by a joining peer", "none")
    step("two actors and a viewer joined in %.1f s" % (time.monotonic() - started))
    actors = sorted(p["id"] for p in peers if p["role"] == "actor")
    viewer = next(p["id"] for p in peers if p["role"] == "viewer")
    endpoints = {p["id"]: p["endpoint"] for p in peers}
    for service, address in [("actor-a", NET + ".3"), ("actor-b", NET + ".4"), ("viewer", NET + ".5")]:
        if not any(e.startswith(address + ":") for e in endpoints.values()):
            fail("the UDP address of %s" % service, address + ":PORT", endpoints)
    by_service = {}
    for service, address in [("actor-a", NET + ".3"), ("actor-b", NET + ".4")]:
        by_service[service] = next(p for p, e in endpoints.items() if e.startswith(address + ":"))

    def split():
        plan = request("GET", "/api/v1/sessions/%s/partition" % session)
        owners = set(plan["owners"])
        return owners == set(actors) and viewer not in owners, plan
    plan = wait_for("the partition", "every tile owned by one of the two actors %s, both holding some" % actors, split, 10)
    counts = {a: plan["owners"].count(a) for a in actors}
    step("partition version %d: %d tiles, %s" % (plan["version"], len(plan["owners"]), counts))

    poke = {"level": 6, "face": 8000, "barycentric": [0.3, 0.3, 0.4], "force_n": 0.8, "duration_s": 0.3}
    routed = request("POST", "/api/v1/sessions/%s/pokes" % session, poke, token)
    if not routed.get("delivered") or sorted(routed.get("delivered_to", [])) != actors:
        fail("a poke through REST", "delivered to both actors %s" % actors, routed)
    step("a REST poke reached %s" % routed["delivered_to"])

    check_frames(session, "two actors")

    # 7. One actor dies.
    victim, survivor = by_service["actor-b"], by_service["actor-a"]
    steps_before = next(p for p in peers_of(session) if p["id"] == survivor)["stats"].get("steps", 0)
    victim_container = container("actor-b")
    killed = time.monotonic()  # before docker kill: its own latency counts against the 2 s
    docker("kill", "--signal", "KILL", victim_container)

    def taken_over():
        plan = request("GET", "/api/v1/sessions/%s/partition" % session)
        return set(plan["owners"]) == {survivor}, plan
    plan = wait_for("the killed actor's tiles reassigned", "every tile owned by %s" % survivor, taken_over, 2.0, 0.02)
    reassigned = time.monotonic() - killed
    step("actor-b SIGKILLed: its tiles were the survivor's %.3f s later (partition version %d)" % (reassigned, plan["version"]))

    def going_on():
        steps = next(p for p in peers_of(session) if p["id"] == survivor)["stats"].get("steps", 0)
        return steps > steps_before, steps
    steps_after = wait_for("the survivor simulates on", "its steps growing past %d" % steps_before, going_on, 5, 0.2)
    check_frames(session, "after the kill")
    step("the survivor's steps: %d before the kill, %d after" % (steps_before, steps_after))

    # 8. The coordinator restarts; its state lives in the compose volume.
    compose("restart", "coordinator", env=env)
    restarted = time.monotonic()
    wait_for("the restarted coordinator's /healthz", "200", healthy, 30, 0.2)

    def back():
        body = request("GET", "/api/v1/sessions/%s" % session)
        connected = sorted(p["id"] for p in body["peers"] if p["connected"])
        return connected == sorted([survivor, viewer]), body["peers"]
    wait_for("the session and its peers after a coordinator restart", "peers %s connected again" % sorted([survivor, viewer]),
             back, 15, 0.2)
    step("coordinator restarted: session %s and both peers back in %.1f s" % (session, time.monotonic() - restarted))
    check_frames(session, "after the restart")

    # 9. The peers' own account.
    compose("stop", "-t", "10", "actor-a", "viewer", env=env)
    a = summary("actor-a")
    v = summary("viewer")
    if a["steps"] <= 0 or a["takeovers"]["tiles"] <= 0:
        fail("the survivor's summary", "steps, and tiles taken over from its replica", {k: a[k] for k in ["steps", "takeovers"]})
    # The other actor's --poke reaches it only if both were running at its onset; the REST one always.
    if a["pokes"]["own"] != 1 or a["pokes"]["from_others"] < 1:
        fail("the survivor's pokes", "its own --poke, and the REST one", a["pokes"])
    if v["steps"] != 0 or v.get("frames", {}).get("rendered", 0) <= 0:
        fail("the viewer's summary", "no steps, frames rendered", {"steps": v["steps"], "frames": v.get("frames")})
    step("actor-a: %d steps, %.1f s simulated, pokes %s, %d tiles taken over from a replica %.3f s old; viewer: %d frames rendered" %
         (a["steps"], a["simulated_s"], a["pokes"], a["takeovers"]["tiles"], a["takeovers"]["replica_age_s"], v["frames"]["rendered"]))
    print(json.dumps({"container_test": "ok", "tiles_reassigned_s": round(reassigned, 3), "takeover_tiles": a["takeovers"]["tiles"],
                      "replica_age_s": a["takeovers"]["replica_age_s"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
