#!/usr/bin/python3
"""Runs `membrane-bench work-precision --json --quick --csv F --plot F.png` and checks its
lines: each problem's line (material, no foundation, reference), every integrator (ours and
Boost.Odeint's) at five or more settings with the fields the issue names, counts that agree with
each other (odeint's evaluations per try), errors that fall as the tolerance or step does, and
summary lines that say what the points say. Then the CSV (the same points) and the plot (a PNG
and its gnuplot script; skipped with a note when gnuplot is not installed). No timing targets
here: those are the bench's to report, on a quiet machine."""
import csv
import json
import math
import os
import shutil
import subprocess
import sys

PROBLEMS = {"mode_l5": "exact_mode", "poked_blob_l5": "odeint_rkf78"}
OURS = {"rkf45", "rk4", "symplectic_euler", "stormer_verlet", "verlet4", "nystrom4", "implicit_euler",
        "implicit_trapezoid"}
ODEINT = {"odeint_rkf78", "odeint_dopri5", "odeint_cash_karp54", "odeint_velocity_verlet", "odeint_mclachlan_sb3a"}
# Odeint's fixed-step second-order steppers and their order: the damping is taken out exactly
# (u = exp(c t / 2) x), so each must show its own order against a reference that keeps it in
# the right-hand side.
# Ours that take the damping out the same way: the same orders.
FIXED_STEP_ORDER = {"odeint_velocity_verlet": 2, "odeint_mclachlan_sb3a": 4, "stormer_verlet": 2, "verlet4": 4,
                    "nystrom4": 4}
ERROR_LEVELS = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8]
POINT = ["problem", "integrator", "tolerance_or_dt", "seconds", "steps", "rhs_evals", "max_error", "rms_error",
         "level", "nodes", "family", "control", "runs", "rejected_steps", "outcome"]
SUMMARY = ["problem", "error_level", "criterion", "speedup", "target_met", "target_1_5x", "point_speedup",
           "target_met_points"] + [
    family + field for family in ["ours", "odeint"]
    for field in ["_integrator", "_tolerance_or_dt", "_seconds", "_max_error", "_interpolated", "_point_integrator",
                  "_point_tolerance_or_dt", "_point_seconds", "_point_max_error"]]
# Below this the error is the reference's (the mode's residual, rkf78 at 1e-12) or round-off.
ERROR_FLOOR = 1e-9


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def check_problem(d):
    for k in ["level", "nodes", "description", "duration", "material", "foundation_note", "reference", "omega_max",
              "stable_dt"]:
        if k not in d:
            fail("problem line lacks %r: %r" % (k, d))
    n = 2 ** d["level"]
    if d["nodes"] != 2 * n * n + 2:
        fail("nodes of level %d: %r" % (d["level"], d))
    if d["material"]["foundation"] != 0 or "no elastic foundation" not in d["foundation_note"]:
        fail("the problems run without a foundation and say so: %r" % d)
    if d["reference"]["method"] != PROBLEMS[d["problem"]]:
        fail("reference of %s: %r" % (d["problem"], d["reference"]))
    if d["reference"]["method"] == "odeint_rkf78" and d["reference"]["tolerance"] != 1e-12:
        fail("the poked reference is rkf78 at 1e-12: %r" % d["reference"])
    if d["reference"]["method"] == "exact_mode" and not (d["mode"] and 0 < d["mode"]["lambda"] and
                                                         d["mode"]["residual"] < 1e-8):
        fail("mode of %s: %r" % (d["problem"], d.get("mode")))
    if not all(v > 0 for v in d["stable_dt"].values()):
        fail("stable steps %r" % d["stable_dt"])


