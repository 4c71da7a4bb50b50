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
function show(...nodes) { main.replaceChildren(...nodes); }
function problem(e) { show(el('p', { class: 'error', id: 'problem' }, String(e.message || e))); }
function markNav(name) {
  for (const n of ['library', 'sessions', 'history'])
    document.getElementById('nav-' + n).classList.toggle('on', n === name);
}

// ---- Library ----------------------------------------------------------------------------------

async function libraryView() {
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
  show(el('h1', {}, 'Library on ' + (lib.branch || 'a detached HEAD')),
    el('p', { class: 'muted' }, short(lib.head) + ' ' + (lib.head_subject || '')),
    box, results,
    el('table', { id: 'skills' },
      el('tr', {}, ['skill', 'status', 'versions', 'callers', 'tasks (last test)', 'description'].map(h => el('th', {}, h))),
      rows.length ? rows : el('tr', {}, el('td', { colspan: 6, class: 'muted' }, 'No skills yet: teach one from the Teaching page.'))));
}

// ---- Skill ------------------------------------------------------------------------------------

async function skillView(name, version) {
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
  if (s.log.length > 1) from.selectedIndex = 1;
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
  const tasks = s.tasks.map(t => el('tr', {},
    el('td', {}, el('img', { src: '/api/task-picture?id=' + encodeURIComponent(t.id), width: 160, height: 120, alt: 'scene of ' + t.id })),
    el('td', {}, t.instruction, t.known_bad ? el('div', { class: 'fail' }, 'KNOWN-BAD: ' + t.known_bad) : null,
      t.checks.length ? el('div', { class: 'muted' }, t.checks.join(' · ')) : null),
    el('td', {}, resultCell(t.last))));
  show(el('h1', {}, s.name + ' ', el('span', { class: 'badge' }, s.status), ' v' + s.version + ' of ' + s.version_count),
    el('p', { class: 'muted' }, s.description),
    el('p', {}, 'calls: ' + (s.calls.join(', ') || 'none') + ' · called by: ' + (s.callers.join(', ') || 'none')),
    el('h2', {}, 'Source at ' + short(s.commit)), code(s.source),
    el('h2', {}, 'Versions'), el('table', { id: 'versions' }, versions),
    el('h2', {}, 'Compare'), el('div', { class: 'controls' }, from, ' → ', to), diffOut,
    el('h2', {}, 'Tasks'), el('table', { id: 'tasks' }, tasks.length ? tasks : el('tr', {}, el('td', { class: 'muted' }, 'No accepted task yet.'))));
  if (s.log.length > 1) runDiff();
}

// ---- Teaching sessions ------------------------------------------------------------------------

