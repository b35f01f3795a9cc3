// prserver's dashboard: a small single-page app over /api (see
// server/http/http_server.h). Pages by URL hash: #/jobs, #/jobs/{n},
// #/library, #/policies/{id}, #/submit, #/similarity (the similarity jobs),
// #/similarity/{n} (a matrix's heatmap). No framework; uPlot draws curves.
'use strict';

const $ = (sel, root = document) => root.querySelector(sel);
const main = $('#main');
const esc = (s) => String(s ?? '').replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
const fmt = (x, d = 3) => (typeof x === 'number' && isFinite(x) ? x.toFixed(d) : '–');
const idOf = (name) => String(name || '').split('/').pop();
const shortState = (s) => String(s || '').replace('JOB_STATE_', '').toLowerCase();

// Auth: a token kept in this browser, sent as a bearer header (and as
// ?access_token= to EventSource, which cannot send headers).
const token = () => localStorage.getItem('prToken') || '';
class ApiError extends Error {
  constructor(status, message) { super(message); this.status = status; }
}
async function api(path, options = {}) {
  const mine = page;
  const headers = { ...(options.headers || {}) };
  if (token()) headers.Authorization = 'Bearer ' + token();
  if (options.body) headers['Content-Type'] = 'application/json';
  const res = await fetch(path, { ...options, headers });
  const text = await res.text();
  let body = null;
  try { body = text ? JSON.parse(text) : null; } catch (e) { body = null; }
  if (mine !== page) throw new StalePage();
  if (!res.ok) throw new ApiError(res.status, body?.error?.message || res.statusText);
  return body;
}

// Timers and streams of the page shown; dropped when the page changes.
let cleanups = [];
// Bumped at every page change: work started for an older page sees it and
// stops instead of writing into a page that is gone.
let page = 0;
class StalePage extends Error {}
function onLeave(fn) { cleanups.push(fn); }
function every(ms, fn) { const t = setInterval(fn, ms); onLeave(() => clearInterval(t)); }

function showError(e) {
  if (e instanceof StalePage) return;
  if (e instanceof ApiError && e.status === 401) return askToken();
  $('#status').textContent = e.message || String(e);
}
function askToken() {
  main.innerHTML = `<div class="card"><h1>Token needed</h1>
    <p>This prserver runs with auth on. Paste a bearer token (kept in this browser only).</p>
    <form id="token-form"><input id="token" type="password" size="40" autocomplete="off">
    <button>Use</button></form></div>`;
  $('#token-form').onsubmit = (ev) => { ev.preventDefault(); localStorage.setItem('prToken', $('#token').value.trim()); route(); };
}

// --- Jobs ---
const METHODS = { REUSE_METHOD_TABLE2: 'Policy Reuse (Table 2)', REUSE_METHOD_PRQ: 'PRQ-learning',
  REUSE_METHOD_BANDIT: 'successive halving + PRQ', REUSE_METHOD_SCRATCH: 'from scratch' };
