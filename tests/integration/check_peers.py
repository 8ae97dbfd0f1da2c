#!/usr/bin/python3
"""Peers over UDP as users run them (issue 11, section 7): a coordinator, a host (actor), a
second actor and a viewer, real processes on 127.0.0.1, scenes/shared-sphere.json.

1. Together: pokes from both actors (--poke) and one from REST, each reaching every actor then
   running (through the coordinator, a peer's own echo skipped); the partition covers every tile
   with both actors while both run; each peer's summary shows steps, packets both ways, nothing
   dropped, real time kept; the tiles moved on re-planning (the host's owned tiles go 128 -> 64
   when the second actor joins and back when it leaves); the membrane stays bounded (largest
   |x| under 0.5 m); the viewer integrates nothing and its
   replica of the last actor's final state is within half a quantum at every node.
2. Faults: 10% loss on both actors: both stay stable (exit 0, no guard), loss counted.
3. A dead actor: SIGKILL is noticed within 1 s (the coordinator re-plans its tiles to the
   survivor), which goes on to the end.
   Its summary counts the tiles it resumed from its replica and their age (simulated time lost).
4. A hung actor (SIGSTOP: its control socket stays open, its heartbeats stop) is dropped
   within the session's heartbeat timeout (1 s here) and its tiles go to the survivor.
5. A coordinator restart: the peers keep exchanging over UDP and re-attach their control
   sockets (the restarted coordinator sees them connected again).
6. A session created through REST (no host): the first peers to join make the scene's sphere and
   upload it (two at once upload the same bytes), and both run; a scene whose geometry is a file
   is refused by join with exit status 2, naming the file.
7. Lockstep (the shared sphere at level 5, rk4): a second actor joins a running host, takes
   its step and time from the hand-offs of its tiles, both switch plans at an agreed step,
   a poke from REST reaches both (started at a step they agree on), neither stalls; the joiner
   leaves first and the host takes its tiles back without waiting.

Usage: check_peers.py <membrane-coordinator> <membrane-peer> <source dir> <scratch dir>
"""
import atexit
import json
import math
import os
import shutil
import signal
import struct
import subprocess
import sys
import time
import urllib.request

PEERS_TIMEOUT = 60
STARTED = []  # every process this script starts: killed at exit, a failure included


def stop_all():
    for proc in STARTED:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


atexit.register(stop_all)


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


