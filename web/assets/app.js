// The skl workbench page: views over the JSON routes of web/routes.cpp. Everything the page shows
// comes from the server; it only lays it out (text through textContent, never as HTML) and places
// the shapes of a playback where the server says they are.
'use strict';

const main = document.getElementById('main');
let lastState = '';

// ---- helpers ----------------------------------------------------------------------------------

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null && v !== false) e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

async function api(path) {
  const r = await fetch(path, { credentials: 'same-origin' });
  const j = await r.json().catch(() => ({ error: 'the server answered ' + r.status }));
  if (!r.ok) throw new Error(j.error + (j.hint ? ' (' + j.hint + ')' : ''));
  return j;
}

async function post(path, body) {
  const r = await fetch(path, {
    method: 'POST', credentials: 'same-origin',
    headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body || {}),
  });
  const j = await r.json().catch(() => ({ error: 'the server answered ' + r.status }));
  if (!r.ok) throw new Error(j.error + (j.hint ? ' (' + j.hint + ')' : ''));
  return j;
}

function short(oid) { return (oid || '').slice(0, 10); }
function when(t) { return t ? new Date(t * 1000).toLocaleString() : ''; }
function resultCell(last) {
  if (!last) return el('span', { class: 'muted' }, 'not tested');
  const ok = last.result === 'PASS';
  return el('span', { class: ok ? 'pass' : 'fail', title: last.reason || '' }, last.result);
}
function code(text, lang) {
  const c = el('code', { class: 'language-' + (lang || 'python') }, text || '');
  // Debian's highlight.js 10 calls it highlightBlock; later ones highlightElement.
  const hl = window.hljs && (window.hljs.highlightElement || window.hljs.highlightBlock);
  if (hl) hl.call(window.hljs, c);
  return el('pre', {}, c);
}
function diffView(patch) {
  const pre = el('pre', { class: 'diff' });
  for (const line of (patch || '').split('\n')) {
    const cls = line.startsWith('@@') ? 'hunk' : line.startsWith('+') && !line.startsWith('+++') ? 'add'
      : line.startsWith('-') && !line.startsWith('---') ? 'del' : '';
    pre.append(el('div', { class: cls }, line || ' '));
  }
  return pre;
}
// A job's outcome that outlives the redraw it causes (an accept closes the session whose page
// showed the button): shown at the top of the page at `hash` until the user goes elsewhere.
let notice = null;
function show(...nodes) {
  if (notice && notice.hash !== location.hash) notice = null;
  main.replaceChildren(...(notice ? [notice.node] : []), ...nodes);
}
// Views fetch before they draw, and a later draw (a poll, a job's end, a click) may finish first:
// each view draws through its own drawer, which draws only if no view started after it.
let drawSeq = 0;
function drawer() {
  const t = ++drawSeq;
  return (...nodes) => { if (t === drawSeq) show(...nodes); };
}
function problem(e) { show(el('p', { class: 'error', id: 'problem' }, String(e.message || e))); }
function markNav(name) {
  for (const n of ['library', 'sessions', 'tests', 'history'])
    document.getElementById('nav-' + n).classList.toggle('on', n === name);
}

// ---- Library ----------------------------------------------------------------------------------

async function libraryView() {
  const draw = drawer();
  markNav('library');
  const lib = await api('/api/library');
  const rows = lib.skills.map(s => el('tr', { 'data-skill': s.name },
    el('td', {}, el('a', { href: '#/skill/' + encodeURIComponent(s.name) }, s.name)),
    el('td', {}, el('span', { class: 'badge' }, s.status)),
    el('td', {}, String(s.versions)),
    el('td', {}, s.callers.join(', ')),
    el('td', {}, s.tasks.length ? s.tasks.map(t => el('div', {}, resultCell(t.last), ' ', t.instruction)) : el('span', { class: 'muted' }, 'none')),
    el('td', { class: 'muted' }, s.description)));
  const results = el('div', { id: 'search-results' });
  const box = el('input', { type: 'text', id: 'search', placeholder: 'Search the library: an instruction in words' });
  box.addEventListener('keydown', async ev => {
    if (ev.key !== 'Enter' || !box.value.trim()) return;
    try {
      const r = await api('/api/search?q=' + encodeURIComponent(box.value));
      const hit = h => el('tr', {}, el('td', {}, h.text), el('td', {}, h.score.toFixed(3)), el('td', { class: 'muted' }, h.reason));
      results.replaceChildren(
        el('h2', {}, 'Skills (' + r.backend + ')'),
        el('table', {}, el('tr', {}, el('th', {}, 'skill'), el('th', {}, 'score'), el('th', {}, 'why')), r.skills.map(hit)),
        el('h2', {}, 'Tasks'),
        el('table', {}, el('tr', {}, el('th', {}, 'instruction'), el('th', {}, 'score'), el('th', {}, 'why')), r.tasks.map(hit)));
    } catch (e) { results.replaceChildren(el('p', { class: 'error' }, e.message)); }
  });
  draw(el('h1', {}, 'Library on ' + (lib.branch || 'a detached HEAD')),
    el('p', { class: 'muted' }, short(lib.head) + ' ' + (lib.head_subject || '')),
    box, results,
    el('table', { id: 'skills' },
      el('tr', {}, ['skill', 'status', 'versions', 'callers', 'tasks (last test)', 'description'].map(h => el('th', {}, h))),
      rows.length ? rows : el('tr', {}, el('td', { colspan: 6, class: 'muted' }, 'No skills yet: teach one from the Teaching page.'))));
}

