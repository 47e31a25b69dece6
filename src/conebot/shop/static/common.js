"use strict";
// Shared by both pages: element helpers (text only, never markup) and flavor colours.
window.errors = [];
window.addEventListener("error", (e) => window.errors.push(String(e.message)));
window.addEventListener("unhandledrejection", (e) => window.errors.push(String(e.reason)));
const $ = (sel) => document.querySelector(sel);
function el(tag, text, cls) {
  const n = document.createElement(tag);
  if (text !== undefined && text !== null) n.textContent = String(text);
  if (cls) n.className = cls;
  return n;
}
const KNOWN = { vanilla: "#f3e5ab", chocolate: "#6b3e26", mango: "#ffb347", strawberry: "#f4a7b9",
  pistachio: "#93c572", "cookies and cream": "#d9d4cc", lemon: "#fff44f", mint: "#98ff98" };
function flavorColor(name) {
  if (KNOWN[name]) return KNOWN[name];
  let h = 0;
  for (const c of name) h = (h * 31 + c.charCodeAt(0)) % 360;
  return `hsl(${h}, 60%, 70%)`;
}
// The cone with its layers, bottom first, as SVG built node by node.
function coneSvg(flavors) {
  const ns = "http://www.w3.org/2000/svg";
  const svg = document.createElementNS(ns, "svg");
  svg.setAttribute("viewBox", "0 0 100 160");
  svg.setAttribute("width", "100");
  svg.setAttribute("height", "160");
  svg.setAttribute("role", "img");
  svg.setAttribute("aria-label", flavors.length ? "cone: " + flavors.join(", ") : "empty cone");
  const cone = document.createElementNS(ns, "polygon");
  cone.setAttribute("points", "22,90 78,90 50,158");
  cone.setAttribute("fill", "#d9a25f");
  svg.appendChild(cone);
  flavors.forEach((f, i) => {
    const s = document.createElementNS(ns, "ellipse");
    s.setAttribute("cx", "50");
    s.setAttribute("cy", String(80 - i * 26));
    s.setAttribute("rx", String(30 - i * 4));
    s.setAttribute("ry", "16");
    s.setAttribute("fill", flavorColor(f));
    s.setAttribute("stroke", "#0003");
    svg.appendChild(s);
  });
  return svg;
}
// Server-sent events over fetch (so a header can carry the operator's token).
async function streamEvents(url, headers, onEvent, signal) {
  const res = await fetch(url, { headers, signal });
  if (!res.ok) throw new Error(`${url}: HTTP ${res.status}`);
  const reader = res.body.getReader();
  const dec = new TextDecoder();
  let buf = "";
  for (;;) {
    const { value, done } = await reader.read();
    if (done) return;
    buf += dec.decode(value, { stream: true });
    let i;
    while ((i = buf.indexOf("\n\n")) >= 0) {
      const block = buf.slice(0, i);
      buf = buf.slice(i + 2);
      let ev = "message", data = "";
      for (const line of block.split("\n")) {
        if (line.startsWith("event: ")) ev = line.slice(7);
        else if (line.startsWith("data: ")) data += line.slice(6);
      }
      if (data) onEvent(ev, JSON.parse(data));
    }
  }
}
function fmtWait(s) {
  if (s === undefined || s === null) return "";
  if (s < 60) return `about ${Math.max(1, Math.round(s))} s`;
  return `about ${Math.round(s / 60)} min`;
}
