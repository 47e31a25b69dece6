"use strict";
// The operator page: sign in with the bearer token, then a live view over the operator stream.
let token = sessionStorage.getItem("conebot-token") || "";
let controller = null;
const auth = () => ({ Authorization: "Bearer " + token });

async function call(path) {
  const res = await fetch(path, { method: "POST", headers: auth() });
  if (res.status === 401) { signOut("token refused"); return null; }
  return res.json();
}

function signOut(msg) {
  if (controller) controller.abort();
  token = "";
  sessionStorage.removeItem("conebot-token");
  $("#panel").classList.add("hidden");
  $("#login").classList.remove("hidden");
  $("#login-error").textContent = msg || "";
  $("#state").textContent = "signed out";
}

async function signIn() {
  token = $("#token").value.trim();
  const res = await fetch("/api/operator/stats", { headers: auth() });
  if (res.status !== 200) { signOut("wrong token"); return; }
  sessionStorage.setItem("conebot-token", token);
  $("#login").classList.add("hidden");
  $("#panel").classList.remove("hidden");
  $("#state").textContent = "signed in";
  const cell = await fetch("/api/operator/cell", { headers: auth() });
  if (cell.ok) window.cellScene = await cell.json();
  start();
}

// The order's flight recording (MCAP): fetched with the token, saved as order-ID.mcap.
function recordingButton(o) {
  const b = el("button", "Recording");
  b.title = "MCAP file: open in Foxglove, PlotJuggler or rosbags; conebot replay FILE";
  b.addEventListener("click", async () => {
    const res = await fetch(o.recording, { headers: auth() });
    if (res.status === 401) { signOut("token refused"); return; }
    if (!res.ok) return;
    const a = el("a");
    a.href = URL.createObjectURL(await res.blob());
    a.download = `order-${o.id}.mcap`;
    a.click();
    setTimeout(() => URL.revokeObjectURL(a.href), 60000);
  });
  return b;
}

function stat(label, value) {
  const d = el("div", label);
  d.prepend(el("b", value));
  return d;
}
const num = (x, d = 1) => (x === null || x === undefined ? "—" : Number(x).toFixed(d));

function render(s) {
  const arm = s.arm;
  $("#paused").textContent = arm.paused ? "paused" : "running";
  $("#paused").dataset.paused = arm.paused ? "1" : "0";
  $("#armstate").textContent = arm.state || "idle";
  $("#armwhy").textContent = arm.why || arm.recovery_error || "";
  const cur = s.queue.find((o) => o.status === "preparing");
  $("#current").textContent = cur ? `#${cur.id} ${cur.step || "starting"}` :
    (arm.order_id ? `#${arm.order_id} served, returning home` : "idle");
  $("#safety").textContent = arm.order_id ? `rate ${num(arm.rate, 2)}` +
    (arm.binding ? ` · held by ${arm.binding}` : "") +
    (arm.separation_m !== null && arm.separation_m !== undefined ? ` · ${num(arm.separation_m, 2)} m` : "") : "";
  window.armState = arm;  // drawn by view3d.js
  const st = s.stats;
  window.shopSpeed = st.speed;
  $("#stats").replaceChildren(stat("served", String(st.served)), stat("orders/hour", num(st.orders_per_hour)),
    stat("mean cycle [s]", num(st.planned_cycle_s.mean)), stat("SSM delay [s]", num(st.ssm_delay_s)),
    stat("SSM stops", String(st.ssm_stops)), stat("interrupted", String(st.by_status.interrupted)));
  const rows = s.queue.map((o) => {
    const tr = el("tr");
    tr.dataset.id = String(o.id);
    tr.append(el("td", o.id), el("td", o.name), el("td", o.flavors.join(", ")),
      el("td", o.status + (o.step ? ` (${o.step})` : "") + (o.reason ? ` — ${o.reason}` : "")),
      el("td", o.estimated_ready_s !== undefined ? fmtWait(o.estimated_ready_s) : ""));
    const td = el("td");
    if (o.status === "queued" || o.status === "preparing") {
      const b = el("button", "Cancel");
      b.addEventListener("click", () => call(`/api/orders/${o.id}/cancel`));
      td.append(b);
    } else if (o.status === "ready") {
      const b = el("button", "Collected");
      b.addEventListener("click", () => call(`/api/orders/${o.id}/collected`));
      td.append(b);
    }
    if (o.recording) td.append(recordingButton(o));
    tr.append(td);
    return tr;
  });
  $("#queue").replaceChildren(...rows);
  addEvents(s.events);  // oplog.js
  if (st.served !== lastServed) { lastServed = st.served; drawCharts(); }  // opchart.js
}
let lastServed = null;

// A past order replayed in the 3-D view (view3d.js draws window.replayState), at the shop's
// speed, so it takes as long as the order did.
async function replay() {
  const id = Number($("#replay-id").value);
  if (!id) return;
  const res = await fetch(`/api/operator/replay/${id}`, { headers: auth() });
  const say = (t) => { $("#replay-state").textContent = t; };
  if (!res.ok) { say(`no order #${id}`); return; }
  const data = await res.json();
  if (!data.points_m.length) { say(`#${id} never started: nothing to replay`); return; }
  $("#live").classList.remove("hidden");
  window.replayState = { data, start: performance.now(), speed: window.shopSpeed || 1,
    onframe: (r) => say(`replaying #${id}: ${r.tau.toFixed(1)} s of ${data.timing.at(-1)[0].toFixed(1)} s` +
      (r.done ? " (end)" : "")) };
}

function live() {
  window.replayState = null;
  $("#live").classList.add("hidden");
  $("#replay-state").textContent = "";
}

async function start() {
  controller = new AbortController();
  let after = 0;
  for (;;) {
    try {
      await streamEvents(`/api/operator/stream?after=${after}`, auth(), (ev, s) => {
        if (s.events.length) after = s.events[s.events.length - 1].id;
        render(s);
      }, controller.signal);
    } catch (e) {
      if (controller.signal.aborted) return;
      if (String(e).includes("401")) { signOut("token refused"); return; }
    }
    await new Promise((r) => setTimeout(r, 1000));  // the server restarted: reconnect
  }
}

$("#signin").addEventListener("click", signIn);
$("#token").addEventListener("keydown", (e) => { if (e.key === "Enter") signIn(); });
$("#pause").addEventListener("click", () => call("/api/operator/pause"));
$("#resume").addEventListener("click", () => call("/api/operator/resume"));
$("#stop").addEventListener("click", () => {
  if (confirm("Stop the arm? It brakes along its path; the order in progress fails.")) {
    call("/api/operator/stop");
  }
});
$("#replay").addEventListener("click", replay);
$("#log-order").addEventListener("input", refilter);
$("#log-kind").addEventListener("change", refilter);
$("#live").addEventListener("click", live);
$("#estop").addEventListener("click", () => call("/api/operator/estop"));
if (token) { $("#token").value = token; signIn(); }