def check_point(d):
    missing = [k for k in POINT if k not in d]
    if missing:
        fail("missing %r in %r" % (missing, d))
    if d["outcome"] != "completed":
        fail("a point did not complete: %r" % d)
    if d["family"] != ("odeint" if d["integrator"].startswith("odeint_") else "ours"):
        fail("family %r" % d)
    if not (d["seconds"] > 0 and d["runs"] >= 1 and d["steps"] > 0 and d["tolerance_or_dt"] > 0):
        fail("times and counts %r" % d)
    if d["seconds"] < 0.2 and d["runs"] < 3:
        fail("a point under 0.2 s is the median of >= 3 runs: %r" % d)
    if not d["rhs_evals"] >= d["steps"]:
        fail("fewer right-hand sides than steps: %r" % d)
    if not (math.isfinite(d["max_error"]) and d["max_error"] >= d["rms_error"] >= 0):
        fail("errors %r" % d)
    tries = d["steps"] + d["rejected_steps"]
    # Odeint's evaluations per try: rkf78 13, cash_karp54 6, dopri5 6 (first same as last) plus
    # one to start each piece between the pokes' changes.
    if d["integrator"] == "odeint_rkf78" and d["rhs_evals"] != 13 * tries:
        fail("rkf78 takes 13 evaluations a try: %r" % d)
    if d["integrator"] == "odeint_cash_karp54" and d["rhs_evals"] != 6 * tries:
        fail("cash_karp54 takes 6 evaluations a try: %r" % d)
    if d["integrator"] == "odeint_dopri5" and not 6 * tries < d["rhs_evals"] <= 6 * tries + 3:
        fail("dopri5 takes 6 evaluations a try and one per piece: %r" % d)
    if d["integrator"] == "odeint_velocity_verlet" and not d["steps"] < d["rhs_evals"] <= d["steps"] + 3:
        fail("velocity_verlet takes one evaluation a step and one per piece: %r" % d)
    if d["integrator"] == "odeint_mclachlan_sb3a" and d["rhs_evals"] != 6 * d["steps"]:
        fail("mclachlan_sb3a takes 6 evaluations a step: %r" % d)
    # Ours: Verlet's closing sweep makes the next step's opening kick and drift, so one sweep a
    # step and one more to start afresh (at the first step, at each change of the forces and of
    # the step: a step shortened to land on a change, and the one after it); Nystrom's method
    # takes three.
    if d["integrator"] == "stormer_verlet" and not d["steps"] < d["rhs_evals"] <= d["steps"] + 8:
        fail("stormer_verlet takes one evaluation a step and one per fresh start: %r" % d)
    if d["integrator"] == "nystrom4" and d["rhs_evals"] != 3 * d["steps"]:
        fail("nystrom4 takes 3 evaluations a step: %r" % d)
    # verlet4: two sweeps a step, three more to start afresh: at the first step, at each change of
    # the forces and of the step (a step shortened to land on a change, and the one after it).
    if d["integrator"] == "verlet4" and not 2 * d["steps"] < d["rhs_evals"] <= 2 * d["steps"] + 3 * 8:
        fail("verlet4 takes two evaluations a step and three per fresh start: %r" % d)


def check_order(problem, integrator, points):
    """Between consecutive steps whose errors are well above the floor, the observed order is
    the stepper's."""
    order = FIXED_STEP_ORDER[integrator]
    points = sorted(points, key=lambda d: -d["tolerance_or_dt"])
    if integrator == "verlet4" and problem.startswith("poked"):
        # Its first step, 0.9 of its limit, is h omega = 3.1 on the highest modes, which the poke
        # excites: there the modified equation's frequency, omega sqrt(1 - (h omega)^2 / 12), is
        # 0.45 omega, far from the asymptotic range. Past it, part of its error comes from its
        # fresh starts at each change of the forces and of the step, whose size depends on where
        # in a step the changes fall, so consecutive pairs scatter about 4 by up to 0.5: the order
        # is the least-squares slope of log error on log step over the rest.
        rest = [d for d in points[1:] if d["max_error"] > 10 * ERROR_FLOOR]
        if len(rest) < 3:
            fail("%s verlet4: too few points above the floor for its order: %r" % (problem, rest))
        xs = [math.log(d["tolerance_or_dt"]) for d in rest]
        ys = [math.log(d["max_error"]) for d in rest]
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
        if not order - 0.3 <= slope <= order + 0.5:
            fail("%s verlet4: fitted order %.2f over %d steps, not %d" % (problem, slope, len(rest), order))
        return
    for a, b in zip(points, points[1:]):
        if b["max_error"] > 10 * ERROR_FLOOR:
            observed = math.log(a["max_error"] / b["max_error"]) / math.log(a["tolerance_or_dt"] / b["tolerance_or_dt"])
            if not order - 0.5 <= observed <= order + 0.7:
                fail("%s %s: order %.2f between dt %g and %g, not %d" %
                     (problem, integrator, observed, a["tolerance_or_dt"], b["tolerance_or_dt"], order))


