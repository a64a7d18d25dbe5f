//! The sandbox in a web page (wasm32 only): the same [`Session`], renderer and panel as
//! `omnibot drive`, drawn into a canvas of the page, on the browser's event loop (frames come
//! from `requestAnimationFrame`, time from `performance.now()`), on one thread. The GPU (WebGL2)
//! is found by a future the browser runs, and the window's pictures are made when it resolves.
//!
//! The page reaches the session only through [`WebHandle`]: its state as JSON (for tests and the
//! page's own readouts), shipped scenes by name, scene files pasted or dropped, and the mapping
//! between floor points and the canvas's pixels. Files are never written from here: what would
//! write one (screenshots, videos, recordings) says so in the panel.

use super::draw::GpuParts;
use super::*;
use std::cell::RefCell;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use winit::platform::web::{EventLoopExtWebSys, WindowAttributesExtWebSys};

/// The running sandbox, as the page holds it.
#[derive(Clone)]
pub struct WebHandle {
    app: Rc<RefCell<App>>,
}

/// Why a scene could not be loaded into the page's sandbox.
#[derive(Debug, thiserror::Error)]
pub enum WebError {
    /// No shipped scene has that name.
    #[error("no shipped scene is called `{0}` (the shipped scenes: {1})")]
    UnknownScene(String, String),
    /// The sandbox could not start or go on.
    #[error(transparent)]
    App(#[from] AppError),
    /// The session is busy (a call from inside its own event handling).
    #[error("the sandbox is busy; try again")]
    Busy,
}

impl From<SceneError> for WebError {
    fn from(e: SceneError) -> Self {
        Self::App(e.into())
    }
}

/// The names of the shipped scenes, as the panel lists them.
pub fn shipped_scenes() -> Vec<String> {
    SCENES.iter().map(|(n, _)| n.to_string()).collect()
}

/// Starts the sandbox in the canvas `canvas`, on `scene` (a shipped scene's name; `None`: the
/// playground), and returns the page's handle on it. The first frame comes once the browser
/// has given a WebGL2 device.
pub fn start(
    canvas: web_sys::HtmlCanvasElement,
    scene: Option<&str>,
) -> Result<WebHandle, WebError> {
    // A panic (a bug) says what and where in the page, not only "unreachable" in the console.
    std::panic::set_hook(Box::new(|info| {
        show_text(&format!("omnibot panicked: {info}"))
    }));
    let scene = match scene {
        Some(name) => Some(Scene::parse(shipped(name)?, name)?),
        None => None,
    };
    let event_loop = EventLoop::new().map_err(|e| AppError::Web(e.to_string()))?;
    // Frames are asked for one by one (`requestAnimationFrame`); polling would spin the page.
    event_loop.set_control_flow(ControlFlow::Wait);
    let size = (canvas.width().max(1), canvas.height().max(1));
    let session = Session::new(DriveOptions {
        scene,
        scene_path: None,
        plant: PlantChoice::Scene,
        adapter: AdapterChoice::Auto,
        size,
        top: false,
        state_file: None,
        screenshot_dir: PathBuf::new(),
        quit_after_s: None,
        record: None,
        telemetry: None,
        playback: None,
    })?;
    let app = Rc::new(RefCell::new(App {
        session,
        gfx: None,
        display: event_loop.owned_display_handle(),
    }));
    let handle = WebHandle { app: app.clone() };
    event_loop.spawn_app(WebApp {
        app,
        canvas: Some(canvas),
    });
    Ok(handle)
}

fn shipped(name: &str) -> Result<&'static str, WebError> {
    SCENES
        .iter()
        .find(|(n, _)| *n == name || n.strip_suffix(".ron") == Some(name))
        .map(|(_, text)| *text)
        .ok_or_else(|| WebError::UnknownScene(name.to_string(), shipped_scenes().join(", ")))
}

impl WebHandle {
    fn with<T>(&self, f: impl FnOnce(&mut App) -> Result<T, WebError>) -> Result<T, WebError> {
        let mut app = self.app.try_borrow_mut().map_err(|_| WebError::Busy)?;
        f(&mut app)
    }

    /// The sandbox's state as the state file of `omnibot drive` has it, with the page's own:
    /// `fps` (frames per second over the last seconds), `ready` (the GPU is drawing),
    /// `canvas_px`, `scene_px`, `adapter`, `msaa`, `threads` and `error` (why the sandbox stopped,
    /// if it did).
    pub fn state_json(&self) -> Result<String, WebError> {
        self.with(|app| {
            let mut state = app.session.state_json();
            state["fps"] = serde_json::json!(app.session.recent_fps());
            state["ready"] = serde_json::json!(app.gfx.is_some());
            state["canvas_px"] =
                serde_json::json!(app.gfx.as_ref().map(|g| [g.config.width, g.config.height]));
            state["scene_px"] = serde_json::json!(app.gfx.as_ref().map(|g| {
                app.session
                    .scene_width(g.config.width, g.window.scale_factor())
            }));
            state["adapter"] =
                serde_json::json!(app.gfx.as_ref().map(|g| g.renderer.adapter().to_string()));
            state["msaa"] = serde_json::json!(app.gfx.as_ref().map(|g| g.renderer.sample_count()));
            // One thread where the browser gives one: rayon runs everything on the caller.
            state["threads"] = serde_json::json!(rayon::current_num_threads());
            state["error"] = serde_json::json!(app.session.error.as_ref().map(|e| e.to_string()));
            Ok(state.to_string())
        })
    }

    /// Loads the shipped scene `name` (`paper-ellipse.ron` or `paper-ellipse`), framed anew.
    pub fn load_scene(&self, name: &str) -> Result<(), WebError> {
        let scene = Scene::parse(shipped(name)?, name)?;
        self.load(scene)
    }

