// The sessions page: lists the coordinator's sessions, and for the one picked its peers, its
// partition and its events, live over the session's event WebSocket. Plain modules, no build.

const api = "/api/v1";
let socket = null;

async function getJson(path) {
  const response = await fetch(path);
  if (!response.ok) throw new Error(`${path}: ${response.status}`);
  return response.json();
}

function cell(row, text) {
  const td = document.createElement("td");
  td.textContent = text;
  row.append(td);
}

async function showHealth() {
  try {
    const health = await getJson("/healthz");
    document.getElementById("health").textContent =
      `${health.status}: ${health.sessions} sessions, ${health.peers} peers, up ${Math.round(health.uptime_s)} s`;
  } catch (error) {
    document.getElementById("health").textContent = `unreachable (${error.message})`;
  }
}

async function showSessions() {
  const { sessions } = await getJson(`${api}/sessions`);
  const body = document.querySelector("#sessions tbody");
  body.replaceChildren();
  document.getElementById("no-sessions").hidden = sessions.length > 0;
  for (const s of sessions) {
    const row = document.createElement("tr");
    row.dataset.id = s.id;
    cell(row, s.name);
    cell(row, s.id);
    cell(row, s.peer_count);
    cell(row, s.has_geometry ? "yes" : "no");
    cell(row, s.created_at);
    row.addEventListener("click", () => openSession(s.id));
    body.append(row);
  }
}

async function showSession(id) {
  const session = await getJson(`${api}/sessions/${id}`);
  const plan = await getJson(`${api}/sessions/${id}/partition`);
  document.getElementById("session-id").textContent = `${session.name} (${id})`;
  document.getElementById("partition").textContent = plan.actors.length === 0
    ? "No actors: nobody simulates yet."
    : `Partition ${plan.version}: ${plan.actors.length} actors, imbalance ${(100 * plan.imbalance).toFixed(1)} %, ` +
      `${plan.cut_edges} cut edges, ${plan.fragments} extra fragments.`;
  const peers = document.getElementById("peers");
  peers.replaceChildren(...session.peers.map((p) => {
    const li = document.createElement("li");
    li.textContent = `${p.id} ${p.role} at ${p.endpoint}${p.connected ? ", connected" : ""}`;
    return li;
  }));
}

function openSession(id) {
  history.replaceState(null, "", `#${id}`);  // a link to the page opens this session again
  for (const row of document.querySelectorAll("#sessions tbody tr")) row.classList.toggle("selected", row.dataset.id === id);
  document.getElementById("session").hidden = false;
  document.getElementById("events").replaceChildren();
  if (socket) socket.close();
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  socket = new WebSocket(`${scheme}://${location.host}${api}/sessions/${id}/events?after=0`);
  socket.addEventListener("message", (message) => {
    const event = JSON.parse(message.data);
    if (event.type === "hello") return;
    const li = document.createElement("li");
    li.textContent = event.type === "dropped"
      ? `(${event.count} events dropped: this page read too slowly)`
      : `${event.seq} ${event.time} ${event.type}`;
    document.getElementById("events").prepend(li);
    if (event.type !== "stats") showSession(id).catch(() => {});
  });
  showSession(id).catch((error) => { document.getElementById("partition").textContent = error.message; });
}

showHealth();
showSessions().catch((error) => { document.getElementById("no-sessions").textContent = error.message; });
if (/^#[0-9a-f]{16}$/.test(location.hash)) openSession(location.hash.slice(1));
setInterval(() => { showHealth(); showSessions().catch(() => {}); }, 5000);
