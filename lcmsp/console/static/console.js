// The coach console page: draws the frames the server streams and sends the coach's commands.
// Plain browser JavaScript, no build step and nothing fetched from elsewhere.
"use strict";

const TEAM_COLOURS = { team_0: "#2563eb", team_1: "#dc2626", ego: "#f59e0b" };
const SERIES_COLOURS = ["#2563eb", "#dc2626", "#16a34a", "#9333ea", "#ea580c", "#0891b2"];
const CHART_POINTS = 120;

let socket = null;
let meta = null;
let lastFrame = null;
const teamViews = {};        // team -> its panel's elements and chart history
const editing = {};          // "team/param" -> time until which the server's value is not shown

function el(tag, attributes = {}, text = null) {
  const node = document.createElement(tag);
  for (const [name, value] of Object.entries(attributes)) node.setAttribute(name, value);
  if (text !== null) node.textContent = text;
  return node;
}

function send(message) {
  if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(message));
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  socket = new WebSocket(`${scheme}//${location.host}/ws`);
  socket.onopen = () => { document.getElementById("connection").textContent = "live"; };
  socket.onclose = () => {
    document.getElementById("connection").textContent = "disconnected; retrying...";
    setTimeout(connect, 1000);
  };
  socket.onmessage = (event) => {
    const message = JSON.parse(event.data);
    if (message.type === "meta") setUp(message);
    else if (message.type === "frame") showFrame(message);
    else if (message.type === "style") logStyle(message);
    else if (message.type === "episode") logLine(`episode ${message.episode} over after ${message.steps} steps`);
    else if (message.type === "error") showError(message);
  };
}

// ------------------------------------------------------------------ set-up from the meta message
function setUp(message) {
  meta = message;
  document.getElementById("scenario").textContent = `${meta.scenario} v${meta.version}, translator ${meta.translator}`;
  const speed = document.getElementById("speed");
  speed.replaceChildren();
  for (const value of meta.speeds) {
    const option = el("option", { value: String(value) }, value === "max" ? "max" : `${value}x`);
    speed.appendChild(option);
  }
  speed.value = "1";
  const teams = document.getElementById("teams");
  teams.replaceChildren();
  document.getElementById("log").replaceChildren();
  for (const team of meta.teams) teams.appendChild(teamPanel(team));
}

function teamPanel(team) {
  const panel = el("div", { class: "team", id: `team-${team}` });
  panel.appendChild(el("h2", {}, team === "ego" ? "The car (ego)" : `Team ${team}`));
  const form = el("form", { class: "instruction" });
  const input = el("input", { id: `instruction-${team}`, type: "text", placeholder: "type an instruction and press Enter",
                              maxlength: String(meta.max_instruction_chars * 2), autocomplete: "off" });
  const button = el("button", { id: `send-${team}`, type: "submit" }, "Send");
  form.append(input, button);
  form.addEventListener("submit", (event) => {
    event.preventDefault();
    errorBox(team).textContent = "";
    send({ type: "instruct", team, text: input.value });
  });
  panel.appendChild(form);
  panel.appendChild(el("div", { class: "error", id: `error-${team}`, role: "alert" }));

  panel.appendChild(el("h3", {}, "Degree table"));
  panel.appendChild(el("table", { id: `degrees-${team}` }));
  panel.appendChild(el("p", { class: "reasoning", id: `reasoning-${team}` }));

  panel.appendChild(el("h3", {}, "Style"));
  const controls = el("div", { class: "style-controls" });
  for (const name of meta.floats) {
    const param = meta.params.find((p) => p.name === name);
    const label = el("label", { for: `slider-${team}-${name}`, title: `${param.low} ... ${param.high}` }, name);
    const slider = el("input", { id: `slider-${team}-${name}`, type: "range", min: "0", max: "1", step: "0.05", value: "0.5" });
    const value = el("span", { id: `value-${team}-${name}` }, "0.50");
    slider.addEventListener("input", () => {
      editing[`${team}/${name}`] = Date.now() + 1500;
      value.textContent = Number(slider.value).toFixed(2);
    });
    slider.addEventListener("change", () => {
      editing[`${team}/${name}`] = Date.now() + 1500;
      send({ type: "style", team, values: { [name]: Number(slider.value) } });
    });
    controls.append(label, slider, value);
  }
  for (const group of meta.groups) {
    const row = el("div", { class: "group", id: `group-${team}-${group.name}` });
    row.appendChild(el("b", {}, group.label));
    const inputType = group.exclusive ? "radio" : "checkbox";
    if (group.exclusive) {
      const none = el("input", { type: "radio", name: `${team}-${group.name}`, id: `option-${team}-${group.name}-none` });
      none.addEventListener("change", () => {
        for (const option of group.options) editing[`${team}/${option}`] = Date.now() + 1500;
        send({ type: "style", team, values: Object.fromEntries(group.options.map((o) => [o, 0])) });
      });
      row.append(labelled(none, "no preference"));
    }
    group.options.forEach((option, index) => {
      const box = el("input", { type: inputType, name: `${team}-${group.name}`, id: `option-${team}-${option}` });
      box.addEventListener("change", () => {
        editing[`${team}/${option}`] = Date.now() + 1500;
        send({ type: "style", team, values: { [option]: box.checked ? 1 : 0 } });
      });
      row.append(labelled(box, group.option_labels[index]));
    });
    controls.appendChild(row);
  }
  panel.appendChild(controls);

  panel.appendChild(el("h3", {}, "Live metrics (since the last style change)"));
  panel.appendChild(el("table", { id: `metrics-${team}` }));
  const chart = el("canvas", { class: "chart", id: `chart-${team}`, width: "380", height: "110" });
  panel.appendChild(chart);
  teamViews[team] = { chart, history: [], segment: -1 };
  return panel;
}

