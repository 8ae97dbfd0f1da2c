#!/usr/bin/python3
"""The WebSocket half of bench/coordinator_load.sh: N observers of one session each receive every event.

N clients, spread over --processes client processes (each one asyncio loop), open
GET /api/v1/sessions/{id}/events (WebSocket) and wait for their hello; then a sender process posts
E heartbeats of one joined peer with keep-alive (http.client), paced at --rate events/s (0: as fast
as it can). Each heartbeat carries {"k": index, "sent_at": unix time} in its stats, so each stats
event names its index and its send time; its seq is the hello's last_seq + k + 1 when nothing else
happens in the session.

Every client must receive every stats event exactly once, in order, and no {"type":"dropped"} message.
Prints one JSON line on stdout:
  {"bench":"coordinator_websocket","clients","events","processes","rate_eps","achieved_eps",
   "received_all","missing","duplicates","out_of_order","seq_mismatch","other_events",
   "p50_delivery_ms","p90_delivery_ms","p99_delivery_ms","max_delivery_ms",
   "p50_first_delivery_ms","p50_last_delivery_ms","p99_last_delivery_ms","p50_handled_ms","p99_handled_ms",
   "dropped_messages","dropped_events","messages_received","closed_early",
   "heartbeats_sent","heartbeat_errors","receive_s","client_cpu_pct"}
Delivery latency: the stats' sent_at (taken just before the POST) to the moment the message's bytes
reached the client's socket handler, over every (client, event); "first"/"last": per event, the
earliest and the latest client; "handled": to the moment the client had the parsed message, which
adds the client's own queueing (its process reads its clients' messages one after the other).
client_cpu_pct (the busiest client process) near 100 says the clients, not the server, set the latency.
Exit status: 0 when the check ran (whatever it found), 1 on a malfunction (a client could not connect
or got no hello, a heartbeat failed, the server closed a stream), 2 on bad arguments.
"""

import argparse
import asyncio
import http.client
import json
import math
import multiprocessing
import multiprocessing.connection
import resource
import signal
import sys
import time
import urllib.parse

import websockets
import websockets.legacy.client


class StampingProtocol(websockets.legacy.client.WebSocketClientProtocol):
    """Notes when bytes reach the client, before websockets parses them into messages (which for many
    clients on one loop comes later: all sockets' bytes, then all frames, then all messages)."""

    arrived = 0.0

    def data_received(self, data):
        self.arrived = time.time()
        super().data_received(data)


def log(message):
    print(f"coordinator_ws_clients: {message}", file=sys.stderr, flush=True)


def percentile(sorted_values, p):
    """Nearest rank (the smallest value with at least p % of the values at or below it)."""
    if not sorted_values:
        return None
    rank = max(1, math.ceil(p / 100.0 * len(sorted_values)))
    return sorted_values[min(rank, len(sorted_values)) - 1]


