// The 3D view: the table and its items in the domain's frame (metres, z up), the person and
// the robot, the belief as bars over the items, the robot's point and look rays and the
// mixed-reality highlight sphere, and the rays the session last heard. Labels are HTML
// elements placed over the canvas, every text set with textContent (names and words are data).

import * as THREE from "./vendor/three/three.module.js";

const FLOOR_Z = -0.75; // the table top is z = 0; a table 75 cm high
const BAR_HEIGHT = 0.4; // metres at probability 1
const COLOURS = {
  red: 0xd62828,
  yellow: 0xf4d03f,
  clear: 0xbfe6ff,
  blue: 0x1e88e5,
  green: 0x43a047,
  black: 0x222222,
  white: 0xf5f5f5,
  orange: 0xfb8c00,
  purple: 0x8e24aa,
  brown: 0x795548,
  grey: 0x9e9e9e,
  gray: 0x9e9e9e,
};

const vec = (p) => new THREE.Vector3(p.x, p.y, p.z);

function shapeOf(item) {
  const type = (item.attributes.type || item.id).toLowerCase();
  if (/glass|cup|mug|bottle|can/.test(type)) return new THREE.CylinderGeometry(0.035, 0.03, 0.12, 24);
  if (/marker|pen|pencil/.test(type)) {
    const geometry = new THREE.CylinderGeometry(0.01, 0.01, 0.13, 12);
    geometry.rotateZ(Math.PI / 2); // lying on the table
    return geometry;
  }
  if (/duck|ball|fruit|apple|orange/.test(type)) return new THREE.SphereGeometry(0.045, 24, 16);
  return new THREE.BoxGeometry(0.06, 0.06, 0.06);
}

function materialOf(item) {
  const colour = COLOURS[(item.attributes.colour || item.attributes.color || "").toLowerCase()] ?? 0x9e9e9e;
  const clear = (item.attributes.colour || "").toLowerCase() === "clear";
  return new THREE.MeshStandardMaterial({ color: colour, transparent: clear, opacity: clear ? 0.55 : 1, roughness: 0.5 });
}

function line(colour, dashed = false) {
  const geometry = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3()]);
  const material = dashed
    ? new THREE.LineDashedMaterial({ color: colour, dashSize: 0.05, gapSize: 0.03 })
    : new THREE.LineBasicMaterial({ color: colour });
  const object = new THREE.Line(geometry, material);
  object.visible = false;
  return object;
}

function setLine(object, from, to) {
  object.geometry.setFromPoints([from, to]);
  if (object.material.isLineDashedMaterial) object.computeLineDistances();
  object.visible = true;
}

