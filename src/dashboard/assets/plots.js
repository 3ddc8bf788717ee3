// The figures of a trial's recorded signals — the panels of scripts/plot's trial.png — drawn
// with Chart.js, for the live dashboard and for report.html (one implementation for both).
// Laws name their signals by convention: positions x_*, composites s_*, forces F_*, inputs
// u_*, estimates *_hat, errors e_*; the runtime adds command_*, <input>_delay_ms (age at
// visibility: visible tick - stamp) and <input>_latency_ms (age at arrival: arrival - stamp).
(function (global) {
  'use strict';
  const PANELS = [
    {title: 'positions', unit: 'rad or m', want: (c) => c === 'x_op' || /^x_[ms]1(_j\d+|_ref)?$/.test(c)},
    {title: 'velocities', unit: 'rad/s or m/s', want: (c) => /^x_[ms]2(_j\d+)?$/.test(c)},
    {title: 'composites  s = x\' + \u03bbx', unit: '1/s \u00b7 rad', want: (c) => c.startsWith('s_')},
    {title: 'forces (operator, reflected, environment)', unit: 'N or N\u00b7m', want: (c) => c.startsWith('F_')},
    {title: 'control inputs', unit: 'input units', want: (c) => c.startsWith('u_')},
    {title: 'commands to the device', unit: 'device units', want: (c) => /^command_\d+$/.test(c)},
    {title: 'observer estimates', unit: '', want: (c) => c.endsWith('_hat')},
    {title: 'errors', unit: '', want: (c) => c.startsWith('e_')},
    {title: 'link delay at visibility (visible tick \u2212 stamp)', unit: 'ms', want: (c) => c.endsWith('_delay_ms')},
    {title: 'age at arrival (arrival \u2212 stamp)', unit: 'ms', want: (c) => c.endsWith('_latency_ms')},
  ];
  // 20 colours, so that a panel's many lines stay apart.
  const COLOURS = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#7f7f7f', '#bcbd22',
    '#17becf', '#393b79', '#e6550d', '#31a354', '#843c39', '#756bb1', '#636363', '#bd9e39', '#3182bd', '#de9ed6', '#9c9ede'];

  // One node's rows: arrays of values in its column order (column 0 is t_s).
  class NodeRows {
    constructor(columns) {
      this.columns = columns;
      this.index = new Map(columns.map((c, i) => [c, i]));
      this.rows = [];
    }
    append(rows, windowS) {
      for (const r of rows) this.rows.push(r);
      if (windowS > 0 && this.rows.length) {
        const from = this.rows[this.rows.length - 1][0] - windowS;
        let k = 0;
        while (k < this.rows.length - 1 && this.rows[k][0] < from) ++k;
        if (k) this.rows.splice(0, k);
      }
    }
    latest(column) {
      const i = this.index.get(column);
      if (i === undefined || !this.rows.length) return null;
      const r = this.rows[this.rows.length - 1];
      return [r[0], r[i]];
    }
  }

  // Line styles within one node's colour: a node's lines in a panel differ by dash pattern.
  const DASHES = [[], [6, 3], [2, 2], [10, 3, 2, 3], [1, 3], [12, 5], [4, 2, 1, 2], [8, 2, 2, 2, 2, 2], [3, 5], [14, 2]];

  // A legend entry's sample of its line (colour and dash), as an inline SVG.
  function swatch(colour, dash, width) {
    const ns = 'http://www.w3.org/2000/svg';
    const svg = document.createElementNS(ns, 'svg');
    svg.setAttribute('width', '26');
    svg.setAttribute('height', '8');
    const line = document.createElementNS(ns, 'line');
    for (const [k, v] of [['x1', 1], ['y1', 4], ['x2', 25], ['y2', 4], ['stroke', colour], ['stroke-width', width + 0.6]])
      line.setAttribute(k, String(v));
    if (dash.length) line.setAttribute('stroke-dasharray', dash.join(' '));
    svg.appendChild(line);
    return svg;
  }

  // The legend of `chart` below its plot, in the page's flow: however many lines a panel has
  // (a k x l trial: a dozen or more), every entry shows and the plot keeps its size. Clicking an
  // entry hides or shows its line.
  function htmlLegend(box, chart) {
    const legend = document.createElement('div');
    legend.className = 'legend';
    chart.data.datasets.forEach((d, i) => {
      const item = document.createElement('span');
      item.className = 'legend-item';
      item.setAttribute('data-line', d.label);
      item.title = 'click: hide or show this line';
      item.appendChild(swatch(d.borderColor, d.borderDash, d.borderWidth));
      item.appendChild(document.createTextNode(d.label));  // text, never markup: names come from the trial
      item.onclick = () => {
        const shown = !chart.isDatasetVisible(i);
        chart.setDatasetVisibility(i, shown);
        item.classList.toggle('hidden', !shown);
        chart.update('none');
      };
      legend.appendChild(item);
    });
    box.appendChild(legend);
    return legend;
  }

  // Panels for `nodes` ([{name, columns}]) in `container`; windowS > 0 scrolls. Each node has a
  // colour of its own in every panel (in the trial's order), its lines within a panel a dash
  // pattern each; the legend under each plot names every line ("node:column").
  class TrialPlots {
    constructor(container, nodes, options) {
      this.options = Object.assign({windowS: 0, height: 220}, options || {});
      this.nodes = new Map(nodes.map((n) => [n.name, new NodeRows(n.columns)]));
      this.charts = [];
      const colourOf = new Map(nodes.map((n, i) => [n.name, COLOURS[i % COLOURS.length]]));
      // A live page redraws only the panels on the screen (a k x l trial has more lines than a
      // screen shows, and each redraw costs the browser per point); a panel scrolled into view
      // is redrawn by the next redraw() (options.onShow() tells the page to make one).
      this.observer = this.options.windowS > 0 && typeof IntersectionObserver === 'function' ?
        new IntersectionObserver((entries) => {
          let shown = false;
          for (const e of entries) {
            shown = shown || (e.isIntersecting && !e.target.chart.onScreen);
            e.target.chart.onScreen = e.isIntersecting;
          }
          if (shown && this.options.onShow) this.options.onShow();
        }) : null;
      for (const p of PANELS) {
        const lines = [];
        for (const n of nodes)
          for (const c of n.columns)
            if (p.want(c)) lines.push({node: n.name, column: c});
        if (!lines.length) continue;
        const box = document.createElement('div');
        box.className = 'panel';
        const plot = document.createElement('div');
        plot.className = 'plot';
        plot.style.position = 'relative';
        plot.style.height = this.options.height + 'px';
        const canvas = document.createElement('canvas');
        canvas.setAttribute('data-panel', p.title);
        plot.appendChild(canvas);
        box.appendChild(plot);
        container.appendChild(box);
        const perNode = new Map();
        const datasets = lines.map((l) => {
          const k = perNode.get(l.node) || 0;
          perNode.set(l.node, k + 1);
          // Past the dash patterns, a node's further lines are drawn thicker (still apart).
          const width = 1.2 + Math.floor(k / DASHES.length);
          return {label: l.node + ':' + l.column, data: [], borderColor: colourOf.get(l.node),
            backgroundColor: colourOf.get(l.node), borderDash: DASHES[k % DASHES.length], borderWidth: width,
            pointRadius: 0, spanGaps: false, node: l.node, column: l.column};
        });
        const chart = new Chart(canvas.getContext('2d'), {
          type: 'line',
          data: {datasets},
          options: {
            animation: false, parsing: false, normalized: true, maintainAspectRatio: false, responsive: true,
            interaction: {mode: 'nearest', axis: 'x', intersect: false},
            plugins: {title: {display: true, text: p.title + (p.unit ? '  [' + p.unit + ']' : '')},
              legend: {display: false},
              tooltip: {enabled: true}},
            scales: {x: {type: 'linear', title: {display: true, text: 'trial time [s]'}}, y: {type: 'linear'}},
          },
        });
        chart.panel = p.title;
        chart.legendElement = htmlLegend(box, chart);
        chart.onScreen = true;
        if (this.observer) {
          box.chart = chart;
          this.observer.observe(box);
        }
        this.charts.push(chart);
      }
    }
    // Rows of `node` (arrays of values, its column order).
    append(node, rows) {
      const n = this.nodes.get(node);
      if (n) n.append(rows, this.options.windowS);
    }
    // Redraws every panel on the screen from the rows held (paused pages simply do not call it).
    redraw() {
      for (const chart of this.charts)
        if (chart.onScreen) this.redrawChart(chart);
    }
    redrawChart(chart) {
      let xmax = -Infinity;
      for (const d of chart.data.datasets) {
        const n = this.nodes.get(d.node);
        const i = n.index.get(d.column);
        d.data = n.rows.map((r) => ({x: r[0], y: r[i] === null ? NaN : r[i]}));
        if (n.rows.length) xmax = Math.max(xmax, n.rows[n.rows.length - 1][0]);
      }
      if (this.options.windowS > 0 && xmax > -Infinity) {
        chart.options.scales.x.min = Math.max(0, xmax - this.options.windowS);
        chart.options.scales.x.max = Math.max(xmax, this.options.windowS);
      }
      chart.update('none');
    }
    // The points a panel's line holds now: [[t, value], ...] (what is drawn; for tests).
    points(node, column) {
      for (const chart of this.charts)
        for (const d of chart.data.datasets)
          if (d.node === node && d.column === column) return d.data.map((p) => [p.x, p.y]);
      return null;
    }
    latest(node, column) {
      const n = this.nodes.get(node);
      return n ? n.latest(column) : null;
    }
    // Quantile q of a column over the rows held (NaN when none).
    quantile(node, column, q) {
      const n = this.nodes.get(node);
      const i = n ? n.index.get(column) : undefined;
      if (i === undefined) return NaN;
      const v = n.rows.map((r) => r[i]).filter((x) => typeof x === 'number' && isFinite(x)).sort((a, b) => a - b);
      return v.length ? v[Math.min(v.length - 1, Math.floor(q * v.length))] : NaN;
    }
  }

  // A histogram figure: bins [[lo, hi, count], ...] per label.
  function histogram(container, title, unit, series) {
    const box = document.createElement('div');
    box.className = 'panel';
    box.style.height = '220px';
    const canvas = document.createElement('canvas');
    canvas.setAttribute('data-panel', title);
    box.appendChild(canvas);
    container.appendChild(box);
    const datasets = series.map((s, k) => ({label: s.label, data: s.bins.map((b) => ({x: (b[0] + b[1]) / 2, y: b[2]})),
      backgroundColor: COLOURS[k % COLOURS.length], borderColor: COLOURS[k % COLOURS.length], barPercentage: 1.0,
      categoryPercentage: 1.0}));
    return new Chart(canvas.getContext('2d'), {
      type: 'bar', data: {datasets},
      options: {animation: false, parsing: false, maintainAspectRatio: false,
        plugins: {title: {display: true, text: title}},
        scales: {x: {type: 'linear', title: {display: true, text: unit}}, y: {title: {display: true, text: 'samples'}}}},
    });
  }

  global.CscPlots = {PANELS, TrialPlots, histogram};
})(window);
