// The observer view's logic, without the DOM: the frame message, the orbit camera and its limits,
// click or drag, display-to-frame pixels, send throttling, reconnect backoff, rates and sparkline
// bookkeeping, the peer commands a created session needs. app.js wires these to the page;
// tests/browser/observer_logic_test.mjs tests them under node.
//
// The view and the frame message are protocol/include/membrane/protocol/frame.hpp's; the limits
// below are its constants (the coordinator refuses a view outside them and changes nothing).

export const viewLimits = Object.freeze({
  width: [16, 1920],
  height: [16, 1080],
  quality: [1, 100],
  elevation: [-1.55, 1.55],  // rad, short of the poles (the camera's up vector)
  distance: [1.05, 100],     // bounding radii: just outside the surface's bounding sphere
  fov_deg: [5, 120],
});

export function defaultView() {
  return { width: 640, height: 480, quality: 80, tint: false,
    camera: { azimuth: 0.6, elevation: 0.3, distance: 3, fov_deg: 40 } };
}

export function clamp(value, lo, hi) {
  return Math.min(hi, Math.max(lo, value));
}

/// Azimuth in (-pi, pi]: any finite value is valid, but a long drag should not grow it unbounded.
export function wrapAngle(a) {
  const turn = 2 * Math.PI;
  const wrapped = a - turn * Math.floor((a + Math.PI) / turn);
  return wrapped === -Math.PI ? Math.PI : wrapped;
}

/// A copy of `view` inside the limits (integers where the protocol wants integers).
export function clampView(view) {
  const L = viewLimits;
  const c = view.camera;
  return {
    width: Math.round(clamp(view.width, ...L.width)),
    height: Math.round(clamp(view.height, ...L.height)),
    quality: Math.round(clamp(view.quality, ...L.quality)),
    tint: Boolean(view.tint),
    camera: {
      azimuth: wrapAngle(c.azimuth),
      elevation: clamp(c.elevation, ...L.elevation),
      distance: clamp(c.distance, ...L.distance),
      fov_deg: clamp(c.fov_deg, ...L.fov_deg),
    },
  };
}

/// The camera after a drag of (dx, dy) CSS pixels over a picture `pictureHeight` pixels tall:
/// the full height turns the camera by pi, so the surface follows the pointer. Dragging right
/// turns the surface right (the camera's azimuth goes down), dragging down tips its top towards
/// the viewer (the camera rises).
export function orbit(camera, dx, dy, pictureHeight) {
  const radiansPerPixel = Math.PI / Math.max(1, pictureHeight);
  return {
    ...camera,
    azimuth: wrapAngle(camera.azimuth - dx * radiansPerPixel),
    elevation: clamp(camera.elevation + dy * radiansPerPixel, ...viewLimits.elevation),
  };
}

/// A wheel event's vertical delta in pixels, whatever its deltaMode (0 pixels, 1 lines, 2 pages).
export function wheelPixels(deltaY, deltaMode, pageHeight = 800) {
  if (deltaMode === 1) return deltaY * 16;
  if (deltaMode === 2) return deltaY * pageHeight;
  return deltaY;
}

/// The camera after `wheelPx` of wheel (positive: away from the surface). Exponential, so each
/// notch changes the distance by the same factor near the surface and far from it.
export function zoom(camera, wheelPx) {
  return { ...camera, distance: clamp(camera.distance * Math.exp(wheelPx * 0.0015), ...viewLimits.distance) };
}

/// Whether a press at `down` and release at `up` ({x, y} in pixels, t in ms) is a click (a poke)
/// rather than a drag (an orbit): it moved at most `slopPx` in all (`travelPx`, the path's length,
/// so a drag that comes back is still a drag) and took at most `maxMs`.
export function isClick(down, up, travelPx, { slopPx = 4, maxMs = 800 } = {}) {
  const moved = Math.max(travelPx, Math.hypot(up.x - down.x, up.y - down.y));
  return moved <= slopPx && up.t - down.t <= maxMs;
}

/// The frame pixel under (offsetX, offsetY), a point in an element displayed at
/// `displayed` {width, height} CSS pixels that shows a frame of `frame` {width, height} pixels
/// stretched to fill it; null outside. Pixel (0, 0) is the top-left one, as picks want.
export function toFramePixel(offsetX, offsetY, displayed, frame) {
  if (!(displayed.width > 0 && displayed.height > 0)) return null;
  if (offsetX < 0 || offsetY < 0 || offsetX >= displayed.width || offsetY >= displayed.height) return null;
  return {
    x: Math.min(frame.width - 1, Math.floor((offsetX * frame.width) / displayed.width)),
    y: Math.min(frame.height - 1, Math.floor((offsetY * frame.height) / displayed.height)),
  };
}

/// The picture's size for `availableWidth` CSS pixels: 4:3, as wide as fits up to `maxWidth`,
/// inside the view's limits (the frame is then drawn 1:1 with the page's pixels).
export function fitPicture(availableWidth, maxWidth = 640) {
  const width = Math.round(clamp(Math.floor(availableWidth), viewLimits.width[0], Math.min(maxWidth, viewLimits.width[1])));
  const height = Math.round(clamp(Math.round((width * 3) / 4), ...viewLimits.height));
  return { width, height };
}

