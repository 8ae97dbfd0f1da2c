#!/usr/bin/python3
"""Runs `membrane-bench remesh --json --quick` and checks each JSON line: every table the
issue asks for is there for every input, the fields are present and consistent with each other
(grid sizes, Hausdorff >= RMS, targets computed from the figures beside them), no triangle is
folded anywhere, the error falls as the level rises, and exact and raster lookup are compared.
No timing targets here: those are the bench's to report, on a quiet machine."""
import json
import math
import subprocess
import sys

INPUTS = {"paper_size", "large", "ellipsoid_10_1_1", "blob", "uneven_blob", "bent_tube", "dumbbell", "star", "hand",
          "cgal_hand", "cgal_spool"}
HAUSDORFF_TARGET = {"ellipsoid_10_1_1", "blob", "dumbbell", "star", "hand", "cgal_hand", "cgal_spool"}
# Issue 13's inputs (limbs, real meshes): a map of degree 1, and 10 s for a 50K-face input.
HARD = {"dumbbell", "star", "hand", "cgal_hand", "cgal_spool"}
BIG_INPUT_FACES = 40000
QUICK_LEVELS = [3, 4, 5]
QUICK_FIDELITY_LEVEL = 5
FIDELITIES = [0.0, 0.25, 0.5, 0.75, 1.0]
PATHS = {"projection", "relaxation", "tutte", "stretch"}

CASE = ["shape", "input_vertices", "input_faces", "level", "grid_nodes", "runs", "seconds", "min_seconds",
        "stage_seconds", "path", "folded_triangles", "hausdorff", "rms_distance", "distance_samples",
        "area_uniformity", "sphere_area_uniformity", "l2_stretch_efficiency", "max_stretch", "map_degree",
        "shortest_edge", "stable_step_s", "targets"]
LOOKUP = ["level", "grid_nodes", "exact_seconds", "exact_hausdorff", "raster_available", "raster_seconds",
          "raster_first_seconds", "max_difference", "raster_hausdorff", "raster_rms_distance"]
LEVEL = ["level", "grid_nodes", "runs", "seconds", "hausdorff", "rms_distance", "area_uniformity",
         "folded_triangles", "path"]
FIDELITY = ["fidelity", "level", "runs", "seconds", "hausdorff", "rms_distance", "area_uniformity",
            "sphere_area_uniformity", "folded_triangles"]
STAGES = ["mesh_to_sphere", "domain_to_sphere", "lookup"]


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def grid_nodes(level):
    n = 2 ** level
    return (n + 1) * (2 * n + 1)


def positive(x):
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


def check_fields(d, required):
    missing = [k for k in required if k not in d]
    if missing:
        fail("missing %r in %r" % (missing, d))


def check_error(d):
    if not (positive(d["hausdorff"]) and positive(d["rms_distance"]) and d["rms_distance"] <= d["hausdorff"]):
        fail("distances: need 0 < rms_distance <= hausdorff: %r" % d)
    if not d["hausdorff"] < 0.5:
        fail("hausdorff is over half the diagonal: %r" % d)
    if not (math.isfinite(d["area_uniformity"]) and d["area_uniformity"] >= 0):
        fail("area_uniformity %r" % d)


def check_case(d):
    if "failed" in d:
        fail("the pipeline failed on a --quick input: %r" % d)
    check_fields(d, CASE)
    level = d["level"]
    if d["grid_nodes"] != grid_nodes(level):
        fail("grid_nodes is not (N+1)(2N+1) at level %d: %r" % (level, d))
    if not (d["runs"] >= 3 and positive(d["seconds"]) and 0 < d["min_seconds"] <= d["seconds"]):
        fail("case timing (>= 3 runs, 0 < min <= median): %r" % d)
    stages = d["stage_seconds"]
    if sorted(stages) != sorted(STAGES) or not all(math.isfinite(s) and s >= 0 for s in stages.values()):
        fail("stage_seconds %r" % d)
    if d["path"] not in PATHS:
        fail("path %r" % d)
    if d["input"] == "bent_tube" and d["path"] != "tutte":
        fail("the bent tube is not star-shaped and must take the Tutte fallback: %r" % d)
    if not (d["input_vertices"] >= 4 and d["input_faces"] == 2 * d["input_vertices"] - 4):
        fail("a closed genus-0 input has F = 2V - 4: %r" % d)
    check_error(d)
    # With the domain scaled to the surface's area, L2 stretch >= 1 (so the efficiency is at
    # most 1) and the largest stretch is at least 1; a one-to-one map covers the sphere once.
    if not (0 < d["l2_stretch_efficiency"] <= 1 + 1e-9 and d["max_stretch"] >= 1 - 1e-9):
        fail("stretch out of its range: %r" % d)
    if abs(d["map_degree"] - 1) > 1e-6:
        fail("map degree %r, not 1: %r" % (d["map_degree"], d))
    if not (positive(d["shortest_edge"]) and positive(d["stable_step_s"])):
        fail("shortest_edge and stable_step_s must be positive: %r" % d)
    targets = d["targets"]
    if targets.get("folded_zero") is not (d["folded_triangles"] == 0):
        fail("targets.folded_zero does not match folded_triangles: %r" % d)
    expected = {"folded_zero"}
    expected |= {"paper_size": {"seconds_lt_0.5"}, "large": {"seconds_lt_5"}}.get(d["input"], set())
    if d["input"] in HAUSDORFF_TARGET:
        expected.add("hausdorff_le_0.01")
    if d["input"] in HARD:
        expected.add("degree_one")
        if targets.get("degree_one") is not (abs(d["map_degree"] - 1) <= 1e-6):
            fail("targets.degree_one does not match map_degree: %r" % d)
        if d["input_faces"] >= BIG_INPUT_FACES:
            expected.add("seconds_le_10")
    if set(targets) != expected:
        fail("targets of %s: %r, expected the keys %r" % (d["input"], targets, sorted(expected)))
    for key in expected - {"folded_zero", "degree_one"}:
        if targets[key] is not None:
            fail("--quick inputs are not the target's: %s should be null in %r" % (key, d))


