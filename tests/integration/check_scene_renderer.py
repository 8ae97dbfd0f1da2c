#!/usr/bin/python3
"""The peer a scene names renders (issue 12, section 2), real processes on 127.0.0.1:
scenes/poked-sphere.json is observed and has two actors and no viewer, so an actor renders
(peers.renderer defaults to "actor" there).

1. The host (an actor) and a second actor join; an observer opens the session's frame stream
   and asks for a view. The coordinator lets one actor render (the other's upload is refused
   with 409, said once in its log) and the observer gets JPEG frames of its view from it.
2. The renderer leaves (its --seconds end first): the observer hears "renderer" null, then the
   other actor takes over and frames of the same view come again, counted from 1.
3. Each summary counts the frames it rendered; each made one GL context to draw them.

Usage: check_scene_renderer.py <membrane-coordinator> <membrane-peer> <source dir> <scratch dir>
"""
import asyncio
import json
import os
import shutil
import signal
import struct
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_peers import STARTED, Coordinator, fail, joined_line, start_peer, summary_of  # noqa: E402

try:
    import websockets
except ImportError:
    fail("python3-websockets is not installed (bash .ci/deps installs it)")

VIEW = {"width": 320, "height": 240, "quality": 70, "camera": {"azimuth": 0.4, "elevation": 0.2}}


def decode_frame(data):
    """protocol/frame.hpp's binary message: "MFR1", u32 length (little endian), JSON, JPEG."""
    if len(data) < 8 or data[:4] != b"MFR1":
        fail("a frame message that is not MFR1: %r" % data[:16])
    (length,) = struct.unpack("<I", data[4:8])
    meta = json.loads(data[8:8 + length])
    jpeg = data[8 + length:]
    if jpeg[:2] != b"\xff\xd8":
        fail("frame %r carries no JPEG" % meta)
    return meta, jpeg


async def watch(url, session, first_renderer_ends):
    """Frames from the first renderer, its departure, and frames from the next."""
    uri = url.replace("http://", "ws://") + "/api/v1/sessions/%s/frames" % session
    renderers, frames = [], []  # (peer) as announced; (renderer then, meta) of each frame
    current = None
    async with websockets.connect(uri, open_timeout=5, max_size=1 << 24) as ws:
        await ws.send(json.dumps({"type": "view", "view": VIEW}))
        deadline = time.monotonic() + first_renderer_ends + 20
        while time.monotonic() < deadline:
            try:
                message = await asyncio.wait_for(ws.recv(), timeout=max(0.1, deadline - time.monotonic()))
            except asyncio.TimeoutError:
                break
            if isinstance(message, bytes):
                meta, jpeg = decode_frame(message)
                frames.append((current, meta, len(jpeg)))
                others = [r for r in renderers if r is not None]
                if len(others) >= 2 and sum(1 for r, _, _ in frames if r == others[1]) >= 3:
                    break  # the second renderer's frames came
                continue
            m = json.loads(message)
            if m.get("type") in ("hello", "view"):
                if m.get("renderer") is not None and current is None:
                    current = m["renderer"]
                    renderers.append(current)
            elif m.get("type") == "renderer":
                current = m["peer"]
                renderers.append(current)
            elif m.get("type") == "error":
                fail("the frame stream said %r" % m)
    return renderers, frames


def main():
    coordinator_bin, peer_bin, source, scratch = sys.argv[1:5]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    scene = os.path.join(source, "scenes", "poked-sphere.json")
    with open(scene) as f:
        if json.load(f)["peers"].get("roles") != ["actor", "actor"]:
            fail("%s no longer has two actors and no viewer" % scene)
    coordinator = Coordinator(coordinator_bin, os.path.join(scratch, "data"))
    logs = {name: os.path.join(scratch, name + ".log") for name in ["host", "actor"]}
    # The actor's own end is far off (it is stopped with SIGINT once its frames came): a loaded
    # machine (ASan beside other tests) delays the start and the takeover, and an actor that
    # ended at 14 s has been seen to go before it rendered.
    host_seconds, actor_seconds = 8, 40
    host = start_peer(peer_bin, ["host", scene, "--coordinator", coordinator.url, "--seconds", str(host_seconds)], logs["host"])
    hosted = joined_line(host, "host")
    session, owner = hosted["session"], hosted["owner_token"]
    actor = start_peer(peer_bin, ["join", "--coordinator", coordinator.url, "--session", session, "--token", owner,
                                  "--seconds", str(actor_seconds)], logs["actor"])
    joined = joined_line(actor, "actor")
    ids = {hosted["peer"]: "host", joined["peer"]: "actor"}
    renderers, frames = asyncio.run(watch(coordinator.url, session, host_seconds))

    named = [r for r in renderers if r is not None]
    if len(named) < 2 or named[0] == named[1] or set(named[:2]) != set(ids):
        fail("renderers announced %r; the actors are %r" % (renderers, ids))
    first, second = named[0], named[1]
    if None not in renderers[renderers.index(first):renderers.index(second, renderers.index(first) + 1)]:
        fail("the observer did not hear the first renderer go before the next came: %r" % renderers)
    by = {r: [meta for who, meta, _ in frames if who == r] for r in (first, second)}
    for r in (first, second):
        got = by[r]
        if len(got) < 3:
            fail("%d frames while %s (peer %d) rendered; frames %r" % (len(got), ids[r], r, [(w, m["frame"]) for w, m, _ in frames]))
        if any((m["spec"]["width"], m["spec"]["height"]) != (VIEW["width"], VIEW["height"]) for m in got):
            fail("a frame of another size: %r" % got[0]["spec"])
    if by[second][0]["frame"] > 5:
        fail("the second renderer's first frame relayed is number %d: it does not count from 1" % by[second][0]["frame"])
    print("ok: %s (peer %d) rendered %d frames, then left; %s (peer %d) took over: %d frames from number %d (%d-byte JPEGs)"
          % (ids[first], first, len(by[first]), ids[second], second, len(by[second]), by[second][0]["frame"], frames[-1][2]))

    waiting = ids[second]
    with open(logs[waiting]) as f:
        refused = [line for line in f if "refused the frame connection" in line and "409" in line]
    if len(refused) != 1 or "already renders" not in refused[0]:
        fail("the %s's log says of its refused frame upload %r (once, with the coordinator's 409)" % (waiting, refused))
    print("ok: while the %s rendered, the %s's upload was refused once: %s" % (ids[first], waiting, refused[0].strip()))

    actor.send_signal(signal.SIGINT)  # the same summary as at the end of its --seconds
    actor_summary = summary_of(actor, "actor", logs["actor"])
    host_summary = summary_of(host, "host", logs["host"])
    for what, s in (("host", host_summary), ("actor", actor_summary)):
        if s.get("frames", {}).get("rendered", 0) < 3 or s.get("gl_contexts") != 1:
            fail("the %s rendered %r frames with %r GL contexts" % (what, s.get("frames"), s.get("gl_contexts")))
    print("ok: summaries: host rendered %d frames, actor %d, each with one GL context"
          % (host_summary["frames"]["rendered"], actor_summary["frames"]["rendered"]))
    coordinator.stop()
    for proc in STARTED:
        if proc.poll() is None:
            fail("a process outlived the test")


if __name__ == "__main__":
    main()