// ---- Skill ------------------------------------------------------------------------------------

async function skillView(name, version) {
  const draw = drawer();
  markNav('library');
  const s = await api('/api/skill?name=' + encodeURIComponent(name) + (version ? '&version=' + encodeURIComponent(version) : ''));
  const versions = s.log.map(r => el('tr', {},
    el('td', {}, el('a', { href: '#/skill/' + encodeURIComponent(name) + '@' + r.commit }, short(r.commit))),
    el('td', {}, el('span', { class: 'badge' }, r.event || 'git')), el('td', {}, r.subject), el('td', { class: 'muted' }, when(r.time))));
  const pick = id => {
    const sel = el('select', { id });
    for (const r of s.log) sel.append(el('option', { value: r.commit }, short(r.commit) + ' ' + r.subject));
    return sel;
  };
  const from = pick('diff-from'), to = pick('diff-to');
  // By default the version before the newest: the log also lists turns and accepts that left the
  // source as it was, so its second row need not be another version.
  from.prepend(el('option', { value: '' }, 'the version before'));
  from.selectedIndex = 0;
  const diffOut = el('div', { id: 'skill-diff' });
  const runDiff = async () => {
    try {
      const d = await api('/api/diff?name=' + encodeURIComponent(name) + '&from=' + from.value + '&to=' + to.value);
      diffOut.replaceChildren(el('div', { class: 'cols' },
        el('div', {}, el('h2', {}, 'v' + d.from.version), code(d.from.source)),
        el('div', {}, el('h2', {}, 'v' + d.to.version), code(d.to.source))),
        el('h2', {}, '+' + d.added + ' −' + d.removed), diffView(d.patch));
    } catch (e) { diffOut.replaceChildren(el('p', { class: 'error' }, e.message)); }
  };
  from.addEventListener('change', runDiff); to.addEventListener('change', runDiff);
  // The behavioural diff: every task in scope run with each version (a job).
  const behaviourOut = el('div', { id: 'behaviour' });
  const behaviour = el('button', { class: 'action', id: 'do-behaviour' }, 'Compare behaviour');
  behaviour.addEventListener('click', async () => {
    behaviourOut.replaceChildren(el('p', { class: 'muted' }, 'running the tasks with each version…'));
    try {
      const r = await runJob('/api/behaviour', { name, from: from.value, to: to.value });
      behaviourOut.replaceChildren(r.tasks.length ? el('table', { id: 'behaviour-table' },
        el('tr', {}, ['task', 'v' + r.from.version, 'v' + r.to.version, 'error mm', 'instruction'].map(h => el('th', {}, h))),
        r.tasks.map(t => el('tr', { class: t.changed ? 'changed' : '', 'data-task': t.task },
          el('td', {}, t.task), el('td', { title: t.a.reason }, resultCell(t.a)), el('td', { title: t.b.reason }, resultCell(t.b)),
          el('td', {}, t.a.max_error_mm.toFixed(1) + ' → ' + t.b.max_error_mm.toFixed(1)), el('td', {}, t.instruction))))
        : el('p', { class: 'muted' }, 'no tasks in scope'));
    } catch (e) { behaviourOut.replaceChildren(el('p', { class: 'error' }, e.message)); }
  });
  const tasks = s.tasks.map(t => el('tr', {},
    el('td', {}, el('img', { src: '/api/task-picture?id=' + encodeURIComponent(t.id), width: 160, height: 120, alt: 'scene of ' + t.id })),
    el('td', {}, t.instruction, t.known_bad ? el('div', { class: 'fail' }, 'KNOWN-BAD: ' + t.known_bad) : null,
      t.checks.length ? el('div', { class: 'muted' }, t.checks.join(' · ')) : null),
    el('td', {}, resultCell(t.last))));
  draw(el('h1', {}, s.name + ' ', el('span', { class: 'badge' }, s.status), ' v' + s.version + ' of ' + s.version_count),
    el('p', { class: 'muted' }, s.description),
    el('p', {}, 'calls: ' + (s.calls.join(', ') || 'none') + ' · called by: ' + (s.callers.join(', ') || 'none')),
    el('h2', {}, 'Source at ' + short(s.commit)), code(s.source),
    el('h2', {}, 'Versions'), el('table', { id: 'versions' }, versions),
    el('h2', {}, 'Compare'), el('div', { class: 'controls' }, from, ' → ', to, behaviour), diffOut,
    el('h2', {}, 'Behaviour'), behaviourOut,
    el('h2', {}, 'Tasks'), el('table', { id: 'tasks' }, tasks.length ? tasks : el('tr', {}, el('td', { class: 'muted' }, 'No accepted task yet.'))));
  if (s.log.length > 1) runDiff();
}

// ---- Teaching sessions ------------------------------------------------------------------------

async function sessionsView() {
  const draw = drawer();
  markNav('sessions');
  const [r, lib] = await Promise.all([api('/api/sessions'), api('/api/library')]);
  draw(el('h1', {}, 'Teaching sessions'), newSessionForm(lib),
    el('h2', {}, 'Sessions'),
    el('table', { id: 'sessions' },
      el('tr', {}, ['session', 'skill', 'task', 'status', 'turns'].map(h => el('th', {}, h))),
      r.sessions.map(s => el('tr', {},
        el('td', {}, el('a', { href: '#/session/' + s.id }, s.id), s.current ? el('span', { class: 'badge' }, 'current') : null),
        el('td', {}, s.skill), el('td', {}, s.instruction), el('td', {}, s.status), el('td', {}, String(s.turns))))));
}

