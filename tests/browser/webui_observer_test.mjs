// The observer view in a real browser (Debian's Chromium through playwright-core), against real
// processes: a coordinator, two actors and a viewer of scenes/observed-sphere.json (without its
// scripted pokes). Frames arrive and advance, shown 1:1 from Blob URLs that do not pile up; a
// click pokes the surface at the clicked pixel with the controls' force (the picture changes
// there, more than on the surface far from it); the partition
// overlay tints the two actors' tiles; a drag orbits and the wheel zooms; a hidden tab stops
// frames and a visible one resumes them; the stats charts fill; the create form makes a session
// and keeps its token; the page says when the coordinator is gone and recovers when it is back;
// no page errors. Screenshots and the frames compared are left in WORKDIR, with the peers' logs.
//
// Usage: node webui_observer_test.mjs COORDINATOR PEER SOURCE_DIR WORKDIR
import { spawn } from "node:child_process";
import { createWriteStream, mkdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import path from "node:path";
import { isDeepStrictEqual } from "node:util";

let chromium;
try {
  ({ chromium } = await import("playwright-core"));
} catch {
  console.error("playwright-core is not installed: run `npm ci --prefix tests/browser` (bash .ci/test does)");
  process.exit(1);
}

const [coordinatorPath, peerPath, sourceDir, workDir] = process.argv.slice(2);
if (!coordinatorPath || !peerPath || !sourceDir || !workDir) {
  console.error("usage: node webui_observer_test.mjs COORDINATOR PEER SOURCE_DIR WORKDIR");
  process.exit(2);
}
rmSync(workDir, { recursive: true, force: true });
mkdirSync(workDir, { recursive: true });
// The main job's scene without its scripted pokes: the click's poke is then the only force, so
// the frames after it must change around the clicked pixel and stay still far from it.
const mainScene = JSON.parse(readFileSync(path.join(sourceDir, "scenes", "observed-sphere.json"), "utf8"));
const scenePath = path.join(workDir, "observed-sphere-quiet.json");
writeFileSync(scenePath, JSON.stringify({ ...mainScene, name: "observed-sphere-quiet", pokes: [] }, null, 2));
const kPeerSeconds = "100";  // longer than the test; every peer is killed at the end anyway

function fail(message) {
  throw new Error(message);
}

// Every process this test starts, killed at the end whatever happens.
const children = new Set();
function track(child, name) {
  children.add(child);
  child.on("exit", () => children.delete(child));
  child.name = name;
  return child;
}
function killAll(signal = "SIGTERM") {
  for (const child of children) child.kill(signal);
}
process.on("exit", () => killAll("SIGKILL"));
for (const signal of ["SIGINT", "SIGTERM"]) process.on(signal, () => process.exit(1));

/// A child whose stderr goes to WORKDIR/NAME.log (the peers print progress there) and whose
/// stdout lines are read until `match` returns something; resolves with that.
function startReading(name, file, args, match, timeoutMs) {
  const child = track(spawn(file, args, { stdio: ["ignore", "pipe", "pipe"] }), name);
  child.stderr.pipe(createWriteStream(path.join(workDir, `${name}.log`)));
  return new Promise((resolve, reject) => {
    let out = "";
    const timer = setTimeout(() => reject(new Error(`${name} said nothing useful in ${timeoutMs / 1000} s: ${JSON.stringify(out)}`)), timeoutMs);
    child.stdout.on("data", (chunk) => {
      out += chunk;
      const found = match(out);
      if (found) {
        clearTimeout(timer);
        resolve({ child, ...found });
      }
    });
    child.on("exit", (code) => reject(new Error(`${name} exited with ${code} (see ${path.join(workDir, `${name}.log`)})`)));
  });
}

function startCoordinator(port = 0) {
  return startReading("coordinator", coordinatorPath, ["--listen", `127.0.0.1:${port}`, "--data", path.join(workDir, "data"),
    "--webui", path.join(sourceDir, "webui")], (out) => {
    const m = /listening on 127\.0\.0\.1:(\d+)/.exec(out);
    return m && { port: Number(m[1]) };
  }, 10000);
}

function joinedLine(out) {
  for (const line of out.split("\n").slice(0, -1)) {
    try {
      const json = JSON.parse(line);
      if (json.type === "joined") return { joined: json };
    } catch { /* not this line */ }
  }
  return null;
}

async function call(base, method, route, body, token) {
  const headers = { "Content-Type": "application/json" };
  if (token) headers.Authorization = `Bearer ${token}`;
  const response = await fetch(base + route, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const text = await response.text();
  return { status: response.status, json: text ? JSON.parse(text) : null };
}

/// Polls `probe` (async; truthy ends it) every 100 ms until `timeoutMs`; fails with `what`.
async function until(what, probe, timeoutMs = 15000) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const value = await probe();
    if (value) return value;
    if (Date.now() > end) fail(`timed out after ${timeoutMs / 1000} s waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

// ---- in the page

/// The metadata of the frame on screen (null before one).
const shownMeta = (page) => page.evaluate(() => {
  const meta = document.getElementById("frame").dataset.meta;
  return meta ? JSON.parse(meta) : null;
});

/// The frame on screen, copied into `window[slot]` as {meta, width, height, rgba} (drawn from
/// the <img> onto a canvas: what the user sees, decoded by the browser); returns its metadata.
const keepFrame = (page, slot) => page.evaluate(async (slot) => {
  const img = await window.settledFrame();
  const canvas = document.createElement("canvas");
  canvas.width = img.naturalWidth;
  canvas.height = img.naturalHeight;
  const ctx = canvas.getContext("2d");
  ctx.drawImage(img, 0, 0);
  window[slot] = { meta: JSON.parse(img.dataset.meta), width: canvas.width, height: canvas.height,
    rgba: ctx.getImageData(0, 0, canvas.width, canvas.height).data };
  return window[slot].meta;
}, slot);

/// Writes frame `slot` to WORKDIR/frame-SLOT.png, to look at (and when a check fails).
async function saveFrame(page, slot) {
  const png = await page.evaluate((slot) => {
    const { rgba, width, height } = window[slot];
    const canvas = document.createElement("canvas");
    canvas.width = width;
    canvas.height = height;
    canvas.getContext("2d").putImageData(new ImageData(new Uint8ClampedArray(rgba), width, height), 0, 0);
    return canvas.toDataURL("image/png");
  }, slot);
  writeFileSync(path.join(workDir, `frame-${slot}.png`), Buffer.from(png.slice(png.indexOf(",") + 1), "base64"));
}

/// Pixels of frame `slot` by nearest colour direction (shading scales brightness, not hue):
/// the tints of the first two actors, the untinted surface, and dark (background, shadow).
const countColours = (page, slot) => page.evaluate((slot) => {
  const { rgba } = window[slot];
  const refs = { blue: [0.35, 0.6, 0.95], orange: [0.95, 0.55, 0.25], pink: [0.8, 0.62, 0.55] };
  const unit = (v) => { const n = Math.hypot(...v); return v.map((x) => x / n); };
  const dirs = Object.entries(refs).map(([name, v]) => [name, unit(v)]);
  const counts = { blue: 0, orange: 0, pink: 0, dark: 0 };
  for (let i = 0; i < rgba.length; i += 4) {
    const c = [rgba[i], rgba[i + 1], rgba[i + 2]];
    if (Math.max(...c) < 70) { counts.dark++; continue; }
    const u = unit(c);
    let best = null, bestDot = -2;
    for (const [name, d] of dirs) {
      const dot = u[0] * d[0] + u[1] * d[1] + u[2] * d[2];
      if (dot > bestDot) { bestDot = dot; best = name; }
    }
    counts[best]++;
  }
  return counts;
}, slot);

/// Mean absolute difference (over RGB, 0..255) of frames `a` and `b` in a square window of half
/// size `half` around (x, y).
const windowDifference = (page, a, b, x, y, half) => page.evaluate(({ a, b, x, y, half }) => {
  const A = window[a], B = window[b];
  let sum = 0, n = 0;
  for (let j = Math.max(0, y - half); j < Math.min(A.height, y + half); j++) {
    for (let i = Math.max(0, x - half); i < Math.min(A.width, x + half); i++) {
      const k = 4 * (j * A.width + i);
      sum += Math.abs(A.rgba[k] - B.rgba[k]) + Math.abs(A.rgba[k + 1] - B.rgba[k + 1]) + Math.abs(A.rgba[k + 2] - B.rgba[k + 2]);
      n += 3;
    }
  }
  return sum / n;
}, { a, b, x, y, half });

/// Mean absolute difference (over RGB) of frames `a` and `b` over the pixels that show the
/// surface in both (not dark: background and deep shadow are) and lie farther than `distance`
/// from (x, y); with how many pixels that is.
const surfaceDifference = (page, a, b, x, y, distance) => page.evaluate(({ a, b, x, y, distance }) => {
  const A = window[a], B = window[b];
  let sum = 0, n = 0;
  for (let j = 0; j < A.height; j++) {
    for (let i = 0; i < A.width; i++) {
      if (Math.hypot(i - x, j - y) <= distance) continue;
      const k = 4 * (j * A.width + i);
      const lit = (F) => Math.max(F.rgba[k], F.rgba[k + 1], F.rgba[k + 2]) >= 70;
      if (!lit(A) || !lit(B)) continue;
      sum += Math.abs(A.rgba[k] - B.rgba[k]) + Math.abs(A.rgba[k + 1] - B.rgba[k + 1]) + Math.abs(A.rgba[k + 2] - B.rgba[k + 2]);
      n++;
    }
  }
  return { mean: n ? sum / (3 * n) : 0, pixels: n };
}, { a, b, x, y, distance });

/// Makes the page believe its tab is hidden (or visible again) and runs its own handler.
const setHidden = (page, hidden) => page.evaluate((hidden) => {
  if (hidden) {
    Object.defineProperty(document, "visibilityState", { configurable: true, get: () => "hidden" });
    Object.defineProperty(document, "hidden", { configurable: true, get: () => true });
  } else {
    delete document.visibilityState;  // back to Document.prototype's real getters
    delete document.hidden;
  }
  document.dispatchEvent(new Event("visibilitychange"));
}, hidden);

const received = async (page) => Number(await page.locator("#observer").getAttribute("data-received"));

// ---- the test

let coordinator = await startCoordinator();
const port = coordinator.port;
const base = `http://127.0.0.1:${port}`;
let browser;
const errors = [];
let outage = false;  // from when the coordinator is stopped on purpose: refused connections are expected
try {
  const browserStarting = chromium.launch({
    executablePath: "/usr/bin/chromium",
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  // 1. The peers: the host creates the session (its heartbeat short enough for stats every 2 s).
  const peerArgs = ["--coordinator", base, "--seconds", kPeerSeconds];
  const host = await startReading("host", peerPath, ["host", scenePath, ...peerArgs, "--heartbeat", "8"], joinedLine, 30000);
  const { session: id, owner_token: owner } = host.joined;
  const joinArgs = ["join", ...peerArgs, "--session", id, "--token", owner];
  await startReading("actor", peerPath, joinArgs, joinedLine, 30000);
  await startReading("viewer", peerPath, [...joinArgs, "--role", "viewer"], joinedLine, 30000);
  console.log(`ok: session ${id} on port ${port}: the host, a second actor and a viewer joined`);

  browser = await browserStarting;
  const context = await browser.newContext({ viewport: { width: 1200, height: 900 } });
  // Test helpers in the page. blobUrls counts the page's Blob URLs: one made per frame, each
  // revoked once the next is on screen. settledFrame resolves with the <img> once it shows the
  // picture its metadata describes (not one still decoding, nor decoded but not yet described).
  await context.addInitScript(() => {
    window.settledFrame = () => new Promise((resolve) => {
      const img = document.getElementById("frame");
      const check = () => (img.complete && img.naturalWidth > 0 && img.src === img.dataset.metaSrc ? resolve(img) : setTimeout(check, 5));
      check();
    });
    const live = new Set();
    let made = 0;
    const create = URL.createObjectURL.bind(URL), revoke = URL.revokeObjectURL.bind(URL);
    URL.createObjectURL = (object) => { const url = create(object); live.add(url); made++; return url; };
    URL.revokeObjectURL = (url) => { live.delete(url); revoke(url); };
    window.blobUrls = () => ({ live: live.size, made });
  });
  const page = await context.newPage();
  page.on("pageerror", (error) => errors.push(error.message));
  page.on("console", (message) => {
    if (message.type() !== "error") return;
    if (outage && /ERR_CONNECTION_REFUSED|WebSocket connection to .* failed/.test(message.text())) return;
    errors.push(message.text());
  });
  await page.goto(`${base}/#${id}`);
  await page.locator(`#sessions tbody tr[data-id="${id}"]`).waitFor({ timeout: 10000 });
  await page.locator("#session").waitFor({ state: "visible", timeout: 5000 });

  // 2. Frames arrive and advance; the picture is a JPEG of the view's size, shown 1:1.
  const first = await until("a first frame on screen", () => shownMeta(page), 30000);
  const later = await until("frames to advance", async () => {
    const m = await shownMeta(page);
    return m.frame >= first.frame + 5 && m.time > first.time && m;
  }, 20000);
  const picture = await page.evaluate(async () => {
    const img = await window.settledFrame();
    return { natural: [img.naturalWidth, img.naturalHeight], shown: [img.clientWidth, img.clientHeight], src: img.src,
      spec: JSON.parse(img.dataset.meta).spec };
  });
  if (picture.natural.join("x") !== `${picture.spec.width}x${picture.spec.height}` || picture.shown.join("x") !== picture.natural.join("x")) {
    fail(`the picture is ${JSON.stringify(picture)}`);
  }
  if (!picture.src.startsWith("blob:")) fail(`the picture's source is ${picture.src}, not a Blob URL`);
  const blobs = await page.evaluate(() => window.blobUrls());
  if (blobs.made < 5 || blobs.live > 2) fail(`Blob URLs: ${JSON.stringify(blobs)} (at most the shown and the decoding one may live)`);
  const status = await page.locator("#frame-status").textContent();
  if (!/frames\/s, frame \d+, step \d+, t = [\d.]+ s, level \d+/.test(status)) fail(`status line: ${status}`);
  const renderer = await page.locator("#renderer-status").textContent();
  if (!/rendered by peer \d+/.test(renderer)) fail(`renderer line: ${renderer}`);
  console.log(`ok: frames advance from ${first.frame} (t = ${first.time.toFixed(2)} s) to ${later.frame} (t = ${later.time.toFixed(2)} s), ` +
    `${picture.natural.join("x")} JPEG shown 1:1 from a Blob URL (${blobs.made} made, ${blobs.live} live); ${renderer}; "${status}"`);
  await page.screenshot({ path: path.join(workDir, "observer.png") });
  console.log(`ok: screenshot ${path.join(workDir, "observer.png")}`);

  // 3. A click pokes the surface under it: the pick names the clicked pixel and the controls'
  // force, radius and duration, a poke event follows, and the picture changes around the click.
  // Without a token the page explains. First of the checks on the picture: the surface moves
  // more and more on its own as time goes on.
  const box = await page.locator("#frame").boundingBox();
  // Above the middle: a pixel mapped upside down or unscaled would name another one.
  const aim = { x: 0.5, y: 0.35 };
  const clickAim = () => page.mouse.click(box.x + aim.x * box.width, box.y + aim.y * box.height);
  await clickAim();
  const noToken = await until("the page to say a token is needed", async () => {
    const text = await page.locator("#pick-status").textContent();
    return text && text;
  }, 5000);
  if (!/needs the session's owner token/.test(noToken)) fail(`a click without a token says: ${noToken}`);
  await page.locator("#token").fill(owner);
  await page.locator("#poke-force").fill("1.2");
  await page.locator("#poke-radius").fill("0.1");
  await page.locator("#poke-duration").fill("0.3");
  const pokeEvents = async () => (await call(base, "GET", `/api/v1/sessions/${id}/events?after=0`)).json.events.filter((e) => e.type === "poke");
  const pokesBefore = (await pokeEvents()).length;
  const pokesDrawn = (await keepFrame(page, "before")).pokes;
  await clickAim();
  // "before" is the last frame drawn before the renderer heard of the poke: the surface keeps
  // moving on its own, so the shorter the span compared, the less of that motion it holds.
  let before = null;
  const heard = await until("a frame drawn with the poke", async () => {
    const m = await shownMeta(page);
    if (m.pokes > pokesDrawn) return m;
    if (m.frame !== before?.frame || m.view !== before?.view) before = await keepFrame(page, "before");
    return null;
  }, 15000);
  if (!before) fail("no frame was kept before the poke");
  const clicked = { x: Math.floor(aim.x * before.spec.width), y: Math.floor(aim.y * before.spec.height) };
  const pickStatus = await until("the pick's answer", async () => {
    const text = await page.locator("#pick-status").textContent();
    return /^pick \d+ at/.test(text) && text;
  }, 5000);
  if (!pickStatus.startsWith(`pick 1 at (${clicked.x}, ${clicked.y}) sent to peer `)) fail(`the pick: ${pickStatus}, not at (${clicked.x}, ${clicked.y})`);
  const poke = await until("a poke event in the session's log", async () => (await pokeEvents())[pokesBefore], 10000);
  // A pick's positive force presses in; a poke's presses in when negative.
  if (poke.poke.force_n !== -1.2 || poke.poke.radius_m !== 0.1 || poke.poke.duration_s !== 0.3) fail(`the poke: ${JSON.stringify(poke)}`);
  await until("the poke in the page's event list", async () => (await page.locator("#events li").allTextContents()).some((t) => / poke$/.test(t)), 10000);
  // Around the click against the surface far from it: the mean change in a window around the
  // clicked pixel, and over the pixels that show the surface in both frames and lie more than
  // the sphere's radius on screen from the click (the poke's wave, at sqrt(T / rho) = 1 m/s, has
  // not reached them in the half second compared; nothing else moves the surface of this scene
  // but the drift of the sphere as a whole that the poke's impulse starts). The frames that
  // follow are compared until one shows the dent, for up to 15 s: on a busy machine the actor
  // that owns the poked tiles falls behind real time, and the viewer's clock (a frame's `time`)
  // runs on while its replica of those tiles stands still.
  const disc = await page.evaluate(() => {
    const { rgba, width, height } = window.before;
    let n = 0, sx = 0, sy = 0;
    for (let j = 0; j < height; j++) {
      for (let i = 0; i < width; i++) {
        const k = 4 * (j * width + i);
        if (Math.max(rgba[k], rgba[k + 1], rgba[k + 2]) >= 70) { n++; sx += i; sy += j; }
      }
    }
    return { pixels: n, centre: [sx / n, sy / n], radius: Math.sqrt(n / Math.PI) };
  });
  if (!(disc.pixels > 0.1 * before.spec.width * before.spec.height)) fail(`the surface covers ${disc.pixels} pixels of the frame before the poke`);
  let after = null, near = 0, far = { mean: 0, pixels: 0 };
  const dented = () => near > 8 && near > 3 * far.mean && far.pixels > 2000;
  for (const end = Date.now() + 15000; !dented() && Date.now() < end; await new Promise((r) => setTimeout(r, 100))) {
    const m = await shownMeta(page);
    if (m.time < heard.time + 0.3 || (after && m.frame === after.frame)) continue;
    after = await keepFrame(page, "after");
    near = await windowDifference(page, "before", "after", clicked.x, clicked.y, 40);
    far = await surfaceDifference(page, "before", "after", clicked.x, clicked.y, disc.radius);
  }
  if (!after) fail(`no frame came 0.3 s after the poke (t ${heard.time})`);
  await page.screenshot({ path: path.join(workDir, "poked.png") });
  await saveFrame(page, "before");
  await saveFrame(page, "after");
  const map = [];
  for (let y = 40; y < before.spec.height; y += 80) {
    const row = [];
    for (let x = 40; x < before.spec.width; x += 80) row.push((await windowDifference(page, "before", "after", x, y, 40)).toFixed(1).padStart(5));
    map.push(row.join(" "));
  }
  const span = `frame ${before.frame} -> ${after.frame} (t ${before.time.toFixed(2)} -> ${heard.time.toFixed(2)} (the first with the poke) -> ${after.time.toFixed(2)} s)`;
  const changes = `${near.toFixed(2)} around the click, ${far.mean.toFixed(2)} over the surface farther than ` +
    `${disc.radius.toFixed(0)} px from it (${far.pixels} pixels)`;
  if (!dented()) fail(`${span} changed by ${changes}; by 80 px window:\n${map.join("\n")}`);
  console.log(`ok: the click at (${clicked.x}, ${clicked.y}) poked: "${pickStatus}", poke event ${poke.seq} at face ${poke.poke.face} ` +
    `(force ${poke.poke.force_n} N, radius ${poke.poke.radius_m} m, ${poke.poke.duration_s} s); ${span} changed by ${changes}; ` +
    `by 80 px window:\n${map.join("\n")}`);
  console.log(`ok: screenshot ${path.join(workDir, "poked.png")} (the frames compared: frame-before.png, frame-after.png)`);

  // 4. The partition overlay: two actors' colours on the picture, none without it.
  await keepFrame(page, "plain");
  const plain = await countColours(page, "plain");
  await page.locator("#tint").check();
  await until("a tinted frame", async () => (await shownMeta(page))?.spec.tint === true, 10000);
  await keepFrame(page, "tinted");
  await saveFrame(page, "tinted");
  const tinted = await countColours(page, "tinted");
  if (!(tinted.blue > 500 && tinted.orange > 500)) fail(`a tinted frame has ${JSON.stringify(tinted)} pixels of each colour`);
  if (!(plain.pink > 10 * (plain.blue + plain.orange))) fail(`an untinted frame has ${JSON.stringify(plain)} pixels of each colour`);
  console.log(`ok: the partition overlay shows two actors' colours (${JSON.stringify(tinted)}; untinted ${JSON.stringify(plain)})`);
  await page.locator("#tint").uncheck();
  await until("an untinted frame", async () => (await shownMeta(page))?.spec.tint === false, 10000);

  // 5. A drag orbits, the wheel zooms; neither pokes.
  const pokesBeforeDrag = (await pokeEvents()).length;
  const camera = (await shownMeta(page)).spec.camera;
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  for (let i = 1; i <= 10; i++) await page.mouse.move(box.x + box.width / 2 + 12 * i, box.y + box.height / 2 + 3 * i);
  await page.mouse.up();
  const orbited = await until("a frame from the orbited camera", async () => {
    const m = await shownMeta(page);
    return m.spec.camera.azimuth !== camera.azimuth && m.spec.camera;
  }, 10000);
  if (!(orbited.elevation > camera.elevation)) fail(`dragging down left the elevation at ${orbited.elevation}`);
  await page.mouse.wheel(0, 300);
  const zoomed = await until("a frame from further away", async () => {
    const m = await shownMeta(page);
    return m.spec.camera.distance > orbited.distance && m.spec.camera;
  }, 10000);
  if ((await pokeEvents()).length !== pokesBeforeDrag) fail("the drag poked");
  console.log(`ok: the drag orbited (azimuth ${camera.azimuth.toFixed(3)} -> ${orbited.azimuth.toFixed(3)}, elevation ` +
    `${camera.elevation.toFixed(3)} -> ${orbited.elevation.toFixed(3)}), the wheel zoomed (distance ${orbited.distance} -> ` +
    `${zoomed.distance.toFixed(3)}), no poke`);

  // 6. A hidden tab receives no frames; a visible one gets them again.
  await setHidden(page, true);
  await until("the pause's answer", async () => /paused/.test(await page.locator("#renderer-status").textContent()), 5000);
  await page.waitForTimeout(300);  // a frame already on its way may still land
  const hiddenCount = await received(page);
  await page.waitForTimeout(1500);  // nothing to wait for: the check is that nothing comes
  const hiddenLater = await received(page);
  if (hiddenLater !== hiddenCount) fail(`a hidden tab received ${hiddenLater - hiddenCount} frames in 1.5 s`);
  await setHidden(page, false);
  await until("frames after the tab is visible again", async () => (await received(page)) >= hiddenCount + 5, 10000);
  console.log(`ok: hidden, the page paused (${hiddenCount} frames, none in 1.5 s); visible, frames resumed (${await received(page)})`);

  // 7. Stats charts: each actor's step rate and error estimate, once two heartbeats gave a rate.
  const legendOf = async (chart) => (await page.locator(`#${chart} + .legend span`).allTextContents()).join(", ");
  const legend = await until("step rates of two actors", async () => {
    const text = await legendOf("chart-steps");
    return (text.match(/peer \d+ \(actor\): \d+/g) ?? []).length >= 2 && text;
  }, 20000);
  const realtime = await legendOf("chart-realtime");
  const traffic = await legendOf("chart-bandwidth");
  const fps = await legendOf("chart-fps");
  if (!/\d/.test(realtime) || !/\d/.test(traffic) || !/this page: \d/.test(fps)) fail(`charts: ${realtime} / ${traffic} / ${fps}`);
  // The actors' RKF45 error estimate: a mean error norm of accepted steps, so in (0, 1].
  let errorLegend = "";
  const error = await until("the actors' error estimates", async () => {
    const text = errorLegend = await legendOf("chart-error");
    const values = [...text.matchAll(/peer \d+ \(actor\): ([\d.e+-]+)/g)].map((m) => Number(m[1]));
    return values.length >= 2 && values.every((v) => v > 0 && v <= 1) && text;
  }, 10000).catch((e) => fail(`${e.message}: the chart's legend reads "${errorLegend}"`));
  console.log(`ok: stats charts: steps/s ${legend}; realtime factor ${realtime}; kB/s ${traffic}; frames/s ${fps}; error estimate ${error}`);

  // 8. The create form: a session of the bundled scene, its token kept, the peers' commands shown.
  await page.locator("#create-session summary").click();
  await page.locator("#create button[type=submit]").click();
  await page.locator("#created").waitFor({ state: "visible", timeout: 5000 });
  const createdId = await page.locator("#created-id").textContent();
  // The coordinator stores a scene with its defaults filled in: the form's must read as the one
  // the host made from scenes/observed-sphere.json (its name and scripted pokes put back).
  const created = await call(base, "GET", `/api/v1/sessions/${createdId}`);
  const hosted = await call(base, "GET", `/api/v1/sessions/${id}`);
  const bundled = { ...hosted.json.scene, name: mainScene.name, pokes: mainScene.pokes };
  if (created.status !== 200 || !isDeepStrictEqual(created.json.scene, bundled)) {
    fail(`the created session ${createdId} reads ${created.status} ${JSON.stringify(created.json)}`);
  }
  const kept = await page.evaluate((key) => localStorage.getItem(key), `membrane.owner_token.${createdId}`);
  const commands = await page.locator("#created-commands").textContent();
  if (!kept || !commands.includes(`--session ${createdId} --token ${kept}`) || !commands.includes(`--coordinator ${base}`)) {
    fail(`token ${kept}, commands:\n${commands}`);
  }
  if (!page.url().endsWith(`#${createdId}`) || (await page.locator("#token").inputValue()) !== kept) fail("the page did not open the created session");
  console.log(`ok: the form created ${createdId}, kept its token and shows ${commands.split("\n").length} commands`);

  // 9. The coordinator goes away: the page says so; back on the same port, the page recovers.
  outage = true;
  killAll("SIGTERM");  // the peers' part is done; they would leave without a coordinator anyway
  await until("every process to stop", () => children.size === 0, 15000);
  await until("the page to say the coordinator is gone", async () => {
    const banner = page.locator("#connection");
    return (await banner.isVisible()) && /closed|does not answer/.test(await banner.textContent());
  }, 15000);
  const gone = await page.locator("#connection").textContent();
  coordinator = await startCoordinator(port);
  await until("the page to recover", async () => (await page.locator("#connection").isHidden()) &&
    /^ok: 2 sessions/.test(await page.locator("#health").textContent()), 30000);
  // The event stream is live again: a peer joining now shows in the list.
  const joined = await call(base, "POST", `/api/v1/sessions/${createdId}/peers`, { role: "viewer", endpoint: "127.0.0.1:40002" }, kept);
  if (joined.status !== 201) fail(`join after the restart: ${joined.status}`);
  await until("the join in the page's event list", async () => (await page.locator("#events li").allTextContents()).some((t) => / peer_joined$/.test(t)), 10000);
  outage = false;
  console.log(`ok: the page said "${gone}" and recovered once the coordinator was back`);

  const blobsAtEnd = await page.evaluate(() => window.blobUrls());
  if (blobsAtEnd.live > 2) fail(`Blob URLs at the end: ${JSON.stringify(blobsAtEnd)}`);
  if (errors.length) fail(`the page logged errors: ${errors.join("; ")}`);
  console.log(`ok: no page errors; ${blobsAtEnd.made} Blob URLs made, ${blobsAtEnd.live} live at the end`);
} catch (error) {
  if (errors.length) console.error(`the page logged errors: ${errors.join("; ")}`);
  throw error;
} finally {
  if (browser) await browser.close();
  killAll("SIGTERM");
}
const code = await new Promise((resolve) => (coordinator.child.exitCode !== null ? resolve(coordinator.child.exitCode) : coordinator.child.on("exit", (c) => resolve(c))));
if (code !== 0) {
  console.error(`the coordinator exited with ${code} after SIGTERM`);
  process.exit(1);
}
console.log("ok: every process stopped");
