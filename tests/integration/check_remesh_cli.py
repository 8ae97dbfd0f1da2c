#!/usr/bin/python3
"""membrane-peer remesh as a user runs it: a procedural shape written to a file, re-meshed,
the .mgrid and the report checked; each bad input gets exit status 2, one line naming the
file and the fault, and no output file; a 200K-face input stays under 2 GB."""
import json
import os
import resource
import subprocess
import sys
import tempfile

REPORT_FIELDS = ["input_vertices", "input_faces", "level", "grid_nodes", "seconds", "stage_seconds", "folded_triangles",
                 "hausdorff", "rms_distance", "area_uniformity", "path", 
                 "coincident_vertices", "l2_stretch_efficiency", "max_stretch", "map_degree", "shortest_edge", "stable_step_s"]


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def run(args):
    return subprocess.run(args, capture_output=True, text=True, timeout=600)


def main():
    peer = sys.argv[1]
    with tempfile.TemporaryDirectory() as tmp:
        shape = os.path.join(tmp, "tube.ply")
        r = run([peer, "shape", "tube", "-o", shape, "--detail", "3"])
        if r.returncode != 0:
            fail("shape: %s" % r.stderr)
        out, report = os.path.join(tmp, "tube.mgrid"), os.path.join(tmp, "tube.json")
        r = run([peer, "remesh", shape, "-o", out, "--level", "5", "--report", report, "--samples", "20000",
                 "--export", os.path.join(tmp, "tube-l5.ply"), "--compare-lookups"])
        if r.returncode != 0:
            fail("remesh exited %d: %s" % (r.returncode, r.stderr))
        if r.stderr:
            fail("a progress bar or message on a non-terminal: %r" % r.stderr)
        with open(report) as f:
            rep = json.load(f)
        missing = [k for k in REPORT_FIELDS if k not in rep]
        if missing:
            fail("report lacks %r" % missing)
        n = 2 ** 5
        if rep["grid_nodes"] != (n + 1) * (2 * n + 1) or rep["folded_triangles"] != 0:
            fail("report %r" % rep)
        if not (0 <= rep["hausdorff"] < 0.1 and 0 <= rep["rms_distance"] <= rep["hausdorff"]):
            fail("error figures %r %r" % (rep["hausdorff"], rep["rms_distance"]))
        cmp = rep.get("lookup_comparison")
        if cmp is not None and not (cmp["exact_seconds"] > 0 and cmp["raster_seconds"] > 0 and 0 <= cmp["max_difference"] < 0.05):
            fail("lookup comparison %r" % cmp)
        stages = rep["stage_seconds"]
        if not all(v >= 0 for v in stages.values()) or sum(stages.values()) > rep["seconds"] * 1.01:
            fail("stage seconds %r against %r" % (stages, rep["seconds"]))
        expected_size = 32 + (n + 1) * (2 * n + 1) * 24 + 4
        if os.path.getsize(out) != expected_size:
            fail(".mgrid has %d bytes, expected %d" % (os.path.getsize(out), expected_size))
        print("ok: %s" % r.stdout.splitlines()[0])

        # The limbs: each shape re-meshes one to one through the stretch-minimizing map (the
        # fast paths squeeze them: the star's efficiency was 1.7e-11 by the relaxation, and the
        # Tutte fallback folded the dumbbell's bar in double precision).
        for name in ["dumbbell", "star", "hand"]:
            mesh, rep_path = os.path.join(tmp, name + ".ply"), os.path.join(tmp, name + ".json")
            r = run([peer, "shape", name, "--detail", "2", "-o", mesh])
            if r.returncode != 0:
                fail("shape %s: %s" % (name, r.stderr))
            r = run([peer, "remesh", mesh, "-o", os.path.join(tmp, name + ".mgrid"), "--level", "4", "--report", rep_path,
                     "--samples", "2000"])
            if r.returncode != 0:
                fail("remesh %s: %s" % (name, r.stderr))
            with open(rep_path) as f:
                rep = json.load(f)
            if abs(rep["map_degree"] - 1) > 1e-6 or rep["folded_triangles"] != 0:
                fail("%s: map degree %r, %r folded" % (name, rep["map_degree"], rep["folded_triangles"]))
            if not (0 < rep["l2_stretch_efficiency"] <= 1 and rep["max_stretch"] >= 1 and rep["stable_step_s"] > 0):
                fail("%s: stretch %r / %r, stable step %r" % (name, rep["l2_stretch_efficiency"], rep["max_stretch"], rep["stable_step_s"]))
            if rep["path"] != "stretch" or rep["l2_stretch_efficiency"] < 0.02:
                fail("%s: path %r with efficiency %r, expected the stretch map at 0.02 or more" % (name, rep["path"], rep["l2_stretch_efficiency"]))
            print("ok: shape %s: %d faces, level 4 hausdorff %.3g, L2 stretch efficiency %.3g, largest stretch %.3g"
                  % (name, rep["input_faces"], rep["hausdorff"], rep["l2_stretch_efficiency"], rep["max_stretch"]))
        r = run([peer, "shape", "cube", "-o", os.path.join(tmp, "cube.ply")])
        if r.returncode != 2:
            fail("an unknown shape exits %d: %r" % (r.returncode, r.stderr))

        # The ellipsoid's semi-axes, as --help writes them (a b c) and with commas; a wrong
        # count or a non-positive axis is refused, naming the value.
        for form in (["2", "1", "0.5"], ["2,1,0.5"]):
            egg = os.path.join(tmp, "egg.ply")
            r = run([peer, "shape", "ellipsoid", "--axes"] + form + ["--detail", "2", "-o", egg])
            if r.returncode != 0:
                fail("shape ellipsoid --axes %s: %r" % (" ".join(form), r.stderr))
            with open(egg, "rb") as f:
                header = f.read(400).decode("ascii", "replace")
            if "element vertex 162" not in header:
                fail("shape ellipsoid --axes %s wrote %r" % (" ".join(form), header[:200]))
        for form, message in ((["2", "1"], "3 required"), (["2", "1", "-1"], "got '-1'"), (["2", "1", "x"], "got 'x'")):
            r = run([peer, "shape", "ellipsoid", "--axes"] + form + ["-o", os.path.join(tmp, "bad.ply")])
            if r.returncode != 2 or message not in r.stderr:
                fail("shape ellipsoid --axes %s: exit %d, %r" % (" ".join(form), r.returncode, r.stderr))
        print("ok: shape ellipsoid --axes a b c and a,b,c; a wrong count or axis is refused")

        bad = {
            "open.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\n", "open surface: 3 boundary edges"),
            "nan.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n", "non-finite coordinates"),
            "garbage.ply": ("ply\nthis is not a mesh\n", "cannot read"),
            "flipped.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 3 4\n", "inconsistent orientation"),
        }
        for name, (text, fault) in bad.items():
            path = os.path.join(tmp, name)
            with open(path, "w") as f:
                f.write(text)
            target = os.path.join(tmp, name + ".mgrid")
            r = run([peer, "remesh", path, "-o", target, "--level", "4"])
            lines = r.stderr.strip().splitlines()
            if r.returncode != 2 or len(lines) != 1 or not lines[0].startswith(path) or fault not in lines[0]:
                fail("%s: exit %d, stderr %r (expected 2 and one line with %r)" % (name, r.returncode, r.stderr, fault))
            if os.path.exists(target) or any(x.startswith(name + ".mgrid") for x in os.listdir(tmp)):
                fail("%s: an output file was written" % name)
        r = run([peer, "remesh", os.path.join(tmp, "missing.obj"), "-o", os.path.join(tmp, "m.mgrid")])
        if r.returncode != 2 or "no such file" not in r.stderr:
            fail("missing file: %d %r" % (r.returncode, r.stderr))
        print("ok: bad inputs rejected with exit 2 and nothing written")

        big = os.path.join(tmp, "big.ply")
        r = run([peer, "shape", "uneven-blob", "--detail", "6", "-o", big])
        if r.returncode != 0:
            fail("shape: %s" % r.stderr)
        faces = int(r.stdout.split()[-2])
        if faces < 200000:
            fail("the large input has only %d faces" % faces)
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        r = run([peer, "remesh", big, "-o", os.path.join(tmp, "big.mgrid"), "--level", "7", "--samples", "20000"])
        peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        if r.returncode != 0:
            fail("large remesh: %s" % r.stderr)
        if peak_kib <= before:
            print("note: the remesh's peak did not exceed an earlier child's (%d KiB)" % before)
        if peak_kib > 2 * 1024 * 1024:
            fail("peak memory %.0f MiB for %d faces, over 2 GiB" % (peak_kib / 1024, faces))
        print("ok: %d faces to level 7, peak memory %.0f MiB: %s" % (faces, peak_kib / 1024, r.stdout.splitlines()[0]))


if __name__ == "__main__":
    main()
