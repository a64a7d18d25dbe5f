//! What the user is doing with the keyboard and the mouse between events: held keys and
//! modifiers, the cursor, drags in progress and the waypoints of a path being placed. Plain state
//! the window's handlers (`input`) write and the session reads; it decides nothing.

use winit::keyboard::{KeyCode, ModifiersState};

#[derive(Debug, Default)]
pub(super) struct Input {
    pub(super) keys: std::collections::HashSet<KeyCode>,
    pub(super) modifiers: ModifiersState,
    /// Window pixels.
    pub(super) cursor: (f64, f64),
    /// Left button: where it went down on the ground and where the cursor is now.
    pub(super) goal_drag: Option<([f64; 2], [f64; 2])>,
    /// Right and middle buttons: where the cursor was at the last move (orbit, pan).
    pub(super) right_drag: Option<(f64, f64)>,
    pub(super) middle_drag: Option<(f64, f64)>,
    /// Ctrl+drag: the robot pulled, and the ground point its spring is anchored to.
    pub(super) spring: Option<(String, [f64; 2])>,
    /// Shift+clicks so far: the poses of the path being placed.
    pub(super) waypoints: Vec<[f64; 3]>,
}
