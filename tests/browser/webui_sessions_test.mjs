// The sessions page in a real browser (Debian's Chromium through playwright-core): the page
// lists a session made over REST, opens it on a click, shows its peers and partition, and its
// event list grows live over the session's WebSocket when a peer joins; a private session shows
// nothing until its viewer token is given.
//
// Usage: node webui_sessions_test.mjs COORDINATOR SOURCE_DIR WORKDIR
import { spawn } from "node:child_process";
import { mkdirSync, rmSync, readFileSync } from "node:fs";
import path from "node:path";

let chromium;
try {
  ({ chromium } = await import("playwright-core"));
} catch {
  console.error("playwright-core is not installed: run `npm ci --prefix tests/browser` (bash .ci/test does)");
  process.exit(1);
}

const [coordinatorPath, sourceDir, workDir] = process.argv.slice(2);
if (!coordinatorPath || !sourceDir || !workDir) {
  console.error("usage: node webui_sessions_test.mjs COORDINATOR SOURCE_DIR WORKDIR");
  process.exit(2);
}
rmSync(workDir, { recursive: true, force: true });
mkdirSync(workDir, { recursive: true });

function fail(message) {
  throw new Error(message);
}

/// Starts the coordinator and resolves with its port once it prints "listening on".
function startCoordinator() {
  const child = spawn(coordinatorPath, ["--listen", "127.0.0.1:0", "--data", path.join(workDir, "data"),
    "--webui", path.join(sourceDir, "webui")], { stdio: ["ignore", "pipe", "inherit"] });
  return new Promise((resolve, reject) => {
    let out = "";
    const timer = setTimeout(() => reject(new Error("the coordinator did not start in 10 s")), 10000);
    child.stdout.on("data", (chunk) => {
      out += chunk;
      const match = /listening on 127\.0\.0\.1:(\d+)/.exec(out);
      if (match) {
        clearTimeout(timer);
        resolve({ child, port: Number(match[1]) });
      }
    });
    child.on("exit", (code) => reject(new Error(`the coordinator exited with ${code} before listening`)));
  });
}

