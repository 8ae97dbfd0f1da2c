#!/usr/bin/python3
"""Runs `membrane-bench network --json --scene SCENE` and checks each JSON line: a bandwidth line
per encoding (raw, raw_xv, quantised at 4 or more depths with delta and zstd, and at 16 bits
with delta off and with zstd off), every field the issue names with a sane value, raw bit-exact,
quantised replicas within half a quantum (2^-(bits+1) of the diagonal), error falling as bits
rise, no loss on loopback, and the target line last, consistent with the lines above it.
Bandwidth figures are the bench's to report; only their consistency is checked here."""
import json
import math
import subprocess
import sys

INTS = ["level", "nodes", "tiles", "frames", "key_frames", "deltas", "raws", "sent", "applied", "lost"]
NUMBERS = ["hz", "seconds", "mbps", "data_mbps", "ack_mbps", "framing_mbps", "max_error", "datagrams_per_frame",
           "bytes_per_frame"]
TARGET_MBPS = 2.0
TARGET_ERROR = 1e-4


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_bandwidth(d):
    for key in INTS:
        if not is_int(d.get(key)) or d[key] < 0:
            fail("%s is not a non-negative integer in %r" % (key, d))
    for key in NUMBERS:
        if not is_number(d.get(key)) or d[key] < 0:
            fail("%s is not a non-negative number in %r" % (key, d))
    for key in ("delta", "compress", "meets_target"):
        if not isinstance(d.get(key), bool):
            fail("%s is not a boolean in %r" % (key, d))
    if not isinstance(d.get("counts"), str) or "28" not in d["counts"] or "ack" not in d["counts"]:
        fail("counts must say what is counted: %r" % d)
    level = d["level"]
    n = 2 ** level
    if d["nodes"] != 2 * n * n + 2 or d["tiles"] != 2 * 4 ** (level - 3):
        fail("nodes or tiles do not match level %d: %r" % (level, d))
    if d["frames"] != round(d["seconds"] * d["hz"]) or d["frames"] < 1:
        fail("frames %r" % d)
    if not d["mbps"] > 0 or not d["data_mbps"] > 0 or not d["ack_mbps"] > 0:
        fail("bandwidth must be positive both ways: %r" % d)
    if not math.isclose(d["mbps"], d["data_mbps"] + d["ack_mbps"], rel_tol=1e-9):
        fail("mbps is not data_mbps + ack_mbps: %r" % d)
    if not d["framing_mbps"] < d["mbps"]:
        fail("framing_mbps above mbps: %r" % d)
    if not math.isclose(d["mbps"], d["bytes_per_frame"] * d["frames"] * 8 / d["seconds"] / 1e6, rel_tol=1e-9):
        fail("mbps and bytes_per_frame disagree: %r" % d)
    if d["sent"] != d["key_frames"] + d["deltas"] + d["raws"]:
        fail("sent is not key_frames + deltas + raws: %r" % d)
    if d["lost"] != max(0, d["sent"] - d["applied"]):
        fail("lost is not sent - applied: %r" % d)
    if d["lost"] != 0:
        fail("tile states lost on loopback (bursts should drain the receiver): %r" % d)
    fields = 2 if d["encoding"] == "raw_xv" else 1
    if d["sent"] != fields * d["tiles"] * d["frames"]:
        fail("every tile's field must be sent every frame: %r" % d)
    if d["datagrams_per_frame"] <= fields * d["tiles"]:
        fail("datagrams_per_frame must count the data and the acks: %r" % d)
    meets = d["lost"] == 0 and d["mbps"] <= TARGET_MBPS and d["max_error"] <= TARGET_ERROR
    if d["meets_target"] is not meets:
        fail("meets_target disagrees with the figures: %r" % d)
    if d["encoding"] in ("raw", "raw_xv"):
        if d["bits"] is not None or d["delta"] or d["compress"]:
            fail("raw lines have bits null, delta and compress false: %r" % d)
        if d["max_error"] != 0:
            fail("raw must be bit-exact: %r" % d)
        if d["raws"] != d["sent"]:
            fail("raw lines send raw states only: %r" % d)
    elif d["encoding"] == "quantised":
        bits = d["bits"]
        if not is_int(bits) or not 1 <= bits <= 32:
            fail("bits %r" % d)
        if not d["max_error"] <= 2.0 ** -(bits + 1) * (1 + 1e-9):
            fail("quantised error above half a quantum (2^-%d): %r" % (bits + 1, d))
        if d["raws"] != 0:
            fail("quantised lines send no raw states: %r" % d)
        if d["delta"]:
            if not d["deltas"] > d["key_frames"]:
                fail("acks should turn key frames into deltas: %r" % d)
        elif d["deltas"] != 0:
            fail("deltas with delta off: %r" % d)
    else:
        fail("encoding %r" % d)


def pick(lines, **match):
    return [d for d in lines if all(d.get(k) == v for k, v in match.items())]


