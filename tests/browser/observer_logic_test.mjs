// The observer view's logic (webui/observer.js) under node, no browser: the frame message
// decoder against hostile bytes, the orbit camera staying inside the protocol's limits, click or
// drag, display-to-frame pixels, the throttle, backoff, rates from running totals, sparkline
// geometry, and that the bundled scene is scenes/observed-sphere.json.
//
// Usage: node --test observer_logic_test.mjs
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";

import {
  RateMeter, Series, StatsTracker, Throttle, backoffMs, chartRange, clampView, defaultView, fitPicture, isClick, orbit,
  parseFrameMessage, peerCommands, pickRequest, pokeControls, sparklinePoints, toFramePixel, viewLimits, wheelPixels,
  wrapAngle, zoom,
} from "../../webui/observer.js";
import { bundledScenes, observedSphere } from "../../webui/scenes.js";

/// A frame message as protocol::encodeFrame writes it.
function encodeFrame(meta, jpeg = [0xff, 0xd8, 0xff, 0xe0, 1, 2, 3, 0xff, 0xd9]) {
  const metaBytes = new TextEncoder().encode(typeof meta === "string" ? meta : JSON.stringify(meta));
  const out = new Uint8Array(8 + metaBytes.length + jpeg.length);
  out.set([0x4d, 0x46, 0x52, 0x31]);
  new DataView(out.buffer).setUint32(4, metaBytes.length, true);
  out.set(metaBytes, 8);
  out.set(jpeg, 8 + metaBytes.length);
  return out.buffer;
}

const sampleMeta = {
  view: 1, frame: 7, step: 120, time: 1.25, partition_version: 3, level_drawn: 6, triangles: 16384, pokes: 2,
  render_ms: 12.5, spec: defaultView(),
};

test("a frame message round-trips: metadata and the JPEG's bytes, without a copy", () => {
  const buffer = encodeFrame(sampleMeta);
  const frame = parseFrameMessage(buffer);
  assert.equal(frame.error, undefined);
  assert.deepEqual(frame.meta, sampleMeta);
  assert.deepEqual([...frame.jpeg], [0xff, 0xd8, 0xff, 0xe0, 1, 2, 3, 0xff, 0xd9]);
  assert.equal(frame.jpeg.buffer, buffer);
});

test("hostile frame messages are errors, never exceptions", () => {
  const good = new Uint8Array(encodeFrame(sampleMeta));
  const cases = {
    empty: new Uint8Array(0),
    "header only": good.slice(0, 8),
    "bad magic": Uint8Array.from(good, (b, i) => (i === 3 ? 0x32 : b)),
    "length past the end": (() => { const b = good.slice(); new DataView(b.buffer).setUint32(4, good.length, true); return b; })(),
    "length over 4096": (() => { const b = good.slice(); new DataView(b.buffer).setUint32(4, 5000, true); return b; })(),
    "length 0xffffffff": (() => { const b = good.slice(); new DataView(b.buffer).setUint32(4, 0xffffffff, true); return b; })(),
    "not JSON": new Uint8Array(encodeFrame("{not json")),
    "JSON array": new Uint8Array(encodeFrame("[1,2]")),
    "JSON null": new Uint8Array(encodeFrame("null")),
    "bad UTF-8": new Uint8Array(encodeFrame(String.fromCharCode(0xff))).map((b, i) => (i === 8 ? 0xff : b)),
    "no frame number": new Uint8Array(encodeFrame({ ...sampleMeta, frame: "7" })),
    "no spec": new Uint8Array(encodeFrame({ ...sampleMeta, spec: undefined })),
    "no JPEG": new Uint8Array(encodeFrame(sampleMeta, [])),
    "not a JPEG": new Uint8Array(encodeFrame(sampleMeta, [0x89, 0x50, 0x4e, 0x47])),
  };
  for (const [name, bytes] of Object.entries(cases)) {
    const frame = parseFrameMessage(bytes);
    assert.match(frame.error ?? "", /^frame: /, name);
    assert.equal(frame.meta, undefined, name);
  }
  // Every cut before the JPEG's first two bytes is refused too (the JPEG's own end is the
  // image decoder's to check).
  const jpegAt = good.length - 9;
  for (let n = 0; n < jpegAt + 2; n++) assert.ok(parseFrameMessage(good.slice(0, n)).error, `cut at ${n}`);
});

test("a frame inside a larger buffer (a Uint8Array view) decodes at its offset", () => {
  const inner = new Uint8Array(encodeFrame(sampleMeta));
  const outer = new Uint8Array(inner.length + 10);
  outer.set(inner, 5);
  assert.deepEqual(parseFrameMessage(outer.subarray(5, 5 + inner.length)).meta, sampleMeta);
});

