//! Keys and the mouse: the hotkeys, keyboard driving, clicks on the floor (goals, waypoints with
//! shift), and the camera's orbit, pan and zoom. Hotkeys are handled before the panel sees them.

use super::*;

impl Session {
    pub(super) fn key(&mut self, code: KeyCode, el: &ActiveEventLoop) -> Result<(), AppError> {
        match code {
            // A page is closed by the browser, not by a key.
            KeyCode::Escape if cfg!(not(target_arch = "wasm32")) => el.exit(),
            KeyCode::Space => {
                self.clock.paused = !self.clock.paused;
                self.note_pause(self.clock.paused);
                if !self.clock.paused {
                    self.timeline.live();
                }
            }
            KeyCode::KeyB => self.branch()?,
            KeyCode::F9 => self.toggle_recording()?,
            KeyCode::Period => self.single_step()?,
            KeyCode::Comma => {
                self.pause();
                self.timeline.back(1);
            }
            KeyCode::Equal | KeyCode::NumpadAdd => {
                self.clock.speed_index = (self.clock.speed_index + 1).min(SPEEDS.len() - 1)
            }
            KeyCode::Minus | KeyCode::NumpadSubtract => {
                self.clock.speed_index = self.clock.speed_index.saturating_sub(1)
            }
            KeyCode::KeyT => self.camera.toggle_top(),
            KeyCode::KeyN => self.select_next(),
            KeyCode::KeyC => self.following = !self.following,
            KeyCode::KeyF => self.robot_frame = !self.robot_frame,
            KeyCode::KeyH => self.panel.show_help = !self.panel.show_help,
            KeyCode::KeyG => self.panel.hidden = !self.panel.hidden,
            KeyCode::KeyI => self.toggle_ice(),
            KeyCode::KeyK => self.show_contacts = !self.show_contacts,
            // Shift+P takes the last payload off (or says there is none), never the robot's own
            // mass.
            KeyCode::KeyP if self.input.modifiers.shift_key() => {
                self.act(ActionSpec::RemovePayload)?
            }
            KeyCode::KeyP => self.act(ActionSpec::AddPayload {
                mass_kg: PAYLOAD_KG,
                inertia_kg_m2: PAYLOAD_INERTIA,
            })?,
            KeyCode::Tab => self.switch_controller()?,
            KeyCode::KeyO => {
                let back = crate::recording::SessionAction::RestoreReference {
                    robot: self.robot.clone(),
                };
                if self.act_on(back)?.is_none() {
                    return Ok(());
                }
                self.hand_driven = false;
                self.input.waypoints.clear();
                self.last_goal = None;
            }
            KeyCode::KeyR => {
                let scene = self.scene.clone();
                self.load(scene)?;
            }
            KeyCode::F12 if self.input.modifiers.shift_key() => self.window_shots += 1,
            KeyCode::F12 => self.screenshot_pending(),
            KeyCode::KeyV => self.video_toggles += 1,
            _ => {
                let digits = [
                    KeyCode::Digit1,
                    KeyCode::Digit2,
                    KeyCode::Digit3,
                    KeyCode::Digit4,
                    KeyCode::Digit5,
                    KeyCode::Digit6,
                    KeyCode::Digit7,
                    KeyCode::Digit8,
                    KeyCode::Digit9,
                ];
                if let Some(i) = digits.iter().position(|d| *d == code) {
                    self.load_shipped(i)?;
                }
            }
        }
        Ok(())
    }
}

/// The heading of a goal dragged from `a` to `b`: towards `b`, or the robot's own when the drag
/// is shorter than 2 cm.
pub(super) fn drag_heading(a: [f64; 2], b: [f64; 2], current: f64) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    if dx.hypot(dy) < 0.02 {
        current
    } else {
        dy.atan2(dx)
    }
}

impl App {
    pub(super) fn ground_point(&self, x: f64, y: f64) -> Option<[f64; 2]> {
        let g = self.gfx.as_ref()?;
        let sw = self
            .session
            .scene_width(g.config.width, g.window.scale_factor());
        if x >= f64::from(sw) {
            return None;
        }
        self.session.camera.pick_ground(x, y, sw, g.config.height)
    }

