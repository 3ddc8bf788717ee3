// The live page: the trial's description once (/api/trial), then its rows and statuses as
// Server-Sent Events (/api/events), drawn at most once per animation frame.
(function () {
  'use strict';
  const $ = (id) => document.getElementById(id);
  const view = {trial: null, plots: null, paused: false, dirty: false, states: {}, status: {}, events: 0, draws: 0,
    drawMs: 0};
  window.cscDashboard = view;  // read by the browser tests

  function cell(tr, text, cls) {
    const td = document.createElement('td');
    td.textContent = text;  // text, never markup: names and messages come from the network
    if (cls) td.className = cls;
    tr.appendChild(td);
    return td;
  }
  const fixed = (v, d) => (typeof v === 'number' && isFinite(v) ? v.toFixed(d) : '–');

  function linkText(node) {
    const parts = [];
    for (const c of node.columns) {
      if (!c.endsWith('_delay_ms')) continue;
      const input = c.slice(0, -'_delay_ms'.length);
      const d = view.plots.latest(node.name, c), a = view.plots.latest(node.name, input + '_latency_ms');
      parts.push(input + ' ' + fixed(d && d[1], 2) + ' / ' + fixed(a && a[1], 3));
    }
    return parts.join('\n');  // a line per link (td.links keeps line breaks)
  }

  function renderTable() {
    const body = document.querySelector('#nodes tbody');
    body.textContent = '';
    for (const n of view.trial.nodes) {
      const s = view.status[n.name] || {};
      const tr = document.createElement('tr');
      tr.setAttribute('data-node', n.name);
      cell(tr, n.name, 'name');
      cell(tr, n.role, 'role');
      cell(tr, n.host || '', 'host');
      const st = view.states[n.name] || 'not seen';
      const badge = document.createElement('span');
      badge.className = 'state ' + st;
      badge.textContent = st;
      cell(tr, '', 'st').appendChild(badge);
      cell(tr, fixed(s.trial_time_s, 2), 'time');
      cell(tr, fixed(s.rate_hz, 1), 'rate');
      cell(tr, s.overruns === undefined ? '–' : String(s.overruns), 'overruns');
      cell(tr, fixed(view.plots.quantile(n.name, 'period_error_us', 0.99), 1), 'p99');
      cell(tr, linkText(n), 'links');
      cell(tr, s.message || '', 'msg');
      body.appendChild(tr);
    }
  }

  // At most one redraw per animation frame and per event, and never more than half of the
  // browser's time: a redraw costs per point drawn, and a k x l trial on a busy machine would
  // otherwise leave the page no time to read its events (it would fall ever further behind).
  // view.drawMs: the last redraw's cost; view.draws: redraws so far.
  let nextDraw = 0;
  function frame(now) {
    if (view.dirty && !view.paused && now >= nextDraw) {
      const t0 = performance.now();
      view.plots.redraw();
      renderTable();
      view.dirty = false;
      view.drawMs = performance.now() - t0;
      ++view.draws;
      nextDraw = t0 + 2 * view.drawMs;
    }
    requestAnimationFrame(frame);
  }

  function connect() {
    const es = new EventSource('/api/events');
    es.onopen = () => { $('connection').textContent = 'live'; $('connection').className = 'ok'; };
    es.onerror = () => { $('connection').textContent = 'connection lost (retrying)'; $('connection').className = 'lost'; };
    es.addEventListener('end', () => {
      es.close();
      view.ended = true;
      $('connection').textContent = 'trial ended';
      $('connection').className = 'lost';
    });
    es.onmessage = (m) => {
      const d = JSON.parse(m.data);
      for (const [name, n] of Object.entries(d.nodes)) {
        view.plots.append(name, n.rows);
        view.states[name] = n.state;
        if (n.status) view.status[name] = n.status;
      }
      ++view.events;
      view.dirty = true;
    };
  }

  async function start() {
    view.trial = await (await fetch('/api/trial')).json();
    const t = view.trial.trial || {};
    $('title').textContent = 'csc-teleop — ' + (t.id || 'trial');
    $('meta').textContent = [t.architecture, t.fingerprint && 'fingerprint ' + t.fingerprint, t.path].filter(Boolean).join(' · ');
    $('window').value = view.trial.window_s;
    view.plots = new CscPlots.TrialPlots($('panels'), view.trial.nodes, {windowS: view.trial.window_s,
      onShow: () => { view.dirty = true; }});
    renderTable();
    connect();
    requestAnimationFrame(frame);
  }

  $('pause').onclick = () => {
    view.paused = !view.paused;
    $('pause').textContent = view.paused ? 'Resume' : 'Pause';
    view.dirty = true;
  };
  $('window').onchange = () => {
    const w = parseFloat($('window').value);
    if (isFinite(w) && w >= 0.5) { view.plots.options.windowS = w; view.dirty = true; }
  };
  $('estop').onclick = async () => {
    if (!window.confirm('Emergency stop: every node of the trial zeroes its device and exits. Stop the trial?')) return;
    const r = await fetch('/api/estop', {method: 'POST', headers: {'X-CSC-EStop': 'confirm'}});
    $('note').textContent = r.ok ? 'e-stop: ' + (await r.json()).result : 'e-stop refused: ' + (await r.text());
  };
  start().catch((e) => { $('note').textContent = 'cannot load the trial: ' + e; });
})();
