#!/usr/bin/python3
"""Runs `membrane-bench network --json --scene SCENE` and checks each JSON line: a bandwidth line
per encoding (raw, raw_xv, quantised at 4 or more depths with delta and zstd, and at 16 bits
with delta off and with zstd off), every field the issue names with a sane value, raw bit-exact,
quantised replicas within half a quantum, coarse tiles used and cheaper than plan tiles alone (2^-(bits+1) of the diagonal), error falling as bits
rise, no loss on loopback, and the target line after them, consistent with the lines above it.
Then the peers' lines: coupling (lockstep rk4 and symplectic_euler equal to the one-peer run to
1e-12 m; loose rkf45 at several rates, paced, its error lower at the fastest rate than at the
slowest, medians of 3 runs), sleep (tiles_awake 1 and max_error 0 with sleeping off, tiles_awake falling as the
threshold rises), the sleeping target line, and the two speedup lines' fields (lockstep, loose).
Bandwidth and timing figures are the bench's to report; only their consistency is checked here."""
import json
import math
import subprocess
import sys

INTS = ["level", "nodes", "tiles", "frames", "key_frames", "deltas", "raws", "coarse", "sent", "applied", "lost"]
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
    for key in ("delta", "compress", "merge", "meets_target"):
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
    data = d["key_frames"] + d["deltas"] + d["raws"]
    if d["coarse"] > data:
        fail("more coarse datagrams than data datagrams: %r" % d)
    if (d["coarse"] > 0) != (data < d["sent"]):
        fail("only coarse datagrams carry more than one tile's state: %r" % d)
    if d["lost"] != max(0, d["sent"] - d["applied"]):
        fail("lost is not sent - applied: %r" % d)
    if d["lost"] != 0:
        fail("tile states lost on loopback (bursts should drain the receiver): %r" % d)
    fields = 2 if d["encoding"] == "raw_xv" else 1
    if d["sent"] != fields * d["tiles"] * d["frames"]:
        fail("every tile's field must be sent every frame: %r" % d)
    if not d["datagrams_per_frame"] > data / d["frames"]:
        fail("datagrams_per_frame must count the data and the acks: %r" % d)
    meets = d["lost"] == 0 and d["mbps"] <= TARGET_MBPS and d["max_error"] <= TARGET_ERROR
    if d["meets_target"] is not meets:
        fail("meets_target disagrees with the figures: %r" % d)
    if d["encoding"] in ("raw", "raw_xv"):
        if d["bits"] is not None or d["delta"] or d["compress"]:
            fail("raw lines have bits null, delta and compress false: %r" % d)
        if d["max_error"] != 0:
            fail("raw must be bit-exact: %r" % d)
        if d["raws"] != d["sent"] or d["merge"] or d["coarse"] != 0:
            fail("raw lines send raw states of plan tiles only: %r" % d)
    elif d["encoding"] == "quantised":
        bits = d["bits"]
        if not is_int(bits) or not 1 <= bits <= 32:
            fail("bits %r" % d)
        if not d["max_error"] <= 2.0 ** -(bits + 1) * (1 + 1e-9):
            fail("quantised error above half a quantum (2^-%d): %r" % (bits + 1, d))
        if d["raws"] != 0:
            fail("quantised lines send no raw states: %r" % d)
        if not d["merge"] and d["coarse"] != 0:
            fail("coarse tiles with merging off: %r" % d)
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
    sweep = sorted(pick(bandwidth, encoding="quantised", delta=True, compress=True, merge=True), key=lambda d: d["bits"])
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
    no_delta = pick(bandwidth, encoding="quantised", bits=16, delta=False, compress=True, merge=True)
    no_zstd = pick(bandwidth, encoding="quantised", bits=16, delta=True, compress=False, merge=True)
    no_merge = pick(bandwidth, encoding="quantised", bits=16, delta=True, compress=True, merge=False)
    if len(full) != 1 or len(no_delta) != 1 or len(no_zstd) != 1 or len(no_merge) != 1:
        fail("16 bits with delta, zstd and coarse tiles, with delta off, with zstd off, with merging off: one line each")
    if not full[0]["coarse"] > 0:
        fail("a whole surface from one sender should travel in coarse tiles: %r" % full[0])
    if not no_merge[0]["mbps"] > full[0]["mbps"]:
        fail("coarse tiles should save bandwidth: %r %r" % (no_merge[0], full[0]))
    if not no_delta[0]["mbps"] > full[0]["mbps"]:
        fail("delta should save bandwidth: %r %r" % (no_delta[0], full[0]))
    if not no_zstd[0]["mbps"] >= full[0]["mbps"]:
        fail("zstd is kept only where it shrinks a body: %r %r" % (no_zstd[0], full[0]))

    target = lines[len(bandwidth)]
    if target.get("case") != "bandwidth_target" or len(pick(lines, case="bandwidth_target")) != 1:
        fail("the bandwidth lines must be followed by the one bandwidth_target line: %r" % target)
    if pick(lines[:len(bandwidth)], case="bandwidth") != bandwidth:
        fail("the bandwidth lines come first")
    cases = set(d.get("case") for d in lines)
    if cases != {"bandwidth", "bandwidth_target", "coupling", "sleep", "bandwidth_target_sleeping", "speedup"}:
        fail("unexpected cases: %r" % sorted(cases))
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
    for key in ("floor_mbps", "plan_tile_floor_mbps", "coarsest_tiles", "paper_uncompressed_mbps", "paper_nodes"):
        if not is_number(target.get(key)) or not target[key] > 0:
            fail("%s %r" % (key, target))
    if not target["floor_mbps"] < min(d["mbps"] for d in bandwidth):
        fail("floor_mbps above a measured line: %r" % target)
    if not target["plan_tile_floor_mbps"] < min(d["mbps"] for d in bandwidth if not d["merge"]):
        fail("plan_tile_floor_mbps above a line of plan tiles: %r" % target)
    if not math.isclose(target["plan_tile_floor_mbps"] / target["floor_mbps"], raw[0]["tiles"] / target["coarsest_tiles"]):
        fail("the floors are not in the ratio of their tile counts: %r" % target)
    check_coupling(pick(lines, case="coupling"))
    check_sleep(pick(lines, case="sleep"), pick(lines, case="bandwidth_target_sleeping"))
    check_speedup(pick(lines, case="speedup"))
    print("ok: %d lines; target met: %s" % (len(lines), target["met"]))