// Start a session: a skill of the library or a new one (its header written here), the task in
// words, and the scene as a spec, a saved scene's name, or words for the task-setup prompt.
function newSessionForm(lib) {
  const skill = el('select', { id: 'new-skill' },
    lib.skills.map(s => el('option', { value: s.name }, s.name)), el('option', { value: '' }, 'a new skill…'));
  const name = el('input', { type: 'text', id: 'new-skill-name', placeholder: 'the new skill’s name, e.g. stack_on' });
  const header = el('textarea', { id: 'new-skill-header', rows: 3, class: 'code',
    placeholder: 'def stack_on(obj, base):\n    """Put obj on top of base."""' });
  const fresh = el('div', { id: 'new-skill-fields', hidden: lib.skills.length > 0 }, name, header);
  skill.addEventListener('change', () => { fresh.hidden = skill.value !== ''; });
  if (!lib.skills.length) skill.value = '';
  const task = el('input', { type: 'text', id: 'new-task', placeholder: 'the task, in words: put the red block right of the blue block' });
  const scene = el('input', { type: 'text', id: 'new-scene', placeholder: 'the scene: “2 red blocks, 1 blue block”, a saved scene’s name, or words' });
  const seed = el('input', { type: 'number', id: 'new-seed', min: 0, value: 0, style: 'width:6em' });
  const n = el('input', { type: 'number', id: 'new-candidates', min: 1, max: 8, value: 1, style: 'width:4em' });
  const said = el('p', { id: 'new-result' });
  const start = el('button', { class: 'action', id: 'new-start' }, 'Start teaching');
  start.addEventListener('click', async () => {
    said.textContent = ''; said.className = '';
    try {
      let skillName = skill.value;
      if (!skillName) {
        skillName = name.value.trim();
        if (!skillName) throw new Error('name the new skill');
        await post('/api/propose', { name: skillName, header: header.value, message: 'propose ' + skillName + ' from the workbench' });
      }
      const from = location.hash;
      const r = await runJob('/api/teach/start', { skill: skillName, task: task.value, scene: scene.value, seed: Number(seed.value) || 0,
        candidates: Number(n.value) || 1 }, liveTurn(from));
      await showRecorded('#/session/' + r.session.id, from);
    } catch (e) { said.textContent = e.message; said.className = 'error'; }
  });
  return el('section', { id: 'new-session' }, el('h2', {}, 'Teach'),
    el('div', { class: 'form' }, el('label', {}, 'Skill'), skill, el('span', {}), fresh,
      el('label', {}, 'Task'), task, el('label', {}, 'Scene'), scene,
      el('label', {}, 'Seed'), el('div', { class: 'controls' }, seed, el('label', {}, 'candidates ', n), start)), said);
}

// A rollout played back in 3D: the shapes and per-frame poses of the turn's playback.json.
class Playback {
  constructor(container, data) {
    this.data = data;
    this.frame = 0;
    this.playing = false;
    const w = container.clientWidth || 640, h = container.clientHeight || 420;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setSize(w, h);
    container.append(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xdde3ea);
    this.camera = new THREE.PerspectiveCamera(40, w / h, 0.01, 20);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(1.55, 0.0, 0.95);
    const controls = new THREE.OrbitControls(this.camera, this.renderer.domElement);
    controls.target.set(0.5, 0, 0.05);
    controls.update();
    controls.addEventListener('change', () => this.draw());
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 0.9));
    const sun = new THREE.DirectionalLight(0xffffff, 0.6);
    sun.position.set(0.3, -0.6, 1.5);
    this.scene.add(sun);
    const table = new THREE.Mesh(new THREE.BoxGeometry(1.2, 1.4, 0.02), new THREE.MeshLambertMaterial({ color: 0xc8b89a }));
    table.position.set(0.5, 0, -0.011);
    this.scene.add(table);
    this.meshes = data.shapes.map(s => this.shape(s));
    this.show(0);
  }
  shape(s) {
    const color = new THREE.Color(s.color);
    const mat = new THREE.MeshLambertMaterial({ color, transparent: s.kind === 'zone', opacity: s.kind === 'zone' ? 0.55 : 1 });
    let m;
    if (s.kind === 'box' || s.kind === 'zone') m = new THREE.Mesh(new THREE.BoxGeometry(s.size[0], s.size[1], Math.max(s.size[2], 0.001)), mat);
    else if (s.kind === 'cylinder') {
      const g = new THREE.CylinderGeometry(s.radius, s.radius, s.height, 32);
      g.rotateX(Math.PI / 2);  // three's cylinders stand on y; ours on z
      m = new THREE.Mesh(g, mat);
    } else {
      m = new THREE.Group();
      const body = new THREE.Mesh(new THREE.CylinderGeometry(s.radius, s.radius, 1, 20), mat);
      const a = new THREE.Mesh(new THREE.SphereGeometry(s.radius, 16, 12), mat);
      const b = new THREE.Mesh(new THREE.SphereGeometry(s.radius, 16, 12), mat);
      m.add(body, a, b);
      m.userData = { body, a, b };
    }
    this.scene.add(m);
    return m;
  }
  show(n) {
    const f = this.data.frames[n];
    if (!f) return;
    this.frame = n;
    let p = 0, l = 0;
    this.data.shapes.forEach((s, i) => {
      const m = this.meshes[i];
      if (s.kind === 'link') {
        const v = f.links[l++];
        const a = new THREE.Vector3(v[0], v[1], v[2]), b = new THREE.Vector3(v[3], v[4], v[5]);
        const d = b.clone().sub(a), len = Math.max(d.length(), 1e-6);
        const u = m.userData;
        u.a.position.copy(a); u.b.position.copy(b);
        u.body.position.copy(a.clone().add(b).multiplyScalar(0.5));
        u.body.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.normalize());
        u.body.scale.set(1, len, 1);
      } else {
        const q = f.poses[p++];
        m.position.set(q[0], q[1], q[2]);
        m.quaternion.set(q[3], q[4], q[5], q[6]);
      }
    });
    this.draw();
    if (this.onframe) this.onframe(n, f);
  }
  draw() { this.renderer.render(this.scene, this.camera); }
  play() {
    if (this.playing) return;
    this.playing = true;
    if (this.frame >= this.data.frames.length - 1) this.show(0);
    const start = performance.now() - this.data.frames[this.frame].t * 1000;
    const step = () => {
      if (!this.playing) return;
      const t = (performance.now() - start) / 1000;
      let n = this.frame;
      while (n + 1 < this.data.frames.length && this.data.frames[n + 1].t <= t) n++;
      this.show(n);
      if (n >= this.data.frames.length - 1) { this.playing = false; if (this.onstop) this.onstop(); return; }
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }
  pause() { this.playing = false; }
}

