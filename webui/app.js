// The sessions page: lists the coordinator's sessions, creates one from a bundled scene, and for
// the one picked shows its observer view (frames over /frames, orbit, zoom, click to poke, the
// partition overlay), live stats charts, its peers, its partition and its events. Streams
// reconnect with backoff when the coordinator goes and comes back. Plain modules, no build; the
// logic worth testing lives in observer.js, this file is the DOM around it.

import {
  StatsTracker, RateMeter, Series, Throttle, backoffMs, chartRange, clampView, defaultView, fitPicture, frameStatus,
  isClick, orbit, parseFrameMessage, peerCommands, pickRequest, pokeControls, rendererStatus, sparklinePoints,
  toFramePixel, wheelPixels, zoom,
} from "./observer.js";
import { bundledScenes } from "./scenes.js";

const api = "/api/v1";
const kPollMs = 5000;
const kMaxEventsListed = 500;   // the list is a window on the log, not the log
const kViewIntervalMs = 50;     // at most 20 view messages a second while dragging
const $ = (id) => document.getElementById(id);

// ---- connection problems: one banner, one line per thing that failed, cleared as each recovers

const problems = new Map();

function setProblem(key, text) {
  if (text) problems.set(key, text);
  else problems.delete(key);
  const banner = $("connection");
  banner.hidden = problems.size === 0;
  banner.textContent = [...problems.values()].join(" ");
}

class HttpError extends Error {
  constructor(path, status, body) {
    super(`${path}: ${status}${body?.error?.message ? ` (${body.error.message})` : ""}`);
    this.status = status;
    this.body = body;
  }
}

async function getJson(path, token) {
  const response = await fetch(path, token ? { headers: { Authorization: `Bearer ${token}` } } : {});
  if (!response.ok) throw new HttpError(path, response.status, await response.json().catch(() => null));
  return response.json();
}

async function sendJson(method, path, body, token) {
  const headers = { "Content-Type": "application/json" };
  if (token) headers.Authorization = `Bearer ${token}`;
  const response = await fetch(path, { method, headers, body: JSON.stringify(body) });
  const text = await response.text();
  let json = null;
  try { json = text ? JSON.parse(text) : null; } catch { /* a proxy's HTML error page: status says enough */ }
  return { status: response.status, json };
}

/// A WebSocket that reopens itself after the coordinator went away, waiting backoffMs between
/// tries; `recovered()` (called once the stream says hello) resets the wait. `url` is a function,
/// asked at every try (a stream may resume where it stopped).
class LiveSocket {
  constructor(name, url, { binary = false, onOpen = () => {}, onMessage }) {
    Object.assign(this, { name, url, binary, onOpen, onMessage });
    this.attempt = 0;
    this.socket = null;
    this.timer = null;
    this.stopped = false;
    this.open();
  }

  open() {
    this.timer = null;
    const socket = new WebSocket(this.url());
    if (this.binary) socket.binaryType = "arraybuffer";
    this.socket = socket;
    // A stopped stream's last messages may still be queued: they belong to a session left.
    socket.addEventListener("open", () => { if (!this.stopped) this.onOpen(this); });
    socket.addEventListener("message", (message) => { if (!this.stopped) this.onMessage(message, this); });
    socket.addEventListener("close", () => {
      if (this.stopped || socket !== this.socket) return;
      const wait = backoffMs(this.attempt++);
      setProblem(this.name, `The ${this.name} closed (the coordinator stopped or cannot be reached); reconnecting in ${(wait / 1000).toFixed(1)} s.`);
      this.timer = setTimeout(() => this.open(), wait);
    });
  }

  recovered() {
    this.attempt = 0;
    setProblem(this.name, null);
  }

  send(text) {
    if (this.socket && this.socket.readyState === WebSocket.OPEN) {
      this.socket.send(text);
      return true;
    }
    return false;
  }

  stop() {
    this.stopped = true;
    clearTimeout(this.timer);
    if (this.socket) this.socket.close();
    setProblem(this.name, null);
  }
}

// ---- the sessions list and health line, polled

function cell(row, text) {
  const td = document.createElement("td");
  td.textContent = text;
  row.append(td);
}

async function showHealth() {
  const health = await getJson("/healthz");
  $("health").textContent =
    `${health.status}: ${health.sessions} sessions, ${health.peers} peers, up ${Math.round(health.uptime_s)} s`;
}

