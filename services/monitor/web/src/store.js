// What the page knows of the run, from decoded messages (live or from an MCAP file alike):
// ingest(topic, message, receive time in ns) is the one way in.
export const HISTORY_S = 30; // plots keep this much
const PLOT_STEP_S = 0.05; // one plotted point per car per step
const RATE_WINDOW_S = 2; // topic arrival rates over this window

export class Store {
  constructor() {
    this.reset();
  }

  reset() {
    this.t0Ns = null; // the first message's time: t = 0 on the plots
    this.now = 0; // s since t0, the latest message
    this.scene = this.scene ?? null; // kept across resets (it comes from the server)
    this.cars = new Map(); // car id -> { state, history: [{t, speed, accel}] }
    this.modes = new Map(); // ego car id -> GameModes
    this.beliefs = new Map(); // car id -> Belief
    this.beliefHistory = new Map(); // car id -> [{t, p: [...], n}]
    this.plans = new Map(); // car id -> EgoPlan
    this.loops = new Map(); // "service carK" -> {service, car, loop, t}
    this.topics = new Map(); // topic -> {count, arrivals: [t]}
    this.messages = 0;
  }

  time(ns) {
    if (this.t0Ns === null) this.t0Ns = ns;
    return Number(ns - this.t0Ns) * 1e-9;
  }

  ingest(topic, m, receiveNs) {
    if (topic === "mpog/scene") {
      this.scene = m;
      return;
    }
    const t = this.time(receiveNs);
    this.now = Math.max(this.now, t);
    this.messages += 1;
    let tr = this.topics.get(topic);
    if (!tr) this.topics.set(topic, (tr = { count: 0, arrivals: [] }));
    tr.count += 1;
    tr.arrivals.push(t);
    while (tr.arrivals.length && tr.arrivals[0] < t - RATE_WINDOW_S) tr.arrivals.shift();

    if (topic === "mpog/vehicle_state") {
      const id = m.car_id;
      let car = this.cars.get(id);
      if (!car) this.cars.set(id, (car = { state: null, history: [], updates: 0 }));
      car.state = m;
      car.updates += 1;
      const last = car.history[car.history.length - 1];
      if (!last || t - last.t >= PLOT_STEP_S) car.history.push({ t, speed: m.speed_mps, accel: m.accel_mps2 });
      trim(car.history, t);
    } else if (topic === "mpog/game_modes") {
      this.modes.set(m.car_id, m);
      this.loop("farm", m.car_id, m.loop, t);
    } else if (topic === "mpog/belief") {
      this.beliefs.set(m.car_id, m);
      let h = this.beliefHistory.get(m.car_id);
      if (!h) this.beliefHistory.set(m.car_id, (h = []));
      const p = [];
      for (let z = 0; z < m.num_modes; z++) p.push(Number(m.probability[z]));
      h.push({ t, p });
      trim(h, t);
    } else if (topic.startsWith("mpog/ego_plan/")) {
      this.plans.set(m.car_id, m);
      this.loop("planner", m.car_id, m.loop, t);
    } else if (topic === "mpog/tracker_status") {
      this.loop("tracker", m.car_id, m.loop, t);
    }
  }

  loop(service, car, loop, t) {
    this.loops.set(`${service} car${car}`, { service, car, loop, t });
  }

  rate(topic) {
    const tr = this.topics.get(topic);
    if (!tr) return 0;
    const recent = tr.arrivals.filter((a) => a >= this.now - RATE_WINDOW_S).length;
    return recent / Math.min(RATE_WINDOW_S, Math.max(this.now, 1e-3));
  }

  // Car ids: the scene's, and any car seen.
  carIds() {
    const ids = new Set(this.scene ? this.scene.cars.map((c) => c.id) : []);
    for (const id of this.cars.keys()) ids.add(id);
    return [...ids].sort((a, b) => a - b);
  }
}

function trim(list, t) {
  while (list.length && list[0].t < t - HISTORY_S) list.shift();
}

// Each agent's predicted path of each mode of a GameModes message: nominal_x is (T+1) x NX,
// row-major, each agent's state of state_dim / num_agents values starting with px, py.
export function modePaths(gm) {
  const nx = gm.state_dim;
  const agents = gm.num_agents;
  const stride = nx / agents;
  const paths = [];
  gm.modes.forEach((mode, z) => {
    const x = mode.nominal_x;
    const steps = x.length / nx;
    const perAgent = [];
    for (let a = 0; a < agents; a++) {
      const pts = [];
      for (let k = 0; k < steps; k++) pts.push([Number(x[k * nx + a * stride]), Number(x[k * nx + a * stride + 1])]);
      perAgent.push(pts);
    }
    paths.push({ z, valid: mode.valid, order: mode.order, agents: perAgent });
  });
  return paths;
}