def check_convergence(problem, integrator, points):
    if len(points) < 5:
        fail("%s %s has %d points; the issue asks for five or more" % (problem, integrator, len(points)))
    points = sorted(points, key=lambda d: -d["tolerance_or_dt"])  # loosest first
    errors = [d["max_error"] for d in points]
    if errors[0] > ERROR_FLOOR and not errors[-1] < 0.1 * errors[0]:
        fail("%s %s: the error does not fall with the %s: %r" % (problem, integrator, points[0]["control"], errors))
    if points[0]["control"] == "dt":
        # Fixed steps: every smaller step is more accurate, down to the floor.
        for a, b in zip(errors, errors[1:]):
            if a > ERROR_FLOOR and not b < a:
                fail("%s %s: a smaller step is not more accurate: %r" % (problem, integrator, errors))


def fastest(points, family, level):
    reaching = [d for d in points if d["family"] == family and d["max_error"] <= level]
    return min(reaching, key=lambda d: d["seconds"]) if reaching else None


def estimate(line, level):
    """What one integrator needs to reach the level, as the bench computes it: log seconds
    piecewise linear in log max_error between the two points (sorted by error) that bracket the
    level, or a measured point at or below the level where that is faster."""
    line = sorted(line, key=lambda d: d["max_error"])
    best = None
    for d in line:
        if d["max_error"] <= level and (best is None or d["seconds"] < best[0]):
            best = (d["seconds"], d["integrator"], False)
    for below, above in zip(line, line[1:]):
        if below["max_error"] <= level < above["max_error"] and below["max_error"] > 0:
            t = math.log(level / below["max_error"]) / math.log(above["max_error"] / below["max_error"])
            seconds = below["seconds"] * (above["seconds"] / below["seconds"]) ** t
            if best is None or seconds < best[0]:
                best = (seconds, below["integrator"], True)
    return best


def best_estimate(points, family, level):
    found = [estimate([d for d in points if d["integrator"] == name], level)
             for name in {d["integrator"] for d in points if d["family"] == family}]
    found = [e for e in found if e is not None]
    return min(found) if found else None


def check_target(d, ours, odeint, met, factor=1.0):
    if ours is not None and odeint is not None:
        if d[met] != (factor * ours <= odeint):
            fail("%s %r" % (met, d))
    elif d[met] != (None if ours is None and odeint is None else ours is not None):
        fail("%s without both sides %r" % (met, d))


def check_summary(d, points):
    missing = [k for k in SUMMARY if k not in d]
    if missing:
        fail("missing %r in %r" % (missing, d))
    level = d["error_level"]
    for family in ["ours", "odeint"]:
        best = fastest(points, family, level)
        if best is None:
            if d[family + "_point_seconds"] is not None:
                fail("%s reaches no point at %g, yet %r" % (family, level, d))
        elif d[family + "_point_seconds"] != best["seconds"] or d[family + "_point_integrator"] != best["integrator"]:
            fail("%s at %g should be %s at %g s: %r" % (family, level, best["integrator"], best["seconds"], d))
        elif not d[family + "_point_max_error"] <= level:
            fail("summary point error above its level: %r" % d)
        guess = best_estimate(points, family, level)
        if guess is None:
            if d[family + "_seconds"] is not None:
                fail("%s reaches no estimate at %g, yet %r" % (family, level, d))
            continue
        if not (math.isclose(d[family + "_seconds"], guess[0], rel_tol=1e-9) and
                d[family + "_integrator"] == guess[1] and d[family + "_interpolated"] == guess[2]):
            fail("%s at %g should be %r: %r" % (family, level, guess, d))
        if best is not None and not d[family + "_seconds"] <= best["seconds"] * (1 + 1e-12):
            fail("the estimate is slower than a measured point: %r" % d)
    if d["ours_seconds"] is not None and d["odeint_seconds"] is not None:
        if not math.isclose(d["speedup"], d["odeint_seconds"] / d["ours_seconds"], rel_tol=1e-9):
            fail("speedup is not odeint_seconds / ours_seconds: %r" % d)
    if d["ours_point_seconds"] is not None and d["odeint_point_seconds"] is not None:
        if not math.isclose(d["point_speedup"], d["odeint_point_seconds"] / d["ours_point_seconds"], rel_tol=1e-9):
            fail("point_speedup is not odeint_point_seconds / ours_point_seconds: %r" % d)
    check_target(d, d["ours_seconds"], d["odeint_seconds"], "target_met")
    check_target(d, d["ours_seconds"], d["odeint_seconds"], "target_1_5x", 1.5)
    check_target(d, d["ours_point_seconds"], d["odeint_point_seconds"], "target_met_points")