async function showSessions() {
  const { sessions } = await getJson(`${api}/sessions`);
  const body = document.querySelector("#sessions tbody");
  body.replaceChildren();
  $("no-sessions").hidden = sessions.length > 0;
  for (const s of sessions) {
    const row = document.createElement("tr");
    row.dataset.id = s.id;
    if (s.id === current?.id) row.classList.add("selected");
    if (s.private) privateSessions.add(s.id);
    else privateSessions.delete(s.id);
    cell(row, s.private ? "(private)" : s.name);  // the list names no private session
    cell(row, s.id);
    cell(row, s.peer_count);
    cell(row, s.has_geometry ? "yes" : "no");
    cell(row, s.created_at);
    row.addEventListener("click", () => openSession(s.id));
    body.append(row);
  }
}

let pollAttempt = 0;
const privateSessions = new Set();  // the ids the list marks private

async function poll() {
  try {
    await Promise.all([showHealth(), showSessions()]);
    pollAttempt = 0;
    setProblem("http", null);
    setTimeout(poll, kPollMs);
  } catch (error) {
    const wait = backoffMs(pollAttempt++, { baseMs: 1000 });
    $("health").textContent = "unreachable";
    setProblem("http", `The coordinator does not answer (${error.message}); asking again in ${(wait / 1000).toFixed(1)} s.`);
    setTimeout(poll, wait);
  }
}

// ---- creating a session from a bundled scene

function tokenKey(id) {
  return `membrane.owner_token.${id}`;
}

function viewerTokenKey(id) {
  return `membrane.viewer_token.${id}`;
}

/// The token this page reads a session with: a private session's viewer token if one was given
/// (or kept when this page created it), else the owner token kept here; none for most sessions.
function readToken(id) {
  return localStorage.getItem(viewerTokenKey(id)) || localStorage.getItem(tokenKey(id)) || "";
}

function setupCreateForm() {
  const select = $("create-scene");
  for (const [i, s] of bundledScenes.entries()) select.add(new Option(s.name, String(i)));
  $("create").addEventListener("submit", async (event) => {
    event.preventDefault();
    const bundled = bundledScenes[Number(select.value)];
    const heartbeat = Number($("create-heartbeat").value);
    $("create-status").textContent = "creating…";
    try {
      const body = { scene: bundled.scene, heartbeat_timeout_s: heartbeat };
      if ($("create-private").checked) body.private = true;
      const created = await sendJson("POST", `${api}/sessions`, body);
      if (created.status !== 201) {
        const e = created.json?.error;
        $("create-status").textContent = `not created (${created.status}): ${e ? `${e.field ?? ""} ${e.message}` : "no reason given"}`;
        return;
      }
      const id = created.json.session.id;
      localStorage.setItem(tokenKey(id), created.json.owner_token);
      if (created.json.viewer_token) localStorage.setItem(viewerTokenKey(id), created.json.viewer_token);
      $("created-id").textContent = id;
      $("created-commands").textContent = peerCommands({
        url: location.origin, session: id, token: created.json.owner_token, roles: bundled.scene.peers?.roles,
      }).join("\n");
      $("created").hidden = false;
      $("create-status").textContent = "";
      openSession(id);
      showSessions().catch(() => {});
    } catch (error) {
      $("create-status").textContent = `not created: ${error.message}`;
    }
  });
}

// ---- the session picked: details, events, stats

let current = null;  // {id, events, frames: LiveSocket, lastSeq, roles: Map}

async function showSession(id) {
  const token = readToken(id);
  const session = await getJson(`${api}/sessions/${id}`, token);
  const plan = await getJson(`${api}/sessions/${id}/partition`, token);
  if (current?.id !== id) return;
  $("private-box").hidden = !session.private;
  $("private-status").textContent = "";
  $("session-id").textContent = `${session.name} (${id})`;
  $("partition").textContent = plan.actors.length === 0
    ? "No actors: nobody simulates yet."
    : `Partition ${plan.version}: ${plan.actors.length} actors, imbalance ${(100 * plan.imbalance).toFixed(1)} %, ` +
      `${plan.cut_edges} cut edges, ${plan.fragments} extra fragments.`;
  current.roles = new Map(session.peers.map((p) => [p.id, p.role]));
  $("peers").replaceChildren(...session.peers.map((p) => {
    const li = document.createElement("li");
    li.textContent = `${p.id} ${p.role} at ${p.endpoint}${p.connected ? ", connected" : ""}`;
    return li;
  }));
}

