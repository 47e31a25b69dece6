"use strict";
// The operator's event log: each event in words with the raw JSON one click away (a
// <details>), filtered by order and kind. Filtering by order asks the server for that
// order's whole log (GET /api/operator/events), so an old order shows too.
const LOG_MAX = 300;
let liveEvents = [];
const m = (x) => (x === null || x === undefined ? "?" : `${Number(x).toFixed(2)} m`);

function says(e) {
  const why = e.why || e.reason ? `: ${e.why || e.reason}` : "";
  if (e.kind === "status") {
    const s = { queued: "ordered, waiting in the queue", preparing: "preparing", ready: "ready to collect",
      collected: "collected", cancelled: "cancelled", failed: "failed", interrupted: "interrupted (the shop restarted)" };
    return (s[e.status] || e.status) + (e.step ? ` — ${e.step}` : "") + why;
  }
  if (e.kind === "ssm") {
    const verb = { slowdown: "safety: slowing down", stop: "safety: protective stop", resume: "safety: moving on",
      "full-speed": "safety: full speed again" }[e.event] || `safety: ${e.event}`;
    return `${verb}${e.who ? ` for ${e.who}` : ""} (separation ${m(e.separation_m)}, S_p ${m(e.protective_m)}, ` +
      `plan time ${Number(e.plan_time_s ?? 0).toFixed(1)} s)`;
  }
  if (e.kind === "arm") {
    if (e.event === "state") return `arm ${e.state}${why}`;
    if (e.event === "end") return `cycle ended: ${e.outcome}${why}`;
    if (e.event === "recovery") return `recovery move to ${e.goal}`;
    if (e.event === "no recovery") return `no safe recovery${why}`;
    if (e.event === "estop") return e.release ? "emergency stop released" : "EMERGENCY STOP";
    if (e.event === "stopping") return "stopping: braking along the path";
    if (e.event === "late") return `control loop late by ${Number(e.late_s).toFixed(3)} s`;
    return `arm: ${e.event}${why}`;
  }
  if (e.kind === "system" && e.event === "start") {
    const n = (e.interrupted || []).length;
    return `shop started (driver ${e.driver})` + (n ? `; ${n} order(s) interrupted` : "");
  }
  if (e.kind === "operator") {  // a setting the operator changed: {key: value}
    if (e.paused !== undefined) return e.paused === "1" ? "operator: queue paused" : "operator: queue resumed";
    const set = Object.entries(e).filter(([k]) => !["id", "t", "order_id", "kind"].includes(k));
    return "operator: " + (set.map(([k, v]) => `${k} = ${v}`).join(", ") || "changed a setting");
  }
  return `${e.kind}: ${e.event || e.status || ""}${why}`;
}

function logItem(e) {
  const li = el("li");
  li.dataset.kind = e.kind;
  li.dataset.order = e.order_id ?? "";
  const when = new Date(e.t * 1000).toLocaleTimeString();
  li.append(el("span", `${when} ${e.order_id ? "#" + e.order_id + " " : ""}${says(e)}`, "says"));
  const raw = el("details");
  raw.append(el("summary", "JSON"), el("pre", JSON.stringify(e, null, 1)));
  li.append(raw);
  return li;
}

const logFilter = () => ({ order: Number($("#log-order").value) || null, kind: $("#log-kind").value });
const matches = (e, f) => (!f.order || e.order_id === f.order) && (!f.kind || e.kind === f.kind);

function addEvents(evs) {
  if (!evs.length) return;
  liveEvents = liveEvents.concat(evs).slice(-LOG_MAX);
  const f = logFilter(), log = $("#log");
  for (const e of evs) if (matches(e, f)) log.prepend(logItem(e));
  while (log.children.length > LOG_MAX) log.lastChild.remove();
}

async function refilter() {
  const f = logFilter();
  let evs = liveEvents.filter((e) => matches(e, f));
  if (f.order) {
    const q = `order_id=${f.order}` + (f.kind ? `&kind=${encodeURIComponent(f.kind)}` : "");
    const res = await fetch(`/api/operator/events?${q}`, { headers: auth() });
    if (res.ok) evs = (await res.json()).events;
  }
  $("#log").replaceChildren(...evs.slice(-LOG_MAX).reverse().map(logItem));
}