// three.js (600 kB) is loaded when a view first plays a rollout back, not with every page.
let threeLoading = null;
function loadThree() {
  const add = src => new Promise((resolve, reject) => {
    const s = document.createElement('script');
    s.src = src; s.onload = resolve; s.onerror = () => reject(new Error('cannot load ' + src));
    document.head.append(s);
  });
  if (!threeLoading) threeLoading = add('/assets/three.min.js').then(() => add('/assets/OrbitControls.js')).catch(() => null);
  return threeLoading;
}

function webglWorks() {
  try { const c = document.createElement('canvas'); return !!(window.THREE && (c.getContext('webgl') || c.getContext('experimental-webgl'))); }
  catch (e) { return false; }
}

// A turn's rollout: the 3D playback, else the GIF. `of`: how many candidates the turn has (needed
// for a turn still running, whose files are there before its record); `main`: the page's main
// viewer (its parts have ids).
async function viewer(sessionId, turn, candidate, of, main) {
  const box = el('div', { class: 'viewer', id: main ? 'viewer' : null, 'data-candidate': candidate });
  const gif = '/api/turn-file?id=' + sessionId + '&turn=' + turn + '&candidate=' + candidate + '&of=' + (of || 1) + '&file=';
  const wrap = el('div', {}, box);
  const fallback = () => el('img', { src: gif + 'rollout.gif', alt: 'the rollout', id: main ? 'rollout-gif' : null, class: 'gif' });
  let data = null;
  try { [data] = await Promise.all([api(gif + 'playback.json'), loadThree()]); } catch (e) { data = null; }
  if (!data || !data.frames.length || !webglWorks()) {
    box.replaceWith(fallback());
    return wrap;
  }
  // Laid out first so the renderer knows its size.
  setTimeout(() => {
    let pb;
    try { pb = new Playback(box, data); } catch (e) {
      box.replaceWith(fallback());
      return;
    }
    const scrub = el('input', { type: 'range', min: 0, max: data.frames.length - 1, value: 0, id: main ? 'scrub' : null });
    const label = el('span', { id: main ? 'time' : null }, '0.0 s');
    const button = el('button', { class: 'action', id: main ? 'play' : null }, 'Play');
    pb.onframe = (n, f) => {
      scrub.value = n;
      label.textContent = f.t.toFixed(1) + ' / ' + data.duration.toFixed(1) + ' s' + (f.held ? ' · holding ' + f.held : '');
      box.dataset.frame = n;
    };
    pb.onstop = () => { button.textContent = 'Play'; };
    scrub.addEventListener('input', () => { pb.pause(); button.textContent = 'Play'; pb.show(Number(scrub.value)); });
    button.addEventListener('click', () => {
      if (pb.playing) { pb.pause(); button.textContent = 'Play'; } else { button.textContent = 'Pause'; pb.play(); }
    });
    box.dataset.frames = data.frames.length;
    wrap.append(el('div', { class: 'controls' }, button, scrub, label));
    pb.show(0);
  }, 0);
  return wrap;
}

// ---- jobs: long work streamed from the server -------------------------------------------------

let busy = null;  // the job running from this page: the page is not redrawn under it

