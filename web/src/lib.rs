//! omnibot's sandbox in a web page: the wasm32 module that `web/index.html` loads. The page
//! calls [`start`] with its canvas and gets an [`Omnibot`], which `web/omnibot.js` exposes as
//! `window.omnibot` (the page's state for tests, shipped scenes, scene files pasted or dropped).
//!
//! Only the JavaScript interface lives here; the sandbox is the library's `app` module, the same
//! session, renderer and panel as `omnibot drive`. Built by `web/build.sh` (cargo +
//! wasm-bindgen); on other targets this crate is empty.
#![cfg(target_arch = "wasm32")]

use wasm_bindgen::prelude::*;

/// The sandbox running in the page.
#[wasm_bindgen]
pub struct Omnibot {
    handle: omnibot::app::web::WebHandle,
}

/// Starts the sandbox in the canvas whose id is `canvas_id`, on the shipped scene `scene`
/// (`None`: the playground). Fails with the reason (no such canvas, an unknown scene, no WebGL2).
#[wasm_bindgen]
pub fn start(canvas_id: &str, scene: Option<String>) -> Result<Omnibot, JsError> {
    let canvas = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id(canvas_id))
        .ok_or_else(|| JsError::new(&format!("the page has no element #{canvas_id}")))?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .map_err(|_| JsError::new(&format!("#{canvas_id} is not a canvas")))?;
    let handle = omnibot::app::web::start(canvas, scene.as_deref()).map_err(js)?;
    Ok(Omnibot { handle })
}

/// The shipped scenes' file names.
#[wasm_bindgen]
pub fn scenes() -> Vec<String> {
    omnibot::app::web::shipped_scenes()
}

fn js(e: impl std::fmt::Display) -> JsError {
    JsError::new(&e.to_string())
}

#[wasm_bindgen]
impl Omnibot {
    /// The sandbox's state as JSON text (what `omnibot drive --state-file` writes, with `fps`,
    /// `ready`, `canvas_px`, `scene_px` and `error`).
    pub fn state(&self) -> Result<String, JsError> {
        self.handle.state_json().map_err(js)
    }

    /// Loads a shipped scene by its file name.
    #[wasm_bindgen(js_name = loadScene)]
    pub fn load_scene(&self, name: &str) -> Result<(), JsError> {
        self.handle.load_scene(name).map_err(js)
    }

    /// Loads a scene file's text; `name` names it in errors (`name:line:column: reason`).
    #[wasm_bindgen(js_name = loadSceneText)]
    pub fn load_scene_text(&self, name: &str, text: &str) -> Result<(), JsError> {
        self.handle.load_scene_text(name, text).map_err(js)
    }

    /// Where on the canvas (CSS px from its top left) the floor point (x, y) m is drawn, as
    /// `[x, y]`; `undefined` when it is not in view.
    #[wasm_bindgen(js_name = screenOf)]
    pub fn screen_of(&self, x_m: f64, y_m: f64) -> Option<Vec<f64>> {
        self.handle.screen_of(x_m, y_m).map(Vec::from)
    }

    /// The floor point (m) under the canvas pixel (x, y) (CSS px), as `[x, y]`.
    #[wasm_bindgen(js_name = floorAt)]
    pub fn floor_at(&self, x_css: f64, y_css: f64) -> Option<Vec<f64>> {
        self.handle.floor_at(x_css, y_css).map(Vec::from)
    }
}