function method(spec) {
  if (!spec) return '';
  if (spec.similarity) return `similarity matrix, ${plural((spec.candidatePolicies || []).length, 'policy', 'policies')}`;
  if (spec.fromScratch && (!spec.method || spec.method === 'REUSE_METHOD_UNSPECIFIED')) return 'from scratch';
  const name = METHODS[spec.method] || 'Policy Reuse';
  const n = (spec.candidatePolicies || []).length;
  return n && spec.method !== 'REUSE_METHOD_SCRATCH' ? `${name}, ${plural(n, 'candidate', 'candidates')}` : name;
}
function plural(n, one, many) { return `${n} ${n === 1 ? one : many}`; }
function progressCell(job) {
  const p = job.progress || {};
  const pct = p.trialsTotal ? Math.round((100 * p.trialsDone) / p.trialsTotal) : 0;
  return `<span class="bar"><span style="width:${pct}%"></span></span>${p.trialsDone ?? 0}/${p.trialsTotal ?? 0}`;
}
async function jobsPage(params) {
  const state = params.get('state') || '';
  main.innerHTML = `<h1>Jobs</h1>
    <p><label>State <select id="state-filter">
      ${['', 'queued', 'running', 'succeeded', 'failed', 'cancelled'].map((s) => `<option value="${s}" ${s === state ? 'selected' : ''}>${s || 'all'}</option>`).join('')}
    </select></label></p>
    <div class="scroll"><table id="jobs"><thead><tr><th>Job</th><th>State</th><th class="hide-narrow">Method</th>
    <th>Progress</th><th class="num">Avg gain</th><th class="num hide-narrow">Test gain</th><th></th></tr></thead><tbody></tbody></table></div>`;
  $('#state-filter').onchange = (ev) => { location.hash = '#/jobs' + (ev.target.value ? '?state=' + ev.target.value : ''); };
  const refresh = async () => {
    const list = await api('/api/jobs?page_size=200' + (state ? '&state=' + state : ''));
    const rows = (list.jobs || []).slice().reverse().map((j) => {
      const live = j.state === 'JOB_STATE_QUEUED' || j.state === 'JOB_STATE_RUNNING';
      return `<tr data-job="${esc(j.name)}"><td><a href="#/jobs/${esc(idOf(j.name))}">${esc(j.name)}</a></td>
        <td class="state-${esc(j.state)}">${esc(shortState(j.state))}</td><td class="hide-narrow">${esc(method(j.spec))}</td>
        <td class="num">${progressCell(j)}</td><td class="num">${fmt(j.progress?.averageGain)}</td>
        <td class="num hide-narrow">${j.result?.learnedPolicy ? fmt(j.result.testGain) : '–'}</td>
        <td>${live ? `<button class="secondary cancel" data-name="${esc(j.name)}">Cancel</button>` : ''}</td></tr>`;
    });
    $('#jobs tbody').innerHTML = rows.join('') || '<tr><td colspan="7">No jobs.</td></tr>';
    main.querySelectorAll('button.cancel').forEach((b) => { b.onclick = () => cancelJob(b.dataset.name).then(refresh, showError); });
  };
  await refresh();
  every(1000, () => refresh().catch(showError));
}
const cancelJob = (name) => api(`/api/jobs/${idOf(name)}/cancel`, { method: 'POST' });