async function sessionsView() {
  markNav('sessions');
  const r = await api('/api/sessions');
  show(el('h1', {}, 'Teaching sessions'),
    el('table', { id: 'sessions' },
      el('tr', {}, ['session', 'skill', 'task', 'status', 'turns'].map(h => el('th', {}, h))),
      r.sessions.map(s => el('tr', {},
        el('td', {}, el('a', { href: '#/session/' + s.id }, s.id), s.current ? el('span', { class: 'badge' }, 'current') : null),
        el('td', {}, s.skill), el('td', {}, s.instruction), el('td', {}, s.status), el('td', {}, String(s.turns))))));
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

function webglWorks() {
  try { const c = document.createElement('canvas'); return !!(window.THREE && (c.getContext('webgl') || c.getContext('experimental-webgl'))); }
  catch (e) { return false; }
}

async function viewer(sessionId, turn, candidate) {
  const box = el('div', { class: 'viewer', id: 'viewer' });
  const gif = '/api/turn-file?id=' + sessionId + '&turn=' + turn + '&candidate=' + candidate + '&file=';
  const wrap = el('div', {}, box);
  let data = null;
  try { data = await api(gif + 'playback.json'); } catch (e) { data = null; }
  if (!data || !data.frames.length || !webglWorks()) {
    box.replaceWith(el('img', { src: gif + 'rollout.gif', alt: 'the rollout', id: 'rollout-gif' }));
    return wrap;
  }
  // Laid out first so the renderer knows its size.
  setTimeout(() => {
    let pb;
    try { pb = new Playback(box, data); } catch (e) {
      box.replaceWith(el('img', { src: gif + 'rollout.gif', alt: 'the rollout', id: 'rollout-gif' }));
      return;
    }
    const scrub = el('input', { type: 'range', min: 0, max: data.frames.length - 1, value: 0, id: 'scrub' });
    const label = el('span', { id: 'time' }, '0.0 s');
    const button = el('button', { class: 'action', id: 'play' }, 'Play');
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

async function sessionView(id, turnNumber) {
  markNav('sessions');
  const s = await api('/api/session?id=' + encodeURIComponent(id));
  const turn = s.turns.find(t => t.number === Number(turnNumber)) || s.turns[s.turns.length - 1];
  const timeline = el('div', { class: 'turns', id: 'timeline' }, s.turns.map(t =>
    el('button', { class: t === turn ? 'on' : '', 'data-turn': t.number, title: t.text || '',
      onclick: () => { location.hash = '#/session/' + s.id + '/' + t.number; } },
      t.number + ' ' + t.event)));
  const parts = [el('h1', {}, s.skill + ': ', el('span', { class: 'muted' }, s.instruction)),
    el('p', {}, 'session ' + s.id + ' · ' + s.status + ' · on ' + s.branch), timeline];
  if (turn) {
    const c = turn.candidates[turn.chosen];
    const r = c.rollout;
    parts.push(el('div', { class: 'cols' },
      el('div', {}, await viewer(s.id, turn.number, turn.chosen)),
      el('div', { id: 'account' },
        el('h2', {}, 'Turn ' + turn.number + ': ' + turn.event + (turn.text ? ' — “' + turn.text + '”' : '')),
        r.ok ? el('p', { class: 'pass' }, 'ran to the end') : el('p', { class: 'error' }, r.error),
        el('h2', {}, 'What happened'), el('ul', {}, r.account.map(a => el('li', {}, a))),
        r.messages.length ? el('div', {}, el('h2', {}, 'Messages'), el('ul', {}, r.messages.map(m => el('li', {}, m)))) : null,
        r.warnings.length ? el('div', {}, el('h2', {}, 'Warnings'), el('ul', {}, r.warnings.map(m => el('li', {}, m)))) : null,
        turn.prior.length ? el('div', { id: 'prior' }, el('h2', {}, 'Earlier tasks'),
          el('table', {}, turn.prior.map(p => el('tr', {}, el('td', {}, resultCell(p)), el('td', {}, p.instruction), el('td', { class: 'muted' }, p.reason))))) : null)));
    parts.push(el('h2', {}, turn.continues ? 'Change from turn ' + turn.continues : 'Skill source'),
      turn.continues ? el('div', { id: 'turn-diff' }, diffView(turn.diff)) : code(c.skill_source),
      el('h2', {}, 'Task code'), code(c.task_code));
  }
  show(...parts);
}

// ---- History ----------------------------------------------------------------------------------

async function historyView() {
  markNav('history');
  const h = await api('/api/history');
  const undo = el('button', { class: 'action', id: 'undo', disabled: !h.undo }, h.undo ? 'Undo “' + h.undo.description + '”' : 'Nothing to undo');
  const msg = el('span', { id: 'undo-result' });
  undo.addEventListener('click', async () => {
    try {
      const r = await post('/api/undo', { op: h.undo.id });
      msg.textContent = 'undid ' + r.undone.description;
      refresh(true);
    } catch (e) { msg.textContent = e.message; msg.className = 'error'; }
  });
  show(el('h1', {}, 'History of ' + (h.branch || 'HEAD')),
    el('table', { id: 'commits' },
      el('tr', {}, ['commit', 'event', 'subject', 'skills', 'trailers', 'when'].map(x => el('th', {}, x))),
      h.commits.map(c => el('tr', {},
        el('td', {}, short(c.commit), c.parents.length > 1 ? el('span', { class: 'badge' }, 'merge') : null),
        el('td', {}, el('span', { class: 'badge' }, c.event || 'git')), el('td', {}, c.subject),
        el('td', {}, c.skills.join(', ')), el('td', { class: 'muted' }, el('pre', {}, c.trailers)), el('td', { class: 'muted' }, when(c.time))))),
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
    else await libraryView();
    document.body.dataset.view = parts[0] || 'library';
  } catch (e) { problem(e); }
}

// The page follows the repository: when the CLI (or another page) moves it, the view is drawn again.
async function refresh(force) {
  try {
    const s = await api('/api/state');
    document.getElementById('where').textContent = s.workdir + ' · ' + (s.branch || 'detached') + ' ' + short(s.head);
    if (force || (lastState && s.state !== lastState)) await route();
    lastState = s.state;
    document.getElementById('status').textContent = '';
  } catch (e) { document.getElementById('status').textContent = 'the workbench server is not answering: ' + e.message; }
}

window.addEventListener('hashchange', route);
route().then(() => refresh(false));
setInterval(() => refresh(false), 2000);