async function call(base, method, route, body, token) {
  const headers = { "Content-Type": "application/json" };
  if (token) headers.Authorization = `Bearer ${token}`;
  const response = await fetch(base + route, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const text = await response.text();
  return { status: response.status, json: text ? JSON.parse(text) : null };
}

const { child, port } = await startCoordinator();
const base = `http://127.0.0.1:${port}`;
let browser;
try {
  const scene = JSON.parse(readFileSync(path.join(sourceDir, "scenes", "poked-sphere.json"), "utf8"));
  const created = await call(base, "POST", "/api/v1/sessions", { scene, heartbeat_timeout_s: 600 });
  if (created.status !== 201) fail(`create: ${created.status}`);
  const id = created.json.session.id;
  const owner = created.json.owner_token;
  for (const port of [40000, 40001]) {
    const joined = await call(base, "POST", `/api/v1/sessions/${id}/peers`, { role: "actor", endpoint: `127.0.0.1:${port}` }, owner);
    if (joined.status !== 201) fail(`join: ${joined.status}`);
  }
  console.log(`session ${id} with two actors on port ${port}`);

  browser = await chromium.launch({
    executablePath: "/usr/bin/chromium",
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  const page = await browser.newPage({ viewport: { width: 1000, height: 700 } });
  const errors = [];
  page.on("pageerror", (error) => errors.push(error.message));
  page.on("console", (message) => { if (message.type() === "error") errors.push(message.text()); });
  await page.goto(base + "/");

  const row = page.locator(`#sessions tbody tr[data-id="${id}"]`);
  await row.waitFor({ timeout: 10000 });
  const cells = await row.locator("td").allTextContents();
  if (cells[0] !== "poked-sphere" || cells[2] !== "2") fail(`the row reads ${JSON.stringify(cells)}`);
  console.log(`ok: the list shows ${JSON.stringify(cells.slice(0, 3))}`);
  if (!/ok: 1 sessions, 2 peers/.test(await page.locator("#health").textContent())) fail("health line");

  await row.click();
  await page.locator("#session").waitFor({ state: "visible", timeout: 5000 });
  await page.locator("#peers li").nth(1).waitFor({ timeout: 5000 });
  const partition = await page.locator("#partition").textContent();
  if (!/2 actors/.test(partition)) fail(`partition line: ${partition}`);
  console.log(`ok: ${partition}`);
  const eventText = () => page.locator("#events li").allTextContents();
  await page.waitForFunction(() => document.querySelectorAll("#events li").length >= 5, null, { timeout: 5000 });
  const before = await eventText();
  for (const type of ["session_created", "peer_joined", "partition_changed"]) {
    if (!before.some((t) => t.includes(type))) fail(`no ${type} in ${JSON.stringify(before)}`);
  }
  console.log(`ok: ${before.length} events replayed over the WebSocket`);
  if (!page.url().endsWith(`#${id}`)) fail(`the page's address ${page.url()} does not name the session`);

  // Live: a third peer joins over REST; the page shows it without a reload.
  const third = await call(base, "POST", `/api/v1/sessions/${id}/peers`, { role: "viewer", endpoint: "127.0.0.1:40002" }, owner);
  if (third.status !== 201) fail(`third join: ${third.status}`);
  await page.locator("#peers li").nth(2).waitFor({ timeout: 5000 });
  const after = await eventText();
  if (after.filter((t) => t.includes("peer_joined")).length !== 3) fail(`live events: ${JSON.stringify(after)}`);
  console.log(`ok: the third peer's join arrived live (${after.length} events)`);

  // A private session: listed as such; opened without its token the page asks for it and shows
  // nothing of it; with the viewer token typed in, its partition and events come.
  const hidden = await call(base, "POST", "/api/v1/sessions", { scene, heartbeat_timeout_s: 600, private: true });
  if (hidden.status !== 201 || !hidden.json.viewer_token) fail(`private create: ${hidden.status}`);
  const hiddenId = hidden.json.session.id;
  const hiddenRow = page.locator(`#sessions tbody tr[data-id="${hiddenId}"]`);
  await hiddenRow.waitFor({ timeout: 10000 });
  const hiddenName = (await hiddenRow.locator("td").allTextContents())[0];
  if (hiddenName !== "(private)") fail(`the private session's row reads ${hiddenName}: the list must not name it`);
  await hiddenRow.click();
  await page.locator("#private-box").waitFor({ state: "visible", timeout: 5000 });
  await page.waitForFunction(() => /Enter its viewer token/.test(document.querySelector("#private-status").textContent), null,
    { timeout: 5000 });
  if ((await page.locator("#events li").count()) !== 0) fail("a private session's events showed without its token");
  console.log("ok: a private session opened without its token asks for it and shows no event");
  await page.locator("#viewer-token").fill(hidden.json.viewer_token);
  await page.locator("#viewer-token").dispatchEvent("change");
  await page.waitForFunction(() => [...document.querySelectorAll("#events li")].some((li) => li.textContent.includes("session_created")),
    null, { timeout: 5000 });
  // The partition comes by its own request, which may still be on its way after the events.
  await page.waitForFunction(() => /No actors/.test(document.querySelector("#partition").textContent), null, { timeout: 5000 })
    .catch(() => {});
  const hiddenPartition = await page.locator("#partition").textContent();
  if (!/No actors/.test(hiddenPartition)) fail(`private session's partition line: ${hiddenPartition}`);
  console.log("ok: with its viewer token the private session's partition and events show");

  await page.screenshot({ path: path.join(workDir, "sessions.png") });
  if (errors.length) fail(`the page logged errors: ${errors.join("; ")}`);
  console.log(`ok: no page errors; screenshot ${path.join(workDir, "sessions.png")}`);
} finally {
  if (browser) await browser.close();
  child.kill("SIGTERM");
}
const code = await new Promise((resolve) => child.on("exit", (c) => resolve(c)));
if (code !== 0) {
  console.error(`the coordinator exited with ${code} after SIGTERM`);
  process.exit(1);
}
console.log("ok: the coordinator stopped cleanly");