// Starts a job (a POST answered with {"job"}) and follows its events until its result, which the
// promise gives (or its failure, which it throws). `on` handles progress, turn and prior events.
async function runJob(path, body, on) {
  const panel = jobPanel();
  const lines = panel.querySelector('#job-lines');
  const j = await post(path, body);  // a refusal (409: another job runs) leaves that job's panel alone
  lines.replaceChildren();
  busy = j.job;
  document.body.classList.add('busy');
  panel.hidden = false;
  panel.querySelector('#cancel').onclick = async () => {
    try { await post('/api/jobs/cancel', { job: j.job }); } catch (e) { lines.append(el('div', { class: 'error' }, e.message)); }
  };
  return new Promise((resolve, reject) => {
    const es = new EventSource('/api/jobs/events?job=' + encodeURIComponent(j.job));
    const data = ev => JSON.parse(ev.data);
    let done = false;
    const end = () => { done = true; es.close(); busy = null; document.body.classList.remove('busy'); panel.hidden = true; };
    const fail = d => reject(new Error(d.error + (d.hint ? ' (' + d.hint + ')' : '')));
    es.addEventListener('progress', ev => {
      const d = data(ev);
      lines.append(el('div', { class: 'progress-line' }, d.line));
      if (on && on.progress) on.progress(d);
    });
    es.addEventListener('turn', ev => { if (on && on.turn) on.turn(data(ev)); });
    es.addEventListener('prior', ev => { if (on && on.prior) on.prior(data(ev)); });
    es.addEventListener('task', ev => { if (on && on.task) on.task(data(ev)); });
    es.addEventListener('result', ev => { end(); resolve(data(ev)); });
    es.addEventListener('failure', ev => { end(); fail(data(ev)); });
    // The stream closed for good without its last event (the job is gone, the server restarted with
    // another token): ask once for the job's end, else give up rather than wait for ever.
    es.onerror = async () => {
      if (done || es.readyState !== EventSource.CLOSED) return;
      let last = null;
      try {
        const all = await api('/api/job?job=' + encodeURIComponent(j.job));
        if (all.ended) last = all.events[all.events.length - 1];
      } catch (e) { last = null; }
      end();
      if (last && last.type === 'result') resolve(last.data);
      else if (last) fail(last.data);
      else reject(new Error('the job’s progress stopped arriving (is the workbench still running?)'));
    };
  });
}

function jobPanel() {
  let p = document.getElementById('job');
  if (!p) {
    p = el('section', { id: 'job', hidden: true },
      el('div', { class: 'controls' }, el('strong', {}, 'Working…'), el('button', { class: 'action', id: 'cancel' }, 'Cancel')),
      el('div', { id: 'job-lines' }));
    document.body.insertBefore(p, document.getElementById('status'));
  }
  return p;
}

function priorRow(p) {
  return el('tr', { 'data-task': p.task }, el('td', {}, resultCell(p)), el('td', {}, p.instruction || p.task),
    el('td', { class: 'muted' }, p.reason));
}

async function sessionView(id, turnNumber, preview) {
  const draw = drawer();
  markNav('sessions');
  loadThree();  // while the session is fetched
  const s = await api('/api/session?id=' + encodeURIComponent(id));
  if (preview) s.turns.push(preview);  // a turn whose earlier tasks are still running
  const last = s.turns[s.turns.length - 1];
  const turn = preview || s.turns.find(t => t.number === Number(turnNumber)) || last;
  const open = s.status === 'open';
  const timeline = el('div', { class: 'turns', id: 'timeline' }, s.turns.map(t =>
    el('button', { class: t === turn ? 'on' : '', 'data-turn': t.number, title: t.text || '',
      onclick: () => { if (!busy) location.hash = '#/session/' + s.id + '/' + t.number; } },
      t.number + ' ' + t.event)));
  const parts = [el('h1', {}, s.skill + ': ', el('span', { class: 'muted' }, s.instruction)),
    el('p', {}, 'session ' + s.id + ' · ', el('span', { id: 'session-status' }, s.status), ' · on ' + s.branch), timeline];
  const said = el('p', { id: 'action-result' });
  if (turn) {
    const c = turn.candidates[turn.chosen];
    const r = c.rollout;
    const priorTable = el('table', { id: 'prior-table' }, turn.prior.map(priorRow));
    parts.push(el('div', { class: 'cols' },
      el('div', {}, await viewer(s.id, turn.number, turn.chosen, turn.candidates.length, true)),
      el('div', { id: 'account', 'data-turn': turn.number },
        el('h2', {}, 'Turn ' + turn.number + ': ' + turn.event + (turn.text ? ' — “' + turn.text + '”' : '')),
        c.bug_fix ? el('p', { class: 'muted' }, c.bug_fix) : null,
        r.ok ? el('p', { class: 'pass' }, 'ran to the end') : el('p', { class: 'error' }, r.error),
        el('h2', {}, 'What happened'), el('ul', {}, r.account.length ? r.account.map(a => el('li', {}, a)) : el('li', { class: 'muted' }, 'nothing moved')),
        r.messages.length ? el('div', {}, el('h2', {}, 'Messages'), el('ul', {}, r.messages.map(m => el('li', {}, m)))) : null,
        r.warnings.length ? el('div', {}, el('h2', {}, 'Warnings'), el('ul', {}, r.warnings.map(m => el('li', {}, m)))) : null,
        el('div', { id: 'prior' }, el('h2', {}, 'Earlier tasks', preview ? el('span', { class: 'muted', id: 'prior-running' }, ' — running…') : null),
          priorTable, !preview && !turn.prior.length ? el('p', { class: 'muted' }, 'none yet') : null))));
    if (turn.candidates.length > 1) {
      const cands = [];
      for (let k = 0; k < turn.candidates.length; k++) {
        const ck = turn.candidates[k];
        cands.push(el('div', { class: 'candidate', 'data-candidate': k + 1 },
          el('h2', {}, 'Candidate ' + (k + 1) + (k === turn.chosen ? ' (chosen)' : '')),
          await viewer(s.id, turn.number, k, turn.candidates.length, false),
          ck.rollout.ok ? el('p', { class: 'pass' }, 'ran to the end') : el('p', { class: 'error' }, ck.rollout.error),
          el('ul', {}, ck.rollout.account.map(a => el('li', {}, a))),
          open && turn === last && k !== turn.chosen && !preview
            ? el('button', { class: 'action', id: 'pick-' + (k + 1), onclick: () => turnAction(s, { action: 'pick', candidate: k + 1 }, said) }, 'Pick candidate ' + (k + 1))
            : null));
      }
      parts.push(el('h2', {}, 'Candidates'), el('div', { class: 'candidates', id: 'candidates' }, cands));
    }
    parts.push(el('h2', {}, turn.continues ? 'Change from turn ' + turn.continues : 'Skill source'),
      turn.continues ? el('div', { id: 'turn-diff' }, diffView(turn.diff)) : code(c.skill_source),
      el('h2', {}, 'Task code'), code(c.task_code));
    if (open && !preview) parts.splice(3, 0, actions(s, turn, last, said));
    else if (!open) parts.splice(3, 0, el('p', { class: 'muted' }, 'This session is ' + s.status + '; start a new one from the Teaching page.'));
  }
  draw(...parts);
}

