"use strict";
// Today's stats as three small bar charts, hour by hour (UTC): orders served, mean planned
// cycle time, SSM delay (GET /api/operator/hourly). SVG built node by node.
const SVGNS = "http://www.w3.org/2000/svg";
const CHART_HOURS = 12;

function svgEl(tag, attrs) {
  const n = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) n.setAttribute(k, String(v));
  return n;
}

function barChart(title, rows, key, unit, color) {
  const W = 180, H = 70, pad = 14, vals = rows.map((r) => r[key] ?? 0);
  const top = Math.max(...vals, 1e-9), bw = (W - 4) / rows.length;
  const fig = el("figure", undefined, "chart");
  const svg = svgEl("svg", { viewBox: `0 0 ${W} ${H + pad}`, role: "img",
    "aria-label": `${title} per hour: ` + rows.map((r, i) => `${r.hour}h ${vals[i].toFixed(1)}`).join(", ") });
  rows.forEach((r, i) => {
    const h = (vals[i] / top) * (H - 4);
    const bar = svgEl("rect", { x: 2 + i * bw + 1, y: H - h, width: Math.max(1, bw - 2), height: h, fill: color });
    const tip = svgEl("title", {});
    tip.textContent = `${r.hour}:00 UTC: ${vals[i].toFixed(1)} ${unit}`;
    bar.append(tip);
    svg.append(bar);
    if (i % 3 === 0) {
      const t = svgEl("text", { x: 2 + i * bw, y: H + pad - 2, "font-size": 10, fill: "#5c5148" });
      t.textContent = `${r.hour}h`;
      svg.append(t);
    }
  });
  svg.append(svgEl("line", { x1: 0, y1: H, x2: W, y2: H, stroke: "#5c5148" }));
  fig.append(el("figcaption", `${title} (max ${top.toFixed(1)} ${unit})`), svg);
  return fig;
}

async function drawCharts() {
  const res = await fetch("/api/operator/hourly", { headers: auth() });
  if (!res.ok) return;
  const rows = (await res.json()).hours.slice(-CHART_HOURS);
  $("#charts").replaceChildren(barChart("orders/hour", rows, "served", "orders", "#c2410c"),
    barChart("mean cycle", rows, "cycle_s", "s", "#2563eb"), barChart("SSM delay", rows, "ssm_delay_s", "s", "#b91c1c"));
}