// --- One job: its facts, candidates' W_i and the live curve ---
async function jobPage(n) {
  const first = await api(`/api/jobs/${n}`);
  if (first.spec?.similarity) return similarityJobPage(n, first);
  main.innerHTML = `<h1 id="job-title">jobs/${esc(n)}</h1><div class="facts" id="facts"></div>
    <div class="card"><div id="chart" data-points="0"></div></div>
    <h2>Candidates (W<sub>i</sub>, similarity)</h2><div class="scroll"><table id="scores"><thead><tr><th>Policy</th><th class="num">W</th><th class="num">Trials</th></tr></thead><tbody></tbody></table></div>`;
  const chartBox = $('#chart');
  let plot = null;
  let selectionEnd = 0;
  const width = () => Math.max(300, chartBox.clientWidth);
  const draw = (curve) => {
    const b = curve.buckets;
    const data = [b.map((x) => x[1]), b.map((x) => x[3]), b.map((x) => x[2]), b.map((x) => x[6]), b.map((x) => x[4])];
    selectionEnd = curve.selectionEnd || 0;
    if (!plot) {
      plot = new uPlot({
        width: width(), height: 320,
        scales: { x: { time: false } },
        axes: [{ label: 'trial' }, { label: 'gain' }],
        series: [{ label: 'trial' },
          { label: 'max gain', stroke: 'rgba(31,111,235,.35)', width: 1 },
          { label: 'min gain', stroke: 'rgba(31,111,235,.35)', width: 1 },
          { label: 'gain (mean of the pixel)', stroke: '#1f6feb', width: 1.5 },
          { label: 'running average', stroke: '#d2461f', width: 2 }],
        bands: [{ series: [1, 2], fill: 'rgba(31,111,235,.07)' }],
        hooks: { draw: [(u) => {
          if (!selectionEnd) return;
          const x = u.valToPos(selectionEnd, 'x', true);
          const ctx = u.ctx;
          ctx.save(); ctx.fillStyle = 'rgba(255,193,7,.15)';
          ctx.fillRect(u.bbox.left, u.bbox.top, x - u.bbox.left, u.bbox.height);
          ctx.fillStyle = '#8a6d00'; ctx.font = `${12 * devicePixelRatio}px sans-serif`;
          ctx.fillText('selection', u.bbox.left + 6, u.bbox.top + 16 * devicePixelRatio); ctx.restore();
        }] },
      }, data, chartBox);
    } else {
      plot.setData(data);
    }
    chartBox.dataset.points = String(b.length);
    $('#scores tbody').innerHTML = (curve.scores || []).map((s) => `<tr><td><a href="#/policies/${esc(idOf(s.policy))}">${esc(s.policy)}</a>${s.policy === curve.selected ? ' (chosen)' : ''}</td>
      <td class="num">${fmt(s.similarity)}</td><td class="num">${s.trials}</td></tr>`).join('') || '<tr><td colspan="3">No candidates scored (yet).</td></tr>';
  };
  const facts = (j) => {
    const r = j.result || {};
    $('#facts').innerHTML = [
      ['state', `<span class="state-${esc(j.state)}" id="job-state">${esc(shortState(j.state))}</span>`],
      ['method', esc(method(j.spec))], ['domain', esc(j.spec?.domain)],
      ['goals', esc((j.spec?.task?.goals || []).map((g) => `(${g.x ?? 0},${g.y ?? 0})`).join(' '))],
      ['progress', progressCell(j)], ['average gain', fmt(j.progress?.averageGain)],
      ['chosen policy', r.chosenPolicy ? `<a href="#/policies/${esc(idOf(r.chosenPolicy))}">${esc(r.chosenPolicy)}</a>` : '–'],
      ['learned policy', r.learnedPolicy ? `<a id="learned" href="#/policies/${esc(idOf(r.learnedPolicy))}">${esc(r.learnedPolicy)}</a>` : '–'],
      ['test gain', r.learnedPolicy ? fmt(r.testGain) : '–'],
      ['error', j.error?.message ? `<span class="error">${esc(j.error.message)}</span>` : '–'],
    ].map(([k, v]) => `<div><span>${k}</span>${v}</div>`).join('') +
      ((j.state === 'JOB_STATE_QUEUED' || j.state === 'JOB_STATE_RUNNING') ? '<div><button class="secondary" id="cancel">Cancel</button></div>' : '');
    const c = $('#cancel'); if (c) c.onclick = () => cancelJob(j.name).catch(showError);
  };
  let dirty = true;
  const refresh = async () => {
    if (!dirty) return;
    dirty = false;
    const [job, curve] = await Promise.all([api(`/api/jobs/${n}`), api(`/api/jobs/${n}/curve?buckets=${Math.round(width())}`)]);
    facts(job);
    draw(curve);
  };
  await refresh();
  // Live: every event marks the curve stale; it is fetched again, downsampled
  // by the server to the chart's width, at most twice a second.
  const q = token() ? `?access_token=${encodeURIComponent(token())}` : '';
  const source = new EventSource(`/api/jobs/${n}/events${q}`);
  source.onmessage = () => { dirty = true; };
  source.addEventListener('end', () => { dirty = true; source.close(); });
  source.addEventListener('shutdown', () => source.close());
  source.onerror = () => { if (source.readyState === EventSource.CLOSED) dirty = true; };
  onLeave(() => source.close());
  every(500, () => refresh().catch(showError));
  const resize = () => { if (plot) plot.setSize({ width: width(), height: 320 }); };
  window.addEventListener('resize', resize);
  onLeave(() => window.removeEventListener('resize', resize));
}

