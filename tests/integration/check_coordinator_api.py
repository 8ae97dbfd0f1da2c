#!/usr/bin/env python3
"""Black-box test of membrane-coordinator's REST and WebSocket API against server/api/openapi.yaml.

Usage: check_coordinator_api.py COORDINATOR SOURCE_DIR WORKDIR [PEER] [--keep-going]

Starts `COORDINATOR --listen 127.0.0.1:0 --data WORKDIR/data` and talks to it over loopback
sockets only. Every response's status must be one the document lists for its route and method,
and its body must validate against that status's schema (JSON Schema 2020-12, $refs resolved in
the document); every WebSocket text message must validate against EventStreamMessage,
ControlMessage, FrameStreamMessage or FrameUploadMessage. Beyond the schema it checks what the
contract promises: every error case, that the server has no route the document lacks, geometry
round trips byte for byte, heartbeat timeouts, control and event WebSockets, frames relayed
from a renderer (the test plays it) to observers, picks, and that a restart on the same --data
loses nothing.
At the end every route, method and documented status must have been seen (500 aside).

PEER (membrane-peer), when given, also writes the sphere's .mgrid that is uploaded. One line
per check; the first failure stops with a message and exit status 1 (--keep-going: run every
section and list the failures at the end).
"""

import asyncio
import contextlib
import copy
import datetime
import json
import math
import os
import re
import secrets
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import traceback
import urllib.parse
import zlib

import jsonschema
import websockets
import yaml

KIB = 1024
MIB = 1024 * 1024
JSON_LIMIT = 1 * MIB
GEOMETRY_LIMIT = 64 * MIB
HEADER_LIMIT = 8 * KIB
MAX_PEERS = 64
STOP_SECONDS = 3
FLOOD_MESSAGES = 10000  # 2.6 KB stats events: 26 MB, more than loopback buffers and the server's queue hold  # "exits within a few seconds" of SIGTERM
METHODS = ("GET", "POST", "PUT", "DELETE", "PATCH")
ERROR_CODES = {
    400: {"invalid_json", "invalid_field", "invalid_target"},
    401: {"unauthorized"},
    403: {"forbidden"},
    404: {"not_found"},
    405: {"method_not_allowed"},
    409: {"conflict", "limit_reached"},
    413: {"payload_too_large"},
    415: {"unsupported_media_type"},
    426: {"upgrade_required"},
    500: {"internal"},
}
# Documented statuses no test provokes: a fault of the server, and 10000 sessions.
# 409s at limits this run cannot reach with the default flags (10000 sessions, 256 observers of a
# session): tests/unit/server/api/limits_test.cpp reaches each with small limits.
UNEXERCISED = {("*", "*", "500"), ("/api/v1/sessions", "post", "409"), ("/api/v1/sessions/{id}/events", "get", "409"),
               ("/api/v1/sessions/{id}/frames", "get", "409")}


class CheckFailure(Exception):
    pass


def fail(message):
    raise CheckFailure(message)


def check(condition, message):
    if not condition:
        fail(message)


def ok(message):
    print(f"ok   {message}", flush=True)


def short(data, limit=400):
    text = data if isinstance(data, str) else json.dumps(data) if not isinstance(data, bytes) else data.decode("utf-8", "replace")
    return text if len(text) <= limit else text[:limit] + "..."


def random_token():
    return secrets.token_hex(32)


# ---------------------------------------------------------------------------------------------
# The OpenAPI document


class Document:
    """The OpenAPI document: schemas with $refs resolved inside it, routes, and what was seen."""

    def __init__(self, path):
        with open(path, "rb") as f:
            self.raw = f.read()
        self.doc = yaml.safe_load(self.raw)
        self.resolver = jsonschema.RefResolver(base_uri="", referrer=self.doc)
        self.format_checker = jsonschema.FormatChecker()

        @self.format_checker.checks("date-time", raises=ValueError)
        def is_date_time(value):
            if not isinstance(value, str):
                return True
            datetime.datetime.strptime(value, "%Y-%m-%dT%H:%M:%S.%fZ")
            return True
        self.seen = set()  # (template, method, status)

    def validator(self, schema):
        return jsonschema.Draft202012Validator(schema, resolver=self.resolver, format_checker=self.format_checker)

    def schema_errors(self, instance, schema):
        return list(self.validator(schema).iter_errors(instance))

    def validate(self, instance, schema, where):
        errors = self.schema_errors(instance, schema)
        if errors:
            e = jsonschema.exceptions.best_match(errors)
            path = "/".join(str(p) for p in e.absolute_path)
            fail(f"{where}: does not validate against {schema}: at '{path}': {short(e.message)}\n  body: {short(instance, 1500)}")

    def ref(self, name):
        return {"$ref": f"#/components/schemas/{name}"}

    def resolve(self, obj):
        while isinstance(obj, dict) and "$ref" in obj:
            _, obj = self.resolver.resolve(obj["$ref"])
        return obj

    def methods(self, template):
        """The HTTP methods the document gives a path (its other keys are parameters, summary...)."""
        return {m.upper() for m in self.doc["paths"][template] if m.upper() in METHODS}

    def operation(self, template, method):
        item = self.doc["paths"].get(template)
        return None if item is None else item.get(method.lower())


# ---------------------------------------------------------------------------------------------
# HTTP over a raw socket: full control over bytes, headers and early responses (413)


