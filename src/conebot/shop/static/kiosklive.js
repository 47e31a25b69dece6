"use strict";
// The kiosk's link to the shop and its words: the pickup board and the shop's state polled,
// a banner and reconnection with backoff while the server is unreachable, the walk-away
// timer, and every order state said the way a customer would say it.
const QUERY = new URLSearchParams(location.search);
const IDLE_S = Number(QUERY.get("idle")) > 0 ? Number(QUERY.get("idle")) : 90;
// ^ seconds without a touch before the kiosk goes back to its attract screen (?idle=2 in tests)
const BOARD_S = 2;  // how often the board is fetched while the shop answers [s]
const BACKOFF_S = [0.5, 1, 2, 3, 5];  // waits between retries while unreachable, then the last
const FETCH_TIMEOUT_S = 4;  // a request the shop has not answered by then counts as a failure
const TERMINAL = ["collected", "cancelled", "failed", "interrupted"];

const live = { online: true, shop: "open", board: null, wakers: [], onShop: () => {},
  onIdle: () => {}, kickBoard: () => {}, idleNow: () => true, lastTouch: Date.now() };

function backoff(tries) { return 1000 * BACKOFF_S[Math.min(tries, BACKOFF_S.length - 1)]; }

// Sleep, but wake as soon as the shop answers again (so the live stream resumes at once).
function nap(ms) {
  return new Promise((resolve) => {
    const t = setTimeout(resolve, ms);
    live.wakers.push(() => { clearTimeout(t); resolve(); });
  });
}

function setOnline(ok) {
  if (ok === live.online) return;
  live.online = ok;
  document.body.dataset.online = ok ? "1" : "0";
  $("#offline").classList.toggle("hidden", ok);
  // while unreachable the shop's state is unknown: its note (paused, stopped) would be stale
  $("#shopnote").classList.toggle("hidden", !ok || !SHOP_WORDS[live.shop]);
  $("#pickup").classList.toggle("stale", !ok);
  if (ok) live.wakers.splice(0).forEach((w) => w());
}

const SHOP_WORDS = {
  paused: "The shop is paused for a moment. Orders keep their place in the queue.",
  stopped: "The shop is stopped for now, so we can't take orders. Please ask a member of staff.",
};

function showBoard(b) {
  live.board = b;
  if (b.shop !== live.shop) {
    live.shop = b.shop;
    const note = $("#shopnote");
    note.dataset.shop = b.shop;
    note.textContent = SHOP_WORDS[b.shop] || "";
    note.classList.toggle("hidden", !SHOP_WORDS[b.shop]);
    live.onShop(b.shop);
  }
  const mine = $("#number").textContent;
  for (const key of ["ready", "preparing"]) {
    const items = b[key].map((id) => {
      const li = el("li", id);
      if (String(id) === mine) { li.dataset.mine = "1"; li.setAttribute("aria-label", `${id} (yours)`); }
      return li;
    });
    $("#" + key).replaceChildren(...(items.length ? items : [el("li", "none yet", "none")]));
  }
  $("#queued").textContent = b.queued ? `${b.queued} ${b.queued === 1 ? "order" : "orders"} waiting` : "";
}

async function pollBoard() {
  let failures = 0;
  for (;;) {
    try {
      const res = await fetch("/api/board", { cache: "no-store",
        signal: AbortSignal.timeout(FETCH_TIMEOUT_S * 1000) });
      if (!res.ok) throw new Error(`board: HTTP ${res.status}`);
      showBoard(await res.json());
      failures = 0;
      setOnline(true);
    } catch (e) {
      failures += 1;
      setOnline(false);
    }
    await new Promise((r) => {  // until the next poll, or until the order's news kicks it
      const t = setTimeout(r, live.online ? BOARD_S * 1000 : backoff(failures - 1));
      live.kickBoard = () => { clearTimeout(t); r(); };
    });
  }
}

// What the order is at, in the customer's words (the server's step names are internal).
function stepWords(step, flavors) {
  if (!step || step === "planning") return "Getting the robot ready";
  if (step === "cone") return "Taking a cone";
  const m = /^flavor (\d+): (.*)$/.exec(step);
  if (m) return `Adding ${m[2]} (${m[1]} of ${flavors.length})`;
  if (step === "handing over") return "Bringing your cone to the pickup window";
  if (step === "returning home") return "Almost done";
  return "Making your cone";
}

// An order view -> [headline, detail, wait] for the tracking screen.
function orderWords(o) {
  const paused = live.shop === "paused", stopped = live.shop === "stopped";
  const hold = stopped ? "The shop is stopped for now. Please ask a member of staff."
    : paused ? "The shop is paused for a moment; you keep your place." : "";
  const wait = o.estimated_ready_s !== undefined ? `Ready in ${fmtWait(o.estimated_ready_s)}` : "";
  switch (o.status) {
    case "queued": {
      const pos = o.position || 0;
      const ahead = pos === 0 ? "You're next" : `${pos} ${pos === 1 ? "order" : "orders"} ahead of you`;
      return ["In the queue", ahead, hold || wait];
    }
    case "preparing": return ["Being made now", stepWords(o.step, o.flavors), hold || wait];
    case "ready": return ["Ready — collect your cone here", "Show your number at the pickup window.", ""];
    case "collected": return ["Collected — enjoy!", "", ""];
    case "cancelled": return ["Your order was cancelled",
      "Please ask a member of staff if you didn't expect this.", ""];
    default: return ["Sorry — we couldn't make your cone",
      "Please ask a member of staff; they will sort it out for you.", ""];
  }
}

function watchIdle() {
  const touched = () => { live.lastTouch = Date.now(); };
  for (const t of ["pointerdown", "keydown", "input", "touchstart", "wheel"]) {
    window.addEventListener(t, touched, { capture: true, passive: true });
  }
  setInterval(() => {
    if (Date.now() - live.lastTouch >= IDLE_S * 1000 && live.idleNow()) {
      live.lastTouch = Date.now();
      live.onIdle();
    }
  }, 250);
}