def check_csv(path, points):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if len(rows) != len(points):
        fail("the CSV has %d rows for %d points" % (len(rows), len(points)))
    for row, d in zip(rows, points):
        if row["problem"] != d["problem"] or row["integrator"] != d["integrator"]:
            fail("CSV row %r is not point %r" % (row, d))
        for k in ["tolerance_or_dt", "seconds", "max_error", "rms_error"]:
            if not math.isclose(float(row[k]), d[k], rel_tol=1e-8):
                fail("CSV %s %r differs from the JSON %r" % (k, row[k], d[k]))
        for k in ["steps", "rhs_evals"]:
            if int(row[k]) != d[k]:
                fail("CSV %s %r differs from the JSON %r" % (k, row[k], d[k]))


def main():
    bench, outdir = sys.argv[1], sys.argv[2]
    os.makedirs(outdir, exist_ok=True)
    csv_path = os.path.join(outdir, "work-precision.csv")
    png_path = os.path.join(outdir, "work-precision.png")
    for p in [csv_path, png_path, png_path[:-4] + ".gp"]:
        if os.path.exists(p):
            os.remove(p)
    plot = shutil.which("gnuplot") is not None
    command = [bench, "work-precision", "--json", "--quick", "--csv", csv_path]
    if plot:
        command += ["--plot", png_path]
    else:
        print("note: gnuplot is not installed; --plot is not checked")
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    run = subprocess.run(command, capture_output=True, text=True, timeout=240, env=env)
    if run.returncode != 0:
        fail("exit %d: %s" % (run.returncode, run.stderr))
    lines = [json.loads(line) for line in run.stdout.splitlines() if line.strip()]
    if not all(d.get("bench") == "work_precision" for d in lines):
        fail("a line is not bench work_precision")

    problems = {d["problem"]: d for d in lines if d["kind"] == "problem"}
    if set(problems) != set(PROBLEMS):
        fail("problems %r" % sorted(problems))
    for d in problems.values():
        check_problem(d)

    points = [d for d in lines if d["kind"] == "point"]
    for d in points:
        check_point(d)
        if d["nodes"] != problems[d["problem"]]["nodes"]:
            fail("nodes differ from the problem's: %r" % d)
    for problem in PROBLEMS:
        mine = [d for d in points if d["problem"] == problem]
        integrators = {d["integrator"] for d in mine}
        if not (OURS | ODEINT) <= integrators:
            fail("%s lacks integrators %r" % (problem, sorted((OURS | ODEINT) - integrators)))
        for integrator in integrators:
            check_convergence(problem, integrator, [d for d in mine if d["integrator"] == integrator])
            if integrator in FIXED_STEP_ORDER:
                check_order(problem, integrator, [d for d in mine if d["integrator"] == integrator])

    summaries = [d for d in lines if d["kind"] == "summary"]
    for problem in PROBLEMS:
        levels = sorted(d["error_level"] for d in summaries if d["problem"] == problem)
        if levels != sorted(ERROR_LEVELS):
            fail("%s: summary levels %r" % (problem, levels))
    for d in summaries:
        check_summary(d, [p for p in points if p["problem"] == d["problem"]])

    check_csv(csv_path, points)
    if plot:
        with open(png_path, "rb") as f:
            if f.read(8) != b"\x89PNG\r\n\x1a\n":
                fail("%s is not a PNG" % png_path)
        if not os.path.exists(png_path[:-4] + ".gp"):
            fail("no gnuplot script beside the plot")

    met = sum(1 for d in summaries if d["target_met"])
    print("ok: %d points, %d summary lines (target met on %d)" % (len(points), len(summaries), met))


if __name__ == "__main__":
    main()