// --- Similarity: a matrix job's heatmap, W(Pi_i, Omega_j) ---
const goalsText = (task) => (task?.goals || []).map((g) => `(${g.x ?? 0},${g.y ?? 0})`).join(' ');
function similarityFacts(j) {
  const o = j.spec?.similarity || {};
  return [
    ['state', `<span class="state-${esc(j.state)}" id="job-state">${esc(shortState(j.state))}</span>`],
    ['domain', esc(j.spec?.domain)], ['policies', String((j.spec?.candidatePolicies || []).length)],
    ['per entry', `${o.trials ?? '–'} trials × ${o.runs ?? '–'} runs`], ['seed', esc(j.spec?.seed ?? '–')],
    ['progress', progressCell(j)],
    ['error', j.error?.message ? `<span class="error">${esc(j.error.message)}</span>` : '–'],
  ].map(([k, v]) => `<div><span>${k}</span>${v}</div>`).join('');
}
// The job page of a similarity job: its facts and the way to its heatmap.
function similarityJobPage(n, job) {
  main.innerHTML = `<h1 id="job-title">jobs/${esc(n)}</h1><div class="facts" id="facts">${similarityFacts(job)}</div>
    <div class="card"><p>A similarity-matrix job: W of π-reuse of each policy on each one's task.</p>
    <p><a id="similarity-link" href="#/similarity/${esc(n)}">Open the heatmap</a></p></div>`;
  every(1000, async () => { $('#facts').innerHTML = similarityFacts(await api(`/api/jobs/${n}`)); });
}
// White to dark blue, as prclient's SVG heatmap (experiment/svg_heatmap.cc).
function heatColour(t) {
  t = Math.max(0, Math.min(1, t));
  const c = [[247, 8], [251, 48], [255, 107]].map(([a, b]) => Math.round(a + (b - a) * t));
  return { bg: `rgb(${c.join(',')})`, ink: t > 0.55 ? '#fff' : '#111' };
}
async function similarityListPage() {
  main.innerHTML = `<h1>Similarity matrices</h1><p>Measure one with <code>prclient similarity submit --domain office</code>.</p>
    <div class="scroll"><table id="similarity-jobs"><thead><tr><th>Job</th><th>State</th><th>Domain</th><th class="num">Policies</th><th>Progress</th></tr></thead><tbody></tbody></table></div>`;
  const refresh = async () => {
    const list = await api('/api/jobs?page_size=1000');
    const rows = (list.jobs || []).filter((j) => j.spec?.similarity).reverse().map((j) => `<tr>
      <td><a href="#/similarity/${esc(idOf(j.name))}">${esc(j.name)}</a></td><td class="state-${esc(j.state)}">${esc(shortState(j.state))}</td>
      <td>${esc(j.spec.domain)}</td><td class="num">${(j.spec.candidatePolicies || []).length}</td><td class="num">${progressCell(j)}</td></tr>`);
    $('#similarity-jobs tbody').innerHTML = rows.join('') || '<tr><td colspan="5">No similarity jobs.</td></tr>';
  };
  await refresh();
  every(2000, () => refresh().catch(showError));
}
async function similarityPage(n) {
  const job = await api(`/api/jobs/${n}`);
  if (!job.spec?.similarity) throw new Error(`jobs/${n} is not a similarity job`);
  const policies = job.spec.candidatePolicies || [];
  const k = policies.length;
  main.innerHTML = `<h1>Similarity of <a href="#/jobs/${esc(n)}">jobs/${esc(n)}</a></h1>
    <div class="facts" id="facts">${similarityFacts(job)}</div>
    <div class="card"><p class="legend">Row Π<sub>i</sub>: the policy reused. Column Ω<sub>j</sub>: the task of policy j.
    Each cell: W(Π<sub>i</sub>, Ω<sub>j</sub>), the mean gain of π-reuse of Π<sub>i</sub> on Ω<sub>j</sub>, ± its standard deviation over the runs;
    outlined: the largest of its column.</p>
    <div class="scroll"><table id="heatmap" class="heatmap" data-cells="0"><thead><tr><th class="corner">Π<sub>i</sub> \\ Ω<sub>j</sub></th>
    ${policies.map((p, j) => `<th class="num" title="${esc(p)}"><a href="#/policies/${esc(idOf(p))}">${esc(idOf(p))}</a></th>`).join('')}</tr></thead>
    <tbody>${policies.map((p, i) => `<tr><th title="${esc(p)}"><a href="#/policies/${esc(idOf(p))}">${esc(idOf(p))}</a></th>
      ${policies.map((q, j) => `<td class="cell" data-row="${i}" data-col="${j}">…</td>`).join('')}</tr>`).join('')}</tbody></table></div></div>`;
  const mean = new Array(k * k).fill(null);
  const sd = new Array(k * k).fill(null);
  const paint = () => {
    const known = mean.filter((x) => x !== null);
    const hi = Math.max(0, ...known), lo = Math.min(0, ...known);
    const best = [];
    for (let j = 0; j < k; j++) {
      let b = -1;
      for (let i = 0; i < k; i++) if (mean[i * k + j] !== null && (b < 0 || mean[i * k + j] > mean[b * k + j])) b = i;
      best.push(b);
    }
    let cells = 0;
    main.querySelectorAll('#heatmap td.cell').forEach((td) => {
      const i = Number(td.dataset.row), j = Number(td.dataset.col), v = mean[i * k + j];
      if (v === null) return;
      const { bg, ink } = heatColour(hi > lo ? (v - lo) / (hi - lo) : 0);
      td.style.background = bg; td.style.color = ink;
      td.dataset.mean = String(v);
      td.classList.toggle('best', best[j] === i);
      td.innerHTML = `${fmt(v)}<small>± ${fmt(sd[i * k + j])}</small>`;
      td.title = `W(${policies[i]}, task of ${policies[j]}) = ${fmt(v, 4)} ± ${fmt(sd[i * k + j], 4)}`;
      cells++;
    });
    $('#heatmap').dataset.cells = String(cells);
  };
  const final = async () => {
    const m = await api(`/api/jobs/${n}/similarity`);
    (m.mean || []).forEach((v, i) => { mean[i] = v; sd[i] = (m.stddev || [])[i] ?? 0; });
    paint();
  };
  if (job.state === 'JOB_STATE_SUCCEEDED') return final();
  // Live: every entry as it is measured, from the job's event stream.
  const q = token() ? `?access_token=${encodeURIComponent(token())}` : '';
  const source = new EventSource(`/api/jobs/${n}/events${q}`);
  source.onmessage = (ev) => {
    const e = JSON.parse(ev.data).similarityEntry;
    if (!e) return;
    const at = (e.row ?? 0) * k + (e.column ?? 0);
    mean[at] = e.mean ?? 0; sd[at] = e.stddev ?? 0;
    paint();
  };
  source.addEventListener('end', async () => {
    source.close();
    const j = await api(`/api/jobs/${n}`);
    $('#facts').innerHTML = similarityFacts(j);
    if (j.state === 'JOB_STATE_SUCCEEDED') await final();
  });
  source.addEventListener('shutdown', () => source.close());
  onLeave(() => source.close());
  every(1000, async () => { $('#facts').innerHTML = similarityFacts(await api(`/api/jobs/${n}`)); });
}

