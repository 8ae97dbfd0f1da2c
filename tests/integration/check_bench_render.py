#!/usr/bin/python3
"""Runs `membrane-bench render --json --quick` (frames of a level-6 surface at 320x240, then a
coordinator and peers as processes with 1 and 2 observers and 5 pokes) and checks each line has
the fields the issue names with sane values: frame lines for the Gouraud and Phong full level,
the screen-chosen level (the same picture as the fixed line of its level) and a sweep of coarser
ones, their PSNR falling as the level drawn falls,
the JPEG decoding close to its pixels; observer lines with frames for every observer; the poke to
pixels line with every poke seen. The figures are the bench's to report; their consistency only
is checked here (the targets are for level 8 and the full sizes: `membrane-bench render`).

Usage: check_bench_render.py MEMBRANE_BENCH SOURCE_DIR"""
import json
import math
import os
import subprocess
import sys


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def number(d, key, lo=0.0):
    v = d.get(key)
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v < lo:
        fail(f"{key} is not a number >= {lo} in {d}")
    return v


def main():
    bench, source = sys.argv[1], sys.argv[2]
    run = subprocess.run([bench, "render", "--json", "--quick", "--scene", os.path.join(source, "scenes", "observed-sphere.json")],
                         capture_output=True, text=True, timeout=240)
    if run.returncode != 0:
        fail(f"exit {run.returncode}: {run.stderr[-2000:]}")
    lines = [json.loads(l) for l in run.stdout.splitlines() if l.strip()]
    frames = [l for l in lines if l.get("case") == "frame"]
    if len(frames) != 5:
        fail(f"{len(frames)} frame lines, expected 5 (gouraud full, phong full, phong screen, levels 4 and 5)")
    for f in frames:
        for key in ("width", "height", "grid_nodes", "level_drawn", "drawn_triangles", "frames"):
            if not isinstance(f.get(key), int) or f[key] <= 0:
                fail(f"{key} missing in {f}")
        for key in ("fps", "median_ms", "p95_ms", "bytes_per_frame", "jpeg_psnr_db", "baseline_fps"):
            number(f, key)
        if f["drawn_triangles"] != 4 ** (f["level_drawn"] + 1):
            fail(f"drawn_triangles {f['drawn_triangles']} is not 4N^2 at level {f['level_drawn']}")
        if f["grid_nodes"] != (2 ** 6 + 1) * (2 ** 7 + 1):
            fail(f"grid_nodes {f['grid_nodes']}: the surface is level 6")
        if f["jpeg_psnr_db"] < 30:
            fail(f"the JPEG decodes {f['jpeg_psnr_db']} dB from its pixels: {f}")
        if f["lp_num_threads"] != "0":
            fail(f"llvmpipe threads {f['lp_num_threads']}, the bench sets 0")
    reference = [f for f in frames if f["shading"] == "phong" and f["psnr_db"] is None]
    if len(reference) != 1 or reference[0]["level_drawn"] != 6:
        fail(f"one Phong line of the full level is the reference: {reference}")
    sweep = sorted([f for f in frames if f["shading"] == "phong" and f["choice"] == "fixed" and f["psnr_db"] is not None],
                   key=lambda f: f["level_drawn"])
    if [f["level_drawn"] for f in sweep] != [4, 5] or not sweep[0]["psnr_db"] < sweep[1]["psnr_db"]:
        fail(f"PSNR must rise with the level drawn: {[(f['level_drawn'], f['psnr_db']) for f in sweep]}")
    screen = [f for f in frames if f["choice"] == "screen"]
    if len(screen) != 1:
        fail(f"one screen-chosen line: {screen}")
    same = [f for f in sweep + reference if f["level_drawn"] == screen[0]["level_drawn"]]
    if same and same[0]["psnr_db"] is not None and abs(same[0]["psnr_db"] - screen[0]["psnr_db"]) > 1e-6:
        fail(f"the screen-chosen level {screen[0]['level_drawn']} draws what the fixed one does: {screen[0]['psnr_db']} != {same[0]['psnr_db']} dB")
    gouraud = [f for f in frames if f["shading"] == "gouraud"]
    if len(gouraud) != 1 or abs(gouraud[0]["speedup_vs_baseline"] - 1) > 1e-9:
        fail(f"the Gouraud line is the baseline: {gouraud}")
    print(f"ok: frame lines: screen level {screen[0]['level_drawn']} at {screen[0]['psnr_db']:.1f} dB; "
          f"levels 4, 5 at {sweep[0]['psnr_db']:.1f}, {sweep[1]['psnr_db']:.1f} dB")

    observers = [l for l in lines if l.get("case") == "observers"]
    if [l["observers"] for l in observers] != [1, 2]:
        fail(f"observer lines for 1 and 2 observers: {observers}")
    for l in observers:
        if not l["fps_each"]["min"] > 0:
            fail(f"an observer got no frames: {l}")
        if l["frames_relayed"] <= 0:
            fail(f"the coordinator relayed nothing: {l}")
    print(f"ok: observers: {[round(l['fps_each']['median'], 1) for l in observers]} fps each")
    poke = [l for l in lines if l.get("case") == "poke_to_pixels"]
    if len(poke) != 1 or poke[0]["seen"] != poke[0]["pokes"] or not 0 < poke[0]["poke_to_pixels_ms"]["p50"] < 2000:
        fail(f"poke to pixels: {poke}")
    print(f"ok: poke to pixels p50 {poke[0]['poke_to_pixels_ms']['p50']:.1f} ms over {poke[0]['pokes']} pokes")


if __name__ == "__main__":
    main()