def send_heartbeats(host, port, path, token, events, rate, go, results):
    """The sender process: waits for `go`, posts `events` heartbeats, reports through `results`."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    go.wait()
    conn = http.client.HTTPConnection(host, port, timeout=10)
    headers = {"Authorization": f"Bearer {token}", "Content-Type": "application/json"}
    errors = []
    start = time.monotonic()
    sent = 0
    try:
        for k in range(events):
            if rate > 0:
                wait = start + k / rate - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
            body = json.dumps({"stats": {"k": k, "sent_at": time.time()}})
            conn.request("POST", path, body=body, headers=headers)
            response = conn.getresponse()
            payload = response.read()
            sent += 1
            if response.status != 200:
                errors.append(f"heartbeat {k}: HTTP {response.status}: {payload[:200]!r}")
                if len(errors) >= 10:
                    break
    except (OSError, http.client.HTTPException) as error:
        errors.append(f"heartbeat {sent}: {type(error).__name__}: {error}")
    finally:
        conn.close()
    results.send({"sent": sent, "send_s": time.monotonic() - start, "errors": errors})


class Client:
    """One observer: what it received, checked as it arrives."""

    def __init__(self, index):
        self.index = index
        self.ws = None
        self.last_seq = None
        self.seen = set()  # stats indices received
        self.duplicates = 0
        self.out_of_order = 0
        self.seq_mismatch = 0
        self.other_events = 0
        self.dropped_messages = 0
        self.dropped_events = 0
        self.messages = 0
        self.latencies = []  # (k, arrival ms, handled ms)
        self.closed_early = None
        self.previous_k = -1
        self.previous_seq = None

    async def open(self, uri, timeout):
        self.ws = await websockets.connect(uri, create_protocol=StampingProtocol, compression=None, open_timeout=timeout, ping_interval=None,
                                           close_timeout=2, max_queue=4096, max_size=1 << 20)
        hello = json.loads(await asyncio.wait_for(self.ws.recv(), timeout))
        if hello.get("type") != "hello" or not isinstance(hello.get("last_seq"), int):
            raise RuntimeError(f"client {self.index}: expected a hello with last_seq, got {hello!r}")
        self.last_seq = hello["last_seq"]
        self.previous_seq = self.last_seq

    async def receive(self, events, peer_id):
        """Until every stats index 0..events-1 was seen or the stream closed; the caller cancels it
        at its deadline. IMPORTANT: no timeout per message (asyncio.wait_for makes a task and a timer
        each time, which at 100 clients costs more than the messages themselves)."""
        while len(self.seen) < events:
            try:
                text = await self.ws.recv()
            except websockets.ConnectionClosed as closed:
                self.closed_early = f"client {self.index}: stream closed: {closed}"
                return
            # Arrival: when the newest bytes reached this client (for a message that waited behind
            # others in websockets' queue this is later than its own arrival: an overestimate).
            arrived, handled = self.ws.arrived, time.time()
            self.messages += 1
            message = json.loads(text)
            kind = message.get("type")
            if kind == "dropped":
                self.dropped_messages += 1
                self.dropped_events += int(message.get("count", 0))
                continue
            seq = message.get("seq")
            if isinstance(seq, int):
                if seq <= self.previous_seq:
                    self.out_of_order += 1
                self.previous_seq = max(self.previous_seq, seq)
            stats = message.get("stats") if kind == "stats" else None
            if kind != "stats" or message.get("peer_id") != peer_id or not isinstance(stats, dict) or "k" not in stats:
                self.other_events += 1
                continue
            k = int(stats["k"])
            if k in self.seen:
                self.duplicates += 1
                continue
            if k < self.previous_k:
                self.out_of_order += 1
            self.previous_k = max(self.previous_k, k)
            self.seen.add(k)
            if seq != self.last_seq + k + 1:
                self.seq_mismatch += 1
            sent_at = float(stats["sent_at"])
            self.latencies.append((k, (arrived - sent_at) * 1000.0, (handled - sent_at) * 1000.0))

    def summary(self, events):
        return {"index": self.index, "missing": events - len(self.seen), "duplicates": self.duplicates,
                "out_of_order": self.out_of_order, "seq_mismatch": self.seq_mismatch,
                "other_events": self.other_events, "dropped_messages": self.dropped_messages,
                "dropped_events": self.dropped_events, "messages": self.messages,
                "closed_early": self.closed_early, "latencies": self.latencies}

    async def close(self):
        if self.ws is not None:
            try:
                await self.ws.close()
            except (OSError, websockets.WebSocketException):
                pass


def client_process(indices, uri, args, channel, go, stop):
    """A client process: connects its clients, reports their hellos, receives after `go` until each
    has every event or `stop` is set, then reports. Every report goes through `channel`."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    asyncio.run(client_main(indices, uri, args, channel, go, stop))


async def wait_for_event(event):
    """A multiprocessing.Event, polled: a thread blocked on it would keep the loop from closing."""
    while not event.is_set():
        await asyncio.sleep(0.05)


async def client_main(indices, uri, args, channel, go, stop):
    clients = [Client(i) for i in indices]
    loop = asyncio.get_running_loop()
    try:
        opened = await asyncio.gather(*(c.open(uri, args.connect_timeout) for c in clients), return_exceptions=True)
        errors = [f"client {c.index}: {type(o).__name__}: {o}" for c, o in zip(clients, opened) if isinstance(o, BaseException)]
        channel.send({"ready": True, "errors": errors, "last_seqs": [c.last_seq for c in clients]})
        if errors:
            return
        await loop.run_in_executor(None, go.wait)
        receivers = [asyncio.ensure_future(c.receive(args.events, args.peer)) for c in clients]
        cpu_before, wall_before = resource.getrusage(resource.RUSAGE_SELF), time.monotonic()
        stopped = asyncio.ensure_future(wait_for_event(stop))
        await asyncio.wait([*receivers, stopped], return_when=asyncio.FIRST_COMPLETED)
        while not stopped.done() and not all(r.done() for r in receivers):
            await asyncio.wait([*receivers, stopped], return_when=asyncio.FIRST_COMPLETED)
        wall_after, cpu_after = time.monotonic(), resource.getrusage(resource.RUSAGE_SELF)
        stopped.cancel()
        for task in receivers:
            task.cancel()
        await asyncio.gather(*receivers, stopped, return_exceptions=True)
        cpu = (cpu_after.ru_utime - cpu_before.ru_utime) + (cpu_after.ru_stime - cpu_before.ru_stime)
        channel.send({"clients": [c.summary(args.events) for c in clients], "receive_s": wall_after - wall_before,
                      "cpu_pct": 100 * cpu / max(wall_after - wall_before, 1e-9)})
    finally:
        await asyncio.gather(*(c.close() for c in clients), return_exceptions=True)