function listEvent(text) {
  const list = $("events");
  const li = document.createElement("li");
  li.textContent = text;
  list.prepend(li);
  while (list.childElementCount > kMaxEventsListed) list.lastElementChild.remove();
}

function onEvent(message, stream) {
  const event = JSON.parse(message.data);
  if (event.type === "hello") {
    stream.recovered();
    return;
  }
  if (event.type === "stats") {
    const t = Date.parse(event.time);
    current.stats.add(event.peer_id, event.stats, Number.isFinite(t) ? t : Date.now());
    drawStats();
    return;
  }
  if (event.type === "dropped") {
    listEvent(`(${event.count} events dropped: this page read too slowly)`);
    return;
  }
  if (typeof event.seq === "number") current.lastSeq = Math.max(current.lastSeq, event.seq);
  listEvent(`${event.seq} ${event.time} ${event.type}`);
  if (event.type === "peer_left" || event.type === "peer_timed_out") current.stats.forget(event.peer_id);
  if (event.type === "session_deleted" || event.type === "session_expired") {
    sessionGone(current.id, event.type === "session_deleted" ? "was deleted" : "expired (idle, no peers)");
    return;
  }
  refreshSession();
}

/// Re-reads the session's peers and partition once the events of a burst (a replay of the log
/// is up to 1000) have arrived, not once per event.
function refreshSession() {
  if (current.refreshTimer) return;
  current.refreshTimer = setTimeout(() => {
    current.refreshTimer = null;
    showSession(current.id).catch(() => {});
  }, 200);
}

/// The session is no more (deleted, or never on this coordinator): its streams stop retrying.
function sessionGone(id, why) {
  closeSession();
  $("partition").textContent = `Session ${id} ${why}.`;
  $("peers").replaceChildren();
}

function closeSession() {
  if (!current) return;
  current.events?.stop();
  current.frames?.stop();
  clearInterval(current.fpsTimer);
  clearTimeout(current.refreshTimer);
  clearTimeout(observer.sendTimer);
  observer.sendTimer = null;
  resetPicture();
  current = null;
}

function openSession(id) {
  if (current?.id === id) return;
  closeSession();
  history.replaceState(null, "", `#${id}`);  // a link to the page opens this session again
  for (const row of document.querySelectorAll("#sessions tbody tr")) row.classList.toggle("selected", row.dataset.id === id);
  $("session").hidden = false;
  $("events").replaceChildren();
  $("token").value = localStorage.getItem(tokenKey(id)) ?? "";
  $("pick-status").textContent = "";
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const base = `${scheme}://${location.host}${api}/sessions/${id}`;
  current = { id, lastSeq: 0, roles: new Map(), stats: new StatsTracker(60), fps: new Series(60) };
  $("private-box").hidden = true;
  $("viewer-token").value = localStorage.getItem(viewerTokenKey(id)) ?? "";
  // A private session the list named, and no token for it: nothing to ask the coordinator yet.
  if (privateSessions.has(id) && !readToken(id)) {
    privateWithoutToken(id, 401);
    return;
  }
  // The event stream resumes after the last event listed, so a reconnect neither repeats nor loses any.
  const session = current;
  // A private session's streams take its token in the query (a browser cannot set their headers).
  const token = (sep) => (readToken(id) ? `${sep}token=${encodeURIComponent(readToken(id))}` : "");
  current.events = new LiveSocket("event stream", () => `${base}/events?after=${session.lastSeq}${token("&")}`, { onMessage: onEvent });
  current.frames = new LiveSocket("frame stream", () => `${base}/frames${token("?")}`, { binary: true, onOpen: () => sendViewNow(), onMessage: onFrameMessage });
  current.fpsTimer = setInterval(() => {
    current.fps.push(observer.rate.rate(performance.now()));
    drawStats();
  }, 1000);
  showSession(id).catch((error) => {
    if (error.status === 404) sessionGone(id, "is not on this coordinator");
    else if (error.status === 401 || error.status === 403) privateWithoutToken(id, error.status);
    else $("partition").textContent = error.message;
  });
}