// --- Library ---
async function libraryPage() {
  main.innerHTML = '<h1>Library</h1><div id="domains"></div>';
  const domains = (await api('/api/domains?page_size=100')).domains || [];
  const parts = await Promise.all(domains.map(async (d) => {
    const policies = (await api(`/api/policies?page_size=500&domain=${encodeURIComponent(idOf(d.name))}`)).policies || [];
    const rows = policies.map((p) => `<tr><td><a href="#/policies/${esc(idOf(p.name))}">${esc(p.name)}</a></td>
      <td>${esc((p.task?.goals || []).map((g) => `(${g.x ?? 0},${g.y ?? 0})`).join(' '))}</td>
      <td class="num">${fmt(p.measuredGain)}</td>
      <td class="hide-narrow">${p.provenance?.job ? `<a href="#/jobs/${esc(idOf(p.provenance.job))}">${esc(p.provenance.job)}</a>` : 'imported'}</td>
      <td class="hide-narrow">${esc(Object.entries(p.labels || {}).map(([k, v]) => k + '=' + v).join(', '))}</td></tr>`).join('');
    return `<h2>${esc(d.name)} <small>${d.width}×${d.height}</small></h2><div class="scroll"><table class="policies"><thead><tr><th>Policy</th><th>Goals</th>
      <th class="num">Gain</th><th class="hide-narrow">Provenance</th><th class="hide-narrow">Labels</th></tr></thead>
      <tbody>${rows || '<tr><td colspan="5">No policies yet.</td></tr>'}</tbody></table></div>`;
  }));
  $('#domains').innerHTML = parts.join('');
}

