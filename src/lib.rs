//! omnibot: a sandbox for a three-wheeled omnidirectional ("Kiwi drive") robot driven by the adaptive
//! backstepping controller of Huang & Tsai (model (1)–(4), control law (8), update laws (12)–(14),
//! e-modification (16)–(18); corrections in `docs/model.md`).
//!
//! Rooms, each owning one thing (see DESIGN.md):
//! - [`robot`]: parameters, P(θ), the motor model;
//! - [`reference`](mod@reference): trajectories giving (Z_r, Ż_r, Z̈_r);
//! - [`control`]: the `Controller` trait, adaptive and fixed backstepping, voltage scripts;
//! - [`plant`]: the `Plant` trait, the analytic model (4) and the Rapier plant;
//! - [`scene`]: RON scene files and their validation;
//! - [`sim`]: the fixed-step loop tying them together, its robots in lanes on every core;
//! - [`agree`]: the plants side by side, open loop (`omnibot agree`);
//! - [`metrics`], [`telemetry`]: what a run reports; `mcap_log` (feature `mcap`): a run as an MCAP
//!   log of Foxglove's messages, for Foxglove and the Rerun viewer;
//! - `app` (feature `app`): `omnibot drive`, the interactive window;
//! - [`env`](mod@env): learning environments (episodes, observations, rewards; vectorised on every core);
//! - [`bench`](mod@bench): the speed benchmark behind `omnibot bench`;
//! - `render` (feature `render`): the wgpu renderer drawing [`snapshot::Snapshot`]s offscreen;
//! - `report` (feature `render`): `omnibot paper`, the paper's experiments written up;
//! - [`sweep`]: parameter sweeps over scene fields, sharded and resumable;
//! - [`plots`]: PNG plots of a run's telemetry (paths, errors, voltages, estimates);
//! - [`thin`]: series kept within a memory bound on long runs (trails, plots);
//! - [`fastmath`], [`simd`]: the hot paths' tanh and sin/cos, and the registers they fill.

pub mod agree;
#[cfg(feature = "app")]
pub mod app;
pub mod bench;
pub mod control;
pub mod env;
pub mod fastmath;
pub mod files;
#[cfg(feature = "mcap")]
pub mod mcap_log;
pub mod metrics;
pub mod plant;
pub mod plots;
pub mod realism;
pub mod recording;
pub mod reference;
#[cfg(feature = "render")]
pub mod render;
#[cfg(feature = "render")]
pub mod report;
pub mod robot;
pub mod scene;
pub mod sensor;
pub mod sim;
pub mod simd;
pub mod snapshot;
pub mod sweep;
pub mod telemetry;
pub mod thin;