    /// Loads a scene file's text (pasted or dropped on the page; `name` is its file name, for
    /// errors: `name:line:column: reason`). A scene that does not parse leaves the running one.
    pub fn load_scene_text(&self, name: &str, text: &str) -> Result<(), WebError> {
        let scene = Scene::parse(text, name)?;
        self.load(scene)
    }

    fn load(&self, scene: Scene) -> Result<(), WebError> {
        self.with(|app| {
            let s = &mut app.session;
            s.load(scene)?;
            if let Some(g) = &app.gfx {
                let aspect = s.scene_width(g.config.width, g.window.scale_factor()) as f32
                    / g.config.height.max(1) as f32;
                s.camera = OrbitCamera::framing(&s.sim.view(), aspect, s.camera.top);
            }
            Ok(())
        })
    }

    /// The canvas pixel (CSS px from its top left) where the floor point (x, y) m is drawn;
    /// `None` before the first frame or when the point is behind the camera or under the panel.
    pub fn screen_of(&self, x_m: f64, y_m: f64) -> Option<[f64; 2]> {
        let app = self.app.try_borrow().ok()?;
        let g = app.gfx.as_ref()?;
        let scale = g.window.scale_factor();
        let sw = app.session.scene_width(g.config.width, scale);
        let [px, py] = app
            .session
            .camera
            .screen_of([x_m, y_m], sw, g.config.height)?;
        Some([px / scale, py / scale])
    }

    /// The floor point (m) under the canvas pixel (x, y) (CSS px), as a click there picks it.
    pub fn floor_at(&self, x_css: f64, y_css: f64) -> Option<[f64; 2]> {
        let app = self.app.try_borrow().ok()?;
        let scale = app.gfx.as_ref()?.window.scale_factor();
        app.ground_point(x_css * scale, y_css * scale)
    }
}

/// The event loop's handler on the web: the native [`App`] behind a shared cell, so that the
/// page's calls reach it between events.
struct WebApp {
    app: Rc<RefCell<App>>,
    /// The page's canvas, until the window is made on it.
    canvas: Option<web_sys::HtmlCanvasElement>,
}

impl ApplicationHandler for WebApp {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        let Some(canvas) = self.canvas.take() else {
            return;
        };
        let Ok(app) = self.app.try_borrow() else {
            return;
        };
        let attrs = Window::default_attributes()
            .with_title("omnibot")
            .with_canvas(Some(canvas))
            // The page keeps its own keys (reload, paste) only where the sandbox has none.
            .with_prevent_default(true)
            .with_focusable(true);
        let window = match app.create_window(el, attrs) {
            Ok(w) => w,
            Err(e) => {
                drop(app);
                self.fail(AppError::Web(e.to_string()), el);
                return;
            }
        };
        drop(app);
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::GL,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let surface = match instance.create_surface(window.clone()) {
            Ok(s) => s,
            Err(e) => {
                self.fail(AppError::Web(format!("no WebGL2 canvas: {e}")), el);
                return;
            }
        };
        let app = self.app.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let found = find_gpu(window.clone(), instance, surface).await;
            let Ok(mut a) = app.try_borrow_mut() else {
                return;
            };
            if let Err(e) = found.and_then(|parts| a.finish_gfx(parts)) {
                show_error(&e);
                a.session.error = Some(e);
                return;
            }
            window.request_redraw();
        });
    }

    fn window_event(&mut self, el: &ActiveEventLoop, id: WindowId, event: WindowEvent) {
        let Ok(mut app) = self.app.try_borrow_mut() else {
            return;
        };
        if app.session.error.is_some() {
            return;
        }
        if matches!(event, WindowEvent::RedrawRequested) {
            app.session.refuse_files();
        }
        app.window_event(el, id, event);
        if let Some(e) = &app.session.error {
            show_error(e);
        }
    }

    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        if let Ok(mut app) = self.app.try_borrow_mut()
            && app.session.error.is_none()
        {
            app.about_to_wait(el);
        }
    }
}

impl WebApp {
    fn fail(&self, e: AppError, el: &ActiveEventLoop) {
        show_error(&e);
        if let Ok(mut app) = self.app.try_borrow_mut() {
            app.session.error = Some(e);
        }
        el.exit();
    }
}

/// The adapter and device for the canvas: the browser's WebGL2, found asynchronously.
async fn find_gpu(
    window: Arc<Window>,
    instance: wgpu::Instance,
    surface: wgpu::Surface<'static>,
) -> Result<GpuParts, AppError> {
    let adapter = instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            ..Default::default()
        })
        .await
        .map_err(|e| {
            AppError::Web(format!(
                "this browser gives no WebGL2 adapter for the canvas ({e})"
            ))
        })?;
    let (device, queue) = crate::render::request_device(&adapter).await?;
    Ok(GpuParts {
        window,
        instance,
        surface,
        adapter,
        device,
        queue,
    })
}

/// Shows why the sandbox stopped in the page's `#omnibot-error` element (if it has one) and in
/// the browser's console, and marks the page failed (`<body data-omnibot="failed">`).
fn show_error(e: &AppError) {
    show_text(&format!("omnibot stopped: {e}"));
}

fn show_text(text: &str) {
    web_sys::console::error_1(&text.into());
    let document = web_sys::window().and_then(|w| w.document());
    if let Some(body) = document.as_ref().and_then(|d| d.body()) {
        let _ = body.set_attribute("data-omnibot", "failed");
    }
    if let Some(el) = document.and_then(|d| d.get_element_by_id("omnibot-error")) {
        el.set_text_content(Some(text));
        if let Ok(el) = el.dyn_into::<web_sys::HtmlElement>() {
            el.set_hidden(false);
        }
    }
}