export class View {
  constructor(canvas, labels) {
    this.canvas = canvas;
    this.labels = labels;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x15181d);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.05, 50);
    this.camera.up.set(0, 0, 1);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(1, 2, 4);
    this.scene.add(sun);
    this.items = new Map(); // id -> {item, mesh, bar, label, position}
    this.raycaster = new THREE.Raycaster();
    this.tablePlane = new THREE.Plane(new THREE.Vector3(0, 0, 1), 0);
    this.built = false;
    this.highlighted = null; // the item the sphere is over, or null
    this.resize();
    window.addEventListener("resize", () => this.resize());
    const frame = (time) => {
      this.render(time);
      requestAnimationFrame(frame);
    };
    requestAnimationFrame(frame);
  }

  resize() {
    const { clientWidth: w, clientHeight: h } = this.canvas.parentElement;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / Math.max(h, 1);
    this.camera.updateProjectionMatrix();
  }

  label(text, kind = "") {
    const element = document.createElement("div");
    element.className = `label ${kind}`;
    element.textContent = text;
    this.labels.appendChild(element);
    return element;
  }

  // the scene from /deixis/scene ---------------------------------------------------------
  build(scene) {
    if (this.built) return;
    const placed = scene.items.filter((item) => item.position);
    if (!placed.length) return false;
    this.built = true;
    this.sceneInfo = scene;
    const box = new THREE.Box3();
    for (const item of placed) box.expandByPoint(vec(item.position));
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    const table = new THREE.Mesh(
      new THREE.BoxGeometry(size.x + 0.5, size.y + 0.6, 0.03),
      new THREE.MeshStandardMaterial({ color: 0x6d4c41, roughness: 0.9 }),
    );
    table.position.set(centre.x, centre.y, -0.015);
    this.scene.add(table);
    const grid = new THREE.GridHelper(8, 16, 0x444444, 0x2a2a2a);
    grid.rotateX(Math.PI / 2);
    grid.position.z = FLOOR_Z;
    this.scene.add(grid);
    for (const item of placed) {
      const position = vec(item.position);
      const mesh = new THREE.Mesh(shapeOf(item), materialOf(item));
      mesh.position.copy(position);
      mesh.userData.item = item.id;
      const bar = new THREE.Mesh(
        new THREE.BoxGeometry(0.03, 0.03, 1),
        new THREE.MeshStandardMaterial({ color: 0x4fc3f7, transparent: true, opacity: 0.85 }),
      );
      bar.position.set(position.x, position.y + 0.06, position.z + 0.08);
      this.scene.add(mesh, bar);
      const label = this.label("");
      const name = document.createElement("span");
      name.textContent = `${item.name} `;
      const p = document.createElement("span");
      p.className = "p";
      label.append(name, p);
      this.items.set(item.id, { item, mesh, bar, label, value: p, position });
    }
    this.buildPerson(scene.person);
    this.buildRobot(scene.robot);
    this.sphere = new THREE.Mesh(
      new THREE.SphereGeometry(0.09, 32, 24),
      new THREE.MeshStandardMaterial({ color: 0x66ffcc, emissive: 0x22aa77, transparent: true, opacity: 0.35 }),
    );
    this.sphere.visible = false;
    this.pointRay = line(0xffa726);
    this.lookRay = line(0x4fc3f7, true);
    this.gazeRay = line(0xffffff);
    this.gestureRay = line(0xffee58);
    this.scene.add(this.sphere, this.pointRay, this.lookRay, this.gazeRay, this.gestureRay);
    this.placeCamera(centre);
    this.setBelief(Object.fromEntries(placed.map((item) => [item.id, 1 / scene.items.length])));
    return true;
  }

  buildPerson(person) {
    this.person = { head: vec(person.head), hand: vec(person.hand) };
    const skin = new THREE.MeshStandardMaterial({ color: 0xe0ac69 });
    this.head = new THREE.Mesh(new THREE.SphereGeometry(0.1, 24, 16), skin);
    this.hand = new THREE.Mesh(new THREE.SphereGeometry(0.03, 16, 12), skin);
    this.body = new THREE.Mesh(
      new THREE.CylinderGeometry(0.16, 0.16, 1, 20),
      new THREE.MeshStandardMaterial({ color: 0x5c6bc0 }),
    );
    this.body.rotateX(Math.PI / 2);
    this.arm = line(0xe0ac69);
    this.scene.add(this.head, this.hand, this.body, this.arm);
    this.personLabel = this.label("person", "who");
    this.movePerson();
  }

  movePerson() {
    const { head, hand } = this.person;
    this.head.position.copy(head);
    this.hand.position.copy(hand);
    const top = head.z - 0.15;
    this.body.scale.set(1, Math.max(top - FLOOR_Z, 0.1), 1);
    this.body.position.set(head.x, head.y, (top + FLOOR_Z) / 2);
    const shoulder = new THREE.Vector3(head.x + Math.sign(hand.x - head.x || 1) * 0.18, head.y, head.z - 0.22);
    setLine(this.arm, shoulder, hand);
  }

  buildRobot(robot) {
    const face = vec(robot.face);
    this.face = face;
    const metal = new THREE.MeshStandardMaterial({ color: 0xb0bec5, metalness: 0.3, roughness: 0.4 });
    const head = new THREE.Mesh(new THREE.BoxGeometry(0.22, 0.16, 0.16), metal);
    head.position.copy(face);
    const body = new THREE.Mesh(new THREE.BoxGeometry(0.34, 0.24, 1), metal);
    const top = face.z - 0.12;
    body.scale.set(1, 1, Math.max(top - FLOOR_Z, 0.1));
    body.position.set(face.x, face.y - 0.05, (top + FLOOR_Z) / 2);
    const eyes = new THREE.Mesh(new THREE.BoxGeometry(0.14, 0.02, 0.03), new THREE.MeshBasicMaterial({ color: 0x4fc3f7 }));
    eyes.position.set(face.x, face.y + 0.08, face.z + 0.02);
    this.scene.add(head, body, eyes);
    this.shoulder = new THREE.Vector3(face.x + 0.22, face.y + 0.05, face.z - 0.2);
    this.robotLabel = this.label("robot", "who");
    this.speech = this.label("", "speech");
    this.speech.hidden = true;
  }

  // from behind the person's right shoulder and above, far enough to see the table, the
  // person and the robot (their bounding sphere fills the view)
  placeCamera(centre) {
    const points = [...this.items.values()].map((entry) => entry.position);
    points.push(this.person.head, this.face);
    const sphere = new THREE.Sphere().setFromPoints(points);
    const back = this.person.head.clone().sub(centre).setZ(0).normalize();
    const side = new THREE.Vector3(0, 0, 1).cross(back);
    const azimuth = THREE.MathUtils.degToRad(20);
    const elevation = THREE.MathUtils.degToRad(38);
    const direction = back
      .multiplyScalar(Math.cos(azimuth))
      .addScaledVector(side, Math.sin(azimuth))
      .multiplyScalar(Math.cos(elevation))
      .setZ(Math.sin(elevation));
    const fov = THREE.MathUtils.degToRad(this.camera.fov) / 2;
    const distance = (sphere.radius / Math.sin(Math.min(fov, fov * this.camera.aspect))) * 0.9;
    this.target = sphere.center.clone().lerp(centre, 0.35);
    this.camera.position.copy(this.target).addScaledVector(direction, distance);
    this.camera.lookAt(this.target);
  }

  // live state ------------------------------------------------------------------------------
  setBelief(belief) {
    let top = null;
    for (const [id, p] of Object.entries(belief)) {
      const entry = this.items.get(id);
      if (!entry) continue;
      entry.bar.scale.z = Math.max(p * BAR_HEIGHT, 0.002);
      entry.bar.position.z = entry.position.z + 0.08 + (p * BAR_HEIGHT) / 2;
      entry.value.textContent = `${(p * 100).toFixed(0)}%`;
      entry.p = p;
      if (top === null || p > top.p) top = entry;
    }
    for (const entry of this.items.values()) entry.label.classList.toggle("top", entry === top);
  }

  setPersonJoint(joint, position) {
    if (!this.person) return;
    this.person[joint] = vec(position);
    this.movePerson();
  }

  // the robot's action: a question shows until the next action that is not a wait, or the next trial
  showAction(action) {
    if (!this.built || action.kind === "wait") return;
    this.clearAction();
    const target = action.position ? vec(action.position) : null;
    if (action.kind === "highlight" && target) {
      this.sphere.position.copy(target);
      this.sphere.visible = true;
      this.highlighted = action.item;
    } else if (action.kind === "point" && target) {
      setLine(this.pointRay, this.shoulder, target);
    } else if (action.kind === "look" && target) {
      setLine(this.lookRay, this.face, target);
    } else if (action.kind === "pick" && target) {
      setLine(this.pointRay, this.shoulder, target);
    }
    this.speech.textContent = action.text;
    this.speech.hidden = false;
  }

  clearAction() {
    if (!this.built) return;
    this.sphere.visible = false;
    this.highlighted = null;
    this.pointRay.visible = this.lookRay.visible = false;
    this.speech.hidden = true;
  }

  // a ray the session heard (gesture or gaze), drawn for a moment
  showRay(kind, origin, direction) {
    if (!this.built) return;
    const from = new THREE.Vector3(...origin);
    const to = from.clone().addScaledVector(new THREE.Vector3(...direction).normalize(), 3);
    const ray = kind === "gaze" ? this.gazeRay : this.gestureRay;
    setLine(ray, from, to);
    ray.userData.until = performance.now() + (kind === "gaze" ? 250 : 1200);
  }

  // picking: what is under a point of the canvas (client pixels)
  pick(clientX, clientY) {
    if (!this.built) return null;
    const rect = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    const meshes = [...this.items.values()].map((entry) => entry.mesh);
    const [hit] = this.raycaster.intersectObjects(meshes, false);
    if (hit) return { item: hit.object.userData.item, point: hit.point, centre: hit.object.position.clone() };
    const point = this.raycaster.ray.intersectPlane(this.tablePlane, new THREE.Vector3());
    return point ? { item: null, point, centre: point } : null;
  }

  // where an item is on the canvas, in client pixels (tests click there)
  screenOf(id) {
    const entry = this.items.get(id);
    if (!entry) return null;
    const rect = this.canvas.getBoundingClientRect();
    const p = entry.position.clone().project(this.camera);
    return { x: rect.left + ((p.x + 1) / 2) * rect.width, y: rect.top + ((1 - p.y) / 2) * rect.height };
  }

  render(time) {
    if (this.built) {
      const pulse = 1 + 0.08 * Math.sin(time / 200);
      this.sphere.scale.setScalar(pulse);
      for (const ray of [this.gazeRay, this.gestureRay]) {
        if (ray.visible && performance.now() > ray.userData.until) ray.visible = false;
      }
      this.placeLabels();
    }
    this.renderer.render(this.scene, this.camera);
  }

  // item labels that would overlap are stacked upwards, nearest the table first
  separateLabels() {
    const labels = [...this.items.values()].map((entry) => entry.label).filter((label) => label.style.display !== "none");
    labels.sort((a, b) => parseFloat(b.style.top) - parseFloat(a.style.top));
    const placed = [];
    for (const label of labels) {
      const width = label.offsetWidth;
      const height = label.offsetHeight + 2;
      const left = parseFloat(label.style.left) - width / 2;
      let top = parseFloat(label.style.top);
      for (const other of placed) {
        const apart = left + width < other.left || other.left + other.width < left;
        if (!apart && top > other.top - height && top < other.top + height) top = other.top - height;
      }
      label.style.top = `${top}px`;
      placed.push({ left, width, top });
    }
  }

  placeLabels() {
    const place = (element, position) => {
      const p = position.clone().project(this.camera);
      const hidden = p.z > 1 || p.z < -1;
      element.style.display = hidden ? "none" : "";
      element.style.left = `${((p.x + 1) / 2) * this.canvas.clientWidth}px`;
      element.style.top = `${((1 - p.y) / 2) * this.canvas.clientHeight}px`;
    };
    for (const entry of this.items.values()) {
      place(entry.label, entry.position.clone().setZ(entry.position.z + 0.1 + (entry.p || 0) * BAR_HEIGHT));
    }
    this.separateLabels();
    place(this.personLabel, this.person.head.clone().setZ(this.person.head.z + 0.14));
    place(this.robotLabel, this.face.clone().setZ(this.face.z + 0.14));
    place(this.speech, this.face.clone().setZ(this.face.z + 0.32));
  }
}