    pub(super) fn handle(
        &mut self,
        el: &ActiveEventLoop,
        event: WindowEvent,
    ) -> Result<(), AppError> {
        // The panel gets the event first; what it uses (a click on a slider) goes no further.
        // Keys are the sandbox's unless the panel is taking text (a number typed into a field):
        // egui never sees them, so Tab cannot move its focus and a focused widget cannot swallow
        // the hotkeys.
        let key_event = matches!(event, WindowEvent::KeyboardInput { .. });
        if let Some(g) = &mut self.gfx
            && (!key_event || g.panel.ctx.egui_wants_keyboard_input())
        {
            let used = g.egui_state.on_window_event(&g.window, &event).consumed;
            let always = matches!(
                event,
                WindowEvent::CloseRequested
                    | WindowEvent::Destroyed
                    | WindowEvent::Resized(_)
                    | WindowEvent::RedrawRequested
                    | WindowEvent::ModifiersChanged(_)
            );
            let releases = matches!(
                event,
                WindowEvent::KeyboardInput { ref event, .. } if event.state == ElementState::Released
            ) || matches!(
                event,
                WindowEvent::MouseInput {
                    state: ElementState::Released,
                    ..
                }
            );
            if used && !always && !releases {
                return Ok(());
            }
        }
        match event {
            WindowEvent::CloseRequested => el.exit(),
            // Destroyed from outside (`xdotool windowclose`, a window manager): nothing to draw
            // on any more; end the session as a close would.
            WindowEvent::Destroyed => {
                self.gfx = None;
                el.exit();
            }
            WindowEvent::Resized(s) => self.resize(s.width, s.height),
            WindowEvent::RedrawRequested => self.redraw()?,
            WindowEvent::ModifiersChanged(m) => self.session.input.modifiers = m.state(),
            WindowEvent::KeyboardInput {
                event,
                is_synthetic,
                ..
            } => {
                // Synthetic presses (keys already down when the window gains focus) are not
                // the user's: acting on them would repeat the last command.
                if let PhysicalKey::Code(code) = event.physical_key
                    && !(is_synthetic && event.state == ElementState::Pressed)
                {
                    match event.state {
                        ElementState::Pressed => {
                            let driving = matches!(
                                code,
                                KeyCode::KeyW
                                    | KeyCode::KeyA
                                    | KeyCode::KeyS
                                    | KeyCode::KeyD
                                    | KeyCode::KeyQ
                                    | KeyCode::KeyE
                            );
                            if driving {
                                self.session.input.keys.insert(code);
                            } else if !event.repeat {
                                self.session.key(code, el)?;
                            }
                        }
                        ElementState::Released => {
                            self.session.input.keys.remove(&code);
                        }
                    }
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let (x, y) = (position.x, position.y);
                let (px, py) = self.session.input.cursor;
                self.session.input.cursor = (x, y);
                if self.session.input.right_drag.is_some() {
                    self.session.camera.orbit(x - px, y - py);
                }
                if self.session.input.middle_drag.is_some()
                    && let Some(g) = &self.gfx
                {
                    self.session.camera.pan(x - px, y - py, g.config.height);
                }
                if let Some((a, _)) = self.session.input.goal_drag
                    && let Some(b) = self.ground_point(x, y)
                {
                    self.session.input.goal_drag = Some((a, b));
                }
                if self.session.input.spring.is_some()
                    && let Some(b) = self.ground_point(x, y)
                    && let Some((_, anchor)) = &mut self.session.input.spring
                {
                    *anchor = b;
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let (x, y) = self.session.input.cursor;
                match (button, state) {
                    (MouseButton::Left, ElementState::Pressed) => {
                        if let Some(p) = self.ground_point(x, y) {
                            // Ctrl on a robot: pull it with a spring (MuJoCo's viewer does the
                            // same). A click on another robot selects it; elsewhere it starts a
                            // goal.
                            match self.session.robot_at(p) {
                                Some(name) if self.session.input.modifiers.control_key() => {
                                    self.session.input.spring = Some((name, p))
                                }
                                Some(name) if name != self.session.robot => {
                                    self.session.select(name)
                                }
                                _ => self.session.input.goal_drag = Some((p, p)),
                            }
                        }
                    }
                    (MouseButton::Left, ElementState::Released)
                        if self.session.input.spring.take().is_some() => {}
                    (MouseButton::Left, ElementState::Released) => {
                        if let Some((a, b)) = self.session.input.goal_drag.take() {
                            let current = self.session.robot_pose().map_or(0.0, |p| p[2]);
                            self.session
                                .send_goal([a[0], a[1], drag_heading(a, b, current)])?;
                        }
                    }
                    (MouseButton::Right, ElementState::Pressed) => {
                        self.session.input.right_drag = Some((x, y))
                    }
                    (MouseButton::Right, ElementState::Released) => {
                        self.session.input.right_drag = None
                    }
                    (MouseButton::Middle, ElementState::Pressed) => {
                        self.session.input.middle_drag = Some((x, y))
                    }
                    (MouseButton::Middle, ElementState::Released) => {
                        self.session.input.middle_drag = None
                    }
                    _ => {}
                }
            }
            // The wheel over the panel scrolls the panel (egui has it), never the 3D view.
            WindowEvent::MouseWheel { .. }
                if self.gfx.as_ref().is_some_and(|g| {
                    self.session.input.cursor.0
                        >= f64::from(
                            self.session
                                .scene_width(g.config.width, g.window.scale_factor()),
                        )
                }) => {}
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => f64::from(y),
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                self.session.camera.zoom(lines);
            }
            _ => {}
        }
        Ok(())
    }
}
