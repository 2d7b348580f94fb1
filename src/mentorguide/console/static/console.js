// mentorguide console: draws what /api/state says (live or at the replay time).
// Self-contained: no library, no CDN. The token comes from ?token= once, then lives in
// localStorage; it goes in the Authorization header (and ?token= for the WebSocket and audio).
"use strict";
(function () {
  const KEY = "mentorguide-token";
  const $ = (id) => document.getElementById(id);
  const NS = "http://www.w3.org/2000/svg";
  const ROWS = ["right_arm", "left_arm", "head", "carriage", "brows", "eyes"];
  const EMOTION_TINT = {
    neutral: "#9ecae1", joy: "#ffd54f", sad: "#6baed6", angry: "#ef5350", question: "#b39ddb",
    surprise: "#ffffff", fear: "#a5d6a7", interest: "#4dd0e1", sly: "#ffb74d",
    warm: "#ffcc80", cold: "#90caf9", bright: "#fffde7", dim: "#607d8b",
  };
  // brow tilt (deg, positive = inner end down) and lift (px, positive = up)
  const BROWS = {
    neutral: [0, 0], joy: [-6, 3], sad: [-16, 0], angry: [18, -3], question: [-4, 6],
    surprise: [0, 8], fear: [-14, 6], interest: [-3, 4], sly: [10, 0],
    up: [0, 8], down: [0, -4], frown: [18, -3], raised_left: [0, 0], raised_right: [0, 0],
  };
  const MOUTH = {
    joy: "M106 84 Q120 98 134 84", sad: "M108 92 Q120 82 132 92", angry: "M108 90 Q120 86 132 90",
    surprise: "M114 86 Q120 98 126 86 Q120 80 114 86", fear: "M108 90 Q120 84 132 90",
    sly: "M108 88 Q124 94 134 82", question: "M110 88 Q120 88 130 86",
  };
  // arm poses: [shoulder (0 = down, + = out and up), elbow bend]
  const POSES = {
    neutral: [8, 5], attention: [25, 30], right: [85, 0], raised: [165, 0], on_heart: [20, 120],
    open_palm: [55, 30], thinking: [30, 135], open_arms: [70, 10], hands_together: [20, 100],
    akimbo: [35, -110], proud: [15, 40], frightened: [40, 130], speaker: [45, 60],
    pointing: [90, 0],
  };
  // animations: [shoulder base, shoulder swing, elbow base, elbow swing, cycles]
  const ANIMS = {
    wave: [150, 10, 20, 30, 4], show_space: [60, 30, 10, 10, 1], slow_splash: [70, 35, 15, 10, 1],
    scratch_myself: [40, 5, 140, 15, 5], point_self: [30, 5, 130, 10, 1], beckon: [70, 5, 60, 40, 3],
    count_on_fingers: [40, 5, 90, 15, 3], stretch_both_ways: [90, 10, 0, 5, 1], shrug: [25, 15, 90, 15, 1],
    clap: [40, 8, 100, 30, 4], open_palms: [50, 20, 30, 15, 1], bow: [20, 10, 20, 5, 1],
  };
  let token = null, info = null, robot = null, state = null, colours = {};
  let replayT = 0, playing = false, speed = 1, lastFrame = 0, inFlight = false, want = null;

  function takeToken() {
    const url = new URL(location.href);
    const fromUrl = url.searchParams.get("token");
    if (fromUrl) {
      localStorage.setItem(KEY, fromUrl);
      url.searchParams.delete("token");
      history.replaceState(null, "", url.pathname + url.search + url.hash);
    }
    return localStorage.getItem(KEY);
  }

  async function api(path, options) {
    const opts = Object.assign({ headers: {} }, options || {});
    opts.headers = Object.assign({ Authorization: "Bearer " + token }, opts.headers);
    const r = await fetch(path, opts);
    if (r.status === 401) { localStorage.removeItem(KEY); showLogin("the token was not accepted"); throw new Error("401"); }
    return r;
  }

  function showLogin(why) {
    $("main").hidden = true; $("login").hidden = false;
    $("status").textContent = why || "token needed";
  }

  function el(tag, attrs, parent) {
    const e = document.createElementNS(NS, tag);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }

  // ------------------------------------------------------------------ robot drawing
  function armAngles(limb, side) {
    let [shoulder, elbow] = POSES[limb.pose] || POSES.neutral;
    if (limb.anim) {
      const a = ANIMS[limb.anim] || [60, 25, 30, 25, 2];
      const w = Math.sin(2 * Math.PI * a[4] * limb.phase);
      const ease = Math.sin(Math.PI * Math.min(1, limb.phase)); // rise and return
      shoulder = shoulder + (a[0] + a[1] * w - shoulder) * ease;
      elbow = elbow + (a[2] + a[3] * w - elbow) * ease;
    }
    if (limb.point_yaw !== undefined && limb.point_yaw !== null) {
      shoulder = 90; elbow = 0;
    }
    return [shoulder, elbow];
  }

  function drawArm(id, limb, busy, side) {
    const g = $(id);
    const [shoulder, elbow] = armAngles(limb, side);
    const sx = side === "right" ? 84 : 156; // the robot faces us: its right arm is on our left
    const sign = side === "right" ? 1 : -1;
    g.setAttribute("transform", `translate(${sx} 122) rotate(${(sign * shoulder).toFixed(2)})`);
    g.querySelector(".forearm").setAttribute("transform", `translate(0 44) rotate(${(-sign * elbow).toFixed(2)})`);
    g.dataset.shoulder = shoulder.toFixed(2);
    g.dataset.elbow = elbow.toFixed(2);
    g.dataset.anim = limb.anim || "";
    g.dataset.pose = limb.pose || "";
    g.classList.toggle("busy", !!busy);
  }

  function drawRobot(s) {
    const b = s.body;
    drawArm("right-arm", b.right_arm, s.resources.right_arm, "right");
    drawArm("left-arm", b.left_arm, s.resources.left_arm, "left");
    const yaw = Math.max(-80, Math.min(80, b.gaze.yaw || 0));
    let tilt = 0, dy = 0, dx = 0;
    const hp = b.head.pose;
    if (hp === "tilt_left") tilt = -12; else if (hp === "tilt_right") tilt = 12;
    else if (hp === "down") dy = 6; else if (hp === "up") dy = -5;
    if (b.head.anim) {
      const w = Math.sin(2 * Math.PI * 3 * b.head.phase);
      if (b.head.anim === "nodding") dy += 5 * w;
      else if (b.head.anim === "head_shake") dx += 9 * w;
      else if (b.head.anim === "tilt") tilt += 12 * w;
      else dx += 12 * w;
    }
    const head = $("head");
    head.setAttribute("transform", `translate(${dx.toFixed(2)} ${dy.toFixed(2)}) rotate(${tilt} 120 100)`);
    head.dataset.yaw = yaw.toFixed(2);
    // looking to its left (positive yaw) moves the face to our right
    $("face").setAttribute("transform", `translate(${(yaw / 80 * 14).toFixed(2)} 0)`);
    const emo = b.emotion;
    const tint = EMOTION_TINT[emo.eyes] || EMOTION_TINT[emo.facial] || EMOTION_TINT.neutral;
    $("eye-r").style.fill = tint; $("eye-l").style.fill = tint;
    $("eyes").dataset.tint = tint;
    const [bt, lift] = BROWS[emo.brows] || BROWS[emo.facial] || [0, 0];
    let rl = lift, ll = lift;
    if (emo.brows === "raised_left") ll = 8; if (emo.brows === "raised_right") rl = 8;
    $("brow-r").setAttribute("transform", `translate(0 ${-rl}) rotate(${bt} 112 50)`);
    $("brow-l").setAttribute("transform", `translate(0 ${-ll}) rotate(${-bt} 128 50)`);
    $("brows").dataset.emotion = emo.brows;
    $("mouth").setAttribute("d", MOUTH[emo.facial] || "M108 86 Q120 90 132 86");
    $("dial-needle").setAttribute("transform", `rotate(${(-b.heading).toFixed(2)})`);
    $("dial").dataset.heading = b.heading;
  }

  function drawAgents(s) {
    const body = $("agents").querySelector("tbody");
    body.textContent = "";
    Object.keys(s.agents).sort().forEach((agent) => {
      const a = s.agents[agent];
      const tr = document.createElement("tr");
      tr.dataset.agent = agent; tr.dataset.action = a.action; tr.dataset.actionId = a.action_id;
      [agent, a.action, a.source, Math.round(a.progress * 100) + " %"].forEach((v) => {
        const td = document.createElement("td"); td.textContent = v; tr.appendChild(td);
      });
      body.appendChild(tr);
    });
  }

  // ------------------------------------------------------------------ map
  function drawMap(s) {
    const svg = $("map-svg");
    svg.textContent = "";
    const room = s.room;
    const pts = [[s.pose.x, s.pose.y]].concat(room.exhibits.map((e) => e.position), room.listeners, s.route, s.goal ? [s.goal] : []);
    let x0 = Math.min(...pts.map((p) => p[0])) - 1.2, x1 = Math.max(...pts.map((p) => p[0])) + 1.2;
    let y0 = Math.min(...pts.map((p) => p[1])) - 1.2, y1 = Math.max(...pts.map((p) => p[1])) + 1.2;
    // room x is "up" on screen? keep x to the right, y up (SVG y is flipped)
    svg.setAttribute("viewBox", `${x0} ${-y1} ${x1 - x0} ${y1 - y0}`);
    const P = (p) => [p[0], -p[1]];
    const grid = el("g", { stroke: "#eee", "stroke-width": 0.02 }, svg);
    for (let x = Math.ceil(x0); x <= x1; x++) el("line", { x1: x, y1: -y1, x2: x, y2: -y0 }, grid);
    for (let y = Math.ceil(y0); y <= y1; y++) el("line", { x1: x0, y1: -y, x2: x1, y2: -y }, grid);
    if (s.route.length > 1) {
      el("polyline", { points: s.route.map((p) => P(p).join(",")).join(" "), fill: "none", stroke: "#90a4ae", "stroke-width": 0.05, "stroke-dasharray": "0.15 0.1", id: "route" }, svg);
    }
    room.exhibits.forEach((e) => {
      const [x, y] = P(e.position);
      const cur = s.tour.current === e.id || s.sentence.exhibit === e.id;
      el("rect", { x: x - 0.2, y: y - 0.2, width: 0.4, height: 0.4, fill: cur ? "#4c78a8" : "#b0bec5", class: "exhibit", "data-id": e.id }, svg);
      const t = el("text", { x: x + 0.3, y: y + 0.12, "font-size": 0.32, fill: "#455a64" }, svg);
      t.textContent = e.title;
    });
    room.listeners.forEach((p, i) => {
      const [x, y] = P(p);
      const looked = s.body.gaze.person === i;
      el("circle", { cx: x, cy: y, r: 0.16, fill: looked ? "#f58518" : "#78909c", class: "listener" }, svg);
    });
    const [rx, ry] = P([s.pose.x, s.pose.y]);
    const ray = (target, colour, id) => {
      if (!target) return;
      const [tx, ty] = P(target);
      el("line", { x1: rx, y1: ry, x2: tx, y2: ty, stroke: colour, "stroke-width": 0.04, id: id }, svg);
    };
    if (s.goal) {
      const [gx, gy] = P(s.goal);
      el("line", { x1: rx, y1: ry, x2: gx, y2: gy, stroke: "#90a4ae", "stroke-width": 0.05, id: "goal-ray" }, svg);
      el("circle", { cx: gx, cy: gy, r: 0.12, fill: "none", stroke: "#455a64", "stroke-width": 0.04 }, svg);
    }
    ray(s.body.gaze.target, "#f58518", "gaze-ray");
    ray(s.body.right_arm.point, "#4c78a8", "point-ray-right");
    ray(s.body.left_arm.point, "#4c78a8", "point-ray-left");
    const g = el("g", { transform: `translate(${rx} ${ry}) rotate(${-s.body.heading})`, id: "map-robot" }, svg);
    el("circle", { r: 0.32, fill: "#cfd8dc", stroke: "#455a64", "stroke-width": 0.04 }, g);
    el("path", { d: "M0.42 0 L0.05 -0.2 L0.05 0.2 Z", fill: "#d62728" }, g);
  }

  // ------------------------------------------------------------------ speech and lanes
  function drawSpeech(s) {
    const sn = s.sentence;
    $("before").textContent = sn.before ? sn.before : (sn.text ? "" : (s.speaking ? "" : "(silence)"));
    $("word").textContent = sn.word || "";
    $("word").hidden = !sn.word;
    $("after").textContent = sn.after || "";
    $("sentence").dataset.offset = sn.offset !== undefined ? sn.offset : "";
    $("paused").hidden = !s.paused;
  }

  function drawLanes(s) {
    const svg = $("lanes-svg");
    svg.textContent = "";
    const W = 900, label = 80, rowH = 26, top = 22;
    const from = s.lanes.from, to = Math.max(s.lanes.to, from + 1), span = Math.max(20, to - from);
    const X = (t) => label + (t - from) / span * (W - label - 4);
    s.lanes.words.forEach((w) => el("line", { x1: X(w.t), y1: 4, x2: X(w.t), y2: 16, stroke: "#999", "stroke-width": 1 }, svg));
    const speech = el("text", { x: 2, y: 15, "font-size": 11, fill: "#555" }, svg); speech.textContent = "speech";
    ROWS.forEach((r, i) => {
      const y = top + i * rowH;
      const t = el("text", { x: 2, y: y + 16, "font-size": 11, fill: "#555" }, svg); t.textContent = r;
      el("line", { x1: label, y1: y + rowH - 1, x2: W, y2: y + rowH - 1, stroke: "#eee" }, svg);
      (s.lanes.rows[r] || []).forEach((bar) => {
        const x0 = X(Math.max(from, bar.start)), x1 = X(bar.end === null ? s.t : bar.end);
        const rect = el("rect", { x: x0, y: y + 3, width: Math.max(1, x1 - x0), height: rowH - 8, rx: 3,
          fill: colours[bar.source] || "#999", class: "bar", "data-action-id": bar.action_id, "data-resource": r }, svg);
        const tt = el("title", {}, rect); tt.textContent = `${bar.action} (${bar.source})`;
        if (x1 - x0 > 40) { const tx = el("text", { x: x0 + 3, y: y + 15, "font-size": 10, fill: "#fff" }, svg); tx.textContent = bar.label; }
        if (bar.outcome === "cancel" || bar.outcome === "fail") el("line", { x1: x1, y1: y + 1, x2: x1, y2: y + rowH - 3, stroke: "#d62728", "stroke-width": 3 }, svg);
      });
    });
    el("line", { x1: X(s.t), y1: 0, x2: X(s.t), y2: 200, stroke: "#d62728", "stroke-width": 1 }, svg);
  }

  function drawTour(s) {
    const ol = $("tour-list");
    ol.textContent = "";
    const items = s.tour.exhibits.length ? s.tour.exhibits : [{ id: s.title || "scenario", title: s.title || "scenario", outcome: s.done ? "done" : "playing" }];
    items.forEach((e) => {
      const li = document.createElement("li");
      li.textContent = e.title || e.id;
      li.dataset.id = e.id;
      if (s.tour.current === e.id) li.className = "current";
      if (e.outcome) { const o = document.createElement("span"); o.className = "outcome"; o.textContent = e.outcome; li.appendChild(o); }
      ol.appendChild(li);
    });
    const goto = $("goto-select");
    if (goto && goto.options.length !== s.room.exhibits.length) {
      goto.textContent = "";
      s.room.exhibits.forEach((e) => { const o = document.createElement("option"); o.value = e.id; o.textContent = e.title; goto.appendChild(o); });
    }
  }

  function drawLog(s) {
    const ol = $("log");
    if (ol.childElementCount === s.log.length && ol.dataset.t === String(s.t)) return;
    ol.textContent = "";
    s.log.slice().reverse().slice(0, 200).forEach((x) => {
      const li = document.createElement("li");
      li.className = x.event;
      li.textContent = `${x.t.toFixed(2)} s  ${x.text}`;
      ol.appendChild(li);
    });
    ol.dataset.t = String(s.t);
  }

  function drawRobots(all) {
    const nav = $("robots");
    const ids = Object.keys(all);
    if (nav.dataset.ids !== ids.join(",")) {
      nav.textContent = "";
      ids.forEach((id) => {
        const b = document.createElement("button");
        b.type = "button"; b.textContent = id; b.dataset.robot = id;
        b.onclick = () => { robot = id; refresh(); };
        nav.appendChild(b);
      });
      nav.dataset.ids = ids.join(",");
    }
    nav.querySelectorAll("button").forEach((b) => {
      b.classList.toggle("on", b.dataset.robot === robot);
      b.classList.toggle("paused", !!(all[b.dataset.robot] && all[b.dataset.robot].paused));
    });
  }

  function render(all) {
    if (!robot || !all[robot]) robot = Object.keys(all)[0] || null;
    drawRobots(all);
    if (!robot) { $("status").textContent = "no robot yet"; return; }
    const s = all[robot];
    state = s;
    $("clock").textContent = s.t.toFixed(1) + " s";
    $("status").textContent = info.mode === "replay" ? "replay" : (s.done ? "finished" : (s.paused ? "paused" : (s.alive === false ? "robot lost" : "live")));
    $("title").textContent = (s.title || info.title);
    drawRobot(s); drawAgents(s); drawMap(s); drawSpeech(s); drawLanes(s); drawTour(s); drawLog(s);
    document.body.dataset.t = s.t;
    document.body.dataset.robot = robot;
    if (info.mode === "replay") {
      $("scrubber").max = s.end;
      $("scrub-time").textContent = `${s.t.toFixed(2)} / ${s.end.toFixed(2)} s`;
    }
  }

  // ------------------------------------------------------------------ fetching
  async function fetchState(t) {
    if (inFlight) { want = t === undefined ? "live" : t; return; }
    inFlight = true;
    try {
      const q = t === undefined ? "" : "?t=" + encodeURIComponent(t.toFixed(6));
      const r = await api("/api/state" + q);
      const body = await r.json();
      render(body.robots);
    } catch (e) { if (String(e.message) !== "401") $("status").textContent = "no answer"; }
    finally {
      inFlight = false;
      if (want !== null) { const w = want; want = null; fetchState(w === "live" ? undefined : w); }
    }
  }
  function refresh() { fetchState(info.mode === "replay" ? replayT : undefined); }

  function connectEvents() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    const ws = new WebSocket(`${proto}//${location.host}/api/events?token=${encodeURIComponent(token)}`);
    let pending = false;
    ws.onmessage = () => { if (!pending) { pending = true; setTimeout(() => { pending = false; refresh(); }, 50); } };
    ws.onclose = () => { if (info.mode !== "replay") setTimeout(connectEvents, 1000); };
  }

  async function sendCommand(name) {
    const body = { robot: robot, command: name };
    if (name === "goto") body.exhibit = $("goto-select").value;
    const r = await api("/api/command", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    const answer = await r.json();
    $("command-result").textContent = `${name} → ${r.status}: ${answer.ok || answer.error || ""}`;
    $("command-result").dataset.status = r.status;
    refresh();
  }

  function buildCommands() {
    const box = $("commands");
    box.textContent = "";
    if (info.mode === "replay") { $("control-box").querySelector("h2").textContent = "Progress"; return; }
    info.commands.forEach((c) => {
      const b = document.createElement("button");
      b.type = "button"; b.textContent = c; b.dataset.command = c;
      b.onclick = () => sendCommand(c).catch(() => {});
      box.appendChild(b);
      if (c === "goto") { const s = document.createElement("select"); s.id = "goto-select"; box.appendChild(s); }
    });
  }

  // ------------------------------------------------------------------ replay
  function speechStart() {
    return info.speech_start || 0;
  }
  function setupReplay() {
    $("replay-box").hidden = false;
    const audio = $("audio");
    if (info.audio) audio.src = "/api/audio?token=" + encodeURIComponent(token);
    $("scrubber").addEventListener("input", (ev) => {
      replayT = parseFloat(ev.target.value);
      if (info.audio) audio.currentTime = Math.max(0, replayT - speechStart());
      fetchState(replayT);
    });
    $("play").onclick = () => {
      playing = !playing;
      $("play").textContent = playing ? "⏸ pause" : "▶ play";
      lastFrame = performance.now();
      if (info.audio) {
        audio.playbackRate = speed;
        if (playing) { audio.currentTime = Math.max(0, replayT - speechStart()); audio.play().catch(() => {}); } else audio.pause();
      }
    };
    document.querySelectorAll("[data-speed]").forEach((b) => {
      b.onclick = () => {
        speed = parseFloat(b.dataset.speed);
        document.querySelectorAll("[data-speed]").forEach((x) => x.classList.toggle("on", x === b));
        audio.playbackRate = speed;
      };
    });
    const tick = (now) => {
      if (playing) {
        const audioOn = info.audio && !audio.paused && !audio.ended;
        replayT = audioOn ? speechStart() + audio.currentTime : replayT + (now - lastFrame) / 1000 * speed;
        const end = state ? state.end : 0;
        if (replayT >= end) { replayT = end; playing = false; $("play").textContent = "▶ play"; }
        $("scrubber").value = replayT;
        fetchState(replayT);
      }
      lastFrame = now;
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  async function start() {
    token = takeToken();
    if (!token) { showLogin(); return; }
    try {
      const r = await api("/api/info");
      info = await r.json();
    } catch (e) { return; }
    colours = info.colours || {};
    $("legend").textContent = "";
    Object.keys(colours).forEach((k) => {
      const s = document.createElement("span"); const i = document.createElement("i");
      i.style.background = colours[k]; s.appendChild(i); s.appendChild(document.createTextNode(k)); $("legend").appendChild(s);
    });
    $("login").hidden = true; $("main").hidden = false;
    buildCommands();
    connectEvents();
    if (info.mode === "replay") setupReplay();
    else setInterval(refresh, 150);
    refresh();
  }

  $("login").addEventListener("submit", (ev) => {
    ev.preventDefault();
    localStorage.setItem(KEY, $("token-input").value.trim());
    start();
  });
  window.mentorguideConsole = { state: () => state, refresh: refresh, seek: (t) => { replayT = t; $("scrubber").value = t; return fetchState(t); } };
  start();
})();