class Reply:
    def __init__(self, status, reason, headers, body):
        self.status = status
        self.reason = reason
        self.headers = headers  # lower-case name -> list of values
        self.body = body
        self._json = None

    def header(self, name):
        values = self.headers.get(name.lower())
        return values[0] if values else None

    @property
    def json(self):
        if self._json is None:
            try:
                self._json = json.loads(self.body.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as e:
                fail(f"response body is not JSON ({e}): {short(self.body)}")
        return self._json


def _response_complete(buf, method):
    end = buf.find(b"\r\n\r\n")
    if end < 0:
        return False
    head = buf[:end].decode("latin-1")
    status = int(head.split(" ", 2)[1])
    if method == "HEAD" or status in (101, 204, 304) or 100 <= status < 200:
        return True
    lower = head.lower()
    m = re.search(r"\r\ncontent-length:\s*(\d+)", lower)
    if m:
        return len(buf) - end - 4 >= int(m.group(1))
    if re.search(r"\r\ntransfer-encoding:[^\r]*chunked", lower):
        return buf.endswith(b"0\r\n\r\n")
    return False


def _dechunk(body):
    out = b""
    while True:
        line_end = body.find(b"\r\n")
        size = int(body[:line_end].split(b";")[0], 16)
        if size == 0:
            return out
        out += body[line_end + 2:line_end + 2 + size]
        body = body[line_end + 4 + size:]


def http_request(port, method, target, body=None, headers=(), timeout=20):
    """One request on its own connection. Sends the body only while the server has not yet
    answered (a 413 may come before the body is read), then reads the whole response."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    try:
        head = f"{method} {target} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
        if not any(name.lower() == "connection" for name, _ in headers):
            head += "Connection: close\r\n"
        for name, value in headers:
            head += f"{name}: {value}\r\n"
        if body is not None:
            head += f"Content-Length: {len(body)}\r\n"
        data = head.encode("latin-1") + b"\r\n" + (body or b"")
        sock.setblocking(False)
        sent = 0
        deadline = time.monotonic() + timeout
        view = memoryview(data)
        while sent < len(data):
            left = deadline - time.monotonic()
            if left <= 0:
                fail(f"{method} {target}: timed out sending the request ({sent} of {len(data)} bytes sent)")
            readable, writable, _ = select.select([sock], [sock], [], left)
            if readable:
                break  # the server answered before reading everything
            if writable:
                try:
                    sent += sock.send(view[sent:sent + 256 * KIB])
                except BlockingIOError:
                    pass
                except (BrokenPipeError, ConnectionResetError):
                    break
        sock.setblocking(True)
        sock.settimeout(timeout)
        buf = b""
        while not _response_complete(buf, method):
            try:
                chunk = sock.recv(256 * KIB)
            except ConnectionResetError:
                break
            except socket.timeout:
                fail(f"{method} {target}: no complete response within {timeout} s (got {short(buf)})")
            if not chunk:
                break
            buf += chunk
    finally:
        sock.close()
    end = buf.find(b"\r\n\r\n")
    if end < 0:
        fail(f"{method} {target}: the connection closed without a response (got {len(buf)} bytes: {short(buf)})")
    lines = buf[:end].decode("latin-1").split("\r\n")
    parts = lines[0].split(" ", 2)
    if len(parts) < 2 or not parts[0].startswith("HTTP/1."):
        fail(f"{method} {target}: bad status line {lines[0]!r}")
    status = int(parts[1])
    headers = {}
    for line in lines[1:]:
        name, _, value = line.partition(":")
        headers.setdefault(name.strip().lower(), []).append(value.strip())
    body = buf[end + 4:]
    if "chunked" in ",".join(headers.get("transfer-encoding", [])).lower():
        body = _dechunk(body)
    elif "content-length" in headers:
        length = int(headers["content-length"][0])
        if len(body) < length:
            fail(f"{method} {target}: body cut short: {len(body)} of {length} bytes")
        body = body[:length]
    return Reply(status, parts[2] if len(parts) > 2 else "", headers, body)


def media_type(value):
    """'text/plain; version=0.0.4; charset=utf-8' -> ('text/plain', {'version': '0.0.4', ...})."""
    parts = [p.strip() for p in value.split(";")]
    params = {}
    for p in parts[1:]:
        if "=" in p:
            k, v = p.split("=", 1)
            params[k.strip().lower()] = v.strip().strip('"')
    return parts[0].lower(), params


class Client:
    """Requests against the running coordinator, each checked against the document."""

    NOTHING = object()
    issued = set()  # every owner and peer token a response gave, over every Client of the run

    def __init__(self, document, port):
        self.d = document
        self.port = port

    def target(self, template, params=None, query=None):
        path = template
        for name, value in (params or {}).items():
            path = path.replace("{" + name + "}", urllib.parse.quote(str(value), safe=""))
        if query:
            path += "?" + urllib.parse.urlencode(query)
        return path

    def call(self, method, template, params=None, query=None, body=NOTHING, raw=None, content_type=None,
             token=None, authorization=None, headers=(), expect=None, code=None, field=None, path=None,
             doc_rejects=False, what=None):
        """method + template (a path of the document, or None with path= for one it lacks).
        body: a JSON value; raw: bytes. expect: the status required; code, field: the error's."""
        target = path if path is not None else self.target(template, params, query)
        label = what or f"{method} {target}"
        hdrs = list(headers)
        data = None
        if body is not Client.NOTHING:
            data = json.dumps(body).encode()
            hdrs.append(("Content-Type", content_type or "application/json"))
        elif raw is not None:
            data = raw
            if content_type is not None:
                hdrs.append(("Content-Type", content_type))
        if token is not None:
            hdrs.append(("Authorization", f"Bearer {token}"))
        if authorization is not None:
            hdrs.append(("Authorization", authorization))
        reply = http_request(self.port, method, target, data, hdrs)
        self.check_reply(method, template, reply, label)
        if 200 <= reply.status < 300 and (reply.header("content-type") or "").startswith("application/json"):
            for key in ("owner_token", "peer_token"):
                if isinstance(reply.json.get(key), str):
                    Client.issued.add(reply.json[key])

        op = self.d.operation(template, method) if template else None
        if op is not None and body is not Client.NOTHING:
            schema = op.get("requestBody", {}).get("content", {}).get("application/json", {}).get("schema")
            if schema is not None:
                doc_valid = not self.d.schema_errors(body, schema)
                if 200 <= reply.status < 300 and not doc_valid:
                    fail(f"{label}: the server accepted ({reply.status}) a body the document rejects: {short(body)}")
                if doc_rejects and doc_valid:
                    fail(f"{label}: the document's request schema accepts a body that should be invalid: {short(body)}")
        if expect is not None and reply.status != expect:
            fail(f"{label}: expected status {expect}, got {reply.status}: {short(reply.body)}")
        if code is not None or field is not None:
            err = reply.json.get("error", {})
            if code is not None and err.get("code") != code:
                fail(f"{label}: expected error code {code!r}, got {err.get('code')!r}: {short(reply.body)}")
            if field is not None and err.get("field") != field:
                fail(f"{label}: expected error field {field!r}, got {err.get('field')!r}: {short(reply.body)}")
        return reply

    def check_reply(self, method, template, reply, label):
        """The status is one the document lists (405/404 for what it lacks) and the body fits its schema."""
        op = self.d.operation(template, method) if template else None
        if template is None:
            check(reply.status in (400, 404), f"{label}: a path the document lacks must be 404 (400 when malformed), "
                  f"got {reply.status}: {short(reply.body)}")
            response = self.d.doc["components"]["responses"]["NotFound" if reply.status == 404 else "BadRequest"]
        elif op is None:
            check(reply.status == 405,
                  f"{label}: a method the document does not give {template} must be 405, got {reply.status}: {short(reply.body)}")
            response = self.d.doc["components"]["responses"]["MethodNotAllowed"]
            allow = reply.header("allow")
            check(allow is not None, f"{label}: 405 without an Allow header")
            allowed = {m.strip().upper() for m in allow.split(",") if m.strip()}
            check(allowed == self.d.methods(template),
                  f"{label}: Allow is {allow!r}, the document gives {template} {sorted(self.d.methods(template))}")
        else:
            statuses = op["responses"]
            check(str(reply.status) in statuses,
                  f"{label}: status {reply.status} is not one the document lists for {method} {template} "
                  f"({', '.join(statuses)}): {short(reply.body)}")
            response = statuses[str(reply.status)]
            self.d.seen.add((template, method.lower(), str(reply.status)))
        response = self.d.resolve(response)
        content = response.get("content")
        if not content:
            check(len(reply.body) == 0, f"{label}: status {reply.status} has no body in the document, got {short(reply.body)}")
            return
        ctype = reply.header("content-type")
        check(ctype is not None, f"{label}: no Content-Type on a {reply.status} with a body")
        got_type, got_params = media_type(ctype)
        match = None
        for listed in content:
            want_type, want_params = media_type(listed)
            if want_type == got_type and all(got_params.get(k) == v for k, v in want_params.items()):
                match = listed
        check(match is not None, f"{label}: Content-Type {ctype!r} is not one the document lists ({', '.join(content)})")
        schema = content[match].get("schema")
        if got_type == "application/json":
            body = reply.json
            if schema is not None:
                self.d.validate(body, schema, f"{label} -> {reply.status}")
            if reply.status >= 400:
                err = body["error"]
                check(err["status"] == reply.status, f"{label}: error.status {err['status']} != HTTP status {reply.status}")
                check(err["code"] in ERROR_CODES.get(reply.status, set()),
                      f"{label}: error code {err['code']!r} does not go with status {reply.status}")

    def websocket_uri(self, template, params=None, query=None):
        return f"ws://127.0.0.1:{self.port}" + self.target(template, params, query)

    def upgrade_request(self, template, params=None, query=None, token=None, expect=None, code=None):
        """A WebSocket upgrade that must be refused: a plain HTTP response checked like any other."""
        hdrs = [("Upgrade", "websocket"), ("Connection", "Upgrade"), ("Sec-WebSocket-Version", "13"),
                ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ==")]
        if token is not None:
            hdrs.append(("Authorization", f"Bearer {token}"))
        target = self.target(template, params, query)
        reply = http_request(self.port, "GET", target, None, hdrs)
        label = f"GET {target} (WebSocket upgrade)"
        check(reply.status != 101, f"{label}: expected a refusal ({expect}), got 101")
        self.check_reply("GET", template, reply, label)
        if expect is not None:
            check(reply.status == expect, f"{label}: expected {expect}, got {reply.status}: {short(reply.body)}")
        if code is not None:
            check(reply.json["error"]["code"] == code, f"{label}: expected code {code}, got {short(reply.body)}")
        return reply

    def upgraded(self, template):
        self.d.seen.add((template, "get", "101"))


# ---------------------------------------------------------------------------------------------
# The coordinator process


class Coordinator:
    def __init__(self, binary, data_dir, log_path):
        self.binary = binary
        self.data_dir = data_dir
        self.log_path = log_path
        self.proc = None
        self.port = None

    def start(self, timeout=15):
        log = open(self.log_path, "ab")
        log.write(f"---- start {time.strftime('%H:%M:%S')}\n".encode())
        log.flush()
        self.proc = subprocess.Popen([self.binary, "--listen", "127.0.0.1:0", "--data", self.data_dir],
                                     stdout=subprocess.PIPE, stderr=log, stdin=subprocess.DEVNULL)
        deadline = time.monotonic() + timeout
        line = b""
        while not line.endswith(b"\n"):
            left = deadline - time.monotonic()
            if left <= 0:
                self.kill()
                fail(f"coordinator printed no 'listening on' line within {timeout} s (got {line!r}; log {self.log_path})")
            readable, _, _ = select.select([self.proc.stdout], [], [], left)
            if readable:
                byte = os.read(self.proc.stdout.fileno(), 1)  # unbuffered: select sees what is left
                if not byte:
                    rc = self.proc.wait()
                    fail(f"coordinator exited ({rc}) before listening; stdout {line!r}; stderr in {self.log_path}:\n"
                         + open(self.log_path, "rb").read().decode("utf-8", "replace")[-2000:])
                line += byte
        m = re.fullmatch(rb"listening on 127\.0\.0\.1:(\d+)\r?\n", line)
        if not m:
            self.kill()
            fail(f"coordinator's first line is {line!r}, expected 'listening on 127.0.0.1:PORT'")
        self.port = int(m.group(1))
        check(0 < self.port < 65536, f"port {self.port}")

        def drain(fd, sink):
            for chunk in iter(lambda: os.read(fd, 4096), b""):
                sink.write(chunk)
                sink.flush()

        threading.Thread(target=drain, args=(self.proc.stdout.fileno(), log), daemon=True).start()
        return self.port

    def stop(self, give_up=20):
        """SIGTERM; the coordinator must exit 0. Returns the seconds it took (the caller judges them)."""
        check(self.proc is not None, "the coordinator is not running")
        started = time.monotonic()
        self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(give_up)
        except subprocess.TimeoutExpired:
            self.kill()
            fail(f"coordinator did not exit within {give_up} s of SIGTERM")
        self.proc = None
        check(rc == 0, f"coordinator exited with status {rc} on SIGTERM (log {self.log_path})")
        return time.monotonic() - started

    def kill(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self.proc = None


# ---------------------------------------------------------------------------------------------
# The grid (protocol/tetra_grid.hpp, tiles.hpp) and .mgrid files (protocol/mgrid.hpp)


def canonical(level, r, c):
    """Fold rules: (r, 2N) = (r, 0); on rows 0 and N, (r, N+k) = (r, N-k)."""
    n = 1 << level
    if c == 2 * n:
        c = 0
    if (r == 0 or r == n) and c > n:
        c = 2 * n - c
    return r, c


def distinct_ids(level):
    """Distinct node ids: canonical nodes numbered in grid (row-major) order."""
    n = 1 << level
    ids = {}
    for r in range(n + 1):
        for c in range(2 * n + 1):
            if canonical(level, r, c) == (r, c):
                ids[(r, c)] = len(ids)
    assert len(ids) == 2 * n * n + 2
    return ids


def face_nodes(level, face):
    n = 1 << level
    cell, half = divmod(face, 2)
    r, c = divmod(cell, 2 * n)
    if half == 0:
        return [(r, c), (r, c + 1), (r + 1, c)]
    return [(r, c + 1), (r + 1, c + 1), (r + 1, c)]


def tile_of(level, depth, node):
    """Index into a partition's owners (both roots, row-major) of the tile owning a canonical node."""
    n = 1 << level
    side = n >> depth
    r, c = node
    root = 1 if c >= n else 0
    i = min(r // side, (1 << depth) - 1)
    j = min((c - root * n) // side, (1 << depth) - 1)
    return root * 4 ** depth + i * 2 ** depth + j


def planning_tile_depth(level):
    return max(level - 3, 0)  # tiles of 8 x 8 cells (protocol/partition.hpp)


MGRID_MAGIC = b"\x89MGR\r\n\x1a\n"


def mgrid_bytes(level, seam_fault=False):
    """A valid .mgrid of the level: any finite positions, seam duplicates equal to their canonical node."""
    n = 1 << level
    rows, cols = n + 1, 2 * n + 1
    values = []
    for r in range(rows):
        for c in range(cols):
            cr, cc = canonical(level, r, c)
            x, y, z = (cc + cr / 2) / n, cr * math.sqrt(3) / 2 / n, math.sin(cr + 0.1 * cc)
            values += [x, y, z]
    if seam_fault:
        values[3 * (0 * cols + 2 * n)] += 0.5  # (0, 2N) no longer equals (0, 0)
    body = MGRID_MAGIC + struct.pack("<6I", 1, level, rows, cols, 3, 0) + struct.pack(f"<{len(values)}d", *values)
    return body + struct.pack("<I", zlib.crc32(body))


def mgrid_level(data):
    check(data[:8] == MGRID_MAGIC, "mgrid magic")
    version, level, rows, cols, comps, reserved = struct.unpack("<6I", data[8:32])
    check(1 <= level <= 11, f"mgrid level {level}")
    n = 1 << level
    check((version, rows, cols, comps, reserved) == (1, n + 1, 2 * n + 1, 3, 0), "mgrid header")
    check(len(data) == 32 + 24 * rows * cols + 4, "mgrid size")
    check(struct.unpack("<I", data[-4:])[0] == zlib.crc32(data[:-4]), "mgrid CRC-32")
    return level


# ---------------------------------------------------------------------------------------------
# Frames (protocol/frame.hpp): views and the binary frame message

VIEW_DEFAULTS = {"width": 640, "height": 480, "quality": 80, "tint": False,
                 "camera": {"azimuth": 0.6, "elevation": 0.3, "distance": 3, "fov_deg": 40}}
# The smallest picture the coordinator takes: it reads no further than the JPEG's SOI marker.
JPEG_STUB = b"\xff\xd8\xff\xe0" + b"\x00" * 12 + b"\xff\xd9"


def full_view(view):
    """A view with every default filled in: what the coordinator sends back."""
    return {**VIEW_DEFAULTS, **view, "camera": {**VIEW_DEFAULTS["camera"], **view.get("camera", {})}}


def frame_message(meta, jpeg=JPEG_STUB):
    """'MFR1', u32 LE length of the metadata, the metadata (FrameMeta JSON), the JPEG."""
    text = json.dumps(meta).encode() if isinstance(meta, dict) else meta
    return b"MFR1" + struct.pack("<I", len(text)) + text + jpeg


# ---------------------------------------------------------------------------------------------
# The test


class ApiTest:
    def __init__(self, binary, source_dir, workdir, peer_binary):
        self.source_dir = source_dir
        self.workdir = workdir
        self.peer_binary = peer_binary
        self.d = Document(os.path.join(source_dir, "server", "api", "openapi.yaml"))
        with open(os.path.join(source_dir, "scenes", "sphere.json")) as f:
            self.sphere = json.load(f)
        os.makedirs(workdir, exist_ok=True)
        data_dir = os.path.join(workdir, "data")
        shutil.rmtree(data_dir, ignore_errors=True)
        self.server = Coordinator(binary, data_dir, os.path.join(workdir, "coordinator.log"))
        self.c = None
        self.next_port = 50000
        self.keep_going = False
        self.soft_failures = []

    def expect(self, condition, message):
        """A check after which the next ones still make sense: with --keep-going it is noted and the run goes on."""
        if condition:
            return
        if not self.keep_going:
            fail(message)
        print(f"FAIL {message}", flush=True)
        self.soft_failures.append(f"FAIL {message}")

    def soft(self, fn, *args, **kwargs):
        """fn's failure as expect()'s: with --keep-going the section goes on."""
        try:
            return fn(*args, **kwargs)
        except CheckFailure as e:
            self.expect(False, str(e))
            return None

    # -- helpers

    def scene(self, name="sphere", physics=None, **changes):
        scene = copy.deepcopy(self.sphere)
        scene["name"] = name
        if physics is not None:
            scene["levels"] = {"physics": physics}
            scene["geometry"]["level"] = physics
        scene.update(changes)
        return scene

    def create(self, scene=None, heartbeat=None):
        body = {"scene": scene or self.scene()}
        if heartbeat is not None:
            body["heartbeat_timeout_s"] = heartbeat
        reply = self.c.call("POST", "/api/v1/sessions", body=body, expect=201)
        return reply.json["session"], reply.json["owner_token"]

    @staticmethod
    def contains(full, part, where="scene"):
        """Every field of part is in full with the same value (full may add defaults)."""
        if isinstance(part, dict):
            check(isinstance(full, dict), f"{where}: {short(full)} is not an object")
            for k, v in part.items():
                check(k in full, f"{where}.{k} is missing")
                ApiTest.contains(full[k], v, f"{where}.{k}")
        else:
            check(full == part, f"{where} is {full!r}, was sent {part!r}")

    def join(self, sid, owner, role="actor", endpoint=None, poi=None):
        if endpoint is None:
            self.next_port += 1
            endpoint = f"127.0.0.1:{self.next_port}"
        body = {"role": role, "endpoint": endpoint}
        if poi is not None:
            body["point_of_interest"] = poi
        return self.c.call("POST", "/api/v1/sessions/{id}/peers", {"id": sid}, body=body, token=owner, expect=201).json

    def session(self, sid):
        return self.c.call("GET", "/api/v1/sessions/{id}", {"id": sid}, expect=200).json

    def partition(self, sid):
        return self.c.call("GET", "/api/v1/sessions/{id}/partition", {"id": sid}, expect=200).json

    def events(self, sid, **query):
        return self.c.call("GET", "/api/v1/sessions/{id}/events", {"id": sid}, query=query or None, expect=200).json["events"]

    def heartbeat(self, sid, peer, token, stats=None, expect=200):
        body = {} if stats is None else {"stats": stats}
        return self.c.call("POST", "/api/v1/sessions/{id}/peers/{peer}/heartbeat", {"id": sid, "peer": peer},
                           body=body, token=token, expect=expect)

    def poke_body(self, level=6, face=2080, bary=(0.1, 0.1, 0.8), force=1.0, duration=0.25):
        return {"level": level, "face": face, "barycentric": list(bary), "force_n": force, "duration_s": duration}

    def check_partition(self, p, level, actors, where):
        depth = planning_tile_depth(level)
        check(p["level"] == level, f"{where}: partition level {p['level']}, scene physics level {level}")
        check(p["tile_depth"] == depth, f"{where}: tile_depth {p['tile_depth']}, expected {depth} at level {level}")
        check(p["actors"] == sorted(actors), f"{where}: actors {p['actors']}, expected {sorted(actors)}")
        if actors:
            check(len(p["owners"]) == 2 * 4 ** depth, f"{where}: {len(p['owners'])} owners, expected {2 * 4 ** depth}")
            check(set(p["owners"]) == set(actors), f"{where}: owners use {sorted(set(p['owners']))}, actors {sorted(actors)}")
        else:
            check(p["owners"] == [], f"{where}: owners {p['owners'][:8]}... with no actor")

    def check_event_log(self, events, where):
        # Streamed-only stats events take seqs too, so the log may skip some; it never repeats or goes back.
        seqs = [e["seq"] for e in events]
        check(seqs[:1] == [1] and all(a < b for a, b in zip(seqs, seqs[1:])), f"{where}: seqs {seqs}, expected increasing from 1")
        check(all(e["type"] != "stats" for e in events), f"{where}: a stats event was logged")
        times = [e["time"] for e in events]
        check(times == sorted(times), f"{where}: event times not in order: {times}")

    async def until(self, predicate, timeout, what):
        """wait_for for coroutines: the event loop goes on meanwhile, so the websockets a test holds
        keep flushing what it sent and reading what arrives (a blocking wait there can stall them)."""
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value:
                return value
            if time.monotonic() > deadline:
                fail(f"{what}: not within {timeout} s")
            await asyncio.sleep(0.05)

    # -- sections

    def section_document(self):
        doc = self.d.doc
        check(doc.get("openapi") == "3.1.0", f"openapi is {doc.get('openapi')!r}, expected 3.1.0")
        for key in ("info", "paths", "components"):
            check(key in doc, f"the document has no {key}")
        bearer = doc["components"]["securitySchemes"]["bearer"]
        check((bearer["type"], bearer["scheme"]) == ("http", "bearer"), f"securitySchemes.bearer is {bearer}")
        for name, schema in doc["components"]["schemas"].items():
            try:
                jsonschema.Draft202012Validator.check_schema(schema)
            except jsonschema.SchemaError as e:
                fail(f"components/schemas/{name} is not a valid 2020-12 schema: {e.message}")
        refs = []

        def walk(node, where):
            if isinstance(node, dict):
                if isinstance(node.get("$ref"), str):
                    refs.append((node["$ref"], where))
                for k, v in node.items():
                    walk(v, f"{where}/{k}")
            elif isinstance(node, list):
                for i, v in enumerate(node):
                    walk(v, f"{where}/{i}")

        walk(doc, "")
        for ref, where in refs:
            check(ref.startswith("#/"), f"{where}: $ref {ref} leaves the document")
            try:
                self.d.resolver.resolve(ref)
            except jsonschema.RefResolutionError as e:
                fail(f"{where}: $ref {ref} does not resolve: {e}")
        op_ids = []
        for template, item in doc["paths"].items():
            check(template.startswith("/"), f"path {template}")
            names = set(re.findall(r"\{([a-z_]+)\}", template))
            declared = {self.d.resolve(p)["name"] for p in item.get("parameters", []) if self.d.resolve(p)["in"] == "path"}
            check(names == declared, f"{template}: path parameters {sorted(names)}, declared {sorted(declared)}")
            for method in self.d.methods(template):
                op = item[method.lower()]
                check(op.get("responses"), f"{method} {template} has no responses")
                op_ids.append(op.get("operationId"))
                guarded = "401" in op["responses"]
                check(guarded == bool(op.get("security")),
                      f"{method} {template}: {'401 without a security requirement' if guarded else 'security without a 401'}")
                for status, response in op["responses"].items():
                    check(re.fullmatch(r"[1-5][0-9][0-9]", status), f"{method} {template}: status key {status!r}")
                    response = self.d.resolve(response)
                    check("description" in response, f"{method} {template} {status}: no description")
                    if int(status) >= 400:
                        schema = response.get("content", {}).get("application/json", {}).get("schema")
                        check(schema == self.d.ref("Error"), f"{method} {template} {status}: not the Error schema")
        check(None not in op_ids and len(op_ids) == len(set(op_ids)), f"operationIds missing or repeated: {op_ids}")
        ok(f"openapi.yaml: OpenAPI 3.1.0, {len(doc['paths'])} paths, {len(op_ids)} operations, "
           f"{len(doc['components']['schemas'])} schemas valid under 2020-12, {len(refs)} $refs resolve")

        # components Scene, Level, Poke are scenes/scene.schema.json with its $defs moved.
        with open(os.path.join(self.source_dir, "scenes", "scene.schema.json")) as f:
            scene_schema = json.load(f)

        def moved(node):
            if isinstance(node, dict):
                out = {}
                for k, v in node.items():
                    if k == "$ref":
                        v = v.replace("#/$defs/level", "#/components/schemas/Level").replace("#/$defs/poke", "#/components/schemas/Poke")
                    out[k] = moved(v)
                return out
            if isinstance(node, list):
                return [moved(v) for v in node]
            return node

        def first_difference(a, b, where=""):
            if isinstance(a, dict) and isinstance(b, dict):
                for k in sorted(set(a) | set(b)):
                    if k not in a or k not in b:
                        return f"{where}/{k}: only in {'scene.schema.json' if k in a else 'openapi.yaml'}"
                    diff = first_difference(a[k], b[k], f"{where}/{k}")
                    if diff:
                        return diff
                return None
            if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
                for i, (x, y) in enumerate(zip(a, b)):
                    diff = first_difference(x, y, f"{where}/{i}")
                    if diff:
                        return diff
                return None
            same = a == b and type(a) is type(b) or (isinstance(a, (int, float)) and isinstance(b, (int, float))
                                                     and not isinstance(a, bool) and not isinstance(b, bool) and a == b)
            return None if same else f"{where}: {a!r} in scene.schema.json, {b!r} in openapi.yaml"

        ours = doc["components"]["schemas"]
        expected_scene = {k: v for k, v in moved(scene_schema).items() if k not in ("$schema", "$defs", "title", "description")}
        pairs = [("Scene", expected_scene, {k: v for k, v in ours["Scene"].items() if k != "description"}),
                 ("Level", scene_schema["$defs"]["level"], ours["Level"]),
                 ("Poke", moved(scene_schema["$defs"]["poke"]), ours["Poke"])]
        check(set(scene_schema["$defs"]) == {"level", "poke"}, f"scene.schema.json $defs {sorted(scene_schema['$defs'])}: "
              "the document copies level and poke only")
        for name, theirs, mine in pairs:
            diff = first_difference(theirs, mine)
            check(diff is None, f"components/schemas/{name} differs from scenes/scene.schema.json: {diff}")
        ok("components Scene, Level and Poke agree with scenes/scene.schema.json")
        scenes_dir = os.path.join(self.source_dir, "scenes")
        own = jsonschema.Draft202012Validator(scene_schema)
        names = sorted(n for n in os.listdir(scenes_dir) if n.endswith(".json") and n != "scene.schema.json")
        check(names, "no scenes/*.json")
        for name in names:
            with open(os.path.join(scenes_dir, name)) as f:
                scene = json.load(f)
            own.validate(scene)
            self.d.validate(scene, self.d.ref("Scene"), f"scenes/{name}")
        ok(f"every scene ({', '.join(names)}) validates against both scene.schema.json and the document's Scene")

    def section_start(self):
        port = self.server.start()
        self.c = Client(self.d, port)
        ok(f"coordinator listening on 127.0.0.1:{port} (data {self.server.data_dir})")
        # A second coordinator on the same --data would keep its own copy of the state and
        # overwrite the first's rows: it is refused, and the first is untouched.
        second = subprocess.run([self.server.binary, "--listen", "127.0.0.1:0", "--data", self.server.data_dir],
                                capture_output=True, timeout=15, stdin=subprocess.DEVNULL)
        err = second.stderr.decode(errors="replace")
        check(second.returncode == 1, f"a second coordinator on the same --data exited {second.returncode}: {err!r}")
        check(f"in use by another coordinator (pid {self.server.proc.pid})" in err and self.server.data_dir in err,
              f"a second coordinator's error does not name the directory and the first's pid: {err!r}")
        check(b"listening" not in second.stdout, f"the second coordinator listened: {second.stdout!r}")
        self.c.call("GET", "/healthz", expect=200)
        ok(f"a second coordinator on the same --data exits 1: {err.strip()}")

    def section_service(self):
        c = self.c
        health = c.call("GET", "/healthz", expect=200).json
        check(health["sessions"] == 0 and health["peers"] == 0, f"/healthz on an empty store: {health}")
        ok(f"GET /healthz 200 {health}")
        reply = c.call("GET", "/api/v1/openapi.yaml", expect=200)
        check(reply.body == self.d.raw, f"GET /api/v1/openapi.yaml: {len(reply.body)} bytes, not server/api/openapi.yaml "
              f"({len(self.d.raw)} bytes)")
        ok("GET /api/v1/openapi.yaml serves server/api/openapi.yaml byte for byte")
        self.check_metrics(health)

    def check_metrics(self, health, request_route=None):
        text = self.c.call("GET", "/metrics", expect=200).body.decode()
        samples = {}
        for line in text.splitlines():
            if not line or line.startswith("#"):
                check(not line or re.match(r"# (HELP|TYPE) [a-z_]+ ", line), f"/metrics: bad comment line {line!r}")
                continue
            m = re.fullmatch(r'([a-z_:][a-z0-9_:]*)(\{(?:[a-z_][a-z0-9_]*="(?:[^"\\]|\\.)*",?)*\})? '
                             r'([-+0-9.eE]+|NaN|[+-]Inf)( [0-9]+)?', line)
            check(m, f"/metrics: not a Prometheus sample line: {line!r}")
            labels = dict(re.findall(r'([a-z_][a-z0-9_]*)="((?:[^"\\]|\\.)*)"', m.group(2) or ""))
            samples.setdefault(m.group(1), []).append((labels, float(m.group(3))))
        for name in ("membrane_sessions", "membrane_peers", "membrane_websocket_clients", "membrane_http_requests_total",
                     "membrane_events_total", "membrane_events_dropped_total", "membrane_relayed_bytes_total",
                     "membrane_frames_relayed_total", "membrane_frames_dropped_total", "membrane_frame_views"):
            check(name in samples, f"/metrics has no {name}")
        check(samples["membrane_sessions"][0][1] == health["sessions"], f"membrane_sessions {samples['membrane_sessions']} "
              f"!= /healthz sessions {health['sessions']}")
        check(samples["membrane_peers"][0][1] == health["peers"], f"membrane_peers != /healthz peers {health['peers']}")
        if request_route:
            labels = [l for l, _ in samples["membrane_http_requests_total"]]
            route, method, status = request_route
            want = {"route": route, "method": method, "status": status}
            check(any(want.items() <= l.items() for l in labels),
                  f"/metrics: no membrane_http_requests_total{{route=\"{route}\",method=\"{method}\",status=\"{status}\"}} "
                  f"among {labels[:10]}")
        ok(f"GET /metrics: Prometheus text with the {len(samples)} documented metrics, gauges agree with /healthz")

    def section_sessions(self):
        c = self.c
        scene = self.scene("sphere")
        reply = c.call("POST", "/api/v1/sessions", body={"scene": scene}, expect=201)
        s, owner = reply.json["session"], reply.json["owner_token"]
        check(reply.header("location") == f"/api/v1/sessions/{s['id']}", f"Location {reply.header('location')!r}")
        check(s["name"] == "sphere" and s["heartbeat_timeout_s"] == 2 and s["has_geometry"] is False and s["peers"] == [],
              f"new session: {short(s)}")
        self.contains(s["scene"], scene, "session.scene")
        ok(f"POST /api/v1/sessions 201: id {s['id']}, Location, heartbeat_timeout_s default 2, the scene as sent")
        got = self.session(s["id"])
        check(got == s, f"GET session differs from the created one:\n  {short(got)}\n  {short(s)}")
        listed = c.call("GET", "/api/v1/sessions", expect=200).json["sessions"]
        mine = [x for x in listed if x["id"] == s["id"]]
        check(mine == [{"id": s["id"], "name": "sphere", "created_at": s["created_at"], "peer_count": 0, "has_geometry": False,
                        "private": False}],
              f"GET /api/v1/sessions lists {short(mine)}")
        ok("GET /api/v1/sessions/{id} equals the created session; the list has its summary")
        p = self.partition(s["id"])
        self.check_partition(p, 6, [], "partition of a session without peers")
        check(s["partition_version"] == p["version"], f"session partition_version {s['partition_version']} != {p['version']}")
        ev = self.events(s["id"])
        self.expect(ev and ev[0]["type"] == "session_created" and ev[0]["seq"] == 1,
                    f"a new session's log must start with session_created (seq 1): {short([(e['seq'], e['type']) for e in ev])}")
        ev = [e for e in ev if e["type"] == "session_created"] + [e for e in ev if e["type"] != "session_created"]
        check(ev[0]["session"] == {"id": s["id"], "name": "sphere", "created_at": s["created_at"], "peer_count": 0,
                                   "has_geometry": False, "private": False}, f"session_created: {ev[0]}")
        check(all(e["type"] in ("session_created", "partition_changed") for e in ev), f"log of a new session: {short(ev)}")
        ok("a new session has an empty partition at its physics level; its log starts with session_created")

        # Bodies the document and the server both reject.
        bad = [
            ("not JSON", b'{"scene": ', "invalid_json", None),
            ("JSON with trailing garbage", b'{"scene": {}} x', "invalid_json", None),
        ]
        for what, raw, code, field in bad:
            c.call("POST", "/api/v1/sessions", raw=raw, content_type="application/json", expect=400, code=code, field=field,
                   what=f"POST /api/v1/sessions ({what})")
        cases = [
            ("an array", [1], None),
            ("no scene", {}, "scene"),
            ("an unknown field", {"scene": scene, "colour": "red"}, "colour"),
            ("scene not an object", {"scene": "sphere"}, "scene"),
            ("an unknown scene field", {"scene": {**scene, "gravity": 9.8}}, "scene.gravity"),
            ("no scene name", {"scene": {k: v for k, v in scene.items() if k != "name"}}, "scene.name"),
            ("tension a string", {"scene": {**scene, "material": {"tension": "1"}}}, "scene.material.tension"),
            ("tension negative", {"scene": {**scene, "material": {"tension": -1}}}, "scene.material.tension"),
            ("physics level 12", {"scene": {**scene, "levels": {"physics": 12}}}, "scene.levels.physics"),
            ("heartbeat a string", {"scene": scene, "heartbeat_timeout_s": "2"}, "heartbeat_timeout_s"),
            ("heartbeat 0.05 s", {"scene": scene, "heartbeat_timeout_s": 0.05}, "heartbeat_timeout_s"),
            ("heartbeat 3601 s", {"scene": scene, "heartbeat_timeout_s": 3601}, "heartbeat_timeout_s"),
        ]
        for what, body, field in cases:
            c.call("POST", "/api/v1/sessions", body=body, expect=400, code="invalid_field", field=field, doc_rejects=True,
                   what=f"POST /api/v1/sessions ({what})")
        # What only C++ checks (the document's schema accepts these).
        poke = {"level": 6, "face": 4 * 4 ** 6, "barycentric": [0.2, 0.3, 0.5], "force_n": 1, "duration_s": 1}
        c.call("POST", "/api/v1/sessions", body={"scene": {**scene, "pokes": [poke]}}, expect=400, code="invalid_field",
               field="scene.pokes[0].face", what="POST /api/v1/sessions (a poke's face beyond its level)")
        poke = {**poke, "face": 5, "barycentric": [0.2, 0.3, 0.4]}
        c.call("POST", "/api/v1/sessions", body={"scene": {**scene, "pokes": [poke]}}, expect=400, code="invalid_field",
               field="scene.pokes[0].barycentric", what="POST /api/v1/sessions (barycentric weights summing to 0.9)")
        c.call("POST", "/api/v1/sessions", raw=json.dumps({"scene": scene}).encode(), content_type="text/plain", expect=415,
               code="unsupported_media_type", what="POST /api/v1/sessions (JSON sent as text/plain)")
        c.call("POST", "/api/v1/sessions", raw=b"", content_type="application/json", expect=400, code="invalid_json",
               what="POST /api/v1/sessions (no body)")
        ok(f"POST /api/v1/sessions: {len(bad) + 1} bad JSON bodies 400 invalid_json, {len(cases) + 2} bad fields 400 "
           "invalid_field naming the field, text/plain 415")
        for bound in (0.1, 3600):
            edge = self.c.call("POST", "/api/v1/sessions", body={"scene": scene, "heartbeat_timeout_s": bound}, expect=201).json
            check(edge["session"]["heartbeat_timeout_s"] == bound, f"heartbeat_timeout_s {bound} became {edge['session']}")
            self.delete_session(edge["session"]["id"], edge["owner_token"])
        ok("heartbeat_timeout_s 0.1 and 3600 (the bounds) are accepted")

        # The 1 MiB limit: a body of exactly 1 MiB passes, one byte more is 413.
        text = json.dumps({"scene": scene})
        exact = (text[:-1] + " " * (JSON_LIMIT - len(text)) + "}").encode()
        check(len(exact) == JSON_LIMIT, "padding")
        reply = c.call("POST", "/api/v1/sessions", raw=exact, content_type="application/json", expect=201,
                       what="POST /api/v1/sessions (a body of exactly 1 MiB)")
        self.delete_session(reply.json["session"]["id"], reply.json["owner_token"])
        c.call("POST", "/api/v1/sessions", raw=exact[:-1] + b" }", content_type="application/json", expect=413,
               code="payload_too_large", what="POST /api/v1/sessions (1 MiB + 1 byte)")
        ok("a JSON body of exactly 1 MiB is accepted, 1 MiB + 1 byte is 413 payload_too_large")
        self.delete_session(s["id"], owner)
        # The session the following sections share: peers there stay silent for minutes.
        return self.create(self.scene("sphere"), heartbeat=3600)

    def delete_session(self, sid, owner):
        self.c.call("DELETE", "/api/v1/sessions/{id}", {"id": sid}, token=owner, expect=204)

    def section_not_found(self, sid, owner):
        c = self.c
        nobody = "0123456789abcdef" if sid != "0123456789abcdef" else "fedcba9876543210"
        token = random_token()
        routes = [
            ("GET", "/api/v1/sessions/{id}", {}),
            ("DELETE", "/api/v1/sessions/{id}", {}),
            ("GET", "/api/v1/sessions/{id}/geometry", {}),
            ("PUT", "/api/v1/sessions/{id}/geometry", {"raw": mgrid_bytes(1), "content_type": "application/octet-stream"}),
            ("POST", "/api/v1/sessions/{id}/peers", {"body": {"role": "viewer", "endpoint": "127.0.0.1:1"}}),
            ("GET", "/api/v1/sessions/{id}/partition", {}),
            ("POST", "/api/v1/sessions/{id}/partition", {"body": {"peer_id": 1, "point_of_interest": {"level": 6, "face": 1}}}),
            ("POST", "/api/v1/sessions/{id}/pokes", {"body": self.poke_body()}),
            ("GET", "/api/v1/sessions/{id}/events", {}),
            ("DELETE", "/api/v1/sessions/{id}/peers/{peer}", {}),
            ("POST", "/api/v1/sessions/{id}/peers/{peer}/heartbeat", {"body": {}}),
        ]
        count = 0
        for bad_id in (nobody, "NOT-A-SESSION", sid.upper() if sid.upper() != sid else "ABCDEF0123456789"):
            for method, template, kw in routes:
                c.call(method, template, {"id": bad_id, "peer": 1}, token=token, expect=404, code="not_found", **kw)
                count += 1
        for bad_peer in (999, 0, "abc", -1):
            for method, template, kw in routes[-2:]:
                c.call(method, template, {"id": sid, "peer": bad_peer}, token=token, expect=404, code="not_found", **kw)
                count += 1
        ok(f"{count} requests naming a session or peer that does not exist: 404 not_found")

        lacking = ["/api/v2/sessions", "/api/v1", "/api/v1/sessionz", "/api/v1/sessions/x/y/z/w/v", "/api",
                   f"/api/v1/sessions/{sid}/nope", f"/api/v1/sessions/{sid}/peers/1/nope", f"/api/v1/sessions/{sid}/geometry/x",
                   f"/api/v1/sessions/{sid}/peers/1/heartbeat/x", f"/api/v1/sessions/{sid}/events/1", "/api/v1/healthz",
                   "/api/v1/openapi.json", "/api/v2/openapi.yaml"]
        for path in lacking:
            for method in ("GET", "POST"):
                c.call(method, None, path=path, token=owner, **({"body": {}} if method == "POST" else {}))
        ok(f"{len(lacking)} paths under /api the document lacks: 404 not_found for GET and POST")
        for path in ("/api/v1/sessions/%zz", "/api/v1/sessions/%00", f"/api/v1/sessions/{sid}/../{sid}", "/api/v1//sessions"):
            c.call("GET", None, path=path, expect=400, code="invalid_target", what=f"GET {path} (a malformed target)")
        ok("malformed targets (bad escapes, NUL, '..', '//'): 400 invalid_target")

    def section_methods(self, sid, peer_id):
        c = self.c
        count = 0
        failures = []
        for template in self.d.doc["paths"]:
            for method in METHODS:
                if method in self.d.methods(template):
                    continue
                try:
                    c.call(method, template, {"id": sid, "peer": peer_id}, **({"body": {}} if method in ("POST", "PUT", "PATCH") else {}))
                except CheckFailure as e:
                    failures.append(str(e))
                count += 1
        check(not failures, f"{len(failures)} of {count} undocumented method and path pairs are not 405 as they should be:\n  "
              + "\n  ".join(failures))
        ok(f"{count} method and path pairs the document does not list: 405 method_not_allowed with Allow = the documented methods")

    def section_header_limit(self, sid, peer_id):
        c = self.c
        json_routes = [(t, m) for t, item in self.d.doc["paths"].items() for m in self.d.methods(t)
                       if "application/json" in item[m.lower()].get("requestBody", {}).get("content", {})]
        too_big = b'{"pad": "' + b"x" * JSON_LIMIT + b'"}'
        for template, method in json_routes:
            c.call(method, template, {"id": sid, "peer": peer_id}, raw=too_big, content_type="application/json",
                   token=random_token(), expect=413, code="payload_too_large", what=f"{method} {template} (a JSON body over 1 MiB)")
        ok(f"JSON bodies over 1 MiB: 413 payload_too_large on all {len(json_routes)} routes that take one")
        padding = [("X-Padding", "p" * (HEADER_LIMIT + 100))]
        count = 0
        failures = []
        for template in self.d.doc["paths"]:
            for method in sorted(self.d.methods(template)):
                try:
                    c.call(method, template, {"id": sid, "peer": peer_id}, headers=padding, expect=413,
                           code="payload_too_large", **({"body": {}} if method in ("POST", "PUT") else {}))
                except CheckFailure as e:
                    failures.append(str(e))
                count += 1
        check(not failures, f"headers over 8 KiB: {len(failures)} of {count} operations do not answer 413:\n  " + "\n  ".join(failures))
        c.call("GET", "/healthz", headers=[("X-Padding", "p" * (HEADER_LIMIT - 512))], expect=200,
               what="GET /healthz with 7.5 KiB of headers")
        ok(f"headers over 8 KiB: 413 payload_too_large on all {count} operations; 7.5 KiB of headers pass")

    def section_geometry(self, sid, owner):
        c = self.c
        t = "/api/v1/sessions/{id}/geometry"
        ids = {"id": sid}
        c.call("GET", t, ids, expect=404, code="not_found", what="GET geometry before any upload")
        good = mgrid_bytes(6)
        octet = "application/octet-stream"
        c.call("PUT", t, ids, raw=good, content_type=octet, expect=401, code="unauthorized")
        c.call("PUT", t, ids, raw=good, content_type=octet, token=random_token(), expect=403, code="forbidden")
        c.call("PUT", t, ids, raw=good, content_type=octet, authorization=f"Basic {owner}", expect=401, code="unauthorized",
               what="PUT geometry with a Basic authorization")
        for ctype in ("application/json", "text/plain", None):
            c.call("PUT", t, ids, raw=good, content_type=ctype, token=owner, expect=415, code="unsupported_media_type",
                   what=f"PUT geometry as {ctype or 'no content type'}")
        ok("PUT geometry: 401 without a token, 403 with a wrong one, 415 unless application/octet-stream")
        crc_broken = good[:-4] + struct.pack("<I", struct.unpack("<I", good[-4:])[0] ^ 1)
        value_broken = bytearray(good)
        value_broken[40] ^= 0xFF
        bad = [
            ("empty", b""),
            ("random bytes", secrets.token_bytes(5000)),
            ("bad magic", b"\x89MGR\n\x1a\n\n" + good[8:]),
            ("truncated", good[:-100]),
            ("a trailing byte", good + b"\0"),
            ("a wrong CRC-32", crc_broken),
            ("a changed value, old CRC", bytes(value_broken)),
            ("a seam duplicate off its node", mgrid_bytes(6, seam_fault=True)),
            ("level 5 for a level-6 scene", mgrid_bytes(5)),
            ("level 7 for a level-6 scene", mgrid_bytes(7)),
        ]
        for what, raw in bad:
            reply = c.call("PUT", t, ids, raw=raw, content_type=octet, token=owner, expect=400, code="invalid_field", field="body",
                           what=f"PUT geometry ({what})")
        check("level" in reply.json["error"]["message"], f"wrong level: message {reply.json['error']['message']!r}")
        check(self.session(sid)["has_geometry"] is False, "has_geometry after rejected uploads")
        ok(f"PUT geometry: {len(bad)} bad .mgrid bodies (bytes, CRC, seams, wrong level) 400 invalid_field, field body")

        c.call("PUT", t, ids, raw=good, content_type=octet, token=owner, expect=204)
        reply = c.call("GET", t, ids, expect=200)
        check(reply.body == good, f"GET geometry: {len(reply.body)} bytes, not the {len(good)} uploaded")
        check(self.session(sid)["has_geometry"] is True, "has_geometry after the upload")
        ev = self.events(sid)
        check(ev[-1]["type"] == "geometry_uploaded" and ev[-1]["level"] == 6, f"last event {ev[-1]}")
        ok(f"PUT geometry 204, GET geometry returns the {len(good)} bytes unchanged, has_geometry, geometry_uploaded level 6")
        c.call("PUT", t, ids, raw=b"\0" * (GEOMETRY_LIMIT + 1), content_type=octet, token=owner, expect=413,
               code="payload_too_large", what="PUT geometry (64 MiB + 1 byte)")
        check(c.call("GET", t, ids, expect=200).body == good, "a refused upload changed the geometry")
        ok("PUT geometry over 64 MiB: 413 payload_too_large, the stored geometry unchanged")
        big_scene = self.scene("level-8", physics=8)
        s8, owner8 = self.create(big_scene)
        big = mgrid_bytes(8)
        c.call("PUT", t, {"id": s8["id"]}, raw=big, content_type=octet, token=owner8, expect=204,
               what=f"PUT geometry (level 8, {len(big)} bytes: over the JSON limit)")
        check(c.call("GET", t, {"id": s8["id"]}, expect=200).body == big, "level-8 geometry read back")
        self.delete_session(s8["id"], owner8)
        ok(f"a level-8 geometry ({len(big) / MIB:.1f} MiB, over the 1 MiB JSON limit) uploads and reads back")
        if self.peer_binary:
            path = os.path.join(self.workdir, "sphere-l6.mgrid")
            command = [self.peer_binary, "sphere", "--level", "6", "--to", "6", "-o", path]
            run = subprocess.run(command, capture_output=True, text=True, timeout=120)
            check(run.returncode == 0, f"{' '.join(command)}: {run.returncode} {run.stderr}")
            with open(path, "rb") as f:
                sphere = f.read()
            check(mgrid_level(sphere) == 6, f"membrane-peer's .mgrid is of level {mgrid_level(sphere)}, not 6")
            c.call("PUT", t, ids, raw=sphere, content_type=octet, token=owner, expect=204, what="PUT geometry (membrane-peer's sphere)")
            check(c.call("GET", t, ids, expect=200).body == sphere, "GET geometry after replacing it")
            ok("membrane-peer sphere's .mgrid replaces the geometry and reads back byte for byte")
            return sphere
        return good

    def section_peers(self, sid, owner):
        c = self.c
        t = "/api/v1/sessions/{id}/peers"
        ids = {"id": sid}
        before = self.partition(sid)
        reply = c.call("POST", t, ids, body={"role": "actor", "endpoint": "127.0.0.1:40001",
                                             "point_of_interest": {"level": 6, "face": 100}}, token=owner, expect=201)
        a = reply.json
        pa = a["peer"]
        check(reply.header("location") == f"/api/v1/sessions/{sid}/peers/{pa['id']}", f"join's Location {reply.header('location')}")
        check(pa["role"] == "actor" and pa["endpoint"] == "127.0.0.1:40001" and pa["connected"] is False and pa["stats"] is None
              and pa["point_of_interest"] == {"level": 6, "face": 100}, f"joined actor: {pa}")
        check(a["peers"] == [], f"first peer's others: {a['peers']}")
        self.check_partition(a["partition"], 6, [pa["id"]], "after the first actor")
        check(a["partition"]["version"] > before["version"], f"version {a['partition']['version']} after {before['version']}")
        check(a["partition"] == self.partition(sid), "join's partition != GET partition")
        v = self.join(sid, owner, "viewer", "[::1]:40002")
        pv = v["peer"]
        check(pv["role"] == "viewer" and pv["point_of_interest"] is None and pv["id"] > pa["id"], f"joined viewer {pv}")
        check([p["id"] for p in v["peers"]] == [pa["id"]], f"viewer's others: {v['peers']}")
        check(v["partition"]["version"] == a["partition"]["version"], "a viewer's join re-planned the partition")
        b = self.join(sid, owner, "actor", "127.0.0.1:40003")
        pb = b["peer"]
        check(pb["id"] > pv["id"], f"peer ids {pa['id']}, {pv['id']}, {pb['id']} not increasing")
        check(sorted(p["id"] for p in b["peers"]) == [pa["id"], pv["id"]], f"third peer's others: {b['peers']}")
        self.check_partition(b["partition"], 6, [pa["id"], pb["id"]], "after the second actor")
        check(b["partition"]["version"] > a["partition"]["version"], "second actor: version did not increase")
        check(a["session_key"] == v["session_key"] == b["session_key"], "peers of one session got different session keys")
        check(len({a["peer_token"], v["peer_token"], b["peer_token"], owner}) == 4, "tokens repeat")
        s = self.session(sid)
        check([p["id"] for p in s["peers"]] == [pa["id"], pv["id"], pb["id"]], f"session peers {short(s['peers'])}")
        check(s["partition_version"] == b["partition"]["version"], "session partition_version")
        summary = [x for x in c.call("GET", "/api/v1/sessions", expect=200).json["sessions"] if x["id"] == sid][0]
        check(summary["peer_count"] == 3, f"peer_count {summary['peer_count']}")
        ok(f"joined actor {pa['id']}, viewer {pv['id']}, actor {pb['id']}: partitions re-planned for actors only, one "
           f"session key, {len(b['partition']['owners'])} tiles split between the actors")

        base = {"role": "actor", "endpoint": "127.0.0.1:40009"}
        c.call("POST", t, ids, body=base, expect=401, code="unauthorized")
        c.call("POST", t, ids, body=base, token=random_token(), expect=403, code="forbidden")
        c.call("POST", t, ids, body=base, token=a["peer_token"], expect=403, code="forbidden", what="POST peers with a peer's token")
        cases = [
            ("role admin", {**base, "role": "admin"}, "role"),
            ("no role", {"endpoint": "127.0.0.1:1"}, "role"),
            ("no endpoint", {"role": "actor"}, "endpoint"),
            ("endpoint without port", {**base, "endpoint": "127.0.0.1"}, "endpoint"),
            ("endpoint a name", {**base, "endpoint": "peer.example:4000"}, "endpoint"),
            ("endpoint a number", {**base, "endpoint": 40000}, "endpoint"),
            ("an unknown field", {**base, "nickname": "x"}, "nickname"),
            ("interest level 12", {**base, "point_of_interest": {"level": 12, "face": 0}}, "point_of_interest.level"),
            ("interest without face", {**base, "point_of_interest": {"level": 6}}, "point_of_interest.face"),
        ]
        for what, body, field in cases:
            c.call("POST", t, ids, body=body, token=owner, expect=400, code="invalid_field", field=field, doc_rejects=True,
                   what=f"POST peers ({what})")
        c.call("POST", t, ids, body={**base, "endpoint": "127.0.0.1:70000"}, token=owner, expect=400, code="invalid_field",
               field="endpoint", what="POST peers (port 70000)")
        c.call("POST", t, ids, body={**base, "point_of_interest": {"level": 6, "face": 4 * 4 ** 6}}, token=owner, expect=400,
               code="invalid_field", field="point_of_interest.face", what="POST peers (interest face beyond level 6)")
        c.call("POST", t, ids, body={"role": "viewer", "endpoint": "127.0.0.1:1", "point_of_interest": {"level": 6, "face": 1}},
               token=owner, expect=400, code="invalid_field", field="point_of_interest", what="POST peers (a viewer's interest)")
        c.call("POST", t, ids, raw=b"{role: actor}", content_type="application/json", token=owner, expect=400, code="invalid_json",
               what="POST peers (not JSON)")
        c.call("POST", t, ids, raw=json.dumps(base).encode(), content_type="text/plain", token=owner, expect=415,
               code="unsupported_media_type", what="POST peers (as text/plain)")
        c.call("POST", t, ids, body={"role": "viewer", "endpoint": "127.0.0.1:40003"}, token=owner, expect=409, code="conflict",
               field="endpoint", what="POST peers (another peer's endpoint)")
        ok(f"POST peers: 401, 403 (wrong token, a peer's token), {len(cases) + 3} bad fields 400 naming them, bad JSON 400, "
           "text/plain 415, a taken endpoint 409")
        return a, v, b

    def section_heartbeat(self, sid, owner, a, v, b):
        c = self.c
        t = "/api/v1/sessions/{id}/peers/{peer}/heartbeat"
        ida = {"id": sid, "peer": a["peer"]["id"]}
        seen_before = self.session(sid)["peers"][0]["last_seen_at"]
        time.sleep(0.01)
        reply = self.heartbeat(sid, a["peer"]["id"], a["peer_token"]).json
        check(reply == {"partition_version": self.partition(sid)["version"], "heartbeat_timeout_s": 3600}, f"heartbeat: {reply}")
        stats = {"fps": 60, "step_ms": 1.25, "tiles": 64}
        self.heartbeat(sid, a["peer"]["id"], a["peer_token"], stats)
        peer = self.session(sid)["peers"][0]
        check(peer["stats"] == stats, f"stats after a heartbeat: {peer['stats']}")
        check(peer["last_seen_at"] > seen_before, f"last_seen_at {peer['last_seen_at']} not after {seen_before}")
        check(self.heartbeat(sid, v["peer"]["id"], v["peer_token"]).json["partition_version"] == reply["partition_version"],
              "a viewer's heartbeat")
        ok("heartbeat 200 with the partition version and timeout; stats and last_seen_at kept on the peer")
        c.call("POST", t, ida, body={}, expect=401, code="unauthorized")
        c.call("POST", t, ida, body={}, token=random_token(), expect=403, code="forbidden")
        c.call("POST", t, ida, body={}, token=b["peer_token"], expect=403, code="forbidden", what="heartbeat with another peer's token")
        c.call("POST", t, ida, body={}, token=owner, expect=403, code="forbidden", what="heartbeat with the owner's token")
        cases = [
            ("33 stats", {"stats": {f"s{i}": i for i in range(33)}}, "stats"),
            ("a stat not a number", {"stats": {"fps": "60"}}, "stats.fps"),
            ("stats an array", {"stats": [1, 2]}, "stats"),
            ("an unknown field", {"stats": {}, "cpu": 1}, "cpu"),
        ]
        for what, body, field in cases:
            c.call("POST", t, ida, body=body, token=a["peer_token"], expect=400, code="invalid_field", field=field, doc_rejects=True,
                   what=f"heartbeat ({what})")
        c.call("POST", t, ida, body={"stats": {f"s{i}": i for i in range(32)}}, token=a["peer_token"], expect=200,
               what="heartbeat (32 stats)")
        c.call("POST", t, ida, raw=b"{", content_type="application/json", token=a["peer_token"], expect=400, code="invalid_json")
        c.call("POST", t, ida, raw=b"{}", content_type="text/plain", token=a["peer_token"], expect=415, code="unsupported_media_type",
               what="heartbeat (as text/plain)")
        ok("heartbeat: 401, 403 (wrong, another peer's, the owner's token), 400 for bad stats, 415, 32 stats pass")

    def section_partition(self, sid, owner, a, v, b):
        c = self.c
        t = "/api/v1/sessions/{id}/partition"
        ids = {"id": sid}
        ida, idb, idv = a["peer"]["id"], b["peer"]["id"], v["peer"]["id"]
        before = self.partition(sid)
        p1 = c.call("POST", t, ids, body={"peer_id": ida, "point_of_interest": {"level": 6, "face": 9000}}, token=a["peer_token"],
                    expect=200).json
        check(p1["version"] > before["version"], "moving an interest did not raise the version")
        self.check_partition(p1, 6, [ida, idb], "after moving an interest")
        check(self.partition(sid) == p1, "GET partition != the POSTed plan")
        check(self.session(sid)["peers"][0]["point_of_interest"] == {"level": 6, "face": 9000}, "point_of_interest not updated")
        p2 = c.call("POST", t, ids, body={"peer_id": idb, "point_of_interest": {"level": 4, "face": 3}}, token=owner, expect=200).json
        check(p2["version"] > p1["version"], "owner's move did not raise the version")
        ev = self.events(sid)
        check(ev[-1]["type"] == "partition_changed" and ev[-1]["partition"]["version"] == p2["version"], f"last event {ev[-1]}")
        check(ev[-1]["partition"] == {k: x for k, x in p2.items() if k != "owners"}, "partition_changed differs from the plan")
        ok("POST partition 200 by the actor and by the owner: new versions, point_of_interest kept, partition_changed logged")
        poi = {"level": 6, "face": 1}
        c.call("POST", t, ids, body={"peer_id": ida, "point_of_interest": poi}, expect=401, code="unauthorized")
        c.call("POST", t, ids, body={"peer_id": ida, "point_of_interest": poi}, token=b["peer_token"], expect=403, code="forbidden",
               what="POST partition for another actor")
        c.call("POST", t, ids, body={"peer_id": ida, "point_of_interest": poi}, token=v["peer_token"], expect=403, code="forbidden",
               what="POST partition by a viewer for an actor")
        c.call("POST", t, ids, body={"peer_id": idv, "point_of_interest": poi}, token=owner, expect=409, code="conflict",
               what="POST partition for a viewer")
        c.call("POST", t, ids, body={"peer_id": 999, "point_of_interest": poi}, token=owner, expect=404, code="not_found",
               what="POST partition for a peer that does not exist")
        cases = [
            ("no interest", {"peer_id": ida}, "point_of_interest"),
            ("no peer_id", {"point_of_interest": poi}, "peer_id"),
            ("peer_id a string", {"peer_id": str(ida), "point_of_interest": poi}, "peer_id"),
            ("an unknown field", {"peer_id": ida, "point_of_interest": poi, "x": 1}, "x"),
            ("a negative face", {"peer_id": ida, "point_of_interest": {"level": 6, "face": -1}}, "point_of_interest.face"),
        ]
        for what, body, field in cases:
            c.call("POST", t, ids, body=body, token=owner, expect=400, code="invalid_field", field=field, doc_rejects=True,
                   what=f"POST partition ({what})")
        c.call("POST", t, ids, raw=b"[", content_type="application/json", token=owner, expect=400, code="invalid_json")
        c.call("POST", t, ids, raw=json.dumps({"peer_id": ida, "point_of_interest": poi}).encode(), content_type="text/plain",
               token=owner, expect=415, code="unsupported_media_type", what="POST partition (as text/plain)")
        check(self.partition(sid) == p2, "a rejected POST changed the partition")
        ok("POST partition: 401, 403 (another actor's or a viewer's token), 409 for a viewer, 404 for no such peer, 400s")

    def section_pokes(self, sid, owner, a, v, b):
        c = self.c
        t = "/api/v1/sessions/{id}/pokes"
        ids = {"id": sid}
        p = self.partition(sid)
        distinct = distinct_ids(6)
        routed = set()
        for face, token in ((2080, owner), (10300, v["peer_token"]), (77, a["peer_token"]), (16383, b["peer_token"])):
            body = self.poke_body(face=face, bary=(0.1, 0.1, 0.8))
            r = c.call("POST", t, ids, body=body, token=token, expect=202).json
            nearest = canonical(6, *face_nodes(6, face)[2])
            check(r["node"] == distinct[nearest], f"poke on face {face}: node {r['node']}, expected {distinct[nearest]} "
                  f"(distinct id of {nearest}, weight 0.8)")
            first = 2 * (4 ** p["tile_depth"] - 1) // 3  # codes of shallower tiles come first (tiles.hpp)
            index = tile_of(6, p["tile_depth"], nearest)
            check(r["tile"] == first + index, f"poke on face {face}: tile {r['tile']}, expected code {first + index}")
            check(p["owners"][index] == r["routed_to"], f"poke routed to {r['routed_to']}, tile {r['tile']} is "
                  f"owned by {p['owners'][index]}")
            check(r["delivered"] is False, "delivered without a control socket")
            check(r["delivered_to"] == [], f"delivered to {r['delivered_to']} without control sockets")
            ev = self.events(sid)[-1]
            check(ev["type"] == "poke" and ev["routed_to"] == r["routed_to"] and ev["delivered_to"] == [], f"last event {ev}")
            for k, value in body.items():
                check(ev["poke"][k] == value, f"poke event's {k} {ev['poke'][k]} != {value}")
            routed.add(r["routed_to"])
        ok(f"POST pokes 202 with the owner's, a viewer's and actors' tokens: node and tile as the grid says, routed to "
           f"the tile's owner (actors {sorted(routed)}), logged as poke events")
        c.call("POST", t, ids, body=self.poke_body(level=4, face=3, bary=(1, 0, 0)), token=owner, expect=202,
               what="POST pokes (on the level-4 grid)")
        good = self.poke_body()
        c.call("POST", t, ids, body=good, expect=401, code="unauthorized")
        c.call("POST", t, ids, body=good, token=random_token(), expect=403, code="forbidden")
        cases = [
            ("no duration", {k: x for k, x in good.items() if k != "duration_s"}, "duration_s"),
            ("two weights", {**good, "barycentric": [0.5, 0.5]}, "barycentric"),
            ("a negative weight", {**good, "barycentric": [-0.5, 0.5, 1.0]}, "barycentric[0]"),
            ("force a string", {**good, "force_n": "1"}, "force_n"),
            ("an unknown field", {**good, "torque": 1}, "torque"),
            ("level 0", {**good, "level": 0}, "level"),
            ("zero duration", {**good, "duration_s": 0}, "duration_s"),
        ]
        for what, body, field in cases:
            c.call("POST", t, ids, body=body, token=owner, expect=400, code="invalid_field", field=field, doc_rejects=True,
                   what=f"POST pokes ({what})")
        c.call("POST", t, ids, body={**good, "face": 4 * 4 ** 6}, token=owner, expect=400, code="invalid_field", field="face",
               what="POST pokes (a face beyond its level)")
        c.call("POST", t, ids, body={**good, "barycentric": [0.3, 0.3, 0.3]}, token=owner, expect=400, code="invalid_field",
               field="barycentric", what="POST pokes (weights summing to 0.9)")
        c.call("POST", t, ids, raw=b"poke!", content_type="application/json", token=owner, expect=400, code="invalid_json")
        c.call("POST", t, ids, raw=json.dumps(good).encode(), content_type="text/plain", token=owner, expect=415,
               code="unsupported_media_type", what="POST pokes (as text/plain)")
        s2, owner2 = self.create(self.scene("no-actor"))
        c.call("POST", t, {"id": s2["id"]}, body=good, token=owner2, expect=409, code="conflict",
               what="POST pokes in a session without peers")
        v2 = self.join(s2["id"], owner2, "viewer")
        c.call("POST", t, {"id": s2["id"]}, body=good, token=v2["peer_token"], expect=409, code="conflict",
               what="POST pokes in a session with a viewer only")
        c.call("POST", t, ids, body=good, token=owner2, expect=403, code="forbidden", what="POST pokes with another session's owner token")
        self.delete_session(s2["id"], owner2)
        ok("POST pokes: 401, 403 (also another session's owner), 400 naming the field, 409 without an actor")

    def section_events(self, sid):
        c = self.c
        ev = self.events(sid)
        self.check_event_log(ev, "GET events")
        types = [e["type"] for e in ev]
        for needed in ("session_created", "geometry_uploaded", "peer_joined", "partition_changed", "poke"):
            check(needed in types, f"the log has no {needed}: {types}")
        third = ev[2]["seq"]
        check(self.events(sid, after=ev[1]["seq"]) == ev[2:], "GET events?after=(second seq) is not the log from the third")
        check(self.events(sid, limit=2) == ev[:2], "GET events?limit=2 is not the first two")
        check(self.events(sid, after=third, limit=1) == ev[3:4], "GET events?after=(third seq)&limit=1 is not the fourth")
        check(self.events(sid, after=ev[-1]["seq"]) == [], "GET events after the last seq is not empty")
        check(self.events(sid, after=10 ** 9) == [], "GET events far after the last seq is not empty")
        t = "/api/v1/sessions/{id}/events"
        for query, field in (({"after": "x"}, "after"), ({"after": -1}, "after"), ({"limit": 0}, "limit"),
                             ({"limit": "many"}, "limit"), ({"limit": 10001}, "limit")):
            c.call("GET", t, {"id": sid}, query=query, expect=400, code="invalid_field", field=field)
        ok(f"GET events: {len(ev)} events, seqs increasing from 1, after and limit select, bad after/limit 400")
        return ev

    def section_leave(self, sid, owner, a, v, b):
        c = self.c
        t = "/api/v1/sessions/{id}/peers/{peer}"
        ida, idv, idb = a["peer"]["id"], v["peer"]["id"], b["peer"]["id"]
        c.call("DELETE", t, {"id": sid, "peer": idb}, expect=401, code="unauthorized")
        c.call("DELETE", t, {"id": sid, "peer": idb}, token=random_token(), expect=403, code="forbidden")
        c.call("DELETE", t, {"id": sid, "peer": idb}, token=a["peer_token"], expect=403, code="forbidden",
               what="DELETE a peer with another peer's token")
        version = self.partition(sid)["version"]
        c.call("DELETE", t, {"id": sid, "peer": idb}, token=b["peer_token"], expect=204, what="DELETE a peer with its own token")
        ev = self.events(sid)
        check([e["type"] for e in ev[-2:]] == ["peer_left", "partition_changed"], f"events after an actor left: {ev[-2:]}")
        check(ev[-2]["peer_id"] == idb and ev[-2]["reason"] == "left", f"peer_left {ev[-2]}")
        p = self.partition(sid)
        check(p["version"] > version, "an actor left without a new plan")
        self.check_partition(p, 6, [ida], "after an actor left")
        c.call("DELETE", t, {"id": sid, "peer": idb}, token=owner, expect=404, code="not_found", what="DELETE a peer twice")
        c.call("POST", "/api/v1/sessions/{id}/peers/{peer}/heartbeat", {"id": sid, "peer": idb}, body={}, token=b["peer_token"],
               expect=404, code="not_found", what="heartbeat of a peer that left")
        c.call("DELETE", t, {"id": sid, "peer": idv}, token=owner, expect=204, what="DELETE a viewer with the owner's token")
        ev2 = self.events(sid)
        check(len(ev2) == len(ev) + 1 and ev2[-1]["type"] == "peer_left", f"a viewer left: {ev2[len(ev):]}")
        check(self.partition(sid)["version"] == p["version"], "a viewer left and the partition was re-planned")
        check([x["id"] for x in self.session(sid)["peers"]] == [ida], "peers after two left")
        ok("DELETE peer: 401, 403 (wrong, another peer's token), 204 by itself and by the owner, 404 twice; "
           "peer_left reason left; re-planned for the actor only")

    def section_peer_limit(self):
        c = self.c
        # 64 joins in a row take seconds on a loaded machine: a 2 s heartbeat timeout would drop the first.
        s, owner = self.create(self.scene("crowd", physics=3), heartbeat=3600)
        for i in range(MAX_PEERS):
            self.join(s["id"], owner, "viewer", f"127.0.0.1:{41000 + i}")
        c.call("POST", "/api/v1/sessions/{id}/peers", {"id": s["id"]}, body={"role": "viewer", "endpoint": "127.0.0.1:42000"},
               token=owner, expect=409, code="limit_reached", what="POST peers (the 65th)")
        check(len(self.session(s["id"])["peers"]) == MAX_PEERS, "peer count after the refused 65th")
        self.delete_session(s["id"], owner)
        ok(f"{MAX_PEERS} peers join, the 65th is 409 limit_reached")

    def section_private(self):
        """A session created with "private": true: every read of it (its state, geometry, partition,
        log, both observer streams) needs its viewer token, the owner's or a peer's."""
        c = self.c
        body = {"scene": self.scene("private", physics=4), "private": True}
        reply = c.call("POST", "/api/v1/sessions", body=body, expect=201)
        s, owner, viewer = reply.json["session"], reply.json["owner_token"], reply.json.get("viewer_token")
        check(isinstance(viewer, str) and len(viewer) == 64, f"a private session's response has a viewer_token: {short(reply.body)}")
        check(s["private"] is True, "the private session says so")
        ids = {"id": s["id"]}
        peer = self.join(s["id"], owner, "viewer")
        c.call("PUT", "/api/v1/sessions/{id}/geometry", ids, raw=mgrid_bytes(4), content_type="application/octet-stream",
               token=owner, expect=204)
        reads = ["/api/v1/sessions/{id}", "/api/v1/sessions/{id}/geometry", "/api/v1/sessions/{id}/partition",
                 "/api/v1/sessions/{id}/events"]
        for t in reads:
            c.call("GET", t, ids, expect=401, code="unauthorized", what=f"GET {t} of a private session without a token")
            c.call("GET", t, ids, token=random_token(), expect=403, code="forbidden", what=f"GET {t} of a private session, another token")
            for name, token in (("viewer", viewer), ("owner", owner), ("peer", peer["peer_token"])):
                c.call("GET", t, ids, token=token, expect=200, what=f"GET {t} of a private session with the {name}'s token")
        for t in ("/api/v1/sessions/{id}/events", "/api/v1/sessions/{id}/frames"):
            c.upgrade_request(t, ids, expect=401, code="unauthorized")
            c.upgrade_request(t, ids, token=random_token(), expect=403, code="forbidden")

        async def streams():
            for t in ("/api/v1/sessions/{id}/events", "/api/v1/sessions/{id}/frames"):
                async with websockets.connect(c.websocket_uri(t, ids, {"token": viewer}), open_timeout=5, close_timeout=2) as ws:
                    hello = json.loads(await asyncio.wait_for(ws.recv(), 5))
                    check(hello["type"] == "hello", f"{t} with the viewer token: {hello}")
                c.upgraded(t)
        asyncio.run(streams())
        c.call("DELETE", "/api/v1/sessions/{id}", ids, token=viewer, expect=403, code="forbidden",
               what="DELETE a private session with its viewer token")
        listed = [x for x in c.call("GET", "/api/v1/sessions", expect=200).json["sessions"] if x["id"] == s["id"]]
        check(len(listed) == 1 and listed[0]["private"] is True and listed[0]["name"] is None,
              f"the private session is listed as private, without its name: {listed}")
        c.call("POST", "/api/v1/sessions", body=dict(body, private="yes"), expect=400, code="invalid_field", field="private",
               doc_rejects=True)
        self.delete_session(s["id"], owner)
        ok("a private session: its state, geometry, partition, log and both streams take its viewer token, the owner's or "
           "a peer's (401 without one, 403 with another); the viewer token reads, never writes")

    def section_delete(self):
        c = self.c
        t = "/api/v1/sessions/{id}"
        s, owner = self.create(self.scene("doomed"))
        other_session, other_owner = self.create(self.scene("other"))
        peer = self.join(s["id"], owner, "actor")
        c.call("DELETE", t, {"id": s["id"]}, expect=401, code="unauthorized")
        c.call("DELETE", t, {"id": s["id"]}, token=random_token(), expect=403, code="forbidden")
        c.call("DELETE", t, {"id": s["id"]}, token=peer["peer_token"], expect=403, code="forbidden", what="DELETE session with a peer's token")
        c.call("DELETE", t, {"id": s["id"]}, token=other_owner, expect=403, code="forbidden",
               what="DELETE session with another session's owner token")
        c.call("PUT", "/api/v1/sessions/{id}/geometry", {"id": s["id"]}, raw=mgrid_bytes(6), content_type="application/octet-stream",
               token=peer["peer_token"], expect=403, code="forbidden", what="PUT geometry with a peer's token")
        health = c.call("GET", "/healthz", expect=200).json
        c.call("DELETE", t, {"id": s["id"]}, token=owner, expect=204)
        c.call("GET", t, {"id": s["id"]}, expect=404, code="not_found", what="GET a deleted session")
        c.call("GET", "/api/v1/sessions/{id}/events", {"id": s["id"]}, expect=404, code="not_found", what="GET events of a deleted session")
        c.call("DELETE", t, {"id": s["id"]}, token=owner, expect=404, code="not_found", what="DELETE a session twice")
        check(all(x["id"] != s["id"] for x in c.call("GET", "/api/v1/sessions", expect=200).json["sessions"]), "deleted session listed")
        after = c.call("GET", "/healthz", expect=200).json
        check(after["sessions"] == health["sessions"] - 1 and after["peers"] == health["peers"] - 1, f"/healthz {health} -> {after}")
        self.delete_session(other_session["id"], other_owner)
        ok("DELETE session: 401, 403 (wrong, a peer's, another owner's token), 204, then 404 everywhere; /healthz counts follow")

    # -- WebSockets

    async def recv(self, ws, schema, timeout=3.0):
        message = await asyncio.wait_for(ws.recv(), timeout)
        check(isinstance(message, str), f"a binary WebSocket message: {short(message)}")
        value = json.loads(message)
        self.d.validate(value, self.d.ref(schema), f"WebSocket message ({schema})")
        return value

    async def recv_until(self, ws, schema, predicate, what, timeout=3.0):
        got = []
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                fail(f"{what}: not received within {timeout} s; got {short([m.get('type') for m in got])}")
            try:
                message = await self.recv(ws, schema, left)
            except asyncio.TimeoutError:
                continue
            got.append(message)
            if predicate(message):
                return message, got

    async def ws_events(self):
        c = self.c
        t = "/api/v1/sessions/{id}/events"
        s, owner = self.create(self.scene("stream"), heartbeat=60)
        sid = s["id"]
        c.upgrade_request(t, {"id": "0123456789abcdef"}, expect=404, code="not_found")
        async with websockets.connect(c.websocket_uri(t, {"id": sid}), open_timeout=5, close_timeout=2) as ws:
            c.upgraded(t)
            hello = await self.recv(ws, "EventStreamMessage")
            check(hello == {"type": "hello", "session": sid, "last_seq": self.events(sid)[-1]["seq"]}, f"events hello {hello}")
            a = self.join(sid, owner, "actor")
            joined = await self.recv(ws, "EventStreamMessage")
            check(joined["type"] == "peer_joined" and joined["peer"]["id"] == a["peer"]["id"] and joined["seq"] == hello["last_seq"] + 1,
                  f"first streamed event {joined}")
            changed = await self.recv(ws, "EventStreamMessage")
            check(changed["type"] == "partition_changed" and changed["seq"] == joined["seq"] + 1, f"second event {changed}")
            self.heartbeat(sid, a["peer"]["id"], a["peer_token"], {"fps": 59.5})
            stats = await self.recv(ws, "EventStreamMessage")
            check(stats["type"] == "stats" and stats["peer_id"] == a["peer"]["id"] and stats["stats"] == {"fps": 59.5},
                  f"stats event {stats}")
            r = c.call("POST", "/api/v1/sessions/{id}/pokes", {"id": sid}, body=self.poke_body(), token=owner, expect=202).json
            poke = await self.recv(ws, "EventStreamMessage")
            check(poke["type"] == "poke" and poke["routed_to"] == r["routed_to"], f"poke event {poke}")
            log = self.events(sid)
            check(all(e["type"] != "stats" for e in log), "a stats event was logged")
            check([joined, changed, poke] == log[-3:], f"streamed events != logged ones:\n {short([joined, changed, poke])}\n {short(log[-3:])}")
            ok("events WebSocket: hello with last_seq, then peer_joined, partition_changed, stats (streamed, not logged) and "
               "poke as logged")
            async with websockets.connect(c.websocket_uri(t, {"id": sid}, {"after": 0}), open_timeout=5) as replay:
                c.upgraded(t)
                hello2 = await self.recv(replay, "EventStreamMessage")
                check(hello2["type"] == "hello" and hello2["last_seq"] >= log[-1]["seq"], f"replay hello {hello2}, last logged {log[-1]['seq']}")
                replayed = [await self.recv(replay, "EventStreamMessage") for _ in log]
                check(replayed == log, "?after=0 did not replay the log")
                health = c.call("GET", "/metrics", expect=200).body.decode()
                m = re.search(r"^membrane_websocket_clients(\{\})? (\S+)$", health, re.M)
                check(m and float(m.group(2)) >= 2, f"membrane_websocket_clients with two open: {m and m.group(0)}")
            ok(f"events WebSocket with ?after=0 replays the {len(log)} logged events after its hello")
            self.delete_session(sid, owner)
            deleted = await self.recv(ws, "EventStreamMessage")
            check(deleted["type"] == "session_deleted" and deleted["seq"] == poke["seq"] + 1, f"after DELETE: {deleted}")
            try:
                extra = await asyncio.wait_for(ws.recv(), 3)
                fail(f"events WebSocket still open after session_deleted: {short(extra)}")
            except websockets.ConnectionClosed:
                pass
            ok("DELETE session: the stream gets session_deleted and is closed")

    async def ws_control(self):
        c = self.c
        t = "/api/v1/sessions/{id}/peers/{peer}/control"
        s, owner = self.create(self.scene("control"), heartbeat=60)
        sid = s["id"]
        a = self.join(sid, owner, "actor")
        ida = {"id": sid, "peer": a["peer"]["id"]}
        c.upgrade_request(t, ida, expect=401, code="unauthorized")
        c.upgrade_request(t, ida, token=random_token(), expect=403, code="forbidden")
        c.upgrade_request(t, ida, token=owner, expect=403, code="forbidden")
        c.upgrade_request(t, {"id": sid, "peer": 999}, token=a["peer_token"], expect=404, code="not_found")
        c.call("GET", t, ida, token=a["peer_token"], expect=426, code="upgrade_required", what="GET control without an upgrade")
        try:
            async with websockets.connect(c.websocket_uri(t, ida, {"token": random_token()}), open_timeout=5):
                fail("control WebSocket opened with a wrong ?token=")
        except websockets.InvalidStatusCode as e:
            check(e.status_code == 403, f"wrong ?token=: status {e.status_code}")
        ok("control WebSocket refused: 401 without a token, 403 wrong or the owner's, 404 no such peer, 426 without an "
           "upgrade, 403 wrong ?token=")

        headers = [("Authorization", f"Bearer {a['peer_token']}")]
        async with websockets.connect(c.websocket_uri(t, ida), extra_headers=headers, open_timeout=5, close_timeout=2) as ws:
            c.upgraded(t)
            hello = await self.recv(ws, "ControlMessage")
            check(hello["type"] == "hello" and hello["peer_id"] == a["peer"]["id"] and hello["partition"] == self.partition(sid),
                  f"control hello {short(hello)}")
            check(self.session(sid)["peers"][0]["connected"] is True, "connected false with the control socket open")
            ok("control WebSocket (Authorization header): hello with the peer id and the partition; connected true")
            body = self.poke_body(face=2080)
            r = c.call("POST", "/api/v1/sessions/{id}/pokes", {"id": sid}, body=body, token=owner, expect=202).json
            check(r["routed_to"] == a["peer"]["id"] and r["delivered"] is True, f"the only actor, connected: {r}")
            message, got = await self.recv_until(ws, "ControlMessage", lambda m: m["type"] == "poke" and "seq" not in m,
                                                 "the poke on the control socket")
            for k, value in body.items():
                check(message["poke"][k] == value, f"control poke's {k}: {message['poke'][k]} != {value}")
            ok("a POSTed poke arrives on its actor's control WebSocket")
            b = self.join(sid, owner, "actor")
            wanted = {"partition", "partition_changed", "peer_joined"}
            seen = {}

            def all_seen(m):
                seen.setdefault(m["type"], m)
                return wanted <= set(seen)

            await self.recv_until(ws, "ControlMessage", all_seen, f"{sorted(wanted)} on the control socket")
            message = seen["partition"]
            check(message["partition"] == self.partition(sid), "control partition != GET partition")
            check(message["partition"]["actors"] == sorted([a["peer"]["id"], b["peer"]["id"]]), f"actors {message['partition']['actors']}")
            check(seen["peer_joined"]["peer"]["id"] == b["peer"]["id"], f"peer_joined {seen['peer_joined']}")
            ok("a second actor's join: partition message with the new plan and the session's events on the control socket")
            await ws.send(json.dumps({"type": "heartbeat", "stats": {"fps": 30}}))
            await self.until(lambda: self.session(sid)["peers"][0]["stats"] == {"fps": 30}, 2, "stats sent on the control socket")
            ok("a heartbeat message on the control socket updates the peer's stats")
            for bad in ("not json", json.dumps({"type": "dance"}), json.dumps({"type": "heartbeat", "stats": {"fps": "x"}}),
                        json.dumps({"type": "heartbeat", "colour": 1})):
                await ws.send(bad)
                reply, _ = await self.recv_until(ws, "ControlMessage", lambda m: m["type"] == "error", f"an error reply to {bad!r}")
            check(len(self.session(sid)["peers"]) == 2 and self.session(sid)["peers"][0]["stats"] == {"fps": 30},
                  "a bad control message changed the peers")
            ok("bad control messages (not JSON, unknown type, bad stats, unknown field) get an error message; the peer stays")
            idb = {"id": sid, "peer": b["peer"]["id"]}
            async with websockets.connect(c.websocket_uri(t, idb, {"token": b["peer_token"]}), open_timeout=5) as wb:
                c.upgraded(t)
                hello_b = await self.recv(wb, "ControlMessage")
                check(hello_b["type"] == "hello" and hello_b["peer_id"] == b["peer"]["id"], f"hello for b {hello_b}")
            ok("control WebSocket with ?token= opens")
            # wb closed: b is dropped at once.
            await self.until(lambda: len(self.session(sid)["peers"]) == 1, 1.5, "peer b dropped when its control socket closed")
            message, _ = await self.recv_until(ws, "ControlMessage", lambda m: m["type"] == "partition", "a partition after b left")
            check(message["partition"]["actors"] == [a["peer"]["id"]], f"actors after b left: {message['partition']['actors']}")
            before_close = time.monotonic()
        await self.until(lambda: self.session(sid)["peers"] == [], 1.5, "peer a dropped when its control socket closed")
        dropped_after = time.monotonic() - before_close
        ev = self.events(sid)
        left = [e for e in ev if e["type"] == "peer_left"]
        check([(e["peer_id"], e["reason"]) for e in left] == [(b["peer"]["id"], "disconnected"), (a["peer"]["id"], "disconnected")],
              f"peer_left events {left}")
        check(ev[-1]["type"] == "partition_changed" and ev[-1]["partition"]["actors"] == [], f"last event {ev[-1]}")
        self.delete_session(sid, owner)
        ok(f"closing a control WebSocket drops its peer at once ({dropped_after:.2f} s, heartbeat timeout 60 s): "
           "peer_left reason disconnected, re-planned")

    async def ws_timeout(self):
        c = self.c
        s, owner = self.create(self.scene("timeout"), heartbeat=0.3)
        sid = s["id"]
        silent = self.join(sid, owner, "actor")
        alive = self.join(sid, owner, "actor")
        socket_only = self.join(sid, owner, "actor")
        talker = self.join(sid, owner, "actor")
        t = "/api/v1/sessions/{id}/peers/{peer}/control"
        joined = time.monotonic()
        quiet_ws = await websockets.connect(c.websocket_uri(t, {"id": sid, "peer": socket_only["peer"]["id"]},
                                                            {"token": socket_only["peer_token"]}), open_timeout=5)
        talk_ws = await websockets.connect(c.websocket_uri(t, {"id": sid, "peer": talker["peer"]["id"]},
                                                           {"token": talker["peer_token"]}), open_timeout=5)
        c.upgraded(t)
        try:
            async def speak_until(condition, seconds):
                deadline = time.monotonic() + seconds
                while time.monotonic() < deadline and not condition():
                    self.heartbeat(sid, alive["peer"]["id"], alive["peer_token"])
                    await talk_ws.send(json.dumps({"type": "heartbeat"}))
                    await asyncio.sleep(0.1)

            await speak_until(lambda: False, 1.6 - (time.monotonic() - joined))
            peers = {p["id"] for p in self.session(sid)["peers"]}
            check(peers == {alive["peer"]["id"], talker["peer"]["id"]},
                  f"after 1.6 s with a 0.3 s timeout: peers {sorted(peers)}, expected the two that spoke "
                  f"({alive['peer']['id']}, {talker['peer']['id']})")
            await speak_until(lambda: quiet_ws.closed, 1.0)
            check(quiet_ws.closed, "the timed-out peer's control socket is still open")
            ev = self.events(sid)
            plan = self.partition(sid)
        finally:
            await quiet_ws.close()
            await talk_ws.close()
        timed_out = [e["peer_id"] for e in ev if e["type"] == "peer_timed_out"]
        check(sorted(timed_out) == sorted([silent["peer"]["id"], socket_only["peer"]["id"]]), f"peer_timed_out for {timed_out}")
        stamp = lambda text: datetime.datetime.strptime(text, "%Y-%m-%dT%H:%M:%S.%fZ").timestamp()
        for peer in (silent, socket_only):
            event = [e for e in ev if e["type"] == "peer_timed_out" and e["peer_id"] == peer["peer"]["id"]][0]
            # In whole milliseconds, the stamps' resolution: each is truncated to its millisecond,
            # so a silence of 300 ms or more reads as 299 at the least (and the difference of two
            # epoch seconds in floating point gives 0.29999 for exactly 300 ms).
            silence_ms = round((stamp(event["time"]) - stamp(peer["peer"]["joined_at"])) * 1000)
            check(299 <= silence_ms < 2000, f"peer {peer['peer']['id']} timed out {silence_ms} ms after it joined (timeout 0.3 s)")
        check(not any(e["type"] == "peer_left" for e in ev), f"a timed-out peer also got peer_left: {short(ev[-6:])}")
        p = [e for e in ev if e["type"] == "partition_changed"][-1]["partition"]
        check(p["actors"] == sorted([alive["peer"]["id"], talker["peer"]["id"]]), f"last partition_changed actors {p['actors']}")
        self.check_partition(plan, 6, [alive["peer"]["id"], talker["peer"]["id"]], "after the timeouts")
        self.delete_session(sid, owner)
        ok("heartbeat timeout 0.3 s: a silent peer and one with an open but silent control socket are dropped "
           "(peer_timed_out, re-planned); HTTP heartbeats and control heartbeat messages keep the others")

    async def ws_dropped(self):
        """A client that does not read loses the oldest messages and is told how many: what it
        receives plus the dropped counts is everything that was sent."""
        c = self.c
        s, owner = self.create(self.scene("flood"), heartbeat=60)
        sid = s["id"]
        a = self.join(sid, owner, "actor")
        events_t = "/api/v1/sessions/{id}/events"
        control_t = "/api/v1/sessions/{id}/peers/{peer}/control"
        slow = await websockets.connect(c.websocket_uri(events_t, {"id": sid}), open_timeout=5, max_queue=1, read_limit=4096)
        hello = await self.recv(slow, "EventStreamMessage")
        ctrl = await websockets.connect(c.websocket_uri(control_t, {"id": sid, "peer": a["peer"]["id"]}, {"token": a["peer_token"]}),
                                        open_timeout=5, max_size=None)

        async def drain():
            try:
                async for _ in ctrl:
                    pass
            except websockets.ConnectionClosed:
                pass

        drainer = asyncio.ensure_future(drain())
        stats = {f"{'s' * 60}{i:02d}": i for i in range(31)}  # and "n": 32, the most
        sent = FLOOD_MESSAGES
        started = time.monotonic()
        for i in range(sent):
            await ctrl.send(json.dumps({"type": "heartbeat", "stats": {**stats, "n": i}}))
        metrics = lambda: re.search(r"^membrane_events_dropped_total (\S+)$", c.call("GET", "/metrics", expect=200).body.decode(), re.M)
        await self.until(lambda: float(metrics().group(1)) > 0, 20, "membrane_events_dropped_total above 0 while a client does not read")
        # Every heartbeat is a stats event; the last one tells when the flood is over.
        await self.until(lambda: self.session(sid)["peers"][0]["stats"].get("n") == sent - 1, 20, "the last heartbeat of the flood")
        flood_s = time.monotonic() - started
        received, dropped, last_n = 0, 0, -1
        while last_n != sent - 1:
            m = await self.recv(slow, "EventStreamMessage", timeout=10)
            if m["type"] == "dropped":
                dropped += m["count"]
            elif m["type"] == "stats":
                check(m["stats"]["n"] > last_n, f"stats events out of order: {m['stats']['n']} after {last_n}")
                check(m["seq"] > hello["last_seq"], f"seq {m['seq']}")
                last_n = m["stats"]["n"]
                received += 1
        await slow.close()
        await ctrl.close()
        await drainer
        check(dropped > 0, "the slow client was never told of a drop")
        check(received + dropped == sent, f"received {received} + dropped {dropped} != {sent} sent")
        self.delete_session(sid, owner)
        ok(f"a client that does not read: {sent} stats events ({flood_s:.1f} s), {received} received, {dropped} announced "
           f"as dropped by 'dropped' messages, none lost unannounced")

    async def recv_frame(self, ws, schema, timeout=3.0):
        """The next binary message; text messages before it must validate against schema and are returned too."""
        texts = []
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                fail(f"no binary frame within {timeout} s; text messages meanwhile: {short(texts)}")
            try:
                message = await asyncio.wait_for(ws.recv(), left)
            except asyncio.TimeoutError:
                continue
            if isinstance(message, bytes):
                return message, texts
            value = json.loads(message)
            self.d.validate(value, self.d.ref(schema), f"WebSocket message ({schema})")
            texts.append(value)

    async def quiet(self, ws, seconds, what):
        """Nothing arrives on ws for that long."""
        try:
            message = await asyncio.wait_for(ws.recv(), seconds)
        except asyncio.TimeoutError:
            return
        fail(f"{what}: got {short(message)}")

    async def ws_frames(self):
        """Frames: the test plays the rendering peer on the upload route (a viewer's token) and three
        observers; two watch one view, the third another."""
        c = self.c
        obs_t = "/api/v1/sessions/{id}/frames"
        up_t = "/api/v1/sessions/{id}/peers/{peer}/frames"
        picks_t = "/api/v1/sessions/{id}/picks"
        s, owner = self.create(self.scene("observed", observe=True, peers={"expected": 3, "roles": ["actor", "viewer", "viewer"]}),
                               heartbeat=60)
        sid = s["id"]
        check(s["scene"]["peers"]["renderer"] == "viewer", f"an observed scene with viewers: renderer {s['scene']['peers']}")
        nobody = "0123456789abcdef" if sid != "0123456789abcdef" else "fedcba9876543210"
        v = self.join(sid, owner, "viewer")
        w = self.join(sid, owner, "viewer")
        a = self.join(sid, owner, "actor")
        vid, wid = v["peer"]["id"], w["peer"]["id"]
        idv, idw = {"id": sid, "peer": vid}, {"id": sid, "peer": wid}
        # The scene names the renderer's role: an actor's upload is refused, and any upload of a
        # session nobody observes.
        c.upgrade_request(up_t, {"id": sid, "peer": a["peer"]["id"]}, token=a["peer_token"], expect=409, code="conflict")
        quiet, quiet_owner = self.create(self.scene("unobserved"), heartbeat=60)
        q = self.join(quiet["id"], quiet_owner, "viewer")
        c.upgrade_request(up_t, {"id": quiet["id"], "peer": q["peer"]["id"]}, token=q["peer_token"], expect=409, code="conflict")
        self.c.call("DELETE", "/api/v1/sessions/{id}", {"id": quiet["id"]}, token=quiet_owner, expect=204)

        c.upgrade_request(obs_t, {"id": nobody}, expect=404, code="not_found")
        c.call("GET", obs_t, {"id": sid}, expect=426, code="upgrade_required", what="GET frames without an upgrade")
        c.call("GET", obs_t, {"id": nobody}, expect=404, code="not_found", what="GET frames of no session without an upgrade")
        c.upgrade_request(up_t, idv, expect=401, code="unauthorized")
        c.upgrade_request(up_t, idv, token=random_token(), expect=403, code="forbidden")
        c.upgrade_request(up_t, idv, token=owner, expect=403, code="forbidden")
        c.upgrade_request(up_t, idv, token=w["peer_token"], expect=403, code="forbidden")
        c.upgrade_request(up_t, {"id": sid, "peer": 999}, token=v["peer_token"], expect=404, code="not_found")
        c.upgrade_request(up_t, {"id": nobody, "peer": vid}, token=v["peer_token"], expect=404, code="not_found")
        c.call("GET", up_t, idv, token=v["peer_token"], expect=426, code="upgrade_required", what="GET frame upload without an upgrade")
        try:
            async with websockets.connect(c.websocket_uri(up_t, idv, {"token": random_token()}), open_timeout=5):
                fail("frame upload WebSocket opened with a wrong ?token=")
        except websockets.InvalidStatusCode as e:
            check(e.status_code == 403, f"frame upload with a wrong ?token=: status {e.status_code}")
        ok("frames WebSockets refused: observers 404 no such session, 426 without an upgrade; upload 401 without a token, "
           "403 wrong, the owner's or another peer's token (header or ?token=), 404 no such peer or session, 426; "
           "409 for an actor when the scene has a viewer render, and for a scene nobody observes")

        view_a = {"width": 320, "height": 240, "camera": {"azimuth": 1.0}}
        view_a_spelt = {"width": 320, "height": 240, "quality": 80, "tint": False, "camera": {"azimuth": 1.0, "elevation": 0.3}}
        view_b = {"width": 160, "height": 120, "tint": True, "camera": {"distance": 5, "fov_deg": 30}}
        pick = {"view": view_a, "x": 100, "y": 50.5, "force_n": 2, "duration_s": 0.25}
        c.call("POST", picks_t, {"id": sid}, body=pick, expect=401, code="unauthorized")
        c.call("POST", picks_t, {"id": sid}, body=pick, token=random_token(), expect=403, code="forbidden")
        c.call("POST", picks_t, {"id": nobody}, body=pick, token=owner, expect=404, code="not_found")
        c.call("POST", picks_t, {"id": sid}, body=pick, token=owner, expect=409, code="conflict", what="POST picks while nobody renders")
        c.call("POST", picks_t, {"id": sid}, raw=b"{pick", content_type="application/json", token=owner, expect=400, code="invalid_json")
        c.call("POST", picks_t, {"id": sid}, raw=json.dumps(pick).encode(), content_type="text/plain", token=owner, expect=415,
               code="unsupported_media_type", what="POST picks (as text/plain)")
        ok("POST picks: 401, 403, 404, 409 while nobody renders, bad JSON 400, text/plain 415")

        async with contextlib.AsyncExitStack() as stack:
            observers = []
            for _ in range(3):
                observers.append(await stack.enter_async_context(
                    websockets.connect(c.websocket_uri(obs_t, {"id": sid}), open_timeout=5, close_timeout=2, max_size=None)))
            c.upgraded(obs_t)
            o1, o2, o3 = observers

            async def ask(o, view):
                message = {"type": "view", "view": view}
                self.d.validate(message, self.d.ref("ObserverMessage"), "the test's view message")
                await o.send(json.dumps(message))
                return await self.recv(o, "FrameStreamMessage")

            for o in observers:
                hello = await self.recv(o, "FrameStreamMessage")
                check(hello == {"type": "hello", "session": sid, "renderer": None}, f"frames hello {hello}")
            r1 = await ask(o1, view_a)
            check(r1["type"] == "view" and r1["renderer"] is None, f"answer to a view while nobody renders: {r1}")
            ida = r1["view_id"]
            ok("frames WebSocket: hello with renderer null; a view is answered with its id and renderer null")

            up = await stack.enter_async_context(websockets.connect(
                c.websocket_uri(up_t, idv), extra_headers=[("Authorization", f"Bearer {v['peer_token']}")], open_timeout=5,
                close_timeout=2))
            c.upgraded(up_t)
            views = await self.recv(up, "FrameUploadMessage")
            check(views == {"type": "views", "views": [{"id": ida, "view": full_view(view_a)}]}, f"renderer's first views {views}")
            for o in observers:
                m = await self.recv(o, "FrameStreamMessage")
                check(m == {"type": "renderer", "peer": vid}, f"observers when the renderer connects: {m}")
            c.upgrade_request(up_t, idw, token=w["peer_token"], expect=409, code="conflict")
            ok(f"frame upload (Authorization header) opens: views with the one watched; every observer hears renderer {vid}; "
               "another peer's upload meanwhile is 409")

            r2 = await ask(o2, view_a_spelt)
            check(r2 == {"type": "view", "view_id": ida, "renderer": vid}, f"the same view spelt out: {r2}, expected id {ida}")
            r3 = await ask(o3, view_b)
            idb = r3["view_id"]
            check(r3["type"] == "view" and idb != ida and r3["renderer"] == vid, f"another view: {r3}")
            views = await self.recv(up, "FrameUploadMessage")  # o2's view added none
            check(views == {"type": "views", "views": [{"id": ida, "view": full_view(view_a)}, {"id": idb, "view": full_view(view_b)}]},
                  f"renderer's views after a second view: {short(views)}")
            ok(f"two observers of equal views (one with defaults spelt out) share view {ida}, a third view gets {idb}; the "
               "renderer hears the two views with every field")

            bad_views = [
                ({"type": "view", "view": {**view_b, "camera": {"distance": 0.5}}}, "message.view.camera.distance"),
                ({"type": "view", "view": {"width": 8}}, "message.view.width"),
                ({"type": "view", "view": {"quality": 50.5}}, "message.view.quality"),
                ({"type": "view", "view": {"colour": "red"}}, "message.view.colour"),
                ({"type": "view"}, "message.view"),
                ({"type": "dance"}, "message.type"),
                ({"type": "pause", "view": view_b}, "message.view"),
            ]
            for bad, field in bad_views:
                await o3.send(json.dumps(bad))
                err = await self.recv(o3, "FrameStreamMessage")
                check(err["type"] == "error" and err.get("field") == field, f"reply to {short(bad)}: {err}, expected field {field}")
                check(self.d.schema_errors(bad, self.d.ref("ObserverMessage")), f"the document's ObserverMessage accepts {short(bad)}")
            await o3.send("not json")
            err = await self.recv(o3, "FrameStreamMessage")
            check(err["type"] == "error" and "field" not in err, f"reply to a text that is not JSON: {err}")
            check(await ask(o3, view_b) == {"type": "view", "view_id": idb, "renderer": vid}, "after refused views o3 lost its view")
            ok(f"{len(bad_views)} bad observer messages get an error naming the field (not JSON: no field); the observer keeps "
               "its view and the renderer hears no views message")

            partition_version = self.partition(sid)["version"]

            def meta(view, frame, spec):
                return {"view": view, "frame": frame, "step": 100 + frame, "time": 0.01 * frame, "partition_version": partition_version,
                        "level_drawn": 6, "triangles": 32768, "pokes": 0, "render_ms": 2.5, "spec": spec}

            frame_a = frame_message(meta(ida, 1, view_a))
            frame_b = frame_message(meta(idb, 1, full_view(view_b)))
            for m in (meta(ida, 1, view_a), meta(idb, 1, full_view(view_b))):
                self.d.validate(m, self.d.ref("FrameMeta"), "the test's frame metadata")
            await up.send(frame_a)
            for o in (o1, o2):
                got, texts = await self.recv_frame(o, "FrameStreamMessage")
                check(got == frame_a and not texts, f"observer of view {ida}: {len(got)} bytes (sent {len(frame_a)}), texts {texts}")
            taken = await self.recv(up, "FrameUploadMessage")
            check(taken == {"type": "taken", "view": ida, "frame": 1}, f"after both observers took frame 1: {taken}")
            await asyncio.gather(self.quiet(o3, 0.3, f"the observer of view {idb} while a frame of {ida} was relayed"),
                                 self.quiet(up, 0.3, "the renderer after one taken"))
            await up.send(frame_b)
            got, _ = await self.recv_frame(o3, "FrameStreamMessage")
            check(got == frame_b, f"observer of view {idb}: {len(got)} bytes, sent {len(frame_b)}")
            taken = await self.recv(up, "FrameUploadMessage")
            check(taken == {"type": "taken", "view": idb, "frame": 1}, f"after frame 1 of view {idb}: {taken}")
            await up.send(frame_message(meta(ida + idb + 100, 1, view_a)))  # a view nobody watches: dropped
            await asyncio.gather(*(self.quiet(x, 0.3, "a frame of a view nobody watches") for x in (o1, o2, o3, up)))
            ok(f"a frame of view {ida} reaches its two observers byte for byte ({len(frame_a)} bytes), not the third; the renderer "
               f"hears it taken once; a frame of view {idb} reaches its observer only; one of no view is dropped quietly")

            good_meta = meta(ida, 2, view_a)
            bad_frames = [
                ("random bytes", b"hello, frames"),
                ("a length past the end", b"MFR1" + struct.pack("<I", 1000) + b"{}" + JPEG_STUB),
                ("no JPEG after the metadata", frame_message(good_meta, b"GIF89a")),
                ("metadata not JSON", frame_message(b"{view: 1}")),
                ("metadata without spec", frame_message({k: x for k, x in good_meta.items() if k != "spec"})),
                ("a negative frame number", frame_message({**good_meta, "frame": -1})),
                ("a spec with an unknown field", frame_message({**good_meta, "spec": {"colour": 1}})),
            ]
            await up.send(json.dumps({"type": "hello"}))  # text from the renderer: ignored
            for what, data in bad_frames:
                await up.send(data)
                err = await self.recv(up, "FrameUploadMessage")
                check(err["type"] == "error" and err["message"].startswith("frame"), f"renderer's {what}: {err}")
            await asyncio.gather(*(self.quiet(o, 0.2, "an observer after bad frames") for o in observers))
            ok(f"{len(bad_frames)} bad binary messages from the renderer get an error each and reach no observer; its text is ignored")

            await o3.send(json.dumps({"type": "pause"}))
            check(await self.recv(o3, "FrameStreamMessage") == {"type": "paused"}, "the answer to pause")
            views = await self.recv(up, "FrameUploadMessage")
            check(views == {"type": "views", "views": [{"id": ida, "view": full_view(view_a)}]}, f"views after the pause: {short(views)}")
            metrics = c.call("GET", "/metrics", expect=200).body.decode()
            m = re.search(r"^membrane_frame_views (\S+)$", metrics, re.M)
            check(m and float(m.group(1)) == 1, f"membrane_frame_views with one view watched: {m and m.group(0)}")
            ok(f"pause: paused, and the renderer's views lose view {idb} (watched by no one); membrane_frame_views 1")

            r = c.call("POST", picks_t, {"id": sid}, body=pick, token=w["peer_token"], expect=202, what="POST picks (a peer's token)").json
            check(r["renderer"] == vid, f"pick forwarded to {r['renderer']}, the renderer is {vid}")
            forwarded = await self.recv(up, "FrameUploadMessage")
            want = {"type": "pick", "pick": r["pick"], "view": full_view(view_a), "x": 100, "y": 50.5, "force_n": 2, "radius_m": 0,
                    "duration_s": 0.25}
            check(forwarded == want, f"the forwarded pick {forwarded}, expected {want}")
            cases = [
                ("no view", {k: x for k, x in pick.items() if k != "view"}, "view"),
                ("no x", {k: x for k, x in pick.items() if k != "x"}, "x"),
                ("y negative", {**pick, "y": -1}, "y"),
                ("x a string", {**pick, "x": "1"}, "x"),
                ("fov_deg 200", {**pick, "view": {**view_a, "camera": {"fov_deg": 200}}}, "view.camera.fov_deg"),
                ("elevation 2", {**pick, "view": {"camera": {"elevation": 2}}}, "view.camera.elevation"),
                ("an unknown view field", {**pick, "view": {**view_a, "zoom": 2}}, "view.zoom"),
                ("force a string", {**pick, "force_n": "2"}, "force_n"),
                ("a negative radius", {**pick, "radius_m": -0.1}, "radius_m"),
                ("zero duration", {**pick, "duration_s": 0}, "duration_s"),
                ("an unknown field", {**pick, "button": 1}, "button"),
            ]
            for what, body, field in cases:
                c.call("POST", picks_t, {"id": sid}, body=body, token=owner, expect=400, code="invalid_field", field=field,
                       doc_rejects=True, what=f"POST picks ({what})")
            for what, body, field in (("x = width", {**pick, "x": 320}, "x"), ("y = height", {**pick, "y": 240}, "y"),
                                      ("y past the default height", {**pick, "view": {}, "y": 480}, "y")):
                c.call("POST", picks_t, {"id": sid}, body=body, token=owner, expect=400, code="invalid_field", field=field,
                       what=f"POST picks ({what})")
            second = {**pick, "view": {}, "x": 639.5, "y": 0, "radius_m": 0.01}
            r2 = c.call("POST", picks_t, {"id": sid}, body=second, token=owner, expect=202, what="POST picks (the owner's token)").json
            check(r2 == {"pick": r["pick"] + 1, "renderer": vid}, f"second pick {r2} after {r}")
            forwarded = await self.recv(up, "FrameUploadMessage")
            check(forwarded == {**second, "type": "pick", "pick": r2["pick"], "view": VIEW_DEFAULTS, "force_n": 2, "duration_s": 0.25},
                  f"the second forwarded pick {forwarded}")
            ok(f"POST picks 202 (a peer's and the owner's token): forwarded to the renderer numbered {r['pick']}, {r2['pick']} with "
               f"the full view; {len(cases) + 3} bad fields 400 naming them (x and y within the view's size), none forwarded")

            await up.close()
            for o in observers:
                m = await self.recv(o, "FrameStreamMessage")
                check(m == {"type": "renderer", "peer": None}, f"observers when the renderer disconnects: {m}")
            c.call("POST", picks_t, {"id": sid}, body=pick, token=owner, expect=409, code="conflict",
                   what="POST picks after the renderer disconnected")
            ok("the renderer's disconnection: every observer hears renderer null; picks are 409 again")

            up_w = await stack.enter_async_context(websockets.connect(c.websocket_uri(up_t, idw, {"token": w["peer_token"]}),
                                                                      open_timeout=5, close_timeout=2))
            views = await self.recv(up_w, "FrameUploadMessage")
            check(views == {"type": "views", "views": [{"id": ida, "view": full_view(view_a)}]}, f"second renderer's views {short(views)}")
            for o in observers:
                m = await self.recv(o, "FrameStreamMessage")
                check(m == {"type": "renderer", "peer": wid}, f"observers when peer {wid} renders: {m}")
            c.call("DELETE", "/api/v1/sessions/{id}/peers/{peer}", idw, token=w["peer_token"], expect=204,
                   what="DELETE the rendering peer")
            for o in observers:
                m = await self.recv(o, "FrameStreamMessage")
                check(m == {"type": "renderer", "peer": None}, f"observers when the rendering peer left: {m}")
            try:
                extra = await asyncio.wait_for(up_w.recv(), 3)
                fail(f"the upload of a peer that left is still open: {short(extra)}")
            except websockets.ConnectionClosed:
                pass
            ok(f"another peer's upload (?token=) opens once the first closed: it hears the watched view, observers hear renderer "
               f"{wid}; the peer's DELETE closes its upload and observers hear renderer null")

            metrics = c.call("GET", "/metrics", expect=200).body.decode()
            m = re.search(r"^membrane_frames_relayed_total (\S+)$", metrics, re.M)
            check(m and float(m.group(1)) >= 3, f"membrane_frames_relayed_total after 3 frames written: {m and m.group(0)}")
            self.delete_session(sid, owner)
            for o in observers:
                try:
                    extra = await asyncio.wait_for(o.recv(), 3)
                    fail(f"a frames WebSocket still open after its session was deleted: {short(extra)}")
                except websockets.ConnectionClosed:
                    pass
        ok(f"/metrics: membrane_frames_relayed_total {float(m.group(1)):g}; DELETE session closes the observers' WebSockets")

    def section_websockets(self):
        asyncio.run(self.ws_events())
        asyncio.run(self.ws_control())
        asyncio.run(self.ws_frames())
        asyncio.run(self.ws_timeout())
        asyncio.run(self.ws_dropped())

    def section_restart(self, geometry):
        asyncio.run(self.restart(geometry))

    async def restart(self, geometry):
        c = self.c
        s, owner = self.create(self.scene("persistent"), heartbeat=3600)
        sid = s["id"]
        c.call("PUT", "/api/v1/sessions/{id}/geometry", {"id": sid}, raw=geometry, content_type="application/octet-stream",
               token=owner, expect=204)
        a = self.join(sid, owner, "actor", "127.0.0.1:45001", {"level": 6, "face": 10})
        v = self.join(sid, owner, "viewer", "127.0.0.1:45002")
        b = self.join(sid, owner, "actor", "127.0.0.1:45003")
        self.heartbeat(sid, a["peer"]["id"], a["peer_token"], {"fps": 42})
        c.call("POST", "/api/v1/sessions/{id}/partition", {"id": sid},
               body={"peer_id": b["peer"]["id"], "point_of_interest": {"level": 6, "face": 12000}}, token=owner, expect=200)
        c.call("POST", "/api/v1/sessions/{id}/pokes", {"id": sid}, body=self.poke_body(), token=v["peer_token"], expect=202)
        gone, gone_owner = self.create(self.scene("gone"))
        self.delete_session(gone["id"], gone_owner)
        # Open WebSockets at the stop: closed as "going away", and the peer is not dropped for it.
        control = await websockets.connect(c.websocket_uri("/api/v1/sessions/{id}/peers/{peer}/control",
                                                           {"id": sid, "peer": a["peer"]["id"]}, {"token": a["peer_token"]}))
        stream = await websockets.connect(c.websocket_uri("/api/v1/sessions/{id}/events", {"id": sid}))
        await self.recv(control, "ControlMessage")
        await self.recv(stream, "EventStreamMessage")
        snapshot = {
            "list": c.call("GET", "/api/v1/sessions", expect=200).json,
            "session": self.session(sid),
            "geometry": c.call("GET", "/api/v1/sessions/{id}/geometry", {"id": sid}, expect=200).body,
            "partition": self.partition(sid),
            "events": self.events(sid),
            "health": c.call("GET", "/healthz", expect=200).json,
        }
        check(snapshot["session"]["peers"][0]["connected"] is True, "connected false with the control socket open")
        seconds = await asyncio.to_thread(self.server.stop)  # the loop answers the close handshakes meanwhile
        self.expect(seconds < STOP_SECONDS, f"SIGTERM: the coordinator took {seconds:.2f} s to exit, over {STOP_SECONDS} s")
        for name, ws in (("control", control), ("events", stream)):
            try:
                while True:
                    await asyncio.wait_for(ws.recv(), 2)
            except websockets.ConnectionClosed:
                pass
            except asyncio.TimeoutError:
                fail(f"the {name} WebSocket is still open after the coordinator exited")
            check(ws.close_code in (1001, 1006), f"{name} WebSocket closed with code {ws.close_code}, expected 1001 (going away)")
            self.expect(ws.close_code == 1001, f"{name} WebSocket closed with {ws.close_code} at the stop, not 1001 going away")
        ok(f"SIGTERM with a control and an events WebSocket open: they are closed (going away), exit 0 in {seconds:.2f} s")
        self.c = c = Client(self.d, self.server.start())
        ok(f"restarted on the same --data, now port {c.port}")
        check(c.call("GET", "/api/v1/sessions", expect=200).json == snapshot["list"], "the session list changed across the restart")
        after = self.session(sid)
        for peer_before, peer_after in zip(snapshot["session"]["peers"], after["peers"]):
            check(peer_after["connected"] is False, f"peer {peer_after['id']} connected after a restart")
            check(peer_after["last_seen_at"] >= peer_before["last_seen_at"], "last_seen_at went back")
        strip = lambda x: {**x, "peers": [{k: p[k] for k in p if k not in ("last_seen_at", "connected")} for p in x["peers"]]}
        check(strip(after) == strip(snapshot["session"]), f"the session changed across the restart:\n  before {short(snapshot['session'], 2000)}\n"
              f"  after  {short(after, 2000)}")
        check(c.call("GET", "/api/v1/sessions/{id}/geometry", {"id": sid}, expect=200).body == snapshot["geometry"],
              "the geometry changed across the restart")
        check(self.partition(sid) == snapshot["partition"], "the partition changed across the restart")
        events = self.events(sid)
        check(events == snapshot["events"], f"the event log changed across the restart: {short(events[len(snapshot['events']) - 2:])}")
        c.call("GET", "/api/v1/sessions/{id}", {"id": gone["id"]}, expect=404, what="a deleted session after the restart")
        health = c.call("GET", "/healthz", expect=200).json
        check((health["sessions"], health["peers"]) == (snapshot["health"]["sessions"], snapshot["health"]["peers"]),
              f"/healthz {health} after, {snapshot['health']} before")
        ok(f"after the restart: sessions, peers, geometry ({len(snapshot['geometry'])} bytes, identical), partition and "
           f"the {len(events)} logged events are unchanged")
        self.heartbeat(sid, a["peer"]["id"], a["peer_token"])
        c.call("POST", "/api/v1/sessions/{id}/pokes", {"id": sid}, body=self.poke_body(), token=b["peer_token"], expect=202)
        check(self.events(sid)[-1]["seq"] > events[-1]["seq"], "seq did not continue after the restart")
        c2 = self.join(sid, owner, "actor")
        check(c2["peer"]["id"] > b["peer"]["id"], f"peer id {c2['peer']['id']} reused after the restart")
        check(c2["partition"]["version"] > snapshot["partition"]["version"], "partition version did not continue")
        check(c2["session_key"] == a["session_key"], "the session key changed across the restart")
        fresh, fresh_owner = self.create(self.scene("fresh"))
        check(fresh["id"] != sid, "a session id reused")
        self.check_metrics(c.call("GET", "/healthz", expect=200).json, ("/api/v1/sessions/{id}", "GET", "200"))
        self.delete_session(sid, owner)
        self.delete_session(fresh["id"], fresh_owner)
        ok("tokens work after the restart; seq, peer ids and partition versions continue; the session key is kept")

    def section_coverage(self):
        missing = []
        for template, item in self.d.doc["paths"].items():
            for method in sorted(self.d.methods(template)):
                for status in item[method.lower()]["responses"]:
                    key = (template, method.lower(), status)
                    if key in self.d.seen or ("*", "*", status) in UNEXERCISED or key in UNEXERCISED:
                        continue
                    missing.append(f"{method} {template} {status}")
        check(not missing, "documented responses no check produced:\n  " + "\n  ".join(missing))
        ok(f"every route and method was called; every documented status was seen ({len(self.d.seen)}) but "
           f"{', '.join(' '.join(k) for k in sorted(UNEXERCISED))}")

    def section_tokens_served(self):
        """No token the run was issued comes back in what anybody may read: /metrics, /healthz,
        the session list, any session, its partition or its event log."""
        tokens = Client.issued
        check(len(tokens) >= 60, f"only {len(tokens)} tokens issued in the run")
        c = self.c
        texts = {"/metrics": c.call("GET", "/metrics", expect=200).body,
                 "/healthz": c.call("GET", "/healthz", expect=200).body}
        sessions = c.call("GET", "/api/v1/sessions", expect=200).json["sessions"]
        texts["/api/v1/sessions"] = json.dumps(sessions).encode()
        for s in sessions:
            ids = {"id": s["id"]}
            texts[f"session {s['id']}"] = c.call("GET", "/api/v1/sessions/{id}", ids, expect=200).body
            texts[f"partition {s['id']}"] = c.call("GET", "/api/v1/sessions/{id}/partition", ids, expect=200).body
            texts[f"events {s['id']}"] = c.call("GET", "/api/v1/sessions/{id}/events", ids, query={"limit": 10000},
                                                expect=200).body
        for where, text in texts.items():
            leaked = [t for t in tokens if t.encode() in text]
            check(not leaked, f"{where} shows {len(leaked)} issued token(s), e.g. {leaked[:1]}")
        ok(f"none of the {len(tokens)} issued tokens is in /metrics, /healthz or any of {len(sessions)} sessions, "
           "partitions and event logs")

    def section_stop(self):
        seconds = self.server.stop()
        self.expect(seconds < STOP_SECONDS, f"SIGTERM: the coordinator took {seconds:.2f} s to exit, over {STOP_SECONDS} s")
        ok(f"SIGTERM: exit 0 in {seconds:.2f} s")

    def section_tokens_kept(self):
        """After the stop: no issued token is in the coordinator's log (its stdout and stderr over
        the whole run, both starts) nor in any file of its data directory (the store keeps hashes)."""
        tokens = Client.issued
        places = {self.server.log_path: open(self.server.log_path, "rb").read()}
        for name in sorted(os.listdir(self.server.data_dir)):
            path = os.path.join(self.server.data_dir, name)
            if os.path.isfile(path):
                places[path] = open(path, "rb").read()
        check(any(p.endswith("coordinator.sqlite") for p in places), f"no coordinator.sqlite among {sorted(places)}")
        for path, data in places.items():
            leaked = [t for t in tokens if t.encode() in data or bytes.fromhex(t) in data]
            check(not leaked, f"{path} holds {len(leaked)} issued token(s) as text or bytes, e.g. {leaked[:1]}")
        ok(f"none of the {len(tokens)} issued tokens is in the coordinator's log or its {len(places) - 1} data files")


def main(argv):
    keep_going = "--keep-going" in argv
    args = [a for a in argv[1:] if a != "--keep-going"]
    if len(args) not in (3, 4):
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    binary, source_dir, workdir = (os.path.abspath(a) for a in args[:3])
    peer = os.path.abspath(args[3]) if len(args) == 4 else None
    test = ApiTest(binary, source_dir, workdir, peer)
    test.keep_going = keep_going
    failures = test.soft_failures

    def run(name, fn, *a):
        try:
            return fn(*a)
        except CheckFailure as e:
            message = f"FAIL {name}: {e}"
        except Exception as e:  # a crash of the test is a failure too, with where it happened
            message = f"FAIL {name}: {type(e).__name__}: {e}\n{traceback.format_exc()}"
        print(message, flush=True)
        failures.append(message)
        if not keep_going:
            test.server.kill()
            print(f"coordinator log: {test.server.log_path}", file=sys.stderr)
            sys.exit(1)
        return None

    try:
        run("document", test.section_document)
        run("start", test.section_start)
        if test.c is None:
            return 1
        run("service routes", test.section_service)
        created = run("sessions", test.section_sessions)
        if created is None:  # the rest needs a session
            created = test.create(test.scene("sphere"), heartbeat=3600)
        sid, owner = created[0]["id"], created[1]
        run("404", test.section_not_found, sid, owner)
        geometry = run("geometry", test.section_geometry, sid, owner) or mgrid_bytes(6)
        peers = run("peers", test.section_peers, sid, owner)
        if peers:
            run("heartbeat", test.section_heartbeat, sid, owner, *peers)
            run("partition", test.section_partition, sid, owner, *peers)
            run("pokes", test.section_pokes, sid, owner, *peers)
            run("events", test.section_events, sid)
            run("405", test.section_methods, sid, peers[0]["peer"]["id"])
            run("413 headers", test.section_header_limit, sid, peers[0]["peer"]["id"])
            run("leave", test.section_leave, sid, owner, *peers)
        run("peer limit", test.section_peer_limit)
        run("private", test.section_private)
        run("delete", test.section_delete)
        run("websockets", test.section_websockets)
        run("restart", test.section_restart, geometry)
        run("coverage", test.section_coverage)
        run("tokens served", test.section_tokens_served)
        run("stop", test.section_stop)
        run("tokens kept", test.section_tokens_kept)
    finally:
        test.server.kill()
    if failures:
        print(f"\n{len(failures)} section(s) failed:", flush=True)
        for f in failures:
            print("  " + f.splitlines()[0][:300])
        return 1
    print("all coordinator API checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