def main():
    bench, scene = sys.argv[1], sys.argv[2]
    run = subprocess.run([bench, "network", "--json", "--scene", scene], capture_output=True, text=True, timeout=240)
    if run.returncode != 0:
        fail("exit %d: %s" % (run.returncode, run.stderr))
    lines = [json.loads(line) for line in run.stdout.splitlines() if line.strip()]
    if not lines:
        fail("no output")
    for d in lines:
        if d.get("bench") != "network":
            fail("bench %r" % d)
    bandwidth = pick(lines, case="bandwidth")
    for d in bandwidth:
        check_bandwidth(d)
    if any(d["level"] != 6 or d["nodes"] != 8194 or d["hz"] != 30 for d in bandwidth):
        fail("the paper's size: level 6, 8194 nodes, 30 Hz")

    raw, raw_xv = pick(bandwidth, encoding="raw"), pick(bandwidth, encoding="raw_xv")
    if len(raw) != 1 or len(raw_xv) != 1:
        fail("one raw and one raw_xv line expected")
    if not raw_xv[0]["mbps"] > 1.9 * raw[0]["mbps"]:
        fail("raw_xv should be about twice raw: %r %r" % (raw[0], raw_xv[0]))
    sweep = sorted(pick(bandwidth, encoding="quantised", delta=True, compress=True), key=lambda d: d["bits"])
    depths = [d["bits"] for d in sweep]
    if len(set(depths)) < 4 or len(set(depths)) != len(depths):
        fail("at least 4 distinct depths with delta and zstd, each once: %r" % depths)
    for lower, higher in zip(sweep, sweep[1:]):
        if not higher["max_error"] < lower["max_error"]:
            fail("error must fall as bits rise: %d bits %g, %d bits %g" % (
                lower["bits"], lower["max_error"], higher["bits"], higher["max_error"]))
        if not higher["mbps"] >= lower["mbps"]:
            fail("more bits should not cost less: %r %r" % (lower, higher))
    for d in sweep:
        if not d["mbps"] < raw[0]["mbps"]:
            fail("quantised above raw: %r" % d)
    full = pick(sweep, bits=16)
    no_delta = pick(bandwidth, encoding="quantised", bits=16, delta=False, compress=True)
    no_zstd = pick(bandwidth, encoding="quantised", bits=16, delta=True, compress=False)
    if len(full) != 1 or len(no_delta) != 1 or len(no_zstd) != 1:
        fail("16 bits with delta and zstd, with delta off, with zstd off: one line each")
    if not no_delta[0]["mbps"] > full[0]["mbps"]:
        fail("delta should save bandwidth: %r %r" % (no_delta[0], full[0]))
    if not no_zstd[0]["mbps"] >= full[0]["mbps"]:
        fail("zstd is kept only where it shrinks a body: %r %r" % (no_zstd[0], full[0]))

    target = lines[-1]
    if target.get("case") != "bandwidth_target" or len(pick(lines, case="bandwidth_target")) != 1:
        fail("the last line must be the one bandwidth_target line: %r" % target)
    if len(lines) != len(bandwidth) + 1:
        fail("unexpected cases: %r" % sorted(set(d.get("case") for d in lines)))
    if target.get("mbps_target") != TARGET_MBPS or target.get("max_error_target") != TARGET_ERROR:
        fail("targets %r" % target)
    meeting = [d for d in bandwidth if d["meets_target"]]
    if target.get("met") is not bool(meeting):
        fail("met disagrees with the lines: %r" % target)
    best = target.get("best")
    if meeting:
        cheapest = min(meeting, key=lambda d: d["mbps"])
        if not isinstance(best, dict) or best.get("mbps") != cheapest["mbps"] or best.get("bits") != cheapest["bits"]:
            fail("best is not the cheapest line meeting the target: %r" % target)
    elif best is not None:
        fail("best must be null when no line meets the target: %r" % target)
    within = [d for d in bandwidth if d["max_error"] <= TARGET_ERROR and d["lost"] == 0]
    bwe = target.get("best_within_error")
    if not isinstance(bwe, dict) or bwe.get("mbps") != min(d["mbps"] for d in within):
        fail("best_within_error %r" % target)
    if target.get("raw_mbps") != raw[0]["mbps"] or target.get("raw_xv_mbps") != raw_xv[0]["mbps"]:
        fail("raw_mbps or raw_xv_mbps disagree with the lines: %r" % target)
    for key in ("floor_mbps", "paper_uncompressed_mbps", "paper_nodes"):
        if not is_number(target.get(key)) or not target[key] > 0:
            fail("%s %r" % (key, target))
    if not target["floor_mbps"] < min(d["mbps"] for d in bandwidth):
        fail("floor_mbps above a measured line: %r" % target)
    print("ok: %d lines; target met: %s" % (len(lines), target["met"]))


if __name__ == "__main__":
    main()