// The teaching actions of an open session, over the turn shown.
function actions(s, turn, last, said) {
  const words = el('textarea', { id: 'say', rows: 2, placeholder: 'What should change? (a correction, or a hint such as “use place_at”)' });
  const n = el('input', { type: 'number', id: 'retry-n', min: 1, max: 8, value: 1, style: 'width:4em' });
  const force = el('input', { type: 'checkbox', id: 'force' });
  const need = () => { if (!words.value.trim()) throw new Error('say what should change first'); return words.value; };
  const act = f => async () => { try { await f(); } catch (e) { said.textContent = e.message; said.className = 'error'; } };
  const editor = el('div', { id: 'editor', hidden: true });
  const cur = turn.candidates[turn.chosen];
  const skillText = el('textarea', { id: 'edit-skill', rows: 14, class: 'code' });
  const taskText = el('textarea', { id: 'edit-task', rows: 6, class: 'code' });
  skillText.value = cur.skill_source; taskText.value = cur.task_code;
  editor.append(el('h2', {}, 'Skill source'), skillText, el('h2', {}, 'Task code'), taskText,
    el('div', { class: 'controls' }, el('button', { class: 'action', id: 'do-edit',
      onclick: act(() => turnAction(s, { action: 'edit', skill_source: skillText.value, task_code: taskText.value, text: words.value }, said)) },
    'Roll out the edited code as a new turn')));
  const row = [
    el('button', { class: 'action', id: 'do-correct', onclick: act(() => turnAction(s, { action: 'correct', text: need() }, said)) }, 'Correct'),
    el('button', { class: 'action', id: 'do-hint', onclick: act(() => turnAction(s, { action: 'hint', text: need() }, said)) }, 'Hint'),
    el('span', {}, ' '),
    el('button', { class: 'action', id: 'do-retry', onclick: act(() => turnAction(s, { action: 'retry', candidates: Number(n.value) || 1 }, said)) }, 'Retry'),
    el('label', {}, 'with ', n, ' candidate(s)'),
    el('button', { class: 'action', id: 'do-rerun', onclick: act(() => turnAction(s, { action: 'rerun' }, said)) }, 'Rerun'),
    el('button', { class: 'action', id: 'do-edit-open', onclick: () => { editor.hidden = !editor.hidden; } }, 'Edit code'),
  ];
  if (turn !== last)
    row.push(el('button', { class: 'action', id: 'do-back', onclick: act(() => turnAction(s, { action: 'back', turn: turn.number }, said)) },
      'Continue from turn ' + turn.number));
  row.push(el('span', { class: 'spacer' }),
    el('button', { class: 'action accept', id: 'do-accept', onclick: act(() => acceptAction(s, force.checked, said)) }, 'Accept'),
    el('label', { title: 'accept even when earlier tasks fail (recorded in the commit)' }, force, ' even if earlier tasks fail'),
    el('button', { class: 'action', id: 'do-abandon', onclick: act(async () => {
      const r = await post('/api/teach/abandon', { session: s.id, text: words.value });
      said.textContent = 'abandoned: ' + r.subject; said.className = '';
      await refresh(true);
    }) }, 'Abandon'));
  return el('section', { id: 'actions' }, words, el('div', { class: 'controls' }, row), editor, said);
}

// A turn action as a job: the new turn is drawn as soon as its rollouts are done, its earlier
// tasks' results as they arrive, and the recorded turn once the job ends.
async function turnAction(s, body, said) {
  said.textContent = ''; said.className = '';
  body.session = s.id;
  const from = location.hash;
  const r = await runJob('/api/teach/turn', body, liveTurn(from));
  await showRecorded('#/session/' + r.session.id + '/' + r.session.turns[r.session.turns.length - 1].number, from);
}

// After a job: the page at `hash`, drawn once with the repository's new state noted (so the
// next poll does not draw it again under the user's hands).
async function showRecorded(hash, from) {
  if (location.hash !== from) return refresh(false);  // the user moved on: their page stays
  if (location.hash !== hash) history.replaceState(null, '', hash);
  await refresh(true);
}