def check_lookup(d, case):
    check_fields(d, LOOKUP)
    if d["level"] != case["level"] or d["grid_nodes"] != case["grid_nodes"]:
        fail("lookup not at the case level: %r" % d)
    if not positive(d["exact_seconds"]):
        fail("exact_seconds %r" % d)
    # Same sphere map, grid and samples as the case: the same surface, to the last bit.
    if d["exact_hausdorff"] != case["hausdorff"]:
        fail("the exact lookup alone does not reproduce the pipeline's result: %r vs case %r" % (d, case))
    raster = ["raster_seconds", "raster_first_seconds", "max_difference", "raster_hausdorff", "raster_rms_distance"]
    if d["raster_available"] is True:
        if not all(positive(d[k]) for k in ["raster_seconds", "raster_first_seconds", "raster_hausdorff",
                                            "raster_rms_distance"]):
            fail("raster figures %r" % d)
        if not (math.isfinite(d["max_difference"]) and 0 <= d["max_difference"] < 0.1):
            fail("exact and raster lookup differ by a tenth of the diagonal or more: %r" % d)
    elif d["raster_available"] is False:
        if any(d[k] is not None for k in raster):
            fail("raster fields must be null without rendering: %r" % d)
    else:
        fail("raster_available %r" % d)


def main():
    bench = sys.argv[1]
    run = subprocess.run([bench, "remesh", "--json", "--quick"], capture_output=True, text=True, timeout=280)
    if run.returncode != 0:
        fail("exit %d: %s" % (run.returncode, run.stderr))
    lines = [json.loads(line) for line in run.stdout.splitlines() if line.strip()]
    by_kind = {"case": {}, "lookup": {}, "level": {}, "fidelity": {}}
    for d in lines:
        if d.get("bench") != "remesh" or d.get("kind") not in by_kind or d.get("input") not in INPUTS:
            fail("bench, kind or input %r" % d)
        by_kind[d["kind"]].setdefault(d["input"], []).append(d)

    folded = [d for d in lines if "folded_triangles" in d and d["folded_triangles"] != 0]
    if folded:
        fail("%d lines with folded triangles, first %r" % (len(folded), folded[0]))

    for name in sorted(INPUTS):
        cases = by_kind["case"].get(name, [])
        lookups = by_kind["lookup"].get(name, [])
        if len(cases) != 1 or len(lookups) != 1:
            fail("%s: %d case and %d lookup lines, expected one of each" % (name, len(cases), len(lookups)))
        check_case(cases[0])
        check_lookup(lookups[0], cases[0])

        levels = by_kind["level"].get(name, [])
        if [d["level"] for d in levels] != QUICK_LEVELS:
            fail("%s: levels %r, expected %r" % (name, [d["level"] for d in levels], QUICK_LEVELS))
        for d in levels:
            check_fields(d, LEVEL)
            check_error(d)
            if d["grid_nodes"] != grid_nodes(d["level"]) or not (d["runs"] >= 1 and positive(d["seconds"])):
                fail("level line %r" % d)
            if "targets" in d:  # only issue 13's inputs at level 8 have one
                fail("a level line below 8 with targets: %r" % d)
        hausdorff = [d["hausdorff"] for d in levels]
        if any(b >= a for a, b in zip(hausdorff, hausdorff[1:])):
            fail("%s: hausdorff does not fall as the level rises: %r" % (name, hausdorff))

        fidelity = by_kind["fidelity"].get(name, [])
        if [d["fidelity"] for d in fidelity] != FIDELITIES:
            fail("%s: fidelities %r" % (name, [d["fidelity"] for d in fidelity]))
        for d in fidelity:
            check_fields(d, FIDELITY)
            check_error(d)
            if d["level"] != QUICK_FIDELITY_LEVEL or not positive(d["seconds"]) or not d["sphere_area_uniformity"] >= 0:
                fail("fidelity line %r" % d)
    print("ok: %d lines" % len(lines))


if __name__ == "__main__":
    main()