function labelled(input, text) {
  const label = el("label", {});
  label.append(input, document.createTextNode(" " + text));
  return label;
}

function errorBox(team) {
  return document.getElementById(team ? `error-${team}` : "page-error") || document.getElementById("page-error");
}

// ------------------------------------------------------------------ frames
function showFrame(frame) {
  lastFrame = frame;
  document.getElementById("episode").textContent = frame.episode;
  document.getElementById("step").textContent = frame.step;
  const seconds = Math.floor(frame.step / (meta ? meta.steps_per_second : 10));
  document.getElementById("clock").textContent = `${Math.floor(seconds / 60)}:${String(seconds % 60).padStart(2, "0")}`;
  document.getElementById("pause").textContent = frame.paused ? "Resume" : "Pause";
  const speed = document.getElementById("speed");
  if (document.activeElement !== speed) speed.value = String(frame.speed);
  const scene = frame.scene;
  if (scene.kind === "pitch") {
    document.getElementById("score").textContent = `${scene.sides.left} ${scene.score[0]} - ${scene.score[1]} ${scene.sides.right}`;
    drawPitch(scene);
  } else {
    document.getElementById("score-box").hidden = true;
    drawRoad(scene);
  }
  for (const [team, state] of Object.entries(frame.teams)) showTeam(team, state);
}

function showTeam(team, state) {
  const now = Date.now();
  for (const name of meta.floats) {
    if ((editing[`${team}/${name}`] || 0) > now) continue;
    const slider = document.getElementById(`slider-${team}-${name}`);
    if (document.activeElement === slider && (editing[`${team}/${name}`] || 0) > now) continue;
    slider.value = String(state.style[name]);
    document.getElementById(`value-${team}-${name}`).textContent = state.style[name].toFixed(2);
  }
  for (const group of meta.groups) {
    // A group the coach has just clicked keeps the click until the server's style has caught up.
    if (group.options.some((option) => (editing[`${team}/${option}`] || 0) > now)) continue;
    let any = false;
    for (const option of group.options) {
      const on = state.style[option] >= 0.5;
      any = any || on;
      document.getElementById(`option-${team}-${option}`).checked = on;
    }
    const none = document.getElementById(`option-${team}-${group.name}-none`);
    if (none) none.checked = !any;
  }
  showMetrics(team, state);
}

function activeIndicators(style) {
  // An indicator is active when one of its parameters is a Float or a switched-on option.
  return meta.indicators.filter((indicator) =>
    indicator.params.some((p) => meta.floats.includes(p) || style[p] >= 0.5));
}