// --- Maps: walls, goals and (for a policy) the greedy action of each cell ---
function drawMap(canvas, mapText, goals, actions) {
  const rows = mapText.replace(/\n+$/, '').split('\n');
  const h = rows.length, w = Math.max(...rows.map((r) => r.length));
  const cell = Math.max(8, Math.min(28, Math.floor(Math.min(1200, window.innerWidth - 40) / w)));
  canvas.width = w * cell; canvas.height = h * cell;
  const ctx = canvas.getContext('2d');
  ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, canvas.width, canvas.height);
  const goalSet = new Set(goals.map(([x, y]) => x + ',' + y));
  let arrows = 0;
  for (let y = 0; y < h; y++) {
    for (let x = 0; x < w; x++) {
      const wall = rows[y][x] === '#';
      if (wall) { ctx.fillStyle = '#37474f'; ctx.fillRect(x * cell, y * cell, cell, cell); continue; }
      if (goalSet.has(x + ',' + y)) { ctx.fillStyle = '#2e7d32'; ctx.fillRect(x * cell, y * cell, cell, cell); continue; }
      const a = actions ? actions[y * w + x] : null;
      if (!a) continue;
      const [dx, dy] = { N: [0, -1], E: [1, 0], S: [0, 1], W: [-1, 0] }[a] || [0, 0];
      const cx = x * cell + cell / 2, cy = y * cell + cell / 2, r = cell * 0.35;
      ctx.strokeStyle = '#1f6feb'; ctx.lineWidth = Math.max(1, cell / 12);
      ctx.beginPath(); ctx.moveTo(cx - dx * r, cy - dy * r); ctx.lineTo(cx + dx * r, cy + dy * r);
      ctx.lineTo(cx + dx * r * 0.3 - dy * r * 0.5, cy + dy * r * 0.3 + dx * r * 0.5);
      ctx.moveTo(cx + dx * r, cy + dy * r);
      ctx.lineTo(cx + dx * r * 0.3 + dy * r * 0.5, cy + dy * r * 0.3 - dx * r * 0.5); ctx.stroke();
      arrows++;
    }
  }
  ctx.strokeStyle = '#eceff1'; ctx.lineWidth = 1;
  canvas.dataset.arrows = String(arrows);
  return { cell, w, h };
}
async function policyPage(id) {
  const m = await api(`/api/policies/${encodeURIComponent(id)}/map`);
  main.innerHTML = `<h1>${esc(m.policy)}</h1><div class="facts">
    <div><span>domain</span>${esc(m.domain)}</div><div><span>goals</span>${esc(m.goals.map(([x, y]) => `(${x},${y})`).join(' '))}</div>
    <div><span>measured gain</span>${fmt(m.measuredGain)}</div></div>
    <div class="card"><canvas class="map" id="map"></canvas><p>Arrows: the greedy action of every cell (ties: the lowest of N, E, S, W). Green: goals.</p></div>`;
  drawMap($('#map'), m.mapText, m.goals, m.greedyActions);
}