def check_numbers(d, keys, positive=False):
    for key in keys:
        if not is_number(d.get(key)) or d[key] < 0 or (positive and not d[key] > 0):
            fail("%s is not a %s number in %r" % (key, "positive" if positive else "non-negative", d))


def check_coupling(lines):
    for d in lines:
        check_numbers(d, ["seconds", "one_peer_seconds", "simulated_seconds", "largest_displacement"], positive=True)
        check_numbers(d, ["max_error", "relative_error"])
        if not math.isclose(d["relative_error"], d["max_error"] / d["largest_displacement"], rel_tol=1e-9, abs_tol=1e-300):
            fail("relative_error is not max_error over largest_displacement: %r" % d)
        errors = d.get("max_errors")
        paced_runs = 3 if d.get("paced") else 1
        if d.get("repetitions") != paced_runs or not isinstance(errors, list) or len(errors) != paced_runs:
            fail("%d repetitions and their max_errors expected: %r" % (paced_runs, d))
        if not all(is_number(e) and e >= 0 for e in errors) or sorted(errors)[len(errors) // 2] != d["max_error"]:
            fail("max_error is not the median of max_errors: %r" % d)
    lockstep = pick(lines, coupling="lockstep")
    if sorted(d.get("integrator") for d in lockstep) != ["rk4", "symplectic_euler"]:
        fail("lockstep lines for rk4 and symplectic_euler expected: %r" % lockstep)
    for d in lockstep:
        if d.get("replication_hz") is not None or d.get("paced") is not False:
            fail("lockstep lines: replication_hz null, paced false: %r" % d)
        if not d["max_error"] <= 1e-12:
            fail("lockstep must equal the one-peer run: %r" % d)
    for d in lines:
        if not is_number(d.get("delay_ms")) or not is_number(d.get("jitter_ms")) or d["delay_ms"] < 0 or d["jitter_ms"] < 0:
            fail("coupling lines say their path's delay_ms and jitter_ms: %r" % d)
    delayed = [d for d in lines if d["delay_ms"] > 0]
    if len(delayed) != 1 or delayed[0]["coupling"] != "loose" or delayed[0]["delay_ms"] < 50 or delayed[0]["jitter_ms"] < 20:
        fail("one loose line over a path of 50 ms delay and 20 ms jitter expected: %r" % delayed)
    if not delayed[0]["max_error"] > 0:
        fail("loose coupling over a delayed path cannot be exact: %r" % delayed[0])
    if not delayed[0]["relative_error"] < 10:
        fail("loose coupling over a delayed path must stay stable: %r" % delayed[0])
    lines = [d for d in lines if d["delay_ms"] == 0]
    loose = sorted(pick(lines, coupling="loose"), key=lambda d: d.get("replication_hz") or 0)
    if len(loose) < 3 or len(loose) + len(lockstep) != len(lines):
        fail("loose lines at 3 or more rates expected: %r" % lines)
    for d in loose:
        if d.get("integrator") != "rkf45" or d.get("paced") is not True or not is_number(d.get("replication_hz")):
            fail("loose lines: rkf45, paced, a replication_hz: %r" % d)
        if not d["max_error"] > 0:
            fail("loose coupling cannot be exact: %r" % d)
        if not d["seconds"] >= 0.9 * d["simulated_seconds"]:
            fail("a paced run cannot beat the wall clock: %r" % d)
    rates = [d["replication_hz"] for d in loose]
    if len(set(rates)) != len(rates):
        fail("each loose rate once: %r" % rates)
    if not loose[-1]["max_error"] < loose[0]["max_error"]:
        fail("loose error must fall as the rate rises: %g at %g Hz, %g at %g Hz" % (
            loose[0]["max_error"], loose[0]["replication_hz"], loose[-1]["max_error"], loose[-1]["replication_hz"]))


def check_sleep(lines, targets):
    for d in lines:
        check_numbers(d, ["sleep_threshold", "tiles_awake", "seconds", "max_error", "relative_error"])
        check_numbers(d, ["mbps"], positive=True)
        if not d["tiles_awake"] <= 1:
            fail("tiles_awake above 1: %r" % d)
    lines = sorted(lines, key=lambda d: d["sleep_threshold"])
    if len(lines) < 4 or lines[0]["sleep_threshold"] != 0 or len(set(d["sleep_threshold"] for d in lines)) != len(lines):
        fail("sleep lines: off and 3 or more thresholds, each once: %r" % lines)
    off = lines[0]
    if off["tiles_awake"] != 1 or off["max_error"] != 0:
        fail("with sleeping off every tile is awake and the run is its own reference: %r" % off)
    for lower, higher in zip(lines, lines[1:]):
        if not higher["tiles_awake"] < lower["tiles_awake"]:
            fail("tiles_awake must fall as the threshold rises: %r %r" % (lower, higher))
    for d in lines[1:]:
        if not d["mbps"] < off["mbps"]:
            fail("sleeping tiles are not sent, so sleeping must cost less: %r" % d)
    if len(targets) != 1:
        fail("one bandwidth_target_sleeping line expected")
    t = targets[0]
    if t.get("mbps_target") != TARGET_MBPS or t.get("max_error_target") != TARGET_ERROR or t.get("off_mbps") != off["mbps"]:
        fail("bandwidth_target_sleeping targets or off_mbps: %r" % t)
    meeting = [d for d in lines if d["mbps"] <= TARGET_MBPS and d["relative_error"] <= TARGET_ERROR]
    if t.get("met") is not bool(meeting):
        fail("bandwidth_target_sleeping met disagrees with the sleep lines: %r" % t)
    if meeting:
        cheapest = min(meeting, key=lambda d: d["mbps"])
        if not isinstance(t.get("best"), dict) or t["best"].get("sleep_threshold") != cheapest["sleep_threshold"]:
            fail("best is not the cheapest sleep line meeting the target: %r" % t)
    elif t.get("best") is not None:
        fail("best must be null when no sleep line meets the target: %r" % t)


def check_speedup_figures(d):
    check_numbers(d, ["seconds", "one_peer_seconds", "speedup", "stream_one_thread_gbs", "stream_two_threads_gbs",
                      "stream_ratio", "target"], positive=True)
    if d.get("integrator") != "rk4" or d.get("level") != 8 or d.get("actors") != 2:
        fail("speedup: two rk4 actors at level 8: %r" % d)
    if not is_int(d.get("steps")) or d["steps"] < 1 or d.get("actor_steps") != d["steps"]:
        fail("the actors take the one peer's steps: %r" % d)
    if not math.isclose(d["speedup"], d["one_peer_seconds"] / d["seconds"], rel_tol=1e-9):
        fail("speedup is not one_peer_seconds / seconds: %r" % d)
    if not math.isclose(d["target"], 0.9 * min(d["stream_ratio"], 2), rel_tol=1e-9):
        fail("target is not 0.9 min(stream_ratio, 2): %r" % d)
    if d.get("met") is not (d["speedup"] >= d["target"]):
        fail("met disagrees with speedup and target: %r" % d)
    reps = d.get("repetitions")
    if not is_int(reps) or reps < 3:
        fail("speedup: 3 or more repetitions: %r" % d)
    for key, median_key in (("speedups", "speedup"), ("stream_ratios", "stream_ratio")):
        values = d.get(key)
        if not isinstance(values, list) or len(values) != reps or not all(is_number(v) and v > 0 for v in values):
            fail("%s: one positive figure a repetition: %r" % (key, d))
        if sorted(values)[reps // 2] != d[median_key]:
            fail("%s is not the median of %s: %r" % (median_key, key, d))
    if not math.isclose(d["stream_ratio"], d["stream_two_threads_gbs"] / d["stream_one_thread_gbs"], rel_tol=1e-9):
        fail("stream_ratio is not the two-thread over the one-thread triad: %r" % d)


def check_speedup(lines):
    lockstep, loose = pick(lines, coupling="lockstep"), pick(lines, coupling="loose")
    if len(lockstep) != 1 or len(loose) != 1 or len(lines) != 2:
        fail("one lockstep and one loose speedup line expected: %r" % lines)
    for d in lines:
        check_speedup_figures(d)
    if lockstep[0]["stream_ratios"] != loose[0]["stream_ratios"]:
        fail("both lines measure against the same STREAM runs: %r" % lines)
    d = loose[0]
    check_numbers(d, ["max_error", "relative_error", "simulated_seconds", "replication_hz"])
    for key in ("datagrams_sent", "send_errors"):
        if not is_int(d.get(key)) or d[key] < 0:
            fail("%s is not a non-negative integer in %r" % (key, d))
    if not d["max_error"] > 0:
        fail("loose coupling cannot be exact: %r" % d)
    d = lockstep[0]
    check_numbers(d, ["lockstep_wait_seconds", "max_error"])
    for key in ("lockstep_waits", "datagrams_sent", "retransmissions", "send_errors", "steps_per_exchange"):
        if not is_int(d.get(key)) or d[key] < 0:
            fail("%s is not a non-negative integer in %r" % (key, d))
    if not d["lockstep_wait_seconds"] <= d["seconds"]:
        fail("the wait cannot exceed the run: %r" % d)
    check_numbers(d, ["send_seconds", "receive_seconds", "step_seconds"], positive=True)
    if not d["lockstep_wait_seconds"] <= d["receive_seconds"] * (1 + 1e-9):
        fail("waiting is part of receiving: %r" % d)
    if not max(d["send_seconds"], d["receive_seconds"], d["step_seconds"]) <= d["seconds"] * (1 + 1e-9):
        fail("no part of an actor's time can exceed the run: %r" % d)
    if not d["max_error"] <= 1e-12:
        fail("lockstep must equal the one-peer run: %r" % d)


if __name__ == "__main__":
    main()