function showMetrics(team, state) {
  const view = teamViews[team];
  if (!view) return;
  if (state.segment !== view.segment) { view.segment = state.segment; view.history = []; }
  const active = new Set(activeIndicators(state.style).map((i) => i.metric));
  const table = document.getElementById(`metrics-${team}`);
  table.replaceChildren();
  for (const indicator of meta.indicators) {
    const value = state.metrics[indicator.metric];
    if (value === undefined) continue;
    const row = el("tr", active.has(indicator.metric) ? { class: "active" } : {});
    row.append(el("td", {}, indicator.label), el("td", {}, `${(value * indicator.scale).toFixed(2)} ${indicator.unit}`));
    table.appendChild(row);
  }
  // The server reads the metrics a few times a second; frames in between repeat them.
  const key = JSON.stringify(state.metrics);
  const last = view.history[view.history.length - 1];
  if (!last || last.key !== key) {
    view.history.push({ key, metrics: state.metrics });
    if (view.history.length > CHART_POINTS) view.history.shift();
  }
  drawChart(view, [...active].slice(0, SERIES_COLOURS.length));
}

function drawChart(view, metrics) {
  const canvas = view.chart, context = canvas.getContext("2d");
  context.clearRect(0, 0, canvas.width, canvas.height);
  context.font = "11px sans-serif";
  metrics.forEach((metric, index) => {
    const indicator = meta.indicators.find((i) => i.metric === metric);
    const values = view.history.map((h) => h.metrics[metric]).filter((v) => v !== undefined).map((v) => v * indicator.scale);
    if (!values.length) return;
    let low = Math.min(...values), high = Math.max(...values);
    if (high - low < 1e-9) { low -= 0.5; high += 0.5; }
    context.strokeStyle = context.fillStyle = SERIES_COLOURS[index];
    context.beginPath();
    values.forEach((value, i) => {
      const x = 4 + (canvas.width - 8) * i / Math.max(CHART_POINTS - 1, 1);
      const y = canvas.height - 6 - (canvas.height - 22) * (value - low) / (high - low);
      if (i === 0) context.moveTo(x, y); else context.lineTo(x, y);
    });
    context.stroke();
    context.fillText(indicator.label, 4 + index * 95, 11);
  });
}

// ------------------------------------------------------------------ drawing
function drawPitch(scene) {
  const canvas = document.getElementById("view"), context = canvas.getContext("2d");
  const margin = 20, width = canvas.width - 2 * margin, height = canvas.height - 2 * margin;
  const px = (x) => margin + (x + 1) / 2 * width;
  const py = (y) => margin + (y + 0.42) / 0.84 * height;
  context.fillStyle = "#2f7d32";
  context.fillRect(0, 0, canvas.width, canvas.height);
  context.strokeStyle = "rgba(255,255,255,0.85)";
  context.lineWidth = 2;
  context.strokeRect(px(-1), py(-0.42), width, height);
  context.beginPath(); context.moveTo(px(0), py(-0.42)); context.lineTo(px(0), py(0.42)); context.stroke();
  context.beginPath(); context.arc(px(0), py(0), height * 0.11, 0, 2 * Math.PI); context.stroke();
  for (const side of [-1, 1]) {
    const box = 0.314, half = 0.249;
    const x0 = side < 0 ? px(-1) : px(1 - box);
    context.strokeRect(x0, py(-half), px(-1 + box) - px(-1), py(half) - py(-half));
    context.fillStyle = "#e5e7eb";
    const goalX = side < 0 ? px(-1) - 6 : px(1);
    context.fillRect(goalX, py(-0.044), 6, py(0.044) - py(-0.044));
  }
  const drawTeam = (points, colour, controlled) => {
    points.forEach(([x, y], index) => {
      context.beginPath();
      context.arc(px(x), py(y), 7, 0, 2 * Math.PI);
      context.fillStyle = colour;
      context.fill();
      if (controlled.includes(index)) {
        context.strokeStyle = "#fde047"; context.lineWidth = 3; context.stroke();
      }
    });
  };
  drawTeam(scene.left, TEAM_COLOURS[scene.sides.left], scene.controlled);
  drawTeam(scene.right, TEAM_COLOURS[scene.sides.right], []);
  const [bx, by, bz] = scene.ball;
  context.beginPath();
  context.fillStyle = "rgba(0,0,0,0.3)";
  context.arc(px(bx) + bz * 4, py(by) + bz * 4, 4, 0, 2 * Math.PI); context.fill();
  context.beginPath();
  context.fillStyle = "#ffffff";
  context.arc(px(bx), py(by), 4 + Math.min(bz, 3), 0, 2 * Math.PI); context.fill();
  context.fillStyle = "#ffffff";
  context.font = "bold 16px sans-serif";
  context.fillText(`${scene.score[0]} - ${scene.score[1]}`, canvas.width / 2 - 18, 15);
}

