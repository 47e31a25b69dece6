"use strict";
// The kiosk: pick 1–3 flavors, order, follow the order live until it is ready.
let MAX = 3;
let picked = [];
let source = null;
const LABEL = { queued: "queued", preparing: "preparing", ready: "ready — please collect your cone",
  collected: "collected — enjoy!", cancelled: "cancelled", failed: "failed", interrupted: "interrupted" };

function render() {
  const cone = $("#cone");
  cone.replaceChildren(coneSvg(picked));
  const list = $("#picked");
  list.replaceChildren(...picked.map((f) => el("li", f)));
  $("#undo").disabled = picked.length === 0;
  $("#order").disabled = picked.length === 0;
  document.querySelectorAll(".flavor").forEach((b) => { b.disabled = picked.length >= MAX; });
  quote();
}

async function quote() {
  const q = $("#quote");
  if (!picked.length) { q.textContent = ""; return; }
  const res = await fetch("/api/wait?" + picked.map((f) => "flavors=" + encodeURIComponent(f)).join("&"));
  if (!res.ok) return;
  const w = await res.json();
  q.textContent = `wait ${fmtWait(w.estimated_ready_s)}` + (w.queue_length ? ` · ${w.queue_length} in the queue` : "");
}

async function loadMenu() {
  const res = await fetch("/api/menu");
  const m = await res.json();
  MAX = m.max_flavors;
  $("#max").textContent = String(MAX);
  $("#cell").textContent = "cell: " + m.cell;
  const menu = $("#menu");
  for (const f of m.flavors) {
    const b = el("button", null, "flavor");
    b.dataset.flavor = f;
    const dot = el("span", null, "dot");
    dot.style.background = flavorColor(f);
    b.append(dot, document.createTextNode(f));
    b.addEventListener("click", () => { if (picked.length < MAX) { picked.push(f); render(); } });
    menu.appendChild(b);
  }
  render();
}

function show(o) {
  $("#status").textContent = LABEL[o.status] || o.status;
  $("#status").dataset.status = o.status;
  $("#step").textContent = o.status === "preparing" ? "now: " + (o.step || "starting") :
    (o.reason || "");
  const pos = o.position;
  $("#wait").textContent = o.estimated_ready_s !== undefined ?
    `ready in ${fmtWait(o.estimated_ready_s)}` + (pos ? ` · ${pos} order(s) ahead` : "") : "";
}

async function placeOrder() {
  $("#error").textContent = "";
  $("#order").disabled = true;
  const key = (crypto.randomUUID ? crypto.randomUUID() : String(Date.now()) + Math.random());
  const body = JSON.stringify({ flavors: picked, name: $("#name").value });
  let res;
  for (let i = 0; i < 3; i++) {  // retried with the same key: never ordered twice
    try {
      res = await fetch("/api/orders", { method: "POST", body,
        headers: { "Content-Type": "application/json", "Idempotency-Key": key } });
      break;
    } catch (e) { if (i === 2) { $("#error").textContent = "cannot reach the shop"; render(); return; } }
  }
  const o = await res.json();
  if (res.status !== 201) { $("#error").textContent = o.error; render(); return; }
  $("#choose").classList.add("hidden");
  $("#track").classList.remove("hidden");
  $("#number").textContent = String(o.id);
  $("#mycone").replaceChildren(coneSvg(o.flavors));
  $("#for").textContent = o.name ? "for " + o.name : "";
  show(o);
  source = new EventSource(`/api/orders/${o.id}/events`);
  source.addEventListener("status", (e) => {
    const v = JSON.parse(e.data);
    show(v);
    if (["collected", "cancelled", "failed", "interrupted"].includes(v.status)) source.close();
  });
}

$("#undo").addEventListener("click", () => { picked.pop(); render(); });
$("#order").addEventListener("click", placeOrder);
$("#again").addEventListener("click", () => {
  if (source) source.close();
  picked = [];
  $("#name").value = "";
  $("#track").classList.add("hidden");
  $("#choose").classList.remove("hidden");
  render();
});
loadMenu();