test("the default view is the protocol's", () => {
  assert.deepEqual(defaultView(), { width: 640, height: 480, quality: 80, tint: false,
    camera: { azimuth: 0.6, elevation: 0.3, distance: 3, fov_deg: 40 } });
  assert.deepEqual(clampView(defaultView()), defaultView());
});

test("clampView keeps every field inside the coordinator's limits", () => {
  const wild = { width: 5000.4, height: 2, quality: 0, tint: 1,
    camera: { azimuth: 100, elevation: -9, distance: 0.2, fov_deg: 500 } };
  const v = clampView(wild);
  assert.deepEqual([v.width, v.height, v.quality, v.tint], [1920, 16, 1, true]);
  assert.equal(v.camera.elevation, -1.55);
  assert.equal(v.camera.distance, 1.05);
  assert.equal(v.camera.fov_deg, 120);
  assert.ok(Math.abs(v.camera.azimuth - wrapAngle(100)) < 1e-12);
  assert.equal(clampView({ ...wild, camera: { ...wild.camera, distance: 1e9, fov_deg: 1 } }).camera.distance, 100);
  assert.equal(clampView({ ...wild, camera: { ...wild.camera, fov_deg: 1 } }).camera.fov_deg, 5);
});

test("wrapAngle maps any angle to (-pi, pi] and keeps its direction", () => {
  for (const a of [-20, -Math.PI, -1, 0, 1, Math.PI, 3 * Math.PI, 20]) {
    const w = wrapAngle(a);
    assert.ok(w > -Math.PI && w <= Math.PI, `${a} -> ${w}`);
    assert.ok(Math.abs(Math.cos(w) - Math.cos(a)) < 1e-12 && Math.abs(Math.sin(w) - Math.sin(a)) < 1e-12, `${a}`);
  }
});

test("orbit: a drag of the picture's height turns by pi; elevation stops short of the poles", () => {
  const c = defaultView().camera;
  const right = orbit(c, 240, 0, 480);
  assert.ok(Math.abs(right.azimuth - (c.azimuth - Math.PI / 2)) < 1e-12, "dragging right turns the surface right");
  assert.equal(right.elevation, c.elevation);
  assert.equal(right.distance, c.distance);
  const down = orbit(c, 0, 48, 480);
  assert.ok(Math.abs(down.elevation - (c.elevation + Math.PI / 10)) < 1e-12);
  assert.equal(orbit(c, 0, 10000, 480).elevation, viewLimits.elevation[1]);
  assert.equal(orbit(c, 0, -10000, 480).elevation, viewLimits.elevation[0]);
  // Many drags round and round keep the azimuth bounded.
  let spun = c;
  for (let i = 0; i < 1000; i++) spun = orbit(spun, 480, 0, 480);
  assert.ok(Math.abs(spun.azimuth) <= Math.PI);
  // Back and forth comes back.
  const back = orbit(orbit(c, 37, 11, 480), -37, -11, 480);
  assert.ok(Math.abs(back.azimuth - c.azimuth) < 1e-12 && Math.abs(back.elevation - c.elevation) < 1e-12);
});

test("zoom: the wheel scales the distance by a factor, clamped to 1.05 .. 100", () => {
  const c = defaultView().camera;
  const out = zoom(c, 100), back = zoom(out, -100);
  assert.ok(out.distance > c.distance);
  assert.ok(Math.abs(back.distance - c.distance) < 1e-12, "in and out by the same amount is the identity");
  assert.ok(Math.abs(zoom(c, 100).distance / c.distance - zoom({ ...c, distance: 10 }, 100).distance / 10) < 1e-12);
  assert.equal(zoom(c, -1e6).distance, 1.05);
  assert.equal(zoom(c, 1e6).distance, 100);
  assert.equal(wheelPixels(3, 1), 48);
  assert.equal(wheelPixels(1, 2, 700), 700);
  assert.equal(wheelPixels(-120, 0), -120);
});

test("click or drag: small, short presses click; anything that travelled or lingered drags", () => {
  const down = { x: 100, y: 100, t: 0 };
  assert.ok(isClick(down, { x: 101, y: 102, t: 150 }, 2.5));
  assert.ok(!isClick(down, { x: 110, y: 100, t: 150 }, 10), "moved away");
  assert.ok(!isClick(down, { x: 100, y: 100, t: 150 }, 40), "went and came back");
  assert.ok(!isClick(down, { x: 100, y: 100, t: 5000 }, 0), "held");
  assert.ok(isClick(down, { x: 108, y: 100, t: 150 }, 8, { slopPx: 10 }));
});

