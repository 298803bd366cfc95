// The page: one rosbridge connection to the server that served it (the token, if any, comes
// from this page's ?token=), the 3D view, the belief, the robot's line and a transcript, and
// the person's inputs on the bridge's topics: typed turns (/deixis/speech), yes and no
// (/deixis/answer), a click or a held button points from the hand (/deixis/gesture), the
// mouse over the view is the person's gaze from the head (/deixis/gaze), streamed at the
// headset's rate while the pointer is over the view: the page advertises the gaze topic
// only then, so the robot plans for gaze only while it comes.

import { Ros } from "./rosbridge.js";
import { View } from "./view.js";

const $ = (id) => document.getElementById(id);
const token = new URLSearchParams(location.search).get("token");
const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/${token ? `?token=${encodeURIComponent(token)}` : ""}`;
const ros = new Ros(url);
const view = new View($("scene"), $("labels"));

const RAY = "deixis_msgs/Ray";
const state = {
  connected: false,
  scene: null,
  belief: {},
  action: null,
  trial: null,
  statuses: [],
  errors: [],
};
// for a person at the console and for tests: what the page knows, and where an item is drawn
window.deixis = {
  state,
  view,
  highlighted: () => (view.built && view.sphere.visible ? view.highlighted : null),
  screenOf: (id) => view.screenOf(id),
};

function transcript(text, kind = "") {
  const list = $("transcript");
  const entry = document.createElement("li");
  entry.className = kind;
  entry.textContent = text;
  list.prepend(entry);
  while (list.children.length > 60) list.lastChild.remove();
}

const percent = (p) => `${(p * 100).toFixed(1)}%`;

function showBelief(belief) {
  const list = $("belief");
  const names = new Map((state.scene?.items || []).map((item) => [item.id, item.name]));
  const rows = Object.entries(belief).sort((a, b) => b[1] - a[1]);
  list.replaceChildren(
    ...rows.map(([id, p]) => {
      const row = document.createElement("li");
      const name = document.createElement("span");
      name.textContent = names.get(id) || id;
      const bar = document.createElement("div");
      bar.className = "bar";
      bar.style.width = `${Math.max(p * 100, 0.5)}%`;
      const value = document.createElement("span");
      value.className = "value";
      value.textContent = percent(p);
      row.append(name, bar, value);
      return row;
    }),
  );
}

// what the session publishes ---------------------------------------------------------------
ros.on("connection", () => {
  state.connected = true;
  $("connection").textContent = "connected";
  $("connection").className = "on";
});
ros.on("close", () => {
  state.connected = false;
  $("connection").textContent = "disconnected";
  $("connection").className = "off";
});
ros.on("status", (message) => {
  state.statuses.push(message.msg);
  $("status").textContent = message.msg;
});

ros.subscribe("/deixis/scene", "deixis_msgs/Scene", (scene) => {
  state.scene = scene;
  $("title").textContent = `Deixis · ${scene.domain}${scene.layout ? ` (${scene.layout})` : ""}`;
  const drawn = view.build(scene);
  $("no-layout").hidden = drawn !== false;
});
ros.subscribe("/deixis/belief", "deixis_msgs/Belief", (message) => {
  state.belief = message.belief;
  view.setBelief(message.belief);
  showBelief(message.belief);
});
ros.subscribe("/deixis/action", "deixis_msgs/Action", (action) => {
  if (action.kind === "wait" && state.action && state.action.kind !== "wait") {
    $("waiting").textContent = action.waiting_for ? `waiting for ${action.waiting_for}` : "";
    return; // a question stays on show while the robot waits for its answer
  }
  state.action = action;
  view.showAction(action);
  $("robot-line").textContent = action.kind === "wait" ? "the robot waits" : `the robot ${action.text}`;
  $("waiting").textContent = action.waiting_for ? `waiting for ${action.waiting_for}` : "";
  if (action.kind !== "wait") transcript(`robot ${action.text}`, "robot-said");
});
ros.subscribe("/deixis/trial", "deixis_msgs/Trial", (trial) => {
  state.trial = trial;
  if (trial.status === "started") {
    state.action = null;
    view.clearAction();
    transcript(`trial ${trial.trial}`, "note");
  } else {
    transcript(`trial ${trial.trial}: ${trial.status}${trial.item ? ` ${trial.item}` : ""}`, "note");
  }
});
ros.subscribe("/deixis/observation", "deixis_msgs/Observation", (observation) => {
  const { kind, data, source } = observation;
  if (kind === "gaze" || kind === "gesture") {
    view.showRay(kind, data.origin, data.direction);
    if (kind === "gaze") return; // streamed: drawn, not listed
  }
  const what = kind === "speech" ? `“${data.words.join(" ")}”` : kind;
  transcript(`${source}: ${what}`);
});
ros.subscribe("/deixis/no_evidence", "deixis_msgs/NoEvidence", (message) => {
  transcript(`moved nothing: ${message.reason}`, "note");
});
ros.subscribe("/deixis/sensors", "deixis_msgs/Sensors", (message) => {
  const byMode = {};
  for (const [name, mode] of Object.entries(message.sensors)) (byMode[mode] ||= []).push(name);
  $("sensors").textContent = Object.entries(byMode)
    .map(([mode, names]) => `${mode}: ${names.join(", ")}`)
    .join(" · ");
});
ros.subscribe("/deixis/error", "deixis_msgs/Error", (error) => {
  state.errors.push(error);
  transcript(`error ${error.source}: ${error.message}`, "note");
});
for (const joint of ["head", "hand"]) {
  ros.subscribe(`/deixis/person/${joint}`, "geometry_msgs/PoseStamped", (pose) => {
    view.setPersonJoint(joint, pose.pose.position);
  });
}

// what the person does ----------------------------------------------------------------------
$("say").addEventListener("submit", (event) => {
  event.preventDefault();
  const text = $("turn").value.trim();
  if (!text) return;
  ros.publish("/deixis/speech", "std_msgs/String", { data: text });
  $("turn").value = "";
});
$("yes").addEventListener("click", () => ros.publish("/deixis/answer", "std_msgs/Bool", { data: true }));
$("no").addEventListener("click", () => ros.publish("/deixis/answer", "std_msgs/Bool", { data: false }));
$("new-trial").addEventListener("click", () => ros.publish("/deixis/new_trial", "std_msgs/Empty", {}));

const xyz = (v) => ({ x: v.x, y: v.y, z: v.z });
function ray(from, to) {
  return { origin: xyz(from), direction: xyz(to.clone().sub(from)) };
}

const pointer = { inside: false, x: 0, y: 0, held: false };
const canvas = $("scene");
canvas.addEventListener("pointerenter", () => {
  pointer.inside = true;
});
canvas.addEventListener("pointerleave", () => {
  pointer.inside = false;
  pointer.held = false;
  ros.unadvertise("/deixis/gesture");
});
canvas.addEventListener("pointermove", (event) => {
  pointer.inside = true;
  pointer.x = event.clientX;
  pointer.y = event.clientY;
});

// pointing: a ray from the hand at the item's centre (or the table) while the button is held
function point() {
  const hit = view.pick(pointer.x, pointer.y);
  if (hit) ros.publish("/deixis/gesture", RAY, ray(view.person.hand, hit.centre));
}
canvas.addEventListener("pointerdown", (event) => {
  pointer.x = event.clientX;
  pointer.y = event.clientY;
  pointer.held = true;
  point();
});
window.addEventListener("pointerup", () => {
  if (!pointer.held) return;
  pointer.held = false;
  ros.unadvertise("/deixis/gesture");
});

// gaze: a ray from the head at what is under the pointer, at the headset's rate
function tick() {
  if (pointer.held && pointer.inside && view.built) point();
  if (pointer.inside && $("gaze").checked && view.built && ros.connected) {
    const hit = view.pick(pointer.x, pointer.y);
    if (hit) ros.publish("/deixis/gaze", RAY, ray(view.person.head, hit.point));
  } else {
    ros.unadvertise("/deixis/gaze");
  }
  setTimeout(tick, 1000 / (state.scene?.gaze_rate_hz || 30));
}
tick();
$("gaze").addEventListener("change", () => {
  $("gaze-label").textContent = $("gaze").checked ? "the mouse is your gaze" : "gaze off";
});