def receive_reports(channels, timeout):
    """One report per channel within `timeout` seconds; a dead or silent process gives an error string."""
    reports = {}
    deadline = time.monotonic() + timeout
    pending = list(channels)
    while pending:
        ready = multiprocessing.connection.wait(pending, max(0.0, deadline - time.monotonic()))
        if not ready:
            break
        for channel in ready:
            try:
                reports[channel] = channel.recv()
            except EOFError:
                reports[channel] = "the process ended without reporting"
            pending.remove(channel)
    for channel in pending:
        reports[channel] = f"no report within {timeout:g} s"
    return [reports[c] for c in channels]


def run(args):
    base = urllib.parse.urlsplit(args.base)
    uri = f"ws://{base.netloc}/api/v1/sessions/{args.session}/events"
    report = {"bench": "coordinator_websocket", "clients": args.clients, "events": args.events,
              "processes": args.processes, "rate_eps": args.rate}
    malfunctions = []
    context = multiprocessing.get_context("fork")
    go, stop = context.Event(), context.Event()
    processes, channels = [], []
    sender_results, sender_end = context.Pipe(duplex=False)
    sender = context.Process(target=send_heartbeats, daemon=True,
                             args=(base.hostname, base.port, f"/api/v1/sessions/{args.session}/peers/{args.peer}/heartbeat",
                                   args.peer_token, args.events, args.rate, go, sender_end))
    try:
        for p in range(args.processes):
            parent_end, child_end = context.Pipe()
            indices = list(range(p, args.clients, args.processes))
            process = context.Process(target=client_process, daemon=True, args=(indices, uri, args, child_end, go, stop))
            process.start()
            child_end.close()  # so that a process that dies shows as EOF here rather than a hang
            processes.append(process)
            channels.append(parent_end)
        sender.start()
        sender_end.close()

        hellos = receive_reports(channels, args.connect_timeout + 5)
        for hello in hellos:
            if isinstance(hello, str):
                malfunctions.append(f"client process: {hello}")
            else:
                malfunctions.extend(hello["errors"])
        if malfunctions:
            raise RuntimeError(malfunctions[0])
        last_seqs = sorted({s for h in hellos for s in h["last_seqs"]})
        log(f"{args.clients} clients in {args.processes} processes connected, hello last_seq {last_seqs}; sending "
            f"{args.events} heartbeats" + (f" at {args.rate:g}/s" if args.rate > 0 else " as fast as possible"))

        go.set()
        (sent,) = receive_reports([sender_results], args.events / args.rate * 3 + 60 if args.rate > 0 else 600)
        if isinstance(sent, str):
            raise RuntimeError(f"the heartbeat sender: {sent} (exit code {sender.exitcode})")
        malfunctions.extend(sent["errors"])
        # Once the last heartbeat is answered, the clients get --drain seconds; what they lack then is missing.
        reports = receive_reports(channels, args.drain if not sent["errors"] else min(args.drain, 1.0))
        if any(isinstance(r, str) for r in reports):
            stop.set()
            late = receive_reports([c for c, r in zip(channels, reports) if isinstance(r, str)], 10)
            reports = [r if not isinstance(r, str) else late.pop(0) for r in reports]
        summaries = []
        for r in reports:
            if isinstance(r, str):
                malfunctions.append(f"client process: {r}")
            else:
                summaries.extend(r["clients"])
        if len(summaries) != args.clients:
            raise RuntimeError(malfunctions[-1] if malfunctions else "client reports are missing")
        malfunctions.extend(c["closed_early"] for c in summaries if c["closed_early"])

        latencies = sorted(ms for c in summaries for _, ms, _ in c["latencies"])
        handled = sorted(ms for c in summaries for _, _, ms in c["latencies"])
        per_event = {}
        for c in summaries:
            for k, ms, _ in c["latencies"]:
                first, last = per_event.get(k, (math.inf, -math.inf))
                per_event[k] = (min(first, ms), max(last, ms))
        firsts = sorted(v[0] for v in per_event.values())
        lasts = sorted(v[1] for v in per_event.values())

        def total(field):
            return sum(c[field] for c in summaries)

        def rounded(value):
            return None if value is None else round(value, 3)

        dropped = total("dropped_messages")
        received_all = (total("missing") == 0 and total("duplicates") == 0 and total("out_of_order") == 0
                        and dropped == 0 and not any(c["closed_early"] for c in summaries) and sent["sent"] == args.events)
        report.update({
            "achieved_eps": round(sent["sent"] / sent["send_s"], 1) if sent["send_s"] > 0 else None,
            "received_all": received_all,
            "missing": total("missing"),
            "duplicates": total("duplicates"),
            "out_of_order": total("out_of_order"),
            "seq_mismatch": total("seq_mismatch"),
            "other_events": total("other_events"),
            "p50_delivery_ms": rounded(percentile(latencies, 50)),
            "p90_delivery_ms": rounded(percentile(latencies, 90)),
            "p99_delivery_ms": rounded(percentile(latencies, 99)),
            "max_delivery_ms": rounded(latencies[-1] if latencies else None),
            "p50_first_delivery_ms": rounded(percentile(firsts, 50)),
            "p50_last_delivery_ms": rounded(percentile(lasts, 50)),
            "p99_last_delivery_ms": rounded(percentile(lasts, 99)),
            "p50_handled_ms": rounded(percentile(handled, 50)),
            "p99_handled_ms": rounded(percentile(handled, 99)),
            "dropped_messages": dropped,
            "dropped_events": total("dropped_events"),
            "messages_received": total("messages"),
            "closed_early": sum(1 for c in summaries if c["closed_early"]),
            "heartbeats_sent": sent["sent"],
            "heartbeat_errors": len(sent["errors"]),
            "receive_s": round(max(r["receive_s"] for r in reports), 3),
            "client_cpu_pct": round(max(r["cpu_pct"] for r in reports), 1),
        })
        if dropped:
            log(f"{dropped} 'dropped' messages ({report['dropped_events']} events lost): received_all is false")
    except Exception as error:  # a malfunction: still one JSON line, then a non-zero exit
        if not malfunctions:
            malfunctions.append(f"{type(error).__name__}: {error}")
        report["received_all"] = False
    finally:
        # After their reports the children end by themselves; otherwise (a malfunction, SIGTERM) nobody
        # reads what they would still send, so they are terminated.
        stop.set()
        for process in [*processes, sender]:
            if process.pid is None:
                continue
            process.join(timeout=5 if "received_all" in report and not malfunctions else 0.2)
            if process.is_alive():
                process.terminate()
                process.join()
    if malfunctions:
        report["malfunction"] = malfunctions[0]
        for line in malfunctions[:10]:
            log(f"malfunction: {line}")
    print(json.dumps(report), flush=True)
    return 1 if malfunctions else 0


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--base", required=True, help="the coordinator's base URL, e.g. http://127.0.0.1:8080")
    parser.add_argument("--session", required=True, help="session id")
    parser.add_argument("--peer", required=True, type=int, help="id of the joined peer whose heartbeats are sent")
    parser.add_argument("--peer-token", required=True, help="that peer's token")
    parser.add_argument("--clients", type=int, default=100)
    parser.add_argument("--events", type=int, default=500)
    parser.add_argument("--rate", type=float, default=50.0, help="heartbeats per second; 0: as fast as possible")
    parser.add_argument("--processes", type=int, default=2, help="client processes the clients are spread over")
    parser.add_argument("--connect-timeout", type=float, default=10.0, help="seconds for a client's connect and hello")
    parser.add_argument("--drain", type=float, default=10.0,
                        help="seconds the clients may still take once the last heartbeat was answered")
    args = parser.parse_args()
    if args.clients < 1 or args.events < 1 or args.rate < 0 or args.processes < 1:
        parser.error("--clients, --events and --processes must be >= 1, --rate >= 0")
    args.processes = min(args.processes, args.clients)
    base = urllib.parse.urlsplit(args.base)
    if base.scheme != "http" or not base.hostname or not base.port:
        parser.error(f"--base must be http://HOST:PORT, got {args.base!r}")
    # SIGTERM (the bench script's cleanup) ends run() through its `finally`, which stops the children.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
