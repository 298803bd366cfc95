// A small rosbridge v2 client: the messages roslibjs sends (advertise, unadvertise, publish,
// subscribe), with the same ids and fields, over one WebSocket that reconnects and then
// advertises and subscribes again. Publishing while disconnected drops the message: a stale
// gaze ray is worth nothing later.

export class Ros {
  constructor(url) {
    this.url = url;
    this.count = 0;
    this.subscriptions = new Map(); // topic -> {type, callbacks, id}
    this.advertised = new Map(); // topic -> {type, id}
    this.handlers = { connection: [], close: [], status: [] };
    this.connected = false;
    this.connect();
  }

  on(event, callback) {
    this.handlers[event].push(callback);
  }

  emit(event, value) {
    for (const callback of this.handlers[event]) callback(value);
  }

  nextId(op, topic) {
    this.count += 1;
    return `${op}:${topic}:${this.count}`;
  }

  connect() {
    const socket = new WebSocket(this.url);
    this.socket = socket;
    socket.onopen = () => {
      this.connected = true;
      for (const [topic, ad] of this.advertised) this.sendAdvertise(topic, ad);
      for (const [topic, sub] of this.subscriptions) this.sendSubscribe(topic, sub);
      this.emit("connection");
    };
    socket.onclose = (event) => {
      const was = this.connected;
      this.connected = false;
      this.emit("close", event);
      setTimeout(() => this.connect(), was ? 500 : 2000);
    };
    socket.onerror = () => {}; // onclose follows and says what happened
    socket.onmessage = (event) => this.receive(event.data);
  }

  send(message) {
    if (this.connected) this.socket.send(JSON.stringify(message));
  }

  receive(text) {
    let message;
    try {
      message = JSON.parse(text);
    } catch {
      return;
    }
    if (message.op === "publish") {
      const sub = this.subscriptions.get(message.topic);
      if (sub) for (const callback of sub.callbacks) callback(message.msg);
    } else if (message.op === "status") {
      this.emit("status", message);
    }
  }

  advertise(topic, type) {
    if (this.advertised.has(topic)) return;
    const ad = { type, id: this.nextId("advertise", topic) };
    this.advertised.set(topic, ad);
    this.sendAdvertise(topic, ad);
  }

  sendAdvertise(topic, ad) {
    this.send({ op: "advertise", id: ad.id, type: ad.type, topic, latch: false, queue_size: 100 });
  }

  unadvertise(topic) {
    const ad = this.advertised.get(topic);
    if (!ad) return;
    this.advertised.delete(topic);
    this.send({ op: "unadvertise", id: ad.id, topic });
  }

  publish(topic, type, msg) {
    this.advertise(topic, type);
    this.send({ op: "publish", id: this.nextId("publish", topic), topic, msg, latch: false });
  }

  subscribe(topic, type, callback) {
    let sub = this.subscriptions.get(topic);
    if (!sub) {
      sub = { type, callbacks: [], id: this.nextId("subscribe", topic) };
      this.subscriptions.set(topic, sub);
      this.sendSubscribe(topic, sub);
    }
    sub.callbacks.push(callback);
  }

  sendSubscribe(topic, sub) {
    this.send({
      op: "subscribe",
      id: sub.id,
      type: sub.type,
      topic,
      compression: "none",
      throttle_rate: 0,
      queue_length: 0,
    });
  }
}