const kMagic = [0x4d, 0x46, 0x52, 0x31];  // "MFR1"
const kMaxMetaBytes = 4096;              // protocol::kMaxFrameMetaBytes
const utf8 = new TextDecoder("utf-8", { fatal: true });

/// Decodes one binary frame message:
///   offset 0  4 bytes  "MFR1"
///   offset 4  u32 LE   n, the metadata's length
///   offset 8  n bytes  UTF-8 JSON metadata
///   offset 8+n         the JPEG (FF D8 ...) to the end
/// Returns {meta, jpeg} (jpeg a Uint8Array view into `buffer`, no copy) or {error} for bytes that
/// are not one; never throws.
export function parseFrameMessage(buffer) {
  const bytes = buffer instanceof Uint8Array ? buffer : new Uint8Array(buffer);
  if (bytes.length < 8) return { error: `frame: ${bytes.length} bytes, shorter than the 8-byte header` };
  for (let i = 0; i < 4; i++) {
    if (bytes[i] !== kMagic[i]) return { error: "frame: bad magic (not MFR1)" };
  }
  const n = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength).getUint32(4, true);
  if (n > kMaxMetaBytes || n > bytes.length - 8) {
    return { error: `frame: metadata length ${n} does not fit the message of ${bytes.length} bytes` };
  }
  let meta;
  try {
    meta = JSON.parse(utf8.decode(bytes.subarray(8, 8 + n)));
  } catch (error) {
    return { error: `frame: metadata is not UTF-8 JSON (${error.message})` };
  }
  if (meta === null || typeof meta !== "object" || Array.isArray(meta)) return { error: "frame: metadata is not an object" };
  for (const key of ["view", "frame", "step", "time"]) {
    if (typeof meta[key] !== "number") return { error: `frame: metadata has no number ${key}` };
  }
  const spec = meta.spec;
  if (!spec || typeof spec.width !== "number" || typeof spec.height !== "number" || !spec.camera) {
    return { error: "frame: metadata has no spec (the view drawn)" };
  }
  const jpeg = bytes.subarray(8 + n);
  if (jpeg.length < 2 || jpeg[0] !== 0xff || jpeg[1] !== 0xd8) return { error: "frame: no JPEG after the metadata" };
  return { meta, jpeg };
}

/// Events per second over the last `windowMs` (frames received, say). Keeps only the window's
/// times, so it stays small however long the page runs.
export class RateMeter {
  constructor(windowMs = 2000) {
    this.windowMs = windowMs;
    this.times = [];
  }

  add(t) {
    this.times.push(t);
    this.trim(t);
  }

  rate(t) {
    this.trim(t);
    return (this.times.length * 1000) / this.windowMs;
  }

  trim(t) {
    let drop = 0;
    while (drop < this.times.length && this.times[drop] <= t - this.windowMs) drop++;
    if (drop) this.times.splice(0, drop);
  }
}

/// The last `capacity` samples of one quantity, oldest first.
export class Series {
  constructor(capacity = 60) {
    this.capacity = capacity;
    this.samples = [];
  }

  push(value) {
    this.samples.push(value);
    if (this.samples.length > this.capacity) this.samples.shift();
  }

  values() {
    return this.samples;
  }

  last() {
    return this.samples.length ? this.samples[this.samples.length - 1] : undefined;
  }
}

/// The range a chart of these series spans: from 0 (rates are never negative and a chart that
/// starts at 0 does not magnify noise) to the largest sample, never an empty range.
export function chartRange(seriesList) {
  let max = 0;
  for (const s of seriesList) for (const v of s) if (Number.isFinite(v)) max = Math.max(max, v);
  return { min: 0, max: max > 0 ? max * 1.1 : 1 };
}

/// Polyline points of `values` in a `width` x `height` box (y down, as a canvas), the newest at
/// the right edge and `capacity` samples across: a series fills in from the right as it grows.
export function sparklinePoints(values, width, height, range, capacity = values.length) {
  const span = range.max - range.min || 1;
  const step = capacity > 1 ? width / (capacity - 1) : 0;
  const offset = capacity - values.length;
  return values.map((v, i) => [(offset + i) * step, height - (clamp(v, range.min, range.max) - range.min) / span * height]);
}

/// Rates from peers' heartbeat stats, which carry running totals: each peer's step rate
/// (steps/s), realtime factor (simulated s per wall s) and traffic (bytes/s in and out), over the
/// wall time between two of its stats events (the coordinator's timestamps, not when this page
/// happened to read them), and the integrator's mean error estimate over the steps in between.
export class StatsTracker {
  constructor(capacity = 60) {
    this.capacity = capacity;
    this.peers = new Map();  // peer id -> {last: {stats, t}, steps, realtime, bandwidth, error: Series}
  }