test("display pixels map to frame pixels whatever the element's CSS size", () => {
  const frame = { width: 640, height: 480 };
  assert.deepEqual(toFramePixel(320, 240, { width: 640, height: 480 }, frame), { x: 320, y: 240 });
  assert.deepEqual(toFramePixel(0, 0, { width: 640, height: 480 }, frame), { x: 0, y: 0 });
  assert.deepEqual(toFramePixel(639.9, 479.9, { width: 640, height: 480 }, frame), { x: 639, y: 479 });
  // Shown at half size, and stretched: the same place on the picture.
  assert.deepEqual(toFramePixel(160, 120, { width: 320, height: 240 }, frame), { x: 320, y: 240 });
  assert.deepEqual(toFramePixel(100, 50, { width: 1280, height: 240 }, frame), { x: 50, y: 100 });
  assert.deepEqual(toFramePixel(319.99, 239.99, { width: 320, height: 240 }, frame), { x: 639, y: 479 });
  // Outside, or an element with no size: no pixel.
  for (const [x, y] of [[-1, 10], [10, -0.5], [640, 10], [10, 480]]) {
    assert.equal(toFramePixel(x, y, { width: 640, height: 480 }, frame), null, `${x},${y}`);
  }
  assert.equal(toFramePixel(0, 0, { width: 0, height: 0 }, frame), null);
  // Every pixel a pick may name (0 <= x < width): the whole element maps inside.
  for (let x = 0; x < 320; x += 0.37) assert.ok(toFramePixel(x, 0, { width: 320, height: 240 }, frame).x < 640);
});

test("the picture fits the page at 4:3 up to 640x480, inside the limits", () => {
  assert.deepEqual(fitPicture(1200), { width: 640, height: 480 });
  assert.deepEqual(fitPicture(400), { width: 400, height: 300 });
  assert.deepEqual(fitPicture(-50), { width: 16, height: 16 });
  assert.deepEqual(fitPicture(3000, 4000), { width: 1920, height: 1080 });
});

test("throttle: one view per interval, the next waits for the rest of it", () => {
  const t = new Throttle(50);
  assert.equal(t.request(1000), 0);
  t.sent(1000);
  assert.equal(t.request(1010), 40);
  assert.equal(t.request(1050), 0);
  // Sending every time request says 0 over a second of requests every ms: at most 20 sends.
  const u = new Throttle(50);
  let sends = 0;
  for (let now = 0; now < 1000; now++) if (u.request(now) === 0) { u.sent(now); sends++; }
  assert.equal(sends, 20);
});

test("backoff doubles from 0.5 s to at most 8 s", () => {
  assert.deepEqual([0, 1, 2, 3, 4, 5, 6, 100].map((a) => backoffMs(a)), [500, 1000, 2000, 4000, 8000, 8000, 8000, 8000]);
  assert.equal(backoffMs(0, { baseMs: 1000 }), 1000);
});

test("rate meter counts the last window only, and forgets older times", () => {
  const m = new RateMeter(2000);
  for (let t = 0; t < 10000; t += 100) m.add(t);  // 10 per second
  assert.equal(m.rate(9950), 10);
  assert.ok(m.times.length <= 21);
  assert.equal(m.rate(20000), 0);
  assert.equal(m.times.length, 0);
});

test("series keep their last samples; sparklines span the box with the newest at the right", () => {
  const s = new Series(3);
  for (const v of [1, 2, 3, 4]) s.push(v);
  assert.deepEqual(s.values(), [2, 3, 4]);
  assert.equal(s.last(), 4);
  const range = chartRange([[0, 5], [10]]);
  assert.equal(range.min, 0);
  assert.ok(range.max >= 10);
  assert.deepEqual(chartRange([[], [0, 0]]), { min: 0, max: 1 }, "no empty range");
  const points = sparklinePoints([0, 5, 10], 100, 50, { min: 0, max: 10 }, 5);
  assert.deepEqual(points, [[50, 50], [75, 25], [100, 0]]);
  assert.deepEqual(sparklinePoints([20, -5], 10, 10, { min: 0, max: 10 }, 2), [[0, 0], [10, 10]], "clamped to the box");
});

