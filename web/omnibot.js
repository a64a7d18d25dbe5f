// The page's side of the sandbox: starts the wasm module on the canvas, fills the scene list,
// loads scene files dropped, opened or pasted, and exposes `window.omnibot` (state for tests,
// scenes, floor points ↔ canvas pixels). Everything else happens in Rust (omnibot::app::web).
const $ = (id) => document.getElementById(id);
const messageOf = (e) => (e && e.message ? e.message : String(e));

function showSceneError(message) {
  // Shown until the next scene loads, or a click on it.
  const box = $('scene-error');
  box.textContent = message;
  box.hidden = !message;
}

async function main() {
  // Imported here, not at the top: a module that is missing (a folder not built by
  // web/build.sh, a file:// page) is then an error the page shows, not a page stuck loading.
  let wasm;
  try {
    wasm = await import('./omnibot_web.js');
    await wasm.default();
  } catch (e) {
    const where = location.protocol === 'file:'
      ? 'open the page through a server (omnibot serve), not as a file'
      : 'is this folder the output of `bash web/build.sh`?';
    throw new Error(`the page's module (omnibot_web.js, omnibot_web_bg.wasm) did not load: ${messageOf(e)}; ${where}`);
  }
  const { start, scenes } = wasm;
  const params = new URLSearchParams(location.search);
  const canvas = $('omnibot-canvas');
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.max(1, Math.round(canvas.clientWidth * dpr));
  canvas.height = Math.max(1, Math.round(canvas.clientHeight * dpr));
  const wanted = params.get('scene') || null;
  let bot;
  try {
    bot = start('omnibot-canvas', wanted);
  } catch (e) {
    // A scene the address names that is not shipped: the playground, and why.
    if (!wanted) throw e;
    bot = start('omnibot-canvas', null);
    showSceneError(messageOf(e));
  }
  $('loading').hidden = true;

  const load = (fn) => {
    try {
      fn();
      showSceneError('');
      return null;
    } catch (e) {
      const message = messageOf(e);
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
  // The list shows the scene running, however it was loaded (the panel, keys 1–9, a file).
  const select = $('scene');
  const other = document.createElement('option');
  other.value = '';
  other.textContent = '(a scene of your own)';
  select.append(other);
  for (const name of scenes()) {
    const o = document.createElement('option');
    o.value = name;
    o.textContent = name;
    select.append(o);
  }
  const showRunning = (s) => {
    const name = scenes().find((n) => n === `${s.scene}.ron`) ?? '';
    if (select.value !== name && document.activeElement !== select) select.value = name;
  };
  showRunning(api.state());
  select.addEventListener('change', () => {
    if (select.value) api.loadScene(select.value);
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
    showRunning(s);
    $('fps').textContent = s.fps ? `${s.fps.toFixed(0)} fps · t = ${s.t_s.toFixed(1)} s` : '';
  }, 500);
  canvas.focus();
  // The sandbox may have failed already (no WebGL2), and said so.
  if (document.body.dataset.omnibot !== 'failed') document.body.dataset.omnibot = 'started';
}

main().catch((e) => {
  const box = $('omnibot-error');
  box.textContent = `omnibot could not start: ${messageOf(e)}`;
  box.hidden = false;
  $('loading').hidden = true;
  document.body.dataset.omnibot = 'failed';
});
