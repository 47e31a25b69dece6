"use strict";
// The kiosk: an attract screen, pick 1–3 flavors, order, follow the order live (the stream
// resumed after an outage) until it is ready; back to the attract screen after a walk-away.
let MAX = 3;
let picked = [];
let follow = null;  // the AbortController of the order's live stream
let current = null;  // the order being followed, as the server last told it

function screen(name) {
  for (const s of ["attract", "choose", "track"]) $("#" + s).classList.toggle("hidden", s !== name);
  document.body.dataset.screen = name;
}

function render() {
  $("#cone").replaceChildren(coneSvg(picked));
  $("#picked").replaceChildren(...picked.map((f) => el("li", f)));
  $("#undo").disabled = picked.length === 0;
  $("#order").disabled = picked.length === 0 || live.shop === "stopped";
  document.querySelectorAll(".flavor").forEach((b) => {
    b.disabled = picked.length >= MAX;
    b.setAttribute("aria-pressed", picked.includes(b.dataset.flavor) ? "true" : "false");
  });
  quote();
}

async function quote() {
  const q = $("#quote");
  if (!picked.length) { q.textContent = ""; return; }
  try {
    const res = await fetch("/api/wait?" + picked.map((f) => "flavors=" + encodeURIComponent(f)).join("&"));
    if (!res.ok) return;
    const w = await res.json();
    q.textContent = `Ready in ${fmtWait(w.estimated_ready_s)}` +
      (w.queue_length ? ` · ${w.queue_length} ${w.queue_length === 1 ? "order" : "orders"} before yours` : "");
  } catch (e) { q.textContent = ""; }
}

async function loadMenu() {
  for (let tries = 0; ; tries++) {
    try {
      const res = await fetch("/api/menu");
      if (res.ok) { buildMenu(await res.json()); return; }
    } catch (e) { setOnline(false); }
    await nap(backoff(tries));
  }
}

function buildMenu(m) {
  MAX = m.max_flavors;
  $("#max").textContent = String(MAX);
  for (const f of m.flavors) {
    const b = el("button", null, "flavor");
    b.dataset.flavor = f;
    const dot = el("span", null, "dot");
    dot.style.background = flavorColor(f);
    b.append(dot, document.createTextNode(f));
    b.addEventListener("click", () => { if (picked.length < MAX) { picked.push(f); render(); } });
    $("#menu").appendChild(b);
  }
  render();
}

function show(o) {
  if (current && current.status !== o.status) live.kickBoard();  // the board follows at once
  current = o;
  const [head, detail, wait] = orderWords(o);
  $("#status").textContent = head;
  $("#status").dataset.status = o.status;
  $("#step").textContent = detail;
  $("#wait").textContent = wait;
  if (live.board) showBoard(live.board);  // mark the number as ours
}

// The order's server-sent events; after an outage the stream is opened again (with backoff)
// and its first frame is the order's true state now.
async function track(id) {
  const ctl = new AbortController();
  follow = ctl;
  for (let tries = 0; !ctl.signal.aborted; tries++) {
    try {
      await streamEvents(`/api/orders/${id}/events`, {}, (ev, v) => {
        if (ev === "status") { setOnline(true); tries = 0; show(v); }
      }, ctl.signal);
      if (current && TERMINAL.includes(current.status)) return;  // the stream's own end
    } catch (e) {
      if (ctl.signal.aborted) return;
      if (String(e.message).includes("HTTP 404")) { show({ status: "failed" }); return; }
      setOnline(false);
    }
    await nap(backoff(tries));
  }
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
    } catch (e) {
      if (i === 2) { $("#error").textContent = "We can't reach the shop. Please try again."; render(); return; }
      await nap(backoff(i));
    }
  }
  const o = await res.json();
  if (res.status !== 201) { $("#error").textContent = "Sorry, we couldn't take that order. Please ask a member of staff."; render(); return; }
  $("#number").textContent = String(o.id);
  $("#mycone").replaceChildren(coneSvg(o.flavors));
  $("#for").textContent = o.name ? "for " + o.name : "";
  screen("track");
  show(o);
  live.kickBoard();  // the board counts the new order at once
  $("#h-track").focus();
  track(o.id);
}

function reset(to) {
  if (follow) follow.abort();
  follow = null;
  current = null;
  picked = [];
  $("#name").value = "";
  $("#number").textContent = "";
  $("#error").textContent = "";
  screen(to);
  render();
}

$("#start").addEventListener("click", () => { screen("choose"); $("#h-choose").focus(); });
$("#undo").addEventListener("click", () => { picked.pop(); render(); });
$("#order").addEventListener("click", placeOrder);
$("#again").addEventListener("click", () => { reset("choose"); $("#h-choose").focus(); });
live.onShop = () => { render(); if (current) show(current); };
live.onIdle = () => reset("attract");
// a walk-away resets the kiosk, but not while the customer's cone is still on its way
live.idleNow = () => document.body.dataset.screen === "choose" ||
  (document.body.dataset.screen === "track" && (!current || !["queued", "preparing"].includes(current.status)));
screen("attract");
loadMenu();
pollBoard();
watchIdle();
