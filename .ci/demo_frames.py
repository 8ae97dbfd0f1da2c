#!/usr/bin/python3
"""The main job's observer: watches a session's frames as the browser does (the frame stream,
/api/v1/sessions/ID/frames) and saves COUNT of them about a second apart as DIR/frame-N.jpg with
their metadata beside them (frame-N.json). Usage: demo_frames.py URL SESSION DIR COUNT"""
import asyncio
import json
import os
import struct
import sys
import time

import websockets


async def main(url, session, folder, count):
    uri = url.replace("http://", "ws://") + f"/api/v1/sessions/{session}/frames"
    async with websockets.connect(uri, max_size=8 << 20, open_timeout=10) as ws:
        await ws.send(json.dumps({"type": "view", "view": {"width": 640, "height": 480, "tint": True}}))
        saved, last, deadline = 0, 0.0, time.monotonic() + 30 + 2 * count
        while saved < count and time.monotonic() < deadline:
            message = await asyncio.wait_for(ws.recv(), 30)
            if isinstance(message, str):
                if json.loads(message).get("type") == "error":
                    raise SystemExit(f"demo: the coordinator refused the view: {message}")
                continue
            if time.monotonic() - last < 1.0:
                continue
            n = struct.unpack("<I", message[4:8])[0]
            meta = json.loads(message[8:8 + n])
            saved += 1
            last = time.monotonic()
            with open(os.path.join(folder, f"frame-{saved}.jpg"), "wb") as f:
                f.write(message[8 + n:])
            with open(os.path.join(folder, f"frame-{saved}.json"), "w") as f:
                json.dump(meta, f, indent=1)
            print(f"  frame {meta['frame']}: t = {meta['time']:.2f} s, step {meta['step']}, level {meta['level_drawn']}, "
                  f"{meta['render_ms']:.1f} ms, {len(message) - 8 - n} bytes -> {folder}/frame-{saved}.jpg")
        if saved < count:
            raise SystemExit(f"demo: only {saved} of {count} frames arrived")


if __name__ == "__main__":
    if len(sys.argv) != 5:
        raise SystemExit(__doc__)
    asyncio.run(main(sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])))
