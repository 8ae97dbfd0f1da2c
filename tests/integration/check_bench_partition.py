#!/usr/bin/python3
"""Runs `membrane-bench partition --json --quick` and checks each JSON line: one per
case (levels 6 and 7, 2, 3, 4 and 8 actors), every field the issue names with its type, sizes
that match the tile quad-tree, figures consistent with each other and the target flags with the
figures. Our plans must meet the balance and cut targets (both deterministic: fixed points of
interest, METIS seeded); timing targets are the bench's to report, not this test's."""
import json
import math
import subprocess
import sys

INTS = ["level", "tile_depth", "tiles", "actors", "cut_edges", "fragments", "metis_cut_edges", "metis_fragments"]
NUMBERS = ["imbalance", "planning_ms", "metis_imbalance", "metis_ms", "cut_ratio"]


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def main():
    bench = sys.argv[1]
    run = subprocess.run([bench, "partition", "--json", "--quick"],
                         capture_output=True, text=True, timeout=240)
    if run.returncode != 0:
        fail("exit %d: %s" % (run.returncode, run.stderr))
    lines = [json.loads(line) for line in run.stdout.splitlines() if line.strip()]
    cases = sorted((d.get("level"), d.get("actors")) for d in lines)
    expected = sorted((level, k) for level in (6, 7) for k in (2, 3, 4, 8))
    if cases != expected:
        fail("cases %r, expected %r" % (cases, expected))
    for d in lines:
        if d.get("bench") != "partition":
            fail("bench %r" % d)
        for key in INTS:
            if not isinstance(d.get(key), int) or isinstance(d.get(key), bool) or d[key] < 0:
                fail("%s is not a non-negative integer in %r" % (key, d))
        for key in NUMBERS:
            if not isinstance(d.get(key), (int, float)) or isinstance(d.get(key), bool) or not math.isfinite(d[key]) \
                    or d[key] < 0:
                fail("%s is not a non-negative number in %r" % (key, d))
        level, k = d["level"], d["actors"]
        n = 2 ** level
        if d["tile_depth"] != level - 3 or d["tiles"] != 2 * 4 ** (level - 3):
            fail("tile depth or count %r" % d)
        for key in ("cut_edges", "metis_cut_edges"):
            if not 0 < d[key] <= 6 * n * n:
                fail("%s outside 1 .. 6N^2 = %d: %r" % (key, 6 * n * n, d))
        if not d["planning_ms"] > 0 or not d["metis_ms"] > 0:
            fail("times %r" % d)
        if d["metis_method"] != ("recursive" if k == 2 else "kway"):
            fail("metis_method %r" % d)
        if not math.isclose(d["cut_ratio"], d["cut_edges"] / d["metis_cut_edges"], rel_tol=1e-12):
            fail("cut_ratio is not cut_edges / metis_cut_edges: %r" % d)
        targets = d.get("within_target")
        if not isinstance(targets, dict):
            fail("within_target %r" % d)
        if targets.get("cut") is not (d["cut_edges"] <= 1.3 * d["metis_cut_edges"]):
            fail("within_target.cut disagrees with the figures: %r" % d)
        if targets.get("imbalance") is not (d["imbalance"] <= 0.05):
            fail("within_target.imbalance disagrees with the figures: %r" % d)
        if "planning" not in targets or targets["planning"] is not None:
            fail("within_target.planning must be null below level 9: %r" % d)
        # METIS was asked for 5% (ufactor 50); both figures come from the same evaluate().
        if d["metis_imbalance"] > 0.06:
            fail("METIS's imbalance %r" % d)
        if not (targets["cut"] and targets["imbalance"]):
            fail("our plan misses a target: %r" % d)
        if d["fragments"] != 0:
            fail("fragments with spread points of interest: %r" % d)
    print("ok: %d lines" % len(lines))


if __name__ == "__main__":
    main()