test("stats tracker: rates from running totals over the events' own times, per peer", () => {
  const t = new StatsTracker(10);
  const stats = (steps, simulated, bytesIn, bytesOut) =>
    ({ steps, owned_tiles: 64, simulated_s: simulated, behind_s: 0, bytes_in: bytesIn, bytes_out: bytesOut, dropped: 0 });
  assert.equal(t.add(1, stats(100, 1, 1000, 2000), 10000), null, "the first sample has no rate");
  const r = t.add(1, stats(400, 2.5, 4000, 5000), 12000);
  assert.deepEqual(r, { steps: 150, realtime: 0.75, bandwidth: 3000 });
  assert.equal(t.add(2, stats(0, 0, 0, 0), 12000), null);
  assert.deepEqual(t.add(2, stats(10, 1, 100, 0), 13000), { steps: 10, realtime: 1, bandwidth: 100 });
  assert.deepEqual(t.series("steps").map(([id, s]) => [id, s.values()]), [[1, [150]], [2, [10]]]);
  // A peer that restarted (totals went back) gives no sample, then rates from its new totals.
  assert.equal(t.add(1, stats(5, 0.1, 10, 10), 14000), null);
  assert.deepEqual(t.add(1, stats(105, 1.1, 1010, 10), 15000), { steps: 100, realtime: 1, bandwidth: 1000 });
  assert.equal(t.add(1, stats(200, 2, 2000, 20), 15000), null, "no time elapsed");
  t.forget(2);
  assert.deepEqual(t.series("realtime").map(([id]) => id), [1]);
});

test("the integrator's error estimate is the mean error norm of the steps between two heartbeats", () => {
  const t = new StatsTracker(10);
  const stats = (steps, errorSum) => ({ steps, simulated_s: steps / 100, bytes_in: 0, bytes_out: 0, error_sum: errorSum });
  t.add(1, stats(100, 40), 1000);
  assert.equal(t.add(1, stats(300, 140), 2000).error, 0.5);  // 100 over 200 steps
  assert.equal(t.add(1, stats(300, 140), 3000).error, undefined, "no step taken: no estimate");
  // A fixed-step peer (no error_sum) charts no error but its other rates.
  const fixed = { steps: 10, simulated_s: 0.1, bytes_in: 0, bytes_out: 0 };
  t.add(2, fixed, 1000);
  const r = t.add(2, { ...fixed, steps: 20, simulated_s: 0.2 }, 2000);
  assert.equal(r.steps, 10);
  assert.equal(r.error, undefined);
  assert.deepEqual(t.series("error").map(([id, s]) => [id, s.values()]), [[1, [0.5]], [2, []]]);
});

test("a pick names the frame's own view, the pixel and the controls", () => {
  const spec = { ...defaultView(), tint: true };
  assert.deepEqual(pickRequest(spec, { x: 3, y: 4 }, { force_n: 1.5, radius_m: 0.12, duration_s: 0.4 }),
    { view: spec, x: 3, y: 4, force_n: 1.5, radius_m: 0.12, duration_s: 0.4 });
  assert.deepEqual(pokeControls("1.5", "0.12", "0.4"), { value: { force_n: 1.5, radius_m: 0.12, duration_s: 0.4 } });
  assert.deepEqual(pokeControls("-2", "0.1", "1").value.force_n, -2, "a negative force pulls out");
  for (const bad of [["", "0.1", "1"], ["0", "0.1", "1"], ["1", "0", "1"], ["1", "0.1", "-1"], ["x", "0.1", "1"]]) {
    assert.ok(pokeControls(...bad).error, JSON.stringify(bad));
  }
});

test("peer commands: one process per expected role (the first to join makes a sphere's geometry)", () => {
  const lines = peerCommands({ url: "http://127.0.0.1:8080", session: "0123456789abcdef", token: "t0k",
    roles: ["actor", "actor", "viewer"] });
  assert.equal(lines.length, 3);
  assert.equal(lines[0], "membrane-peer join --coordinator http://127.0.0.1:8080 --session 0123456789abcdef --token t0k");
  assert.equal(lines[1], lines[0]);
  assert.equal(lines[2], `${lines[0]} --role viewer`);
  assert.equal(peerCommands({ url: "u", session: "s", token: "t", roles: ["actor"] }).length, 1);
});

test("the bundled scene is scenes/observed-sphere.json", () => {
  const file = JSON.parse(readFileSync(new URL("../../scenes/observed-sphere.json", import.meta.url), "utf8"));
  assert.deepEqual(observedSphere, file);
  assert.equal(bundledScenes[0].scene, observedSphere);
  assert.equal(bundledScenes[0].scene.geometry.source, "sphere", "the page's commands rely on join making a sphere's geometry");
});
