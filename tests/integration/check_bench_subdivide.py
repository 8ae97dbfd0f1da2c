#!/usr/bin/python3
"""Runs `membrane-bench subdivide --json` on small levels and checks each JSON line: the
fields the issue names are there, sizes match the grid's formulas, ours matches OpenMesh off
the corner edges, and the numbers are consistent with each other (speedup, bandwidth)."""
import json
import math
import subprocess
import sys

REQUIRED = ["level_from", "grid_nodes_out", "distinct_nodes_out", "corner", "ours_ms", "openmesh_ms", "speedup",
            "max_regular_diff", "max_diff_all", "gbytes_per_s", "stream_gbs"]


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def main():
    bench = sys.argv[1]
    run = subprocess.run([bench, "subdivide", "--json", "--levels", "3", "5", "--repetitions", "5"],
                         capture_output=True, text=True, timeout=240)
    if run.returncode != 0:
        fail("exit %d: %s" % (run.returncode, run.stderr))
    lines = [json.loads(line) for line in run.stdout.splitlines() if line.strip()]
    seen = {(d["level_from"], d["corner"]) for d in lines}
    if seen != {(3, "zorin"), (3, "paper"), (5, "zorin"), (5, "paper")}:
        fail("cases %r" % sorted(seen))
    for d in lines:
        missing = [k for k in REQUIRED if k not in d]
        if missing:
            fail("missing %r in %r" % (missing, d))
        n = 2 ** (d["level_from"] + 1)
        if d["grid_nodes_out"] != (n + 1) * (2 * n + 1) or d["distinct_nodes_out"] != 2 * n * n + 2:
            fail("sizes %r" % d)
        if not d["max_regular_diff"] <= 1e-12:
            fail("ours and OpenMesh differ off the corners: %r" % d)
        if d["corner"] == "zorin" and not d["max_diff_all"] <= 1e-12:
            fail("zorin rule differs from OpenMesh: %r" % d)
        if d["corner"] == "paper" and not d["max_diff_all"] > 1e-6:
            fail("paper rule does not differ at the corners: %r" % d)
        if not (d["ours_ms"] > 0 and d["openmesh_ms"] > 0 and d["stream_gbs"] > 0):
            fail("times %r" % d)
        if not math.isclose(d["speedup"], d["openmesh_ms"] / d["ours_ms"], rel_tol=1e-9):
            fail("speedup is not openmesh_ms / ours_ms: %r" % d)
        moved = ((n // 2 + 1) * (n + 1) + (n + 1) * (2 * n + 1)) * 3 * 8
        if not math.isclose(d["gbytes_per_s"], moved / (d["ours_ms"] * 1e-3) / 1e9, rel_tol=1e-9):
            fail("gbytes_per_s is not the bytes moved over ours_ms: %r" % d)
    print("ok: %d lines" % len(lines))


if __name__ == "__main__":
    main()