  /// Records one stats event (tMs: its time in ms); returns the new rates or null for the first
  /// sample of a peer, a counter that went back (the peer restarted) or no time elapsed.
  add(peerId, stats, tMs) {
    let peer = this.peers.get(peerId);
    if (!peer) {
      peer = { last: null, steps: new Series(this.capacity), realtime: new Series(this.capacity), bandwidth: new Series(this.capacity),
        error: new Series(this.capacity) };
      this.peers.set(peerId, peer);
    }
    const last = peer.last;
    peer.last = { stats, t: tMs };
    if (!last) return null;
    const dt = (tMs - last.t) / 1000;
    const traffic = (s) => (s.bytes_in ?? 0) + (s.bytes_out ?? 0);
    const dSteps = stats.steps - last.stats.steps;
    const dSimulated = stats.simulated_s - last.stats.simulated_s;
    const dBytes = traffic(stats) - traffic(last.stats);
    if (!(dt > 0) || dSteps < 0 || dSimulated < 0 || dBytes < 0) return null;
    const rates = { steps: dSteps / dt, realtime: dSimulated / dt, bandwidth: dBytes / dt };
    peer.steps.push(rates.steps);
    peer.realtime.push(rates.realtime);
    peer.bandwidth.push(rates.bandwidth);
    // The integrator's error estimate: the mean error norm (over the tolerance) of the steps
    // taken in between, from running totals; none from a peer with a fixed step or none taken.
    const dError = stats.error_sum - last.stats.error_sum;
    if (dSteps > 0 && dError >= 0) {
      rates.error = dError / dSteps;
      peer.error.push(rates.error);
    }
    return rates;
  }

  /// [peer id, Series] of one quantity ("steps", "realtime", "bandwidth", "error"), by peer id.
  series(quantity) {
    return [...this.peers.entries()].sort((a, b) => a[0] - b[0]).map(([id, p]) => [id, p[quantity]]);
  }

  forget(peerId) {
    this.peers.delete(peerId);
  }
}

/// Milliseconds to wait before reconnect attempt `attempt` (0 for the first): doubling from
/// `baseMs` to at most `maxMs`, so a coordinator that is gone for long is asked every few seconds.
export function backoffMs(attempt, { baseMs = 500, maxMs = 8000 } = {}) {
  return Math.min(maxMs, baseMs * 2 ** Math.min(attempt, 30));
}

/// Rate limit for view messages: at most one per `intervalMs`, the latest wins. `request(now)`
/// says how long to wait before sending (0: now); the caller sends and calls `sent(now)`.
export class Throttle {
  constructor(intervalMs = 50) {
    this.intervalMs = intervalMs;
    this.lastSent = -Infinity;
  }

  request(now) {
    return Math.max(0, this.lastSent + this.intervalMs - now);
  }

  sent(now) {
    this.lastSent = now;
  }
}

/// The body of POST /picks for a click at frame pixel `pixel` on a frame drawn with view `spec`
/// (the frame's own view, not the one asked for since: the click aims at what was shown).
export function pickRequest(spec, pixel, { force_n, radius_m, duration_s }) {
  return { view: spec, x: pixel.x, y: pixel.y, force_n, radius_m, duration_s };
}

/// Checks the poke controls: {value} or {error} naming the input.
export function pokeControls(force, radius, duration) {
  const f = Number(force), r = Number(radius), d = Number(duration);
  if (!Number.isFinite(f) || f === 0) return { error: "force must be a number other than 0 (N; positive presses in)" };
  if (!(r > 0)) return { error: "radius must be a positive number (m)" };
  if (!(d > 0)) return { error: "duration must be a positive number (s)" };
  return { value: { force_n: f, radius_m: r, duration_s: d } };
}

/// One status line for a frame: what the picture shows and how fast frames come.
export function frameStatus(meta, framesPerSecond) {
  const renderMs = typeof meta.render_ms === "number" ? meta.render_ms.toFixed(1) : "?";
  return `${framesPerSecond.toFixed(1)} frames/s, frame ${meta.frame}, step ${meta.step}, ` +
    `t = ${meta.time.toFixed(2)} s, level ${meta.level_drawn} (${meta.triangles} triangles), ` +
    `render ${renderMs} ms, partition ${meta.partition_version}, ${meta.pokes} pokes`;
}

export function rendererStatus(peer) {
  return peer === null || peer === undefined ? "no peer renders this session" : `rendered by peer ${peer}`;
}

function shellQuote(s) {
  return /^[A-Za-z0-9_./:@%+=,-]+$/.test(s) ? s : `'${String(s).replace(/'/g, "'\\''")}'`;
}

/// The commands that bring a session a browser created to life: a browser cannot start
/// processes. One process per peer the scene expects (its `peers.roles`, default two actors and a
/// viewer); the first to join a sphere scene's session makes its geometry and uploads it.
export function peerCommands({ url, session, token, roles = ["actor", "actor", "viewer"] }) {
  const lines = [];
  for (const role of roles) {
    lines.push(`membrane-peer join --coordinator ${shellQuote(url)} --session ${session} --token ${token}` +
      (role === "viewer" ? " --role viewer" : ""));
  }
  return lines;
}
