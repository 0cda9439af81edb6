// SafeGPT episode viewer. Reads the JSON in #episode-data (built by `safegpt view`) and
// animates every episode on one clock. No libraries, no network.
//
// URL options, in the query or the hash: t=SECONDS or t=end (start there), speed=X
// (simulated seconds per second), autoplay (start playing), focus=next (jump to the next
// override after t and show it). The page mirrors its state into <body data-time
// data-playing data-frames> and the metrics panel into elements with ids p{pane}-...
(function () {
  'use strict';

  const SVG_NS = 'http://www.w3.org/2000/svg';
  const DATA = JSON.parse(document.getElementById('episode-data').textContent);
  const STATES = DATA.states;
  const st = (name) => STATES.indexOf(name);
  const GROUND = new Set([st('ready'), st('ground idle'), st('queued'), st('charging'), st('grounded')]);
  const CHARGING = st('charging');
  const QUEUED = st('queued');
  const LOST = st('lost');
  const GROUNDED = st('grounded');
  const FLYING = st('flying');
  const RETURNING = st('returning');
  const SPEEDS = [1, 2, 5, 10, 20, 50, 100, 200, 500];
  const KIND_LABEL = { override: 'override', hallucination: 'hallucination', incident: 'incident' };
  const KIND_COLOUR = { override: '#dd6b20', hallucination: '#e53e3e', incident: '#805ad5' };
  const SECTOR_FILLS = ['#ebf4ff', '#f3ebff', '#e6fffa', '#fffaf0', '#fff5f7', '#f0fff4'];

  // ---- small helpers -------------------------------------------------------------------

  function el(tag, attrs, text) {
    const e = document.createElement(tag);
    for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    return e;
  }

  function svg(tag, attrs) {
    const e = document.createElementNS(SVG_NS, tag);
    for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
    return e;
  }

  function fmtTime(s) {
    const m = Math.floor(s / 60);
    const r = s - 60 * m;
    return m + ':' + (r < 10 ? '0' : '') + r.toFixed(1);
  }

  function socColour(f) {
    const hue = Math.max(0, Math.min(1, f)) * 120;
    return 'hsl(' + hue.toFixed(0) + ',75%,42%)';
  }

  // Number of sorted values <= t.
  function countUpTo(sorted, t) {
    let lo = 0, hi = sorted.length;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (sorted[mid] <= t) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

  // A drone's state at t: linear between samples, the state of the earlier one.
  function sampleAt(samples, t) {
    if (t <= samples[0][0]) return samples[0];
    let lo = 0, hi = samples.length - 1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (samples[mid][0] <= t) lo = mid; else hi = mid - 1;
    }
    const a = samples[lo], b = samples[lo + 1];
    if (!b || b[0] <= a[0]) return a;
    const f = (t - a[0]) / (b[0] - a[0]);
    const mix = (i) => a[i] + (b[i] - a[i]) * f;
    return [t, mix(1), mix(2), mix(3), mix(4), a[5], a[6]];
  }

  // ---- one pane per episode ------------------------------------------------------------

  function buildPane(ep, p) {
    const w = ep.world;
    const [x0, y0, x1, y1] = w.bounds_m;
    const span = Math.max(x1 - x0, y1 - y0);
    const u = span / 100;
    const pad = 4 * u;
    const Y = (y) => -y;

    const root = el('section', { class: 'pane', id: 'pane' + p });
    const h = el('h2', {}, ep.title);
    h.appendChild(el('small', {}, 'ends ' + fmtTime(ep.end_s) + ' (' + ep.end_reason.replace('_', ' ') + ')'));
    root.appendChild(h);
    if (ep.safety) {
      // The engine's ledger of what was flown; non-zero counts stand out.
      const led = el('p', { class: 'ledger' }, 'safety ledger (engine): ');
      ep.safety.forEach(([name, n], i) => {
        if (i > 0) led.appendChild(document.createTextNode(' · '));
        led.appendChild(el('span', { class: n > 0 ? 'bad' : 'ok' }, name.replace(/_/g, ' ') + ' ' + n));
      });
      root.appendChild(led);
    }

    if (w.origin) {
      const o = w.origin;
      const deg = (v, pos, neg) => Math.abs(v).toFixed(5) + '° ' + (v >= 0 ? pos : neg);
      root.appendChild(el('p', { class: 'origin' },
        'origin (0 m, 0 m): ' + deg(o.lat_deg, 'N', 'S') + ', ' + deg(o.lon_deg, 'E', 'W') +
        ' (WGS84; x east, y north, azimuthal equidistant)'));
    }

    // Map.
    const mapBox = el('div', { class: 'map' });
    const map = svg('svg', {
      viewBox: [x0 - pad, -y1 - pad, x1 - x0 + 2 * pad, y1 - y0 + 2 * pad].join(' '),
      role: 'img',
      'aria-label': 'map of ' + ep.title,
    });
    const defs = svg('defs');
    const hatch = svg('pattern', {
      id: 'hatch' + p, width: 2 * u, height: 2 * u, patternUnits: 'userSpaceOnUse',
      patternTransform: 'rotate(45)',
    });
    hatch.appendChild(svg('rect', { width: 2 * u, height: 2 * u, fill: 'rgba(229,62,62,0.10)' }));
    hatch.appendChild(svg('line', { x1: 0, y1: 0, x2: 0, y2: 2 * u, stroke: 'rgba(197,48,48,0.55)', 'stroke-width': 0.5 * u }));
    defs.appendChild(hatch);
    // Sectors are drawn inside the area only (imported ones may reach past it).
    const area = svg('clipPath', { id: 'area' + p });
    area.appendChild(svg('rect', { x: x0, y: -y1, width: x1 - x0, height: y1 - y0 }));
    defs.appendChild(area);
    map.appendChild(defs);
    map.appendChild(svg('rect', {
      x: x0, y: -y1, width: x1 - x0, height: y1 - y0, fill: '#fbfcfd', stroke: '#9aa5b1', 'stroke-width': 0.2 * u,
    }));
    w.sectors.forEach((s, i) => {
      if (s.polygon_m.length < 3) return;
      map.appendChild(svg('polygon', {
        points: s.polygon_m.map((q) => q[0] + ',' + Y(q[1])).join(' '),
        fill: SECTOR_FILLS[i % SECTOR_FILLS.length], stroke: '#bcccdc', 'stroke-width': 0.25 * u,
        'clip-path': 'url(#area' + p + ')',
      }));
      const cx = s.polygon_m.reduce((a, q) => a + q[0], 0) / s.polygon_m.length;
      const cy = s.polygon_m.reduce((a, q) => a + q[1], 0) / s.polygon_m.length;
      const label = svg('text', {
        x: cx, y: Y(cy), 'font-size': 3.2 * u, fill: '#9aa5b1', 'text-anchor': 'middle',
        'font-weight': 600,
      });
      label.textContent = s.name;
      map.appendChild(label);
    });
    w.no_fly.forEach((z) => {
      const style = { fill: 'url(#hatch' + p + ')', stroke: '#c53030', 'stroke-width': 0.35 * u };
      let lx, ly;
      if (z.circle_m) {
        const [cx, cy, r] = z.circle_m;
        map.appendChild(svg('circle', Object.assign({ cx: cx, cy: Y(cy), r: r }, style)));
        lx = cx; ly = cy;
      } else {
        const pts = z.polygon_m;
        map.appendChild(svg('polygon', Object.assign({ points: pts.map((q) => q[0] + ',' + Y(q[1])).join(' ') }, style)));
        lx = pts.reduce((a, q) => a + q[0], 0) / pts.length;
        ly = pts.reduce((a, q) => a + q[1], 0) / pts.length;
      }
      const t = svg('text', { x: lx, y: Y(ly), 'font-size': 2.4 * u, fill: '#9b2c2c', 'text-anchor': 'middle' });
      t.textContent = 'no-fly: ' + z.name;
      map.appendChild(t);
    });

    if (w.origin) {
      // Geographic scenarios: the axes are metres east and north of the origin (drawn over
      // the sectors, which may reach past the area).
      const axis = (attrs, text) => {
        const t = svg('text', Object.assign({ 'font-size': 2.2 * u, fill: '#52606d' }, attrs));
        t.textContent = text;
        map.appendChild(t);
      };
      const below = -y0 + 2.8 * u;
      axis({ x: x0, y: below }, Math.round(x0) + ' m');
      axis({ x: x1, y: below, 'text-anchor': 'end' }, Math.round(x1) + ' m');
      axis({ x: (x0 + x1) / 2, y: below, 'text-anchor': 'middle' }, 'east of origin (m)');
      const left = x0 - 1.2 * u;
      const up = (y) => ({ x: left, y: Y(y), transform: 'rotate(-90 ' + left + ' ' + Y(y) + ')' });
      axis(Object.assign(up(y0), {}), Math.round(y0) + ' m');
      axis(Object.assign(up(y1), { 'text-anchor': 'end' }), Math.round(y1) + ' m');
      axis(Object.assign(up((y0 + y1) / 2), { 'text-anchor': 'middle' }), 'north of origin (m)');
    }

    // Customers.
    const custLayer = svg('g');
    const custEls = ep.customers.map((c, i) => {
      const e = svg('circle', { cx: c.x_m, cy: Y(c.y_m), r: 0.8 * u, 'stroke-width': 0.3 * u });
      const title = svg('title');
      title.textContent = 'C' + i + (c.label ? ' (' + c.label + ')' : '');
      e.appendChild(title);
      custLayer.appendChild(e);
      return e;
    });
    map.appendChild(custLayer);

    // Warehouse and charging pads.
    const [wx, wy] = w.warehouse_m;
    map.appendChild(svg('rect', {
      x: wx - 2.2 * u, y: Y(wy) - 2.2 * u, width: 4.4 * u, height: 4.4 * u, rx: 0.6 * u, fill: '#243b53',
    }));
    const wl = svg('text', { x: wx, y: Y(wy) + 0.9 * u, 'font-size': 2.4 * u, fill: '#fff', 'text-anchor': 'middle', 'font-weight': 700 });
    wl.textContent = 'W';
    map.appendChild(wl);
    const padEls = [];
    const perRow = 10;
    for (let i = 0; i < w.chargers; i++) {
      const row = Math.floor(i / perRow), col = i % perRow;
      const n = Math.min(perRow, w.chargers - row * perRow);
      const e = svg('rect', {
        x: wx + (col - n / 2) * 1.5 * u, y: Y(wy) + 10.5 * u + row * 1.5 * u,
        width: 1.1 * u, height: 1.1 * u, fill: '#cbd2d9',
      });
      const title = svg('title');
      title.textContent = 'charging pad (' + w.charger_kw + ' kW)';
      e.appendChild(title);
      map.appendChild(e);
      padEls.push(e);
    }

    // Drones: a target line, the body, the label.
    const lineLayer = svg('g');
    const markLayer = svg('g');
    const droneLayer = svg('g');
    map.appendChild(lineLayer);
    map.appendChild(markLayer);
    map.appendChild(droneLayer);
    const n = ep.drones.length;
    const droneEls = ep.drones.map((d, i) => {
      const line = svg('line', { 'stroke-width': 0.3 * u, 'stroke-dasharray': u + ' ' + u, opacity: 0.7 });
      lineLayer.appendChild(line);
      const g = svg('g');
      const body = svg('circle', { r: 1.7 * u, stroke: '#102a43', 'stroke-width': 0.35 * u });
      const label = svg('text', { x: 2.1 * u, y: -1.1 * u, 'font-size': 2.3 * u, fill: '#102a43', 'font-weight': 600 });
      label.textContent = d.name;
      const title = svg('title');
      g.appendChild(body);
      g.appendChild(label);
      g.appendChild(title);
      droneLayer.appendChild(g);
      // Drones on the ground sit on a ring around the warehouse so each stays visible.
      const a = (2 * Math.PI * i) / Math.max(1, n);
      const ring = [Math.cos(a) * 6.5 * u, Math.sin(a) * 6.5 * u];
      return { g: g, body: body, label: label, line: line, title: title, ring: ring, onRing: null };
    });

    // Markers.
    const markEls = ep.markers.map((m, i) => {
      const x = m.x_m, y = Y(m.y_m), r = 1.4 * u;
      let e;
      if (m.kind === 'override') {
        e = svg('polygon', { points: [x, y - r, x + r, y, x, y + r, x - r, y].join(' ') });
      } else if (m.kind === 'hallucination') {
        e = svg('polygon', { points: [x, y - r * 1.2, x + r, y + r * 0.8, x - r, y + r * 0.8].join(' ') });
      } else {
        e = svg('circle', { cx: x, cy: y, r: r * 0.9 });
      }
      e.setAttribute('fill', KIND_COLOUR[m.kind]);
      e.setAttribute('stroke', '#fff');
      e.setAttribute('stroke-width', 0.3 * u);
      e.setAttribute('class', 'marker');
      e.addEventListener('mouseenter', (ev) => showTip(m, ev));
      e.addEventListener('mousemove', moveTip);
      e.addEventListener('mouseleave', hideTip);
      e.addEventListener('click', () => select(p, i, true));
      markLayer.appendChild(e);
      return e;
    });
    const focusRing = svg('circle', { r: 3.2 * u, fill: 'none', stroke: '#dd6b20', 'stroke-width': 0.5 * u, visibility: 'hidden' });
    markLayer.appendChild(focusRing);

    mapBox.appendChild(map);
    root.appendChild(mapBox);

    // Panel.
    const panel = el('aside', { class: 'panel' });
    const kpis = el('div', { class: 'kpis' });
    const kpi = (key, label) => {
      const box = el('div', { class: 'kpi' });
      box.appendChild(el('span', { class: 'k' }, label));
      const v = el('span', { class: 'v', id: 'p' + p + '-' + key }, '0');
      box.appendChild(v);
      kpis.appendChild(box);
      return v;
    };
    const kDelivered = kpi('delivered', 'delivered / ordered');
    const kDistance = kpi('distance', 'distance flown (km)');
    const kOverrides = kpi('overrides', 'shield overrides');
    const kHalluc = kpi('hallucinations', 'hallucinations / incidents');
    const kChargers = kpi('chargers', 'pads busy / queued');
    const kEnergy = kpi('battery', 'fleet battery (kWh)');
    panel.appendChild(kpis);

    const table = el('table', { class: 'drones' });
    const head = el('tr');
    ['drone', 'state', 'battery', 'kWh', 'dist m', 'deliv.'].forEach((t) => head.appendChild(el('th', {}, t)));
    table.appendChild(head);
    const rows = ep.drones.map((d, i) => {
      const tr = el('tr');
      tr.appendChild(el('td', {}, d.name));
      const state = el('td', { class: 'state', id: 'p' + p + '-d' + i + '-state' });
      const socCell = el('td');
      const bar = el('span', { class: 'soc' });
      const fill = el('i');
      bar.appendChild(fill);
      socCell.appendChild(bar);
      const pct = el('span', { id: 'p' + p + '-d' + i + '-soc' });
      socCell.appendChild(document.createTextNode(' '));
      socCell.appendChild(pct);
      const kwh = el('td', { class: 'num', id: 'p' + p + '-d' + i + '-kwh' });
      const dist = el('td', { class: 'num', id: 'p' + p + '-d' + i + '-distance' });
      const deliv = el('td', { class: 'num', id: 'p' + p + '-d' + i + '-delivered' });
      [state, socCell, kwh, dist, deliv].forEach((c) => tr.appendChild(c));
      table.appendChild(tr);
      return { state: state, fill: fill, pct: pct, kwh: kwh, dist: dist, deliv: deliv };
    });
    panel.appendChild(table);

    const events = el('div', { class: 'events' });
    events.appendChild(el('h3', {}, 'Latest events'));
    const list = el('ol', { id: 'p' + p + '-events' });
    events.appendChild(list);
    panel.appendChild(events);
    const selected = el('div', { class: 'selected', id: 'p' + p + '-selected', hidden: '' });
    panel.appendChild(selected);

    const legend = el('div', { class: 'legend' });
    [['#cbd2d9', 'not yet ordered'], ['#f6ad55', 'waiting'], ['#4299e1', 'claimed'], ['#48bb78', 'served']]
      .forEach(([c, t]) => { const s = el('span', { style: '--c:' + c }, t); legend.appendChild(s); });
    Object.keys(KIND_COLOUR).forEach((k) => {
      legend.appendChild(el('span', { style: '--c:' + KIND_COLOUR[k], class: 'sq' }, KIND_LABEL[k]));
    });
    legend.appendChild(el('span', { style: '--c:linear-gradient(90deg,' + socColour(0) + ',' + socColour(1) + ')' }, 'drone colour = battery'));
    panel.appendChild(legend);
    root.appendChild(panel);

    // Sorted times for counters.
    const served = ep.customers.filter((c) => c.served_s !== undefined).map((c) => c.served_s).sort((a, b) => a - b);
    const ordered = ep.customers.filter((c) => c.ordered_s !== undefined).map((c) => c.ordered_s).sort((a, b) => a - b);
    const byDrone = ep.drones.map(() => []);
    ep.customers.forEach((c) => { if (c.served_by !== undefined) byDrone[c.served_by].push(c.served_s); });
    byDrone.forEach((a) => a.sort((x, y) => x - y));
    const kindTimes = { override: [], hallucination: [], incident: [] };
    ep.markers.forEach((m) => kindTimes[m.kind].push(m.t_s));
    const markerTimes = ep.markers.map((m) => m.t_s);
    let shownEvents = -1;
    let selectedIndex = -1;

    function customerState(c, t) {
      if (c.ordered_s === undefined || c.ordered_s > t) return 'future';
      if (c.served_s !== undefined && c.served_s <= t) return 'served';
      if (c.claims && c.claims.some((k) => k[0] <= t && t < k[1])) return 'claimed';
      return 'waiting';
    }
    const CUST_STYLE = {
      future: ['#e4e7eb', '#cbd2d9', 0.6],
      waiting: ['#f6ad55', '#c05621', 1],
      claimed: ['#bee3f8', '#2b6cb0', 1],
      served: ['#48bb78', '#276749', 0.9],
    };

    function update(t) {
      const tt = Math.min(t, ep.end_s);
      ep.customers.forEach((c, i) => {
        const s = CUST_STYLE[customerState(c, tt)];
        const e = custEls[i];
        e.setAttribute('fill', s[0]);
        e.setAttribute('stroke', s[1]);
        e.setAttribute('opacity', s[2]);
      });
      let busy = 0, queued = 0, fleetKwh = 0, totalDist = 0;
      ep.drones.forEach((d, i) => {
        const s = sampleAt(d.samples, tt);
        const state = s[5];
        const soc = s[3] / d.capacity_kwh;
        let x = s[1], y = s[2];
        const de = droneEls[i];
        const onRing = GROUND.has(state) && Math.abs(x - wx) < 1 && Math.abs(y - wy) < 1;
        if (onRing) {
          x += de.ring[0];
          y += de.ring[1];
        }
        if (onRing !== de.onRing) {
          // On the ground: smaller, unlabelled (the table names them).
          de.onRing = onRing;
          de.body.setAttribute('r', (onRing ? 1.2 : 1.7) * u);
          de.label.setAttribute('visibility', onRing ? 'hidden' : 'visible');
        }
        de.g.setAttribute('transform', 'translate(' + x.toFixed(2) + ',' + Y(y).toFixed(2) + ')');
        const colour = state === LOST ? '#1a202c' : state === GROUNDED ? '#718096' : socColour(soc);
        de.body.setAttribute('fill', colour);
        de.title.textContent = d.name + ': ' + STATES[state] + ', ' + (100 * soc).toFixed(1) + ' %';
        let target = null;
        if (state === FLYING && s[6] >= 0) target = ep.customers[s[6]];
        if (state === RETURNING) target = { x_m: wx, y_m: wy };
        if (target) {
          de.line.setAttribute('x1', x); de.line.setAttribute('y1', Y(y));
          de.line.setAttribute('x2', target.x_m); de.line.setAttribute('y2', Y(target.y_m));
          de.line.setAttribute('stroke', colour);
          de.line.setAttribute('visibility', 'visible');
        } else {
          de.line.setAttribute('visibility', 'hidden');
        }
        if (state === CHARGING) busy++;
        if (state === QUEUED) queued++;
        fleetKwh += s[3];
        totalDist += s[4];
        const r = rows[i];
        r.state.textContent = STATES[state];
        r.fill.style.width = (100 * Math.max(0, Math.min(1, soc))).toFixed(1) + '%';
        r.fill.style.background = colour;
        r.pct.textContent = (100 * soc).toFixed(1) + '%';
        r.kwh.textContent = s[3].toFixed(2);
        r.kwh.dataset.v = s[3].toFixed(4);
        r.dist.textContent = s[4].toFixed(0);
        r.dist.dataset.v = s[4].toFixed(2);
        const nd = countUpTo(byDrone[i], tt);
        r.deliv.textContent = nd;
        r.deliv.dataset.v = nd;
      });
      padEls.forEach((e, i) => e.setAttribute('fill', i < busy ? '#ecc94b' : '#cbd2d9'));
      const nServed = countUpTo(served, tt), nOrdered = countUpTo(ordered, tt);
      kDelivered.textContent = nServed + ' / ' + nOrdered;
      kDelivered.dataset.v = nServed;
      kDistance.textContent = (totalDist / 1000).toFixed(2);
      kDistance.dataset.v = totalDist.toFixed(2);
      kOverrides.textContent = countUpTo(kindTimes.override, tt);
      kHalluc.textContent = countUpTo(kindTimes.hallucination, tt) + ' / ' + countUpTo(kindTimes.incident, tt);
      kChargers.textContent = busy + ' / ' + w.chargers + ' · ' + queued;
      kEnergy.textContent = fleetKwh.toFixed(1);
      kEnergy.dataset.v = fleetKwh.toFixed(4);

      // Markers: shown from their instant on, the last 30 s highlighted.
      ep.markers.forEach((m, i) => {
        const e = markEls[i];
        if (m.t_s > tt) { e.setAttribute('visibility', 'hidden'); return; }
        e.setAttribute('visibility', 'visible');
        e.setAttribute('opacity', tt - m.t_s < 30 ? 1 : 0.6);
      });
      const upto = countUpTo(markerTimes, tt);
      if (upto !== shownEvents) {
        shownEvents = upto;
        list.textContent = '';
        for (let i = upto - 1; i >= Math.max(0, upto - 6); i--) {
          const m = ep.markers[i];
          const li = el('li', { class: 'kind-' + m.kind, title: m.what },
            fmtTime(m.t_s) + ' D' + m.drone + ' ' + KIND_LABEL[m.kind] + ': ' + m.what);
          li.addEventListener('click', () => { setTime(m.t_s); select(p, i, false); });
          list.appendChild(li);
        }
        if (upto === 0) list.appendChild(el('li', {}, 'none yet'));
      }
      if (selectedIndex >= 0 && ep.markers[selectedIndex].t_s > tt) clearSelection();
    }

    function clearSelection() {
      selectedIndex = -1;
      selected.hidden = true;
      focusRing.setAttribute('visibility', 'hidden');
    }

    function showSelection(i) {
      selectedIndex = i;
      const m = ep.markers[i];
      selected.textContent = '';
      selected.appendChild(el('h3', { class: 'kind-' + m.kind }, KIND_LABEL[m.kind] + ' at ' + fmtTime(m.t_s) + ', D' + m.drone));
      describe(m).forEach((line) => selected.appendChild(line));
      selected.hidden = false;
      focusRing.setAttribute('cx', m.x_m);
      focusRing.setAttribute('cy', Y(m.y_m));
      focusRing.setAttribute('stroke', KIND_COLOUR[m.kind]);
      focusRing.setAttribute('visibility', 'visible');
    }

    const timeline = el('div', { class: 'timeline' });
    timeline.appendChild(el('span', { class: 'name', title: ep.title }, ep.policy + ' (' + ep.markers.length + ' marks)'));
    const strip = svg('svg', { viewBox: '0 0 1000 10', preserveAspectRatio: 'none' });
    const head2 = svg('line', { y1: 0, y2: 10, stroke: '#1f2933', 'stroke-width': 2 });
    timeline.appendChild(strip);
    return {
      ep: ep, root: root, update: update, showSelection: showSelection, clearSelection: clearSelection,
      timeline: timeline, strip: strip, playhead: head2,
    };
  }

  // ---- tooltips and selection ----------------------------------------------------------

  function describe(m) {
    const lines = [];
    const line = (k, v) => {
      const e = el('p');
      e.appendChild(el('span', { class: 'k' }, k + ' '));
      e.appendChild(document.createTextNode(v));
      lines.push(e);
    };
    lines.push(el('p', {}, m.what));
    if (m.tier) line('tier', m.tier.replace('_', '-'));
    if (m.proposal) line('GPT proposed', m.proposal);
    if (m.executed) line(m.kind === 'override' ? 'shield executed' : 'executed', m.executed);
    if (m.violations && m.violations.length) line('violations', m.violations.join(', '));
    if (m.raw) line('reply', JSON.stringify(m.raw));
    return lines;
  }

  const tip = document.getElementById('tip');
  function showTip(m, ev) {
    tip.textContent = '';
    tip.appendChild(el('p', { class: 'kind-' + m.kind }, KIND_LABEL[m.kind] + ' at ' + fmtTime(m.t_s) + ', D' + m.drone));
    describe(m).forEach((l) => tip.appendChild(l));
    tip.hidden = false;
    moveTip(ev);
  }
  function moveTip(ev) {
    const x = Math.min(ev.clientX + 14, window.innerWidth - tip.offsetWidth - 8);
    const y = Math.min(ev.clientY + 14, window.innerHeight - tip.offsetHeight - 8);
    tip.style.left = Math.max(4, x) + 'px';
    tip.style.top = Math.max(4, y) + 'px';
  }
  function hideTip() { tip.hidden = true; }

  // ---- the shared clock ----------------------------------------------------------------

  const panes = DATA.episodes.map(buildPane);
  const clock = {
    t: 0,
    end: Math.max.apply(null, DATA.episodes.map((e) => e.end_s)),
    speed: 20,
    playing: false,
    wall: 0,
    frames: 0,
    timer: 0,
  };
  const body = document.body;
  const playBtn = document.getElementById('play');
  const slider = document.getElementById('slider');
  const clockLabel = document.getElementById('clock');
  const speedSel = document.getElementById('speed');
  const panesBox = document.getElementById('panes');
  // Two episodes side by side: each pane stacks its panel under its map, so the map gets
  // the pane's width and the drone table is never clipped.
  panesBox.classList.toggle('pair', panes.length > 1);
  const timelines = document.getElementById('timelines');

  panes.forEach((pane) => {
    panesBox.appendChild(pane.root);
    pane.ep.markers.forEach((m, i) => {
      const x = (1000 * m.t_s) / Math.max(clock.end, 1e-9);
      const tick = svg('line', { x1: x, x2: x, y1: 0, y2: 10, stroke: KIND_COLOUR[m.kind], 'stroke-width': 3 });
      const title = svg('title');
      title.textContent = fmtTime(m.t_s) + ' ' + KIND_LABEL[m.kind] + ': ' + m.what;
      tick.appendChild(title);
      tick.addEventListener('click', (ev) => { ev.stopPropagation(); setTime(m.t_s); select(panes.indexOf(pane), i, false); });
      pane.strip.appendChild(tick);
    });
    pane.strip.appendChild(pane.playhead);
    pane.strip.addEventListener('click', (ev) => {
      const r = pane.strip.getBoundingClientRect();
      setTime(((ev.clientX - r.left) / r.width) * clock.end);
    });
    timelines.appendChild(pane.timeline);
  });
  slider.max = clock.end;

  function render() {
    panes.forEach((pane) => {
      pane.update(clock.t);
      const x = (1000 * clock.t) / Math.max(clock.end, 1e-9);
      pane.playhead.setAttribute('x1', x);
      pane.playhead.setAttribute('x2', x);
    });
    slider.value = clock.t;
    clockLabel.textContent = fmtTime(clock.t) + ' / ' + fmtTime(clock.end);
    playBtn.textContent = clock.playing ? '\u275a\u275a Pause' : '\u25b6 Play';
    body.dataset.time = clock.t.toFixed(3);
    body.dataset.end = clock.end.toFixed(3);
    body.dataset.playing = String(clock.playing);
    body.dataset.frames = String(clock.frames);
  }

  function setTime(t) {
    clock.t = Math.max(0, Math.min(clock.end, t));
    render();
  }

  function tick() {
    clock.timer = 0;
    if (!clock.playing) return;
    const now = performance.now();
    const dt = Math.min(0.25, (now - clock.wall) / 1000);
    clock.wall = now;
    clock.frames++;
    if (clock.t + dt * clock.speed >= clock.end) {
      clock.playing = false;
      setTime(clock.end);
      return;
    }
    setTime(clock.t + dt * clock.speed);
    clock.timer = setTimeout(tick, 33);
  }

  function play() {
    if (clock.t >= clock.end) clock.t = 0;
    clock.playing = true;
    clock.wall = performance.now();
    render();
    if (!clock.timer) clock.timer = setTimeout(tick, 33);
  }

  function pause() {
    clock.playing = false;
    render();
  }

  // Selecting a marker: show it in its pane; clear the others.
  function select(p, i, fromMap) {
    panes.forEach((pane, q) => { if (q !== p) pane.clearSelection(); });
    if (!fromMap) pause();
    panes[p].showSelection(i);
  }

  // The next (dir = 1) or previous (dir = -1) override across panes; hallucinations and
  // incidents count too when no pane has an override.
  function stepMarker(dir) {
    const anyOverride = panes.some((pane) => pane.ep.markers.some((m) => m.kind === 'override'));
    let best = null;
    panes.forEach((pane, p) => {
      pane.ep.markers.forEach((m, i) => {
        if (anyOverride && m.kind !== 'override') return;
        const ahead = dir > 0 ? m.t_s > clock.t + 1e-6 : m.t_s < clock.t - 1e-6;
        if (!ahead) return;
        if (!best || (dir > 0 ? m.t_s < best.t : m.t_s > best.t)) best = { t: m.t_s, p: p, i: i };
      });
    });
    if (!best) return false;
    pause();
    setTime(best.t);
    select(best.p, best.i, false);
    return true;
  }

  SPEEDS.forEach((s) => speedSel.appendChild(el('option', { value: s }, s + '\u00d7')));
  function setSpeed(s) {
    if (!SPEEDS.includes(s)) {
      speedSel.appendChild(el('option', { value: s }, s + '\u00d7'));
    }
    clock.speed = s;
    speedSel.value = String(s);
  }

  playBtn.addEventListener('click', () => (clock.playing ? pause() : play()));
  document.getElementById('restart').addEventListener('click', () => { pause(); setTime(0); });
  document.getElementById('next').addEventListener('click', () => stepMarker(1));
  document.getElementById('prev').addEventListener('click', () => stepMarker(-1));
  speedSel.addEventListener('change', () => setSpeed(Number(speedSel.value)));
  slider.addEventListener('input', () => setTime(Number(slider.value)));
  document.addEventListener('keydown', (ev) => {
    if (ev.target && ev.target.tagName === 'SELECT') return;
    if (ev.key === ' ') { ev.preventDefault(); clock.playing ? pause() : play(); }
    else if (ev.key === 'ArrowRight') stepMarker(1);
    else if (ev.key === 'ArrowLeft') stepMarker(-1);
    else if (ev.key === 'Home') { pause(); setTime(0); }
    else if (ev.key === 'End') { pause(); setTime(clock.end); }
  });

  // URL options.
  const opts = new URLSearchParams(location.search.slice(1) + '&' + location.hash.slice(1));
  const speed = Number(opts.get('speed'));
  setSpeed(speed > 0 ? speed : 20);
  const start = opts.get('t');
  setTime(start === 'end' ? clock.end : Number(start) || 0);
  if (opts.get('focus') === 'next') stepMarker(1);
  if (opts.has('autoplay')) play();
  // Layout, for the browser test: the narrowest map, and whether any drone table runs past
  // its pane (clipped).
  const widths = panes.map((p) => p.root.querySelector('.map svg').getBoundingClientRect().width);
  body.dataset.mapPx = String(Math.round(Math.min(...widths)));
  body.dataset.clipped = String(panes.some((p) => {
    const t = p.root.querySelector('table.drones');
    return t && t.getBoundingClientRect().right > p.root.getBoundingClientRect().right + 0.5;
  }));
  body.dataset.ready = 'true';
})();