class Coordinator:
    def __init__(self, binary, data, port=0):
        self.binary, self.data = binary, data
        self.start(port)

    def start(self, port):
        self.proc = subprocess.Popen([self.binary, "--listen", "127.0.0.1:%d" % port, "--data", self.data],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        STARTED.append(self.proc)
        line = self.proc.stdout.readline()
        if "listening on" not in line:
            fail("coordinator did not start: %r %s" % (line, self.proc.stderr.read()))
        self.port = int(line.strip().rsplit(":", 1)[1])
        self.url = "http://127.0.0.1:%d" % self.port

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        self.proc.wait(timeout=20)

    def get(self, path):
        with urllib.request.urlopen(self.url + path, timeout=5) as r:
            return json.loads(r.read())

    def post(self, path, body, token):
        headers = {"Content-Type": "application/json"}
        if token:
            headers["Authorization"] = "Bearer " + token
        request = urllib.request.Request(self.url + path, data=json.dumps(body).encode(), method="POST", headers=headers)
        with urllib.request.urlopen(request, timeout=5) as r:
            return json.loads(r.read())


def start_peer(peer, args, log):
    proc = subprocess.Popen([peer] + args, stdout=subprocess.PIPE, stderr=open(log, "w"), text=True)
    STARTED.append(proc)
    return proc


def joined_line(proc, what):
    line = proc.stdout.readline()
    try:
        message = json.loads(line)
    except ValueError:
        fail("%s printed %r instead of its joined line" % (what, line))
    if message.get("type") != "joined":
        fail("%s: %r" % (what, message))
    return message


def summary_of(proc, what, log):
    try:
        out, _ = proc.communicate(timeout=PEERS_TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        fail("%s did not end" % what)
    if proc.returncode != 0:
        fail("%s exited %d: %s" % (what, proc.returncode, open(log).read()[-2000:]))
    lines = [json.loads(l) for l in out.splitlines() if l.strip()]
    summaries = [l for l in lines if l.get("type") == "summary"]
    if len(summaries) != 1:
        fail("%s printed %d summaries: %r" % (what, len(summaries), out))
    return summaries[0]


def check_summary(s, what, role):
    for field in ["steps", "packets_in", "packets_out", "bytes_in", "bytes_out", "dropped", "owned_tiles", "realtime_factor",
                  "kept_up", "largest_replica_error_m", "replans", "simulated_s", "wall_s"]:
        if field not in s:
            fail("%s summary lacks %s: %r" % (what, field, s))
    if s["role"] != role:
        fail("%s: role %r" % (what, s["role"]))
    if s["packets_in"] <= 0 or s["packets_out"] <= 0:
        fail("%s exchanged nothing: %r" % (what, s))
    # (Strangers are not faults here: a peer that left is one, and its last datagrams may arrive after.)
    if s["dropped"] != 0:
        fail("%s dropped datagrams on a clean loopback: %r" % (what, s))
    # The scenes observe nothing: no peer may make a GL context (the frames issue relies on it).
    if s.get("gl_contexts") != 0:
        fail("%s made %r GL contexts with nothing to observe" % (what, s.get("gl_contexts")))
    if role == "actor":
        if s["steps"] <= 0:
            fail("%s took no steps" % what)
        if not s["kept_up"]:
            fail("%s did not keep up with the wall clock (largest lag %.3f s)" % (what, s["largest_lag_s"]))
    elif s["steps"] != 0:
        fail("the viewer integrated: %r" % s)


def scenario_together(coord_bin, peer, source, scratch):
    coord = Coordinator(coord_bin, os.path.join(scratch, "together"))
    scene = os.path.join(source, "scenes", "shared-sphere.json")
    logs = {name: os.path.join(scratch, name + ".log") for name in ["host", "actor", "viewer"]}
    host = start_peer(peer, ["host", scene, "--coordinator", coord.url, "--seconds", "6", "--poke", "2080,1.0,0.5,0.5"], logs["host"])
    hosted = joined_line(host, "host")
    session, token = hosted["session"], hosted["owner_token"]
    common = ["join", "--coordinator", coord.url, "--session", session, "--token", token]
    viewer_state, actor_state = os.path.join(scratch, "viewer-state.json"), os.path.join(scratch, "actor-state.json")
    viewer = start_peer(peer, common + ["--role", "viewer", "--seconds", "8.5", "--state-out", viewer_state], logs["viewer"])
    joined_line(viewer, "viewer")
    time.sleep(1.0)
    actor = start_peer(peer, common + ["--seconds", "6", "--poke", "10300,-0.8,0.5,0.5", "--state-out", actor_state], logs["actor"])
    joined_line(actor, "actor")
    # Both actors run: the partition covers every tile with both.
    time.sleep(1.5)
    plan = coord.get("/api/v1/sessions/%s/partition" % session)
    owners = plan["owners"]
    if sorted(set(owners)) != sorted(plan["actors"]) or len(plan["actors"]) != 2:
        fail("the partition with two actors: actors %r, owners %r" % (plan["actors"], sorted(set(owners))))
    # A poke from REST, routed to the owner of its tile.
    routed = coord.post("/api/v1/sessions/%s/pokes" % session,
                        {"level": 6, "face": 8000, "barycentric": [0.3, 0.3, 0.4], "force_n": 0.5, "duration_s": 0.2}, token)
    if not routed.get("delivered") or routed.get("delivered_to") != sorted(plan["actors"]):
        fail("the REST poke was not delivered to both actors: %r" % routed)
    host_s = summary_of(host, "host", logs["host"])
    actor_s = summary_of(actor, "actor", logs["actor"])
    viewer_s = summary_of(viewer, "viewer", logs["viewer"])
    check_summary(host_s, "host", "actor")
    check_summary(actor_s, "actor", "actor")
    check_summary(viewer_s, "viewer", "viewer")
    # Pokes reach every actor: the host gets the second actor's --poke and the REST one (its own
    # comes back once and is skipped), the second actor the REST one (the host's was shared
    # before it joined).
    if host_s["pokes"] != {"own": 1, "from_others": 2} or actor_s["pokes"] != {"own": 1, "from_others": 1}:
        fail("pokes: host %r, actor %r (expected own 1 each, from others 2 and 1)" % (host_s["pokes"], actor_s["pokes"]))
    tiles = [entry["tiles"] for entry in host_s["owned_tiles"]]
    if tiles[0] != 128 or 64 not in tiles:
        fail("the host's tiles over time %r: expected 128, then 64 once the second actor joined" % tiles)
    # The tiles the host gave up when the second actor joined went to it with their exact state.
    # (Those it takes back when the host has left come from its replica: counted as timed out.)
    if host_s["handoffs"]["out"] < 64 or actor_s["handoffs"]["in"] < 64:
        fail("hand-offs: host %r, actor %r" % (host_s["handoffs"], actor_s["handoffs"]))
    second = [entry["tiles"] for entry in actor_s["owned_tiles"]]
    if 128 not in second:
        fail("the second actor's tiles over time %r: expected all 128 once the host left" % second)
    # The viewer holds the last actor's final state within half a quantum everywhere.
    with open(viewer_state) as f:
        v = json.load(f)
    with open(actor_state) as f:
        a = json.load(f)
    if len(a["owned"]) != len(a["x"]):
        fail("the last actor owned %d of %d nodes at its end" % (len(a["owned"]), len(a["x"])))
    worst = max(abs(x - y) for x, y in zip(v["x"], a["x"]))
    moved = max(abs(x) for x in a["x"])
    if moved < 1e-4:
        fail("the surface did not move (largest |x| %.3g): the pokes did nothing" % moved)
    # Bounded: the pokes dent the unit sphere by centimetres. Loose coupling without its
    # interface damping (MembraneModel::setInterfaceDelay) grew to metres within 6 s, to 1e6 in 10.
    if moved > 0.5:
        fail("the membrane blew up: largest |x| %.3g m after two loose actors shared it" % moved)
    if worst > 0.5 * v["quantum"] * (1 + 1e-9):
        fail("the viewer's replica is %.3g m off the actor's state; half a quantum is %.3g m" % (worst, 0.5 * v["quantum"]))
    coord.stop()
    print("together: host %d steps, actor %d steps, largest |x| %.3g m, viewer replica within %.3g m (half quantum %.3g m); host tiles %r; "
          "in %.2f / out %.2f Mbit/s at the host" % (host_s["steps"], actor_s["steps"], moved, worst, 0.5 * v["quantum"], tiles,
                                                     8e-6 * host_s["bytes_in"] / host_s["wall_s"],
                                                     8e-6 * host_s["bytes_out"] / host_s["wall_s"]))


def scenario_faults(coord_bin, peer, source, scratch):
    coord = Coordinator(coord_bin, os.path.join(scratch, "faults"))
    scene = os.path.join(source, "scenes", "shared-sphere.json")
    lossy = ["--faults", "loss=0.1,seed=3"]
    host = start_peer(peer, ["host", scene, "--coordinator", coord.url, "--seconds", "4"] + lossy, os.path.join(scratch, "fh.log"))
    hosted = joined_line(host, "host")
    actor = start_peer(peer, ["join", "--coordinator", coord.url, "--session", hosted["session"], "--token", hosted["owner_token"],
                              "--seconds", "3", "--poke", "10300,-0.8,0.2,0.5"] + lossy, os.path.join(scratch, "fa.log"))
    joined_line(actor, "actor")
    host_s = summary_of(host, "lossy host", os.path.join(scratch, "fh.log"))
    actor_s = summary_of(actor, "lossy actor", os.path.join(scratch, "fa.log"))
    for s, what in [(host_s, "lossy host"), (actor_s, "lossy actor")]:
        if s.get("faults_dropped", 0) <= 0:
            fail("%s: the fault injector dropped nothing: %r" % (what, s))
        if not s["kept_up"]:
            fail("%s fell behind under loss" % what)
    coord.stop()
    print("faults: 10%% loss, host dropped %d, actor dropped %d datagrams; both stable" %
          (host_s["faults_dropped"], actor_s["faults_dropped"]))


def two_actors(coord_bin, peer, source, scratch, name, host_args):
    """A coordinator, a host and a second actor, both holding tiles; returns them and the second's id."""
    coord = Coordinator(coord_bin, os.path.join(scratch, name))
    scene = os.path.join(source, "scenes", "shared-sphere.json")
    host_log = os.path.join(scratch, name + "-host.log")
    host = start_peer(peer, ["host", scene, "--coordinator", coord.url] + host_args, host_log)
    hosted = joined_line(host, "host")
    actor = start_peer(peer, ["join", "--coordinator", coord.url, "--session", hosted["session"], "--token", hosted["owner_token"],
                              "--poke", "10300,-0.8,0.2,0.5"], os.path.join(scratch, name + "-actor.log"))
    second = joined_line(actor, "actor")["peer"]
    deadline = time.time() + 5
    while len(coord.get("/api/v1/sessions/%s/partition" % hosted["session"])["actors"]) != 2:
        if time.time() > deadline:
            fail("the second actor never got tiles")
        time.sleep(0.05)
    time.sleep(0.5)
    return coord, host, host_log, hosted, actor, second


def wait_dropped(coord, hosted, gone, since, give_up, what):
    """Seconds from `since` until the partition no longer names `gone`; the survivor must own every tile."""
    while True:
        plan = coord.get("/api/v1/sessions/%s/partition" % hosted["session"])
        if gone not in plan["actors"]:
            break
        if time.time() - since > give_up:
            fail("the coordinator still plans for the %s peer after %g s" % (what, give_up))
        time.sleep(0.02)
    if set(plan["owners"]) != {hosted["peer"]}:
        fail("the survivor does not own every tile: %r" % sorted(set(plan["owners"])))
    return time.time() - since


def scenario_kill(coord_bin, peer, source, scratch):
    coord, host, host_log, hosted, actor, victim = two_actors(coord_bin, peer, source, scratch, "kill", ["--seconds", "5"])
    killed = time.time()
    actor.send_signal(signal.SIGKILL)
    actor.wait()
    noticed = wait_dropped(coord, hosted, victim, killed, 3, "killed")
    if noticed > 1.0:
        fail("a SIGKILLed peer was noticed after %.2f s (at most 1 s)" % noticed)
    host_s = summary_of(host, "survivor", host_log)
    tiles = [entry["tiles"] for entry in host_s["owned_tiles"]]
    if tiles[-1] != 128:
        fail("the survivor's tiles %r: it should end with all 128" % tiles)
    taken = check_takeovers(host_s, "survivor of a kill", 0.3)
    coord.stop()
    print("kill: SIGKILL noticed in %.3f s, the survivor took every tile (%r), %d of them from a replica %.3f s old" %
          (noticed, tiles, taken["tiles"], taken["replica_age_s"]))


def check_takeovers(s, what, longest):
    taken = s.get("takeovers")
    if not isinstance(taken, dict) or not isinstance(taken.get("tiles"), int) or not isinstance(taken.get("replica_age_s"), (int, float)):
        fail("%s: the summary lacks takeovers {tiles, replica_age_s}: %r" % (what, s))
    if taken["tiles"] <= 0:
        fail("%s resumed no tile from its replica: %r" % (what, taken))
    # How long the dead peer went unnoticed, plus a few replication periods (30 Hz).
    if not 0 <= taken["replica_age_s"] < longest:
        fail("%s: the replica it resumed from was %r s old (at most %g s expected)" % (what, taken["replica_age_s"], longest))
    return taken


def scenario_hang(coord_bin, peer, source, scratch):
    coord, host, host_log, hosted, actor, hung = two_actors(coord_bin, peer, source, scratch, "hang",
                                                             ["--seconds", "6", "--heartbeat", "1"])
    stopped = time.time()
    actor.send_signal(signal.SIGSTOP)
    try:
        noticed = wait_dropped(coord, hosted, hung, stopped, 4, "hung")
        # The timeout, plus the coordinator's expiry tick and one heartbeat period of slack.
        if noticed > 1.6:
            fail("a hung peer was dropped after %.2f s (heartbeat timeout 1 s)" % noticed)
    finally:
        actor.send_signal(signal.SIGKILL)
        actor.wait()
    host_s = summary_of(host, "survivor of a hang", host_log)
    taken = check_takeovers(host_s, "survivor of a hang", 1.0 + 0.6)
    coord.stop()
    print("hang: SIGSTOP noticed in %.3f s (heartbeat timeout 1 s), %d tiles resumed from a replica %.3f s old" %
          (noticed, taken["tiles"], taken["replica_age_s"]))


def scenario_restart(coord_bin, peer, source, scratch):
    data = os.path.join(scratch, "restart")
    coord = Coordinator(coord_bin, data)
    scene = os.path.join(source, "scenes", "shared-sphere.json")
    host = start_peer(peer, ["host", scene, "--coordinator", coord.url, "--seconds", "7", "--heartbeat", "5"],
                      os.path.join(scratch, "rh.log"))
    hosted = joined_line(host, "host")
    session = hosted["session"]
    actor = start_peer(peer, ["join", "--coordinator", coord.url, "--session", session, "--token", hosted["owner_token"],
                              "--seconds", "6"], os.path.join(scratch, "ra.log"))
    joined_line(actor, "actor")
    time.sleep(1.5)
    port = coord.port
    coord.stop()
    time.sleep(0.5)
    coord.start(port)
    deadline = time.time() + 4
    while True:
        peers = coord.get("/api/v1/sessions/%s" % session).get("peers", [])
        if len(peers) == 2 and all(p.get("connected") for p in peers):
            break
        if time.time() > deadline:
            fail("after a coordinator restart the peers did not re-attach: %r" % peers)
        time.sleep(0.05)
    host_s = summary_of(host, "host across a restart", os.path.join(scratch, "rh.log"))
    actor_s = summary_of(actor, "actor across a restart", os.path.join(scratch, "ra.log"))
    for s, what in [(host_s, "host"), (actor_s, "actor")]:
        if not s["kept_up"]:
            fail("%s stopped keeping up across the restart" % what)
    coord.stop()
    print("restart: both peers kept simulating and exchanging (%d and %d packets in) and re-attached" %
          (host_s["packets_in"], actor_s["packets_in"]))


def scenario_rest_created(coord_bin, peer, source, scratch):
    coord = Coordinator(coord_bin, os.path.join(scratch, "rest"))
    with open(os.path.join(source, "scenes", "shared-sphere.json")) as f:
        scene = json.load(f)
    created = coord.post("/api/v1/sessions", {"scene": scene}, "")
    session, token = created["session"]["id"], created["owner_token"]
    if created["session"].get("has_geometry"):
        fail("a session made through REST has geometry before any upload: %r" % created["session"])
    common = ["join", "--coordinator", coord.url, "--session", session, "--token", token, "--seconds", "3"]
    logs = [os.path.join(scratch, "rest-%d.log" % i) for i in range(2)]
    actors = [start_peer(peer, common + ["--poke", poke], log) for poke, log in zip(["2080,1.0,0.5,0.5", "10300,-0.8,0.5,0.5"], logs)]
    for i, actor in enumerate(actors):
        joined_line(actor, "REST-session actor %d" % i)
    summaries = [summary_of(actor, "REST-session actor %d" % i, log) for i, (actor, log) in enumerate(zip(actors, logs))]
    for i, s in enumerate(summaries):
        check_summary(s, "REST-session actor %d" % i, "actor")
    uploaded = sum("making its scene's level-6 sphere" in open(log).read() for log in logs)
    if uploaded < 1:
        fail("neither actor of a REST-made session made its geometry: %s" % [open(log).read()[-500:] for log in logs])
    with urllib.request.urlopen(coord.url + "/api/v1/sessions/%s/geometry" % session, timeout=5) as r:
        mgrid = r.read()
    # The .mgrid of the scene's level-6 unit sphere: its header's level, its size, every node at radius 1.
    rows, cols = 65, 129
    if len(mgrid) != 32 + 24 * rows * cols + 4 or struct.unpack_from("<I", mgrid, 12)[0] != 6:
        fail("the uploaded geometry is %d bytes of level %d, not the level-6 sphere" % (len(mgrid), struct.unpack_from("<I", mgrid, 12)[0]))
    radii = [math.sqrt(sum(c * c for c in struct.unpack_from("<3d", mgrid, 32 + 24 * i))) for i in range(rows * cols)]
    if max(abs(r - 1) for r in radii) > 1e-12:
        fail("the uploaded geometry is not the unit sphere: radii from %.6g to %.6g" % (min(radii), max(radii)))
    # A scene that names a mesh file: join cannot make it and says whose job it is.
    scene["geometry"] = {"source": "organ.stl", "level": 6}
    filed = coord.post("/api/v1/sessions", {"scene": scene}, "")
    proc = subprocess.run([peer, "join", "--coordinator", coord.url, "--session", filed["session"]["id"], "--token",
                           filed["owner_token"], "--seconds", "1"], capture_output=True, text=True, timeout=30)
    if proc.returncode != 2 or "organ.stl" not in proc.stderr or "membrane-peer host" not in proc.stderr:
        fail("join on a session whose file geometry was never uploaded: exit %d, %r" % (proc.returncode, proc.stderr))
    coord.stop()
    print("rest: a REST-made session's sphere uploaded by %d of 2 joining actors; both ran (%d and %d steps); a file scene refused: %s" %
          (uploaded, summaries[0]["steps"], summaries[1]["steps"], proc.stderr.strip()))


def scenario_lockstep(coord_bin, peer, source, scratch):
    coord = Coordinator(coord_bin, os.path.join(scratch, "lockstep"))
    with open(os.path.join(source, "scenes", "shared-sphere.json")) as f:
        scene = json.load(f)
    scene["name"] = "lockstep-sphere"
    scene["geometry"]["level"] = scene["levels"]["physics"] = 5
    scene["integrator"] = {"method": "rk4"}
    scene["network"]["coupling"] = "lockstep"
    for poke in scene["pokes"]:
        poke["level"], poke["face"] = 5, 520
    path = os.path.join(scratch, "lockstep-sphere.json")
    with open(path, "w") as f:
        json.dump(scene, f)
    logs = {name: os.path.join(scratch, "lockstep-" + name + ".log") for name in ["host", "actor"]}
    host = start_peer(peer, ["host", path, "--coordinator", coord.url, "--seconds", "5"], logs["host"])
    hosted = joined_line(host, "lockstep host")
    time.sleep(1.0)
    actor = start_peer(peer, ["join", "--coordinator", coord.url, "--session", hosted["session"], "--token", hosted["owner_token"],
                              "--seconds", "2.5"], logs["actor"])
    joined_line(actor, "lockstep actor")
    # A poke from REST while both step: the actors agree on the step it starts at.
    deadline = time.time() + 5
    while True:
        peers = coord.get("/api/v1/sessions/%s" % hosted["session"]).get("peers", [])
        if len(coord.get("/api/v1/sessions/%s/partition" % hosted["session"])["actors"]) == 2 and \
                len(peers) == 2 and all(p.get("connected") for p in peers):
            break
        if time.time() > deadline:
            fail("the lockstep actor never got tiles and a control connection: %r" % peers)
        time.sleep(0.05)
    routed = coord.post("/api/v1/sessions/%s/pokes" % hosted["session"],
                        {"level": 5, "face": 2600, "barycentric": [0.3, 0.3, 0.4], "force_n": 0.5, "duration_s": 0.2},
                        hosted["owner_token"])
    if len(routed.get("delivered_to", [])) != 2:
        fail("the REST poke did not reach both lockstep actors: %r" % routed)
    host_s = summary_of(host, "lockstep host", logs["host"])
    actor_s = summary_of(actor, "lockstep actor", logs["actor"])
    check_summary(host_s, "lockstep host", "actor")
    check_summary(actor_s, "lockstep actor", "actor")
    for s, what in [(host_s, "host"), (actor_s, "actor")]:
        if s["coupling"] != "lockstep" or s["lockstep_stalls"] != 0:
            fail("lockstep %s: coupling %r, %d stalls" % (what, s["coupling"], s["lockstep_stalls"]))
        if s["pokes"]["from_others"] != 1:
            fail("lockstep %s: pokes %r (the REST one expected)" % (what, s["pokes"]))
    joined_at = [l for l in open(logs["actor"]).read().splitlines() if "joining at the session's step" in l]
    if len(joined_at) != 1:
        fail("the lockstep joiner did not say at which step it joined: %s" % open(logs["actor"]).read()[-2000:])
    if actor_s["started_at_s"] < 0.5:
        fail("the lockstep joiner started at t = %r s, not the session's time" % actor_s["started_at_s"])
    tiles = [entry["tiles"] for entry in host_s["owned_tiles"]]
    if len(tiles) < 3 or tiles[0] != tiles[-1] or min(tiles) >= tiles[0]:
        fail("the lockstep host's tiles over time %r: all, fewer once the actor joined, all again" % tiles)
    given = tiles[0] - min(tiles)
    if host_s["handoffs"]["out"] != given or actor_s["handoffs"]["in"] != given:
        fail("lockstep hand-offs: host %r, actor %r, %d tiles moved" % (host_s["handoffs"], actor_s["handoffs"], given))
    coord.stop()
    print("lockstep: the joiner joined at %s; host tiles %r, %d handed over exactly; host %d steps, actor %d steps, no stalls" % (
        joined_at[0].split("joining at the session's ")[1], tiles, given, host_s["steps"], actor_s["steps"]))


def main():
    if len(sys.argv) != 5:
        print(__doc__)
        return 2
    coord_bin, peer, source, scratch = sys.argv[1:]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    scenario_together(coord_bin, peer, source, scratch)
    scenario_faults(coord_bin, peer, source, scratch)
    scenario_kill(coord_bin, peer, source, scratch)
    scenario_hang(coord_bin, peer, source, scratch)
    scenario_restart(coord_bin, peer, source, scratch)
    scenario_rest_created(coord_bin, peer, source, scratch)
    scenario_lockstep(coord_bin, peer, source, scratch)
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