/// A private session this page has no (right) token for: its streams stop until one is given.
function privateWithoutToken(id, status) {
  current.events?.stop();
  current.frames?.stop();
  $("private-box").hidden = false;
  $("private-status").textContent = status === 401 ? "Enter its viewer token to watch it." : "That token does not open this session.";
  $("partition").textContent = "";
}

// ---- stats charts: sparklines on canvases, one line per peer

const kPeerColours = ["#2f6fd6", "#e07020", "#2a9d55", "#9b4dca", "#c23b52", "#6b7280"];

function drawChart(canvas, lines, format) {
  const ctx = canvas.getContext("2d");
  const { width, height } = canvas;
  ctx.clearRect(0, 0, width, height);
  ctx.strokeStyle = "#d8dde8";
  ctx.strokeRect(0.5, 0.5, width - 1, height - 1);
  const range = chartRange(lines.map((l) => l.values));
  ctx.lineWidth = 1.5;
  for (const line of lines) {
    const points = sparklinePoints(line.values, width - 4, height - 6, range, 60);
    ctx.strokeStyle = line.colour;
    ctx.beginPath();
    points.forEach(([x, y], i) => (i ? ctx.lineTo(x + 2, y + 3) : ctx.moveTo(x + 2, y + 3)));
    ctx.stroke();
    if (points.length) {  // the newest sample as a dot: also what shows of a series of one
      const [x, y] = points[points.length - 1];
      ctx.fillStyle = line.colour;
      ctx.fillRect(x, y + 1, 4, 4);
    }
  }
  ctx.fillStyle = "#6b7280";
  ctx.font = "10px system-ui, sans-serif";
  ctx.fillText(format(range.max), 4, 11);
  const legend = canvas.nextElementSibling;
  legend.replaceChildren(...lines.map((line) => {
    const span = document.createElement("span");
    span.style.color = line.colour;
    const last = line.values.length ? format(line.values[line.values.length - 1]) : "…";
    span.textContent = `${line.label}: ${last}`;
    return span;
  }));
}

function drawStats() {
  if (!current) return;
  const perPeer = (quantity, scale = 1) => current.stats.series(quantity).map(([id, s]) => ({
    label: `peer ${id}${current.roles.has(id) ? ` (${current.roles.get(id)})` : ""}`,
    colour: kPeerColours[(id - 1) % kPeerColours.length],  // by id: a peer keeps its colour as others come and go
    values: scale === 1 ? s.values() : s.values().map((v) => v * scale),
  }));
  drawChart($("chart-steps"), perPeer("steps"), (v) => v.toFixed(0));
  drawChart($("chart-realtime"), perPeer("realtime"), (v) => v.toFixed(2));
  drawChart($("chart-bandwidth"), perPeer("bandwidth", 1 / 1000), (v) => v.toFixed(0));
  drawChart($("chart-fps"), [{ label: "this page", colour: kPeerColours[0], values: current.fps.values() }], (v) => v.toFixed(1));
  // Only the peers that estimate: a viewer integrates nothing, a fixed-step method estimates nothing.
  const errors = perPeer("error").filter((line) => line.values.length);
  // Small where the step is held by stability rather than accuracy: in powers of ten.
  drawChart($("chart-error"), errors, (v) => (v === 0 ? "0" : v.toExponential(1)));
  if (!errors.length) $("chart-error").nextElementSibling.textContent = "no estimate yet (fixed-step methods make none)";
}

// ---- the observer view: frames in, views and picks out

const observer = {
  view: defaultView(),
  throttle: new Throttle(kViewIntervalMs),
  sendTimer: null,
  rate: new RateMeter(2000),
  received: 0,
  renderer: null,
  paused: false,       // the tab is hidden: the server was told to stop
  shown: null,         // the metadata of the frame on screen
  shownUrl: null,      // its Blob URL, revoked when the next one is on screen
  loading: null,       // {meta, url} being decoded by the <img>
  queued: null,        // the newest frame that arrived while one was decoding (older ones are dropped)
  press: null,         // {x, y, t, travel, last} while a button is down on the picture
};