function drawRoad(scene) {
  const canvas = document.getElementById("view"), context = canvas.getContext("2d");
  if (canvas.height !== 200) canvas.height = 200;
  const span = scene.behind_m + scene.ahead_m;
  const scale = canvas.width / span;                   // pixels per metre
  const half = scene.lane_width / 2;
  const top = scene.lanes[0] - half, bottom = scene.lanes[scene.lanes.length - 1] + half;
  const roadPx = (bottom - top) * scale;
  const y0 = (canvas.height - roadPx) / 2;
  const px = (dx) => (dx + scene.behind_m) * scale;
  const py = (y) => y0 + (y - top) * scale;
  context.fillStyle = "#4b5563";
  context.fillRect(0, 0, canvas.width, canvas.height);
  context.fillStyle = "#374151";
  context.fillRect(0, y0, canvas.width, roadPx);
  context.strokeStyle = "#f9fafb";
  context.lineWidth = 2;
  context.setLineDash([]);
  for (const edge of [top, bottom]) { context.beginPath(); context.moveTo(0, py(edge)); context.lineTo(canvas.width, py(edge)); context.stroke(); }
  context.setLineDash([3 * scale, 6 * scale]);
  context.lineDashOffset = (scene.ego_x % (9)) * scale;
  for (let i = 0; i + 1 < scene.lanes.length; i++) {
    const y = (scene.lanes[i] + scene.lanes[i + 1]) / 2;
    context.beginPath(); context.moveTo(0, py(y)); context.lineTo(canvas.width, py(y)); context.stroke();
  }
  context.setLineDash([]);
  for (const [dx, y, heading, length, width, isEgo, crashed] of scene.cars) {
    context.save();
    context.translate(px(dx), py(y));
    context.rotate(heading);
    context.fillStyle = crashed ? "#ef4444" : (isEgo ? TEAM_COLOURS.ego : "#d1d5db");
    context.fillRect(-length / 2 * scale, -width / 2 * scale, length * scale, width * scale);
    context.restore();
  }
  context.fillStyle = "#f9fafb";
  context.font = "bold 15px sans-serif";
  context.fillText(`${(scene.speed_mps * 3.6).toFixed(0)} km/h`, 10, 20);
}

// ------------------------------------------------------------------ log and errors
function logLine(text, className = "") {
  const log = document.getElementById("log");
  const item = el("li", className ? { class: className } : {}, text);
  log.appendChild(item);
  while (log.children.length > 200) log.removeChild(log.firstChild);
  log.scrollTop = log.scrollHeight;
}

function logStyle(event) {
  const what = event.instruction ? `"${event.instruction}"` : `${event.source} style`;
  const latency = event.latency_ms != null ? `, ${event.latency_ms} ms` : "";
  logLine(`episode ${event.episode}, step ${event.step}: ${event.team} ${what} (${event.source}${latency})`);
  if (event.instruction && !event.history) errorBox(event.team).textContent = "";
  if (event.translator) showTranslation(event);
}

function showTranslation(event) {
  const table = document.getElementById(`degrees-${event.team}`);
  if (!table) return;
  table.replaceChildren();
  for (const [key, degree] of Object.entries(event.degrees)) {
    const group = meta.groups.find((g) => g.name === key);
    const shown = group ? (degree < 0 ? "no preference" : group.option_labels[degree]) : `${degree} / 10`;
    const row = el("tr");
    row.append(el("td", {}, key), el("td", {}, shown));
    table.appendChild(row);
  }
  document.getElementById(`reasoning-${event.team}`).textContent = event.reasoning || "";
}

function showError(message) {
  if (!message.history) errorBox(message.team).textContent = message.message;
  if (message.seq !== undefined) logLine(`step ${message.step}: ${message.message}`, "error");
}

// ------------------------------------------------------------------ controls
document.getElementById("pause").addEventListener("click", () => {
  send({ type: "pause", paused: !(lastFrame && lastFrame.paused) });
});
document.getElementById("restart").addEventListener("click", () => send({ type: "restart" }));
document.getElementById("speed").addEventListener("change", (event) => {
  const value = event.target.value;
  send({ type: "speed", value: value === "max" ? "max" : Number(value) });
});
connect();