// --- Submit: goal cells clicked on the map ---
async function submitPage() {
  const domains = (await api('/api/domains?page_size=100')).domains || [];
  main.innerHTML = `<h1>Submit a task</h1><form id="submit" class="card">
    <label>Domain <select id="domain">${domains.map((d) => `<option value="${esc(d.name)}">${esc(d.name)}</option>`).join('')}</select></label>
    <label>Goal cells: click the map (again to remove)</label><canvas class="map" id="goal-map"></canvas>
    <p id="goals-text">none</p>
    <label>Method <select id="method"><option value="REUSE_METHOD_TABLE2">Policy Reuse over the library (Table 2)</option>
      <option value="REUSE_METHOD_PRQ">PRQ-learning</option><option value="REUSE_METHOD_BANDIT">Successive halving + PRQ</option>
      <option value="scratch">Learn from scratch</option></select></label>
    <label>Total trials (K) <input id="trials" type="number" min="1" max="1000000" value="2000"></label>
    <label>Selection trials (K<sub>s</sub>, blank: default) <input id="selection" type="number" min="0"></label>
    <p><button id="submit-button">Submit</button> <span id="submit-error" class="error"></span></p></form>`;
  let goals = [];
  let geometry = null;
  const render = () => {
    const d = domains.find((x) => x.name === $('#domain').value);
    if (!d) return;
    geometry = drawMap($('#goal-map'), d.mapText, goals, null);
    $('#goals-text').textContent = goals.length ? goals.map(([x, y]) => `(${x},${y})`).join(' ') : 'none';
  };
  $('#domain').onchange = () => { goals = []; render(); };
  $('#goal-map').onclick = (ev) => {
    const c = ev.target.getBoundingClientRect();
    const x = Math.floor(((ev.clientX - c.left) * (ev.target.width / c.width)) / geometry.cell);
    const y = Math.floor(((ev.clientY - c.top) * (ev.target.height / c.height)) / geometry.cell);
    const i = goals.findIndex(([gx, gy]) => gx === x && gy === y);
    if (i >= 0) goals.splice(i, 1); else goals.push([x, y]);
    render();
  };
  $('#submit').onsubmit = async (ev) => {
    ev.preventDefault();
    const spec = { domain: $('#domain').value, task: { goals: goals.map(([x, y]) => ({ x, y })) }, totalTrials: Number($('#trials').value) };
    if ($('#method').value === 'scratch') spec.fromScratch = true; else spec.method = $('#method').value;
    if ($('#selection').value !== '') spec.selectionTrials = Number($('#selection').value);
    try {
      const job = await api('/api/jobs', { method: 'POST', body: JSON.stringify({ spec }) });
      location.hash = '#/jobs/' + idOf(job.name);
    } catch (e) { $('#submit-error').textContent = e.message; }
  };
  render();
}

// --- Routing ---
async function route() {
  cleanups.forEach((f) => f()); cleanups = [];
  page++;
  $('#status').textContent = '';
  const [path, query] = (location.hash.slice(1) || '/jobs').split('?');
  const params = new URLSearchParams(query || '');
  const parts = path.split('/').filter(Boolean);
  document.querySelectorAll('nav a').forEach((a) => a.classList.toggle('active', a.getAttribute('href') === '#/' + parts[0]));
  try {
    if (parts[0] === 'jobs' && parts[1]) await jobPage(parts[1]);
    else if (parts[0] === 'library') await libraryPage();
    else if (parts[0] === 'policies' && parts[1]) await policyPage(parts[1]);
    else if (parts[0] === 'submit') await submitPage();
    else if (parts[0] === 'similarity' && parts[1]) await similarityPage(parts[1]);
    else if (parts[0] === 'similarity') await similarityListPage();
    else await jobsPage(params);
  } catch (e) { showError(e); }
}
window.addEventListener('hashchange', route);
route();