function resetPicture() {
  const img = $("frame");
  img.removeAttribute("src");
  delete img.dataset.meta;
  delete img.dataset.metaSrc;
  for (const url of [observer.shownUrl, observer.loading?.url]) if (url) URL.revokeObjectURL(url);
  Object.assign(observer, { shown: null, shownUrl: null, loading: null, queued: null, received: 0, renderer: null, paused: false });
  observer.rate = new RateMeter(2000);
  $("no-frame").hidden = false;
  $("observer").dataset.received = "0";
  $("frame-status").textContent = "no frames yet";
  $("renderer-status").textContent = "…";
}

function showRenderer(peer) {
  observer.renderer = peer;
  $("renderer-status").textContent = rendererStatus(peer) + (observer.paused ? "; paused while this tab is hidden" : "");
  $("no-frame").textContent = peer === null || peer === undefined
    ? "no peer renders this session: frames come from a viewer peer of a scene that is observed"
    : "waiting for frames…";
}

function decodeFrame(frame) {
  const url = URL.createObjectURL(new Blob([frame.jpeg], { type: "image/jpeg" }));
  observer.loading = { meta: frame.meta, url };
  $("frame").src = url;
}

function onPictureDecoded(ok) {
  const img = $("frame");
  const done = observer.loading;
  observer.loading = null;
  if (done) {
    if (ok) {
      if (observer.shownUrl) URL.revokeObjectURL(observer.shownUrl);
      observer.shownUrl = done.url;
      observer.shown = done.meta;
      // The src moves on to the next frame before it is decoded: metaSrc says which picture the
      // metadata describes (what a reader of both, a test, checks first).
      img.dataset.meta = JSON.stringify(done.meta);
      img.dataset.metaSrc = done.url;
      $("no-frame").hidden = true;
      $("frame-status").textContent = `${frameStatus(done.meta, observer.rate.rate(performance.now()))}; ${observer.received} received`;
    } else {
      URL.revokeObjectURL(done.url);
    }
  }
  if (observer.queued) {
    const next = observer.queued;
    observer.queued = null;
    decodeFrame(next);
  }
}

function onFrameMessage(message, stream) {
  if (typeof message.data !== "string") {
    const frame = parseFrameMessage(message.data);
    if (frame.error) {
      $("frame-status").textContent = frame.error;
      return;
    }
    observer.received++;
    observer.rate.add(performance.now());
    $("observer").dataset.received = String(observer.received);
    if (observer.loading) observer.queued = frame;
    else decodeFrame(frame);
    return;
  }
  const m = JSON.parse(message.data);
  if (m.type === "hello") {
    stream.recovered();
    showRenderer(m.renderer);
  } else if (m.type === "view" || m.type === "renderer") {
    showRenderer(m.type === "view" ? m.renderer : m.peer);
  } else if (m.type === "paused") {
    showRenderer(observer.renderer);
  } else if (m.type === "error") {
    $("frame-status").textContent = `the coordinator refused the view: ${m.field ? `${m.field}: ` : ""}${m.message}`;
  } else if (m.type === "dropped") {
    $("frame-status").textContent = `${m.count} messages dropped: this page read too slowly`;
  }
}

/// Sends the view now, unless the tab is hidden (the server then draws nothing for this page).
function sendViewNow() {
  clearTimeout(observer.sendTimer);
  observer.sendTimer = null;
  if (!current || document.visibilityState === "hidden") return;
  if (current.frames?.send(JSON.stringify({ type: "view", view: observer.view }))) {
    observer.throttle.sent(performance.now());
    observer.paused = false;
  }
}

/// Sends the view within the throttle: the latest view wins, the last one always goes out.
function scheduleView() {
  if (observer.sendTimer !== null) return;
  const wait = observer.throttle.request(performance.now());
  if (wait === 0) sendViewNow();
  else observer.sendTimer = setTimeout(sendViewNow, wait);
}

function setView(view) {
  observer.view = clampView(view);
  scheduleView();
}

function fitToPage() {
  const size = fitPicture(document.querySelector("main").clientWidth - 48);  // main's padding
  const img = $("frame");
  img.width = size.width;
  img.height = size.height;
  if (size.width !== observer.view.width || size.height !== observer.view.height) setView({ ...observer.view, ...size });
}