// The job's new turn drawn as soon as its rollouts are done, unless the user went to another page.
function liveTurn(from) {
  return {
    turn: async d => { if (location.hash === from) await sessionView(d.session, null, d.turn); },
    prior: p => {
      const t = document.getElementById('prior-table');
      if (t) t.append(priorRow(p));
    },
  };
}

async function acceptAction(s, force, said) {
  said.textContent = ''; said.className = '';
  const gate = el('table', { id: 'gate' });
  said.replaceChildren(el('span', {}, 'running every earlier task of ' + s.skill + ' and of its callers…'), gate);
  const r = await runJob('/api/teach/accept', { session: s.id, force }, { prior: p => gate.append(priorRow(p)) });
  if (r.accepted) {
    notice = { hash: location.hash, node: el('div', { class: 'notice', id: 'accept-notice' },
      el('span', { class: 'pass', id: 'accepted' }, 'accepted: ' + r.subject + ' (' + short(r.commit) + ')' +
        (r.forced ? ', forced past ' + r.failing.length + ' failing task(s)' : '') + (r.merged ? ', merged with the branch’s change' : '')),
      ' ', el('a', { href: '#/history', id: 'to-history' }, 'see it in History'), gate) };
    await refresh(true);
  } else {
    said.replaceChildren(el('div', { class: 'error', id: 'refused' }, 'accept refused: ' + r.failing.length + ' earlier task' +
      (r.failing.length === 1 ? ' fails' : 's fail') + ' with this version'),
      el('table', { id: 'failing' }, r.failing.map(priorRow)),
      el('p', { class: 'muted' }, 'correct the skill, or tick “even if earlier tasks fail” to accept anyway (recorded)'));
  }
}

// ---- Tests ------------------------------------------------------------------------------------

async function testsView() {
  const draw = drawer();
  markNav('tests');
  const lib = await api('/api/library');
  const scope = el('select', { id: 'test-scope' }, el('option', { value: '' }, 'every task'),
    lib.skills.map(s => el('option', { value: s.name }, s.name + ' and its callers')));
  const trials = el('input', { type: 'number', id: 'test-trials', min: 1, max: 100, value: 1, style: 'width:5em' });
  const jmm = el('input', { type: 'number', id: 'test-jitter-mm', min: 0, max: 100, step: 'any', value: 0, style: 'width:5em' });
  const jdeg = el('input', { type: 'number', id: 'test-jitter-deg', min: 0, max: 180, step: 'any', value: 0, style: 'width:5em' });
  const noCache = el('input', { type: 'checkbox', id: 'test-no-cache' });
  const record = el('input', { type: 'checkbox', id: 'test-record' });
  const bar = el('progress', { id: 'test-progress', max: 1, value: 0 });
  const rows = el('table', { id: 'test-results' });
  const said = el('p', { id: 'test-summary' });
  const head = () => el('tr', {}, ['result', 'task', 'skill', 'trials', 'why', 'pictures'].map(h => el('th', {}, h)));
  const row = t => {
    const bad = t.result !== 'PASS' && t.result !== 'SKIP';
    const diag = [];
    for (const tr of t.trial_results || []) {
      if (tr.result === 'PASS') continue;
      const o = tr.oracle || {};
      for (const c of o.checks || []) if (!c.ok) diag.push('check ' + c.expr + ': ' + c.text);
      for (const ob of o.objects || []) if (!ob.ok) diag.push(ob.text);
      for (const c of o.collateral || []) diag.push(c);
      if (tr.error) diag.push((tr.error.type || tr.error.kind) + ': ' + tr.error.message + (tr.error.file ? ' (' + tr.error.file + ' line ' + tr.error.line + ')' : ''));
      if (t.trials > 1) diag.push('trial seed ' + tr.seed + ': ' + tr.result);
    }
    return el('tr', { 'data-task': t.task, class: bad ? 'failing' : '' },
      el('td', {}, resultCell(t), t.cached ? el('span', { class: 'muted' }, ' cached') : null,
        t.known_bad ? el('div', { class: 'muted' }, 'known-bad: ' + t.known_bad) : null),
      el('td', {}, t.instruction, el('div', { class: 'muted' }, t.task)), el('td', {}, t.skill),
      el('td', {}, t.passed + '/' + t.trials),
      el('td', {}, t.reason ? el('div', {}, t.reason) : null, diag.length ? el('ul', { class: 'diag' }, [...new Set(diag)].map(d => el('li', {}, d))) : null),
      el('td', {}, bad && t.pictures ? el('div', { class: 'pics' },
        el('figure', {}, el('img', { src: '/api/test-picture?task=' + t.task + '&file=expected.png', width: 200, alt: 'expected' }), el('figcaption', {}, 'expected')),
        el('figure', {}, el('img', { src: '/api/test-picture?task=' + t.task + '&file=actual.png', width: 200, alt: 'actual' }), el('figcaption', {}, 'actual'))) : null));
  };
  const run = el('button', { class: 'action', id: 'test-run' }, 'Run the tests');
  run.addEventListener('click', async () => {
    said.textContent = ''; said.className = '';
    rows.replaceChildren(head());
    bar.value = 0;
    try {
      const r = await runJob('/api/test', { skill: scope.value, trials: Number(trials.value) || 1, jitter_mm: Number(jmm.value) || 0,
        jitter_deg: Number(jdeg.value) || 0, no_cache: noCache.checked, record: record.checked }, {
        progress: d => { if (d.total) { bar.max = d.total; bar.value = d.done; } },
        task: t => rows.append(row(t)),
      });
      // The final results carry the failing tasks' pictures, drawn after the rollouts.
      rows.replaceChildren(head(), ...r.results.map(row));
      const s = r.summary;
      said.textContent = s.passed + ' passed, ' + s.failed + ' failed, ' + s.flaky + ' flaky, ' + s.errors + ' errors, ' + s.skipped +
        ' skipped' + (s.known_bad ? ', ' + s.known_bad + ' known-bad' : '') + ' · ' + s.cached + ' cached, ' + s.rollouts + ' rollouts at ' +
        short(r.commit) + (r.recorded ? ' · recorded as a test note' : '');
      said.className = s.failed + s.flaky + s.errors ? 'fail' : 'pass';
    } catch (e) { said.textContent = e.message; said.className = 'error'; }
  });
  draw(el('h1', {}, 'Tests'),
    el('div', { class: 'controls' }, el('label', {}, 'scope ', scope), el('label', {}, 'trials ', trials),
      el('label', {}, 'jitter ', jmm, ' mm ', jdeg, ' °'), el('label', {}, noCache, ' no cache'), el('label', {}, record, ' record the results'), run),
    bar, said, rows);
}

