// The field viewer: draws the newest world frame from the viewer stage's stream, and
// the latency panel. Everything is served by the stage itself; no external scripts.
(() => {
  'use strict';

  // Division B, used until the geometry arrives (or when it has no field).
  const DEFAULT_FIELD = {
    length: 9, width: 6, goal_width: 1, goal_depth: 0.18, boundary: 0.3,
    defense_depth: 1, defense_width: 2, center_radius: 0.5, line: 0.01,
    penalty_mark: 6, ball_radius: 0.0215, robot_radius: 0.09,
  };
  const COLORS = { yellow: '#ffd400', blue: '#2a6cff' };
  const LAYERS = {
    field: 'field', ball: 'ball', velocity: 'velocity', ours: 'our robots',
    theirs: 'their robots', ids: 'ids', roles: 'roles', targets: 'targets',
    paths: 'paths', tree: 'tree',
  };

  const state = { field: DEFAULT_FIELD, world: null, tree: null, stats: null, pending: false };
  const layers = {};
  let saved = {};
  try { saved = JSON.parse(localStorage.getItem('viewerLayers') || '{}'); } catch (e) { saved = {}; }
  for (const key of Object.keys(LAYERS)) layers[key] = saved[key] !== undefined ? !!saved[key] : true;

  // What the last drawing contained, for tests and for people.
  window.viewerDrawn = { robots: 0, ours: 0, theirs: 0, ball: 0, paths: 0, targets: 0, frames: 0 };
  // Where each robot's centre was drawn, in CSS pixels from the page's top left.
  window.viewerRobotPixels = [];
  window.viewerPause = false;

  const canvas = document.getElementById('field');
  const ctx = canvas.getContext('2d');
  const chart = document.getElementById('chart');
  const $ = (id) => document.getElementById(id);

  // Layer toggles.
  const layerBox = $('layers');
  for (const [key, label] of Object.entries(LAYERS)) {
    const wrap = document.createElement('label');
    const box = document.createElement('input');
    box.type = 'checkbox';
    box.checked = layers[key];
    box.dataset.layer = key;
    box.addEventListener('change', () => {
      layers[key] = box.checked;
      try { localStorage.setItem('viewerLayers', JSON.stringify(layers)); } catch (e) { /* private mode */ }
      schedule();
    });
    wrap.append(box, ' ' + label);
    layerBox.append(wrap);
  }
  $('pause').addEventListener('click', () => {
    window.viewerPause = !window.viewerPause;
    $('pause').textContent = window.viewerPause ? 'resume' : 'pause';
    schedule();
  });

  function schedule() {
    if (state.pending) return;
    state.pending = true;
    requestAnimationFrame(render);
    // Some hosts give hidden pages no animation frames: draw anyway, a little later.
    setTimeout(render, 100);
  }

  function render() {
    if (!state.pending) return;
    state.pending = false;
    if (window.viewerPause) return;
    drawField();
  }

  window.addEventListener('resize', schedule);

  function fieldOf(message) {
    const f = message.field || {};
    // A geometry without a field (a bare pipeline) keeps the default.
    if (!(f.length > 0 && f.width > 0)) return DEFAULT_FIELD;
    return Object.assign({}, DEFAULT_FIELD, f);
  }

  function drawField() {
    const dpr = window.devicePixelRatio || 1;
    const cssW = canvas.clientWidth, cssH = canvas.clientHeight;
    if (canvas.width !== Math.round(cssW * dpr) || canvas.height !== Math.round(cssH * dpr)) {
      canvas.width = Math.round(cssW * dpr);
      canvas.height = Math.round(cssH * dpr);
    }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const f = state.field;
    const margin = f.boundary + f.goal_depth;
    const scale = Math.max(1, Math.min(cssW / (f.length + 2 * margin), cssH / (f.width + 2 * margin)));
    const cx = cssW / 2, cy = cssH / 2;
    const X = (x) => cx + x * scale;
    const Y = (y) => cy - y * scale;
    const box = canvas.getBoundingClientRect();
    const drawn = { robots: 0, ours: 0, theirs: 0, ball: 0, paths: 0, targets: 0, frames: window.viewerDrawn.frames + 1 };
    const pixels = [];

    ctx.fillStyle = '#111';
    ctx.fillRect(0, 0, cssW, cssH);
    const halfL = f.length / 2, halfW = f.width / 2;
    ctx.fillStyle = '#1c6b33';
    ctx.fillRect(X(-halfL - f.boundary), Y(halfW + f.boundary), (f.length + 2 * f.boundary) * scale, (f.width + 2 * f.boundary) * scale);

    if (layers.field) {
      ctx.strokeStyle = '#f4f4f4';
      ctx.lineWidth = Math.max(1, f.line * scale);
      ctx.strokeRect(X(-halfL), Y(halfW), f.length * scale, f.width * scale);
      ctx.beginPath();
      ctx.moveTo(X(0), Y(halfW)); ctx.lineTo(X(0), Y(-halfW));
      ctx.moveTo(X(-halfL), Y(0)); ctx.lineTo(X(halfL), Y(0));
      ctx.stroke();
      ctx.beginPath();
      ctx.arc(X(0), Y(0), f.center_radius * scale, 0, 2 * Math.PI);
      ctx.stroke();
      for (const side of [-1, 1]) {
        const goalX = side * halfL;
        // Defense area: from the goal line into the field.
        ctx.strokeRect(Math.min(X(goalX), X(goalX - side * f.defense_depth)), Y(f.defense_width / 2), f.defense_depth * scale, f.defense_width * scale);
        // Goal: behind the goal line.
        ctx.save();
        ctx.strokeStyle = side < 0 ? '#ddd' : '#aaa';
        ctx.lineWidth = Math.max(2, 0.02 * scale);
        ctx.beginPath();
        ctx.moveTo(X(goalX), Y(f.goal_width / 2));
        ctx.lineTo(X(goalX + side * f.goal_depth), Y(f.goal_width / 2));
        ctx.lineTo(X(goalX + side * f.goal_depth), Y(-f.goal_width / 2));
        ctx.lineTo(X(goalX), Y(-f.goal_width / 2));
        ctx.stroke();
        ctx.restore();
        // Penalty mark.
        ctx.fillStyle = '#f4f4f4';
        ctx.fillRect(X(goalX - side * f.penalty_mark) - 1.5, Y(0) - 1.5, 3, 3);
      }
      ctx.fillStyle = 'rgba(255,255,255,0.6)';
      ctx.font = '12px system-ui, sans-serif';
      ctx.fillText('our goal', X(-halfL) + 4, Y(-halfW) - 4);
      ctx.fillText('their goal', X(halfL) - 60, Y(-halfW) - 4);
    }

    const w = state.world;
    if (w) {
      const ours = COLORS[w.our_color] || COLORS.yellow;
      const theirs = w.our_color === 'blue' ? COLORS.yellow : COLORS.blue;
      const robotPx = Math.max(4, f.robot_radius * scale);

      if (layers.tree && state.tree && state.tree[1].length) {
        const e = state.tree[1];
        ctx.strokeStyle = 'rgba(200,200,200,0.25)';
        ctx.lineWidth = 1;
        ctx.beginPath();
        for (let i = 0; i + 3 < e.length; i += 4) {
          ctx.moveTo(X(e[i] / 1000), Y(e[i + 1] / 1000));
          ctx.lineTo(X(e[i + 2] / 1000), Y(e[i + 3] / 1000));
        }
        ctx.stroke();
      }
      if (layers.paths) {
        ctx.strokeStyle = '#ff8c3a';
        ctx.lineWidth = 2;
        for (const [, points] of w.paths || []) {
          if (points.length < 4) continue;
          ctx.beginPath();
          ctx.moveTo(X(points[0] / 1000), Y(points[1] / 1000));
          for (let i = 2; i + 1 < points.length; i += 2) ctx.lineTo(X(points[i] / 1000), Y(points[i + 1] / 1000));
          ctx.stroke();
          drawn.paths++;
        }
      }
      if (layers.targets) {
        ctx.strokeStyle = '#e0e0ff';
        ctx.lineWidth = 1.5;
        for (const [, , , tx, ty] of w.tasks || []) {
          const x = X(tx / 1000), y = Y(ty / 1000);
          ctx.beginPath();
          ctx.moveTo(x - 4, y - 4); ctx.lineTo(x + 4, y + 4);
          ctx.moveTo(x + 4, y - 4); ctx.lineTo(x - 4, y + 4);
          ctx.stroke();
          drawn.targets++;
        }
      }
      const team = (robots, color, label, ourTeam) => {
        for (const [id, xm, ym, heading] of robots || []) {
          const x = X(xm / 1000), y = Y(ym / 1000);
          const h = heading / 1000;
          ctx.fillStyle = color;
          ctx.strokeStyle = '#000';
          ctx.lineWidth = 1;
          ctx.beginPath();
          ctx.arc(x, y, robotPx, 0, 2 * Math.PI);
          ctx.fill();
          ctx.stroke();
          // Heading: a mark on the rim, leaving the centre in the team's colour.
          ctx.strokeStyle = '#000';
          ctx.lineWidth = 2;
          ctx.beginPath();
          ctx.moveTo(x + Math.cos(h) * robotPx * 0.45, y - Math.sin(h) * robotPx * 0.45);
          ctx.lineTo(x + Math.cos(h) * robotPx, y - Math.sin(h) * robotPx);
          ctx.stroke();
          ctx.fillStyle = '#fff';
          ctx.font = 'bold 11px system-ui, sans-serif';
          if (layers.ids) ctx.fillText(String(id), x + robotPx + 1, y - robotPx);
          if (ourTeam && layers.roles) {
            const task = (w.tasks || []).find((t) => t[0] === id);
            if (task && (task[1] || task[2])) {
              ctx.font = '10px system-ui, sans-serif';
              ctx.fillStyle = '#cfe';
              ctx.fillText(task[1] + (task[2] ? ' / ' + task[2] : ''), x + robotPx + 1, y + robotPx + 9);
            }
          }
          pixels.push({ x: box.left + x, y: box.top + y, team: label, id, dpr });
          drawn.robots++;
          drawn[ourTeam ? 'ours' : 'theirs']++;
        }
      };
      if (layers.theirs) team(w.theirs, theirs, w.our_color === 'blue' ? 'yellow' : 'blue', false);
      if (layers.ours) team(w.ours, ours, w.our_color || 'yellow', true);

      if (w.ball && layers.ball) {
        const [bx, by, vx, vy] = w.ball;
        const x = X(bx / 1000), y = Y(by / 1000);
        if (layers.velocity && (vx || vy)) {
          // Where the ball is in half a second at its speed.
          ctx.strokeStyle = '#ffb070';
          ctx.lineWidth = 2;
          ctx.beginPath();
          ctx.moveTo(x, y);
          ctx.lineTo(X((bx + vx * 0.5) / 1000), Y((by + vy * 0.5) / 1000));
          ctx.stroke();
        }
        ctx.fillStyle = '#ff6a00';
        ctx.strokeStyle = '#000';
        ctx.lineWidth = 1;
        ctx.beginPath();
        ctx.arc(x, y, Math.max(3, f.ball_radius * scale), 0, 2 * Math.PI);
        ctx.fill();
        ctx.stroke();
        drawn.ball = 1;
      }
    }
    window.viewerDrawn = drawn;
    window.viewerRobotPixels = pixels;
    document.body.dataset.drawnRobots = String(drawn.robots);
    document.body.dataset.drawnBall = String(drawn.ball);
  }

  function showWorld(w) {
    state.world = w;
    if (w.tree) state.tree = w.tree;
    const r = w.referee;
    if (r) {
      const left = r.time_left_s;
      const clock = `${left < 0 ? '-' : ''}${Math.floor(Math.abs(left) / 60)}:${String(Math.abs(left) % 60).padStart(2, '0')}`;
      const next = r.next_command ? ` → ${r.next_command}` : '';
      const message = r.status_message ? ` · ${r.status_message}` : '';
      $('referee').textContent = `${r.stage} · ${r.command}${next} · ${clock}${message}`;
      const team = (color, t) => {
        if (!t) return color;
        const cards = t.card_times_s.length ? ` · cards ${t.card_times_s.map((s) => `${s} s`).join(', ')}` : '';
        return `${t.name || color} (keeper ${t.goalkeeper}, ${t.max_allowed_bots} robots${cards})`;
      };
      const teams = r.teams || {};
      // Names are the controller's text: set as text, never as markup.
      $('score').replaceChildren(...[['yellow', `${team('yellow', teams.yellow)} ${r.yellow}`], ['', ' : '], ['blue', `${r.blue} ${team('blue', teams.blue)}`]].map(([color, text]) => {
        const span = document.createElement('span');
        if (color) span.style.color = COLORS[color];
        span.textContent = text;
        return span;
      }));
    }
    $('frame').textContent = `frame ${w.frame} · age ${(w.age_us / 1000).toFixed(1)} ms · we are ${w.our_color}`;
    $('feedback').textContent = (w.feedback || [])
      .map(([id, battery, charged, contact]) => `${id}: ${battery}%${charged ? ' ⚡' : ''}${contact ? ' ●' : ''}`)
      .join('  ');
    const link = w.team_link;
    $('team-link').textContent = link
      ? `game controller ${link.controller}: ${link.state}${link.last_error ? ` · ${link.last_error}` : ''}`
      : '';
    schedule();
  }

  function showStats(s) {
    state.stats = s;
    const e = s.end_to_end;
    const misses = s.deadline_misses > 0 ? `<span class="miss">${s.deadline_misses}</span>` : '0';
    $('end-to-end').innerHTML = `end to end p50 ${e.p50_ms.toFixed(3)} ms · p99 ${e.p99_ms.toFixed(3)} ms · max ${e.max_ms.toFixed(3)} ms<br>deadline ${s.deadline_ms.toFixed(3)} ms · misses ${misses} of ${s.frames} frames`;
    const body = $('stages').tBodies[0];
    body.textContent = '';
    for (const st of s.stages) {
      const row = body.insertRow();
      if (st.restarts > 0) row.className = 'restarted';
      for (const v of [st.name, st.rate_hz.toFixed(1), st.p50_ms.toFixed(3), st.p99_ms.toFixed(3), st.age_p99_ms.toFixed(3), st.skipped, st.restarts]) {
        row.insertCell().textContent = String(v);
      }
    }
    const list = $('events');
    list.textContent = '';
    for (const [t, message] of s.events.slice().reverse()) {
      const item = document.createElement('li');
      item.textContent = `${t.toFixed(1)} s ${message}`;
      list.append(item);
    }
    drawChart(s);
  }

  function drawChart(s) {
    const c = chart.getContext('2d');
    const W = chart.width, H = chart.height;
    c.fillStyle = '#0b0b0b';
    c.fillRect(0, 0, W, H);
    const series = s.series;
    // The last two minutes, or what there is of them (at least ten seconds).
    const t1 = series.length ? series[series.length - 1][0] : s.uptime_s;
    const first = series.length ? series[0][0] : t1;
    const span = Math.min(120, Math.max(10, t1 - first));
    const t0 = t1 - span;
    const top = Math.max(s.deadline_ms * 1.2, ...series.map((p) => p[2]), 1);
    const X = (t) => ((t - t0) / span) * W;
    const Y = (ms) => H - (ms / top) * (H - 10);
    c.strokeStyle = '#f44';
    c.setLineDash([4, 3]);
    c.beginPath(); c.moveTo(0, Y(s.deadline_ms)); c.lineTo(W, Y(s.deadline_ms)); c.stroke();
    c.setLineDash([]);
    c.strokeStyle = '#f6f';
    for (const [t] of s.events) {
      if (t < t0) continue;
      c.beginPath(); c.moveTo(X(t), 0); c.lineTo(X(t), H); c.stroke();
    }
    for (const [index, color] of [[1, '#6cf'], [2, '#fc6']]) {
      c.strokeStyle = color;
      c.lineWidth = 1.5;
      c.beginPath();
      series.forEach((p, i) => (i ? c.lineTo(X(p[0]), Y(p[index])) : c.moveTo(X(p[0]), Y(p[index]))));
      c.stroke();
    }
    c.fillStyle = '#888';
    c.font = '10px system-ui, sans-serif';
    c.fillText(`${top.toFixed(1)} ms`, 2, 10);
  }

  function connect() {
    const scheme = location.protocol === 'https:' ? 'wss' : 'ws';
    const socket = new WebSocket(`${scheme}://${location.host}/ws${location.search}`);
    socket.onopen = () => { $('connection').textContent = 'live'; $('connection').className = 'badge on'; };
    socket.onclose = () => {
      $('connection').textContent = 'reconnecting';
      $('connection').className = 'badge off';
      setTimeout(connect, 1000);
    };
    socket.onmessage = (event) => {
      let message;
      try { message = JSON.parse(event.data); } catch (e) { return; }
      if (message.type === 'world') showWorld(message);
      else if (message.type === 'geometry') { state.field = fieldOf(message); schedule(); }
      else if (message.type === 'stats') showStats(message);
    };
  }

  schedule();
  connect();
})();
