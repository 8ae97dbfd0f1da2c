#!/usr/bin/python3
"""The scene decides what runs (issue 11, section 4): a one-peer run (`membrane-peer simulate`)
opens no network socket at all. Its system calls are traced with strace; the run must succeed,
print its summary, and make no socket(2) call of an IPv4 or IPv6 family. As a control, the same
trace of a command that does open a UDP socket must show one, so a trace that saw nothing
cannot pass for a clean run.

Usage: check_one_peer_sockets.py <membrane-peer> <scene> <scratch dir>
Exits 77 (ctest's skip) when this machine forbids tracing (ptrace refused), saying so.
"""
import json
import os
import re
import shutil
import subprocess
import sys

SKIP = 77
INET = re.compile(r"socket\((AF_INET|AF_INET6|PF_INET|PF_INET6),")


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def trace(command, log):
    """Runs command under strace -f (socket calls only); returns (exit code, stdout, socket lines)."""
    # LeakSanitizer cannot run under ptrace (it ends the process with "fatal error"): a traced
    # ASan build checks everything but leaks here; the untraced runs of the other tests check those.
    env = dict(os.environ)
    env["ASAN_OPTIONS"] = ":".join(filter(None, [env.get("ASAN_OPTIONS", ""), "detect_leaks=0"]))
    run = subprocess.run(["strace", "-f", "-qq", "-e", "trace=socket", "-o", log] + command,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=120, env=env)
    refused = run.stderr.lower()
    if "ptrace" in refused and ("not permitted" in refused or "permission denied" in refused):
        print("SKIP: this machine refuses ptrace, so strace cannot trace: %s" % run.stderr.strip()[:300])
        sys.exit(SKIP)
    calls = open(log).read().splitlines() if os.path.exists(log) else []
    return run.returncode, run.stdout, run.stderr, [c for c in calls if "socket(" in c]


def main():
    if len(sys.argv) != 4:
        print(__doc__)
        return 2
    peer, scene, scratch = sys.argv[1:]
    if shutil.which("strace") is None:
        fail("strace is not installed (.ci/deps installs it)")
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)

    # The control: python3 opening a UDP socket is seen by the same trace.
    code, _, err, calls = trace(["/usr/bin/python3", "-c", "import socket; socket.socket(socket.AF_INET, socket.SOCK_DGRAM)"],
                                os.path.join(scratch, "control.trace"))
    if code != 0:
        fail("the control command failed: %s" % err[-500:])
    if not any(INET.search(c) and "SOCK_DGRAM" in c for c in calls):
        fail("the trace did not see the control's UDP socket: %r" % calls)

    code, out, err, calls = trace([peer, "simulate", scene, "--seconds", "0.05", "--no-progress"],
                                  os.path.join(scratch, "simulate.trace"))
    if code != 0:
        fail("membrane-peer simulate exited %d: %s" % (code, err[-1000:]))
    try:
        summary = json.loads(out.strip().splitlines()[-1])
    except (ValueError, IndexError):
        fail("membrane-peer simulate printed no JSON summary: %r" % out[-500:])
    inet = [c for c in calls if INET.search(c)]
    if inet:
        fail("a one-peer run opened network sockets: %r" % inet)
    print("one peer: %s simulated with %d socket calls, none of them IPv4 or IPv6 (%r)" %
          (summary.get("scene", scene), len(calls), calls[:3]))
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