// ---- History ----------------------------------------------------------------------------------

async function historyView() {
  const draw = drawer();
  markNav('history');
  const [h, br] = await Promise.all([api('/api/history'), api('/api/branches')]);
  const undo = el('button', { class: 'action', id: 'undo', disabled: !h.undo }, h.undo ? 'Undo “' + h.undo.description + '”' : 'Nothing to undo');
  const msg = el('span', { id: 'undo-result' });
  undo.addEventListener('click', async () => {
    try {
      const r = await post('/api/undo', { op: h.undo.id });
      msg.textContent = 'undid ' + r.undone.description;
      refresh(true);
    } catch (e) { msg.textContent = e.message; msg.className = 'error'; }
  });
  draw(el('h1', {}, 'History of ' + (h.branch || 'HEAD')),
    el('table', { id: 'commits' },
      el('tr', {}, ['', 'commit', 'event', 'subject', 'skills', 'trailers', 'when'].map(x => el('th', {}, x))),
      h.commits.map(c => el('tr', { 'data-commit': c.commit },
        el('td', { class: 'graph' }, el('pre', {}, [...c.graph_before, c.graph.replace(/\s+$/, ''), ...c.graph_after].join('\n'))),
        el('td', {}, short(c.commit), c.parents.length > 1 ? el('span', { class: 'badge' }, 'merge') : null),
        el('td', {}, el('span', { class: 'badge' }, c.event || 'git')), el('td', {}, c.subject),
        el('td', {}, c.skills.join(', ')), el('td', { class: 'muted' }, el('pre', {}, c.trailers)), el('td', { class: 'muted' }, when(c.time))))),
    el('h2', {}, 'Branches'), el('table', { id: 'branches' }, br.branches.map(b => el('tr', {},
      el('td', {}, b.name, b.current ? el('span', { class: 'badge' }, 'current') : null), el('td', {}, short(b.commit)), el('td', {}, b.subject),
      el('td', {}, b.current ? null : el('button', { class: 'action', 'data-branch': b.name, onclick: async ev => {
        try { await post('/api/switch', { branch: b.name }); await refresh(true); }
        catch (e) { ev.target.replaceWith(el('span', { class: 'error' }, e.message)); }
      } }, 'Switch to it'))))),
    el('h2', {}, 'Operations'), el('div', { class: 'controls' }, undo, msg),
    el('table', { id: 'ops' }, h.ops.map(o => el('tr', {}, el('td', {}, o.kind), el('td', {}, o.description), el('td', { class: 'muted' }, when(o.time))))));
}

// ---- routing and refreshing -------------------------------------------------------------------

async function route() {
  const parts = location.hash.replace(/^#\/?/, '').split('/').map(decodeURIComponent);
  try {
    if (parts[0] === 'skill' && parts[1]) {
      const [name, version] = parts[1].split('@');
      await skillView(name, version);
    } else if (parts[0] === 'session' && parts[1]) await sessionView(parts[1], parts[2]);
    else if (parts[0] === 'sessions') await sessionsView();
    else if (parts[0] === 'history') await historyView();
    else if (parts[0] === 'tests') await testsView();
    else await libraryView();
    document.body.dataset.view = parts[0] || 'library';
    document.body.dataset.drawnMs = Math.round(performance.now());  // when the view stood, with its data (bench/web)
  } catch (e) { problem(e); }
}

// The page follows the repository: when the CLI (or another page) moves it, the view is drawn again.
// One refresh at a time, in the order asked (a poll and a job's end must not draw over each other).
let refreshing = Promise.resolve();
function refresh(force) {
  refreshing = refreshing.then(() => refreshNow(force));
  return refreshing;
}
async function refreshNow(force) {
  try {
    const s = await api('/api/state');
    document.getElementById('where').textContent = s.workdir + ' · ' + (s.branch || 'detached') + ' ' + short(s.head);
    if (!busy && (force || (lastState && s.state !== lastState))) await route();
    lastState = s.state;
    document.getElementById('status').textContent = '';
  } catch (e) { document.getElementById('status').textContent = 'the workbench server is not answering: ' + e.message; }
}

window.addEventListener('hashchange', route);
route().then(() => refresh(false));
setInterval(() => refresh(false), 2000);
