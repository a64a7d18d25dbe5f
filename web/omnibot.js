// The page's side of the sandbox: starts the wasm module on the canvas, fills the scene list,
// loads scene files dropped, opened or pasted, and exposes `window.omnibot` (state for tests,
// scenes, floor points ↔ canvas pixels). Everything else happens in Rust (omnibot::app::web).
import init, { start, scenes } from './omnibot_web.js';

const $ = (id) => document.getElementById(id);

function showSceneError(message) {
  // Shown until the next scene loads, or a click on it.
  const box = $('scene-error');
  box.textContent = message;
  box.hidden = !message;
}

async function main() {
  await init();
  const params = new URLSearchParams(location.search);
  const canvas = $('omnibot-canvas');
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.max(1, Math.round(canvas.clientWidth * dpr));
  canvas.height = Math.max(1, Math.round(canvas.clientHeight * dpr));
  const wanted = params.get('scene');
  const bot = start('omnibot-canvas', wanted);
  $('loading').hidden = true;

  const load = (fn) => {
    try {
      fn();
      showSceneError('');
      return null;
    } catch (e) {
      const message = e && e.message ? e.message : String(e);
      showSceneError(message);
      return message;
    }
  };
  const api = {
    state: () => JSON.parse(bot.state()),
    scenes: () => scenes(),
    // Loading returns null, or why the scene was refused (file:line:column: reason).
    loadScene: (name) => load(() => bot.loadScene(name)),
    loadSceneText: (text, name = 'pasted.ron') => load(() => bot.loadSceneText(name, text)),
    screenOf: (x, y) => bot.screenOf(x, y) ?? null,
    floorAt: (x, y) => bot.floorAt(x, y) ?? null,
  };
  window.omnibot = api;

  $('scene-error').addEventListener('click', () => showSceneError(''));
  const select = $('scene');
  const first = document.createElement('option');
  first.value = '';
  first.textContent = 'playground (default)';
  select.append(first);
  for (const name of scenes()) {
    const o = document.createElement('option');
    o.value = name;
    o.textContent = name;
    select.append(o);
  }
  if (wanted) select.value = scenes().find((n) => n === wanted || n === `${wanted}.ron`) ?? '';
  select.addEventListener('change', () => {
    if (select.value) api.loadScene(select.value);
    else api.loadScene('playground.ron');
    canvas.focus();
  });

  const loadFile = async (file) => {
    api.loadSceneText(await file.text(), file.name);
    canvas.focus();
  };
  $('open').addEventListener('click', () => $('file').click());
  $('file').addEventListener('change', (e) => {
    if (e.target.files[0]) loadFile(e.target.files[0]);
    e.target.value = '';
  });
  document.addEventListener('dragover', (e) => e.preventDefault());
  document.addEventListener('drop', (e) => {
    e.preventDefault();
    const file = e.dataTransfer && e.dataTransfer.files[0];
    if (file) loadFile(file);
  });
  const dialog = $('paste-dialog');
  $('paste').addEventListener('click', () => dialog.showModal());
  dialog.addEventListener('close', () => {
    if (dialog.returnValue === 'load') api.loadSceneText($('paste-text').value, 'pasted.ron');
    canvas.focus();
  });
  // Ctrl+V outside the canvas and the dialog (the canvas keeps its keys) loads the text too.
  document.addEventListener('paste', (e) => {
    if (dialog.open) return;
    const text = e.clipboardData && e.clipboardData.getData('text');
    if (text && text.trim()) {
      e.preventDefault();
      api.loadSceneText(text, 'pasted.ron');
    }
  });

  setInterval(() => {
    const s = api.state();
    $('fps').textContent = s.fps ? `${s.fps.toFixed(0)} fps · t = ${s.t_s.toFixed(1)} s` : '';
  }, 1000);
  canvas.focus();
  document.body.dataset.omnibot = 'started';
}

main().catch((e) => {
  const box = $('omnibot-error');
  box.textContent = `omnibot could not start: ${e && e.message ? e.message : e}`;
  box.hidden = false;
  $('loading').hidden = true;
  document.body.dataset.omnibot = 'failed';
});