async function poke(pixel) {
  const status = $("pick-status");
  const token = $("token").value.trim();
  if (!token) {
    status.textContent = "A poke needs the session's owner token (or a peer's): paste it above; `membrane-peer host` prints it, and this page keeps the tokens of sessions it created.";
    return;
  }
  const controls = pokeControls($("poke-force").value, $("poke-radius").value, $("poke-duration").value);
  if (controls.error) {
    status.textContent = controls.error;
    return;
  }
  const body = pickRequest(observer.shown.spec, pixel, controls.value);
  status.textContent = `poking at (${pixel.x}, ${pixel.y})…`;
  try {
    const reply = await sendJson("POST", `${api}/sessions/${current.id}/picks`, body, token);
    if (reply.status === 202) status.textContent = `pick ${reply.json.pick} at (${pixel.x}, ${pixel.y}) sent to peer ${reply.json.renderer}`;
    else if (reply.status === 409) status.textContent = "Not poked: no peer renders this session, and a pick needs the renderer to find the surface under the pixel.";
    else if (reply.status === 401 || reply.status === 403) status.textContent = `Not poked: the token is not this session's (${reply.status}).`;
    else status.textContent = `Not poked (${reply.status}): ${reply.json?.error ? `${reply.json.error.field ?? ""} ${reply.json.error.message}` : "no reason given"}`;
  } catch (error) {
    status.textContent = `Not poked: ${error.message}`;
  }
}

function setupPrivateSessions() {
  $("viewer-token").addEventListener("change", () => {
    if (!current) return;
    const id = current.id;
    const token = $("viewer-token").value.trim();
    if (token) localStorage.setItem(viewerTokenKey(id), token);
    else localStorage.removeItem(viewerTokenKey(id));
    closeSession();
    openSession(id);
  });
}

function setupObserver() {
  const img = $("frame");
  img.addEventListener("load", () => onPictureDecoded(true));
  img.addEventListener("error", () => onPictureDecoded(false));
  img.addEventListener("dragstart", (event) => event.preventDefault());
  img.addEventListener("pointerdown", (event) => {
    if (event.button !== 0) return;
    img.setPointerCapture(event.pointerId);
    observer.press = { x: event.clientX, y: event.clientY, t: performance.now(), travel: 0, last: { x: event.clientX, y: event.clientY } };
  });
  img.addEventListener("pointermove", (event) => {
    const press = observer.press;
    if (!press) return;
    const dx = event.clientX - press.last.x, dy = event.clientY - press.last.y;
    press.travel += Math.hypot(dx, dy);
    press.last = { x: event.clientX, y: event.clientY };
    if (press.travel > 4) setView({ ...observer.view, camera: orbit(observer.view.camera, dx, dy, img.clientHeight) });
  });
  const release = (event, cancelled) => {
    const press = observer.press;
    observer.press = null;
    if (!press || cancelled) return;
    const up = { x: event.clientX, y: event.clientY, t: performance.now() };
    if (!isClick(press, up, press.travel) || !observer.shown) return;
    const rect = img.getBoundingClientRect();
    const pixel = toFramePixel(event.clientX - rect.left, event.clientY - rect.top, rect, observer.shown.spec);
    if (pixel) poke(pixel);
  };
  img.addEventListener("pointerup", (event) => release(event, false));
  img.addEventListener("pointercancel", (event) => release(event, true));
  img.addEventListener("wheel", (event) => {
    event.preventDefault();  // the wheel zooms the picture, not the page
    setView({ ...observer.view, camera: zoom(observer.view.camera, wheelPixels(event.deltaY, event.deltaMode, innerHeight)) });
  }, { passive: false });
  $("tint").addEventListener("change", (event) => setView({ ...observer.view, tint: event.target.checked }));
  $("token").addEventListener("input", (event) => {
    if (!current) return;
    const token = event.target.value.trim();
    if (token) localStorage.setItem(tokenKey(current.id), token);
    else localStorage.removeItem(tokenKey(current.id));
  });
  // A hidden tab asks for nothing: the renderer draws only views someone watches.
  document.addEventListener("visibilitychange", () => {
    if (!current) return;
    if (document.visibilityState === "hidden") {
      clearTimeout(observer.sendTimer);
      observer.sendTimer = null;
      if (current.frames?.send(JSON.stringify({ type: "pause" }))) observer.paused = true;
    } else {
      sendViewNow();
    }
  });
  addEventListener("resize", fitToPage);
  fitToPage();
}

setupCreateForm();
setupPrivateSessions();
setupObserver();
poll();
if (/^#[0-9a-f]{16}$/.test(location.hash)) openSession(location.hash.slice(1));
