//! The library's behaviour, one module per subject: the model and its controller, the plants,
//! events and realism, the paper's scenes; with the `render` feature, pictures, framing, the
//! README's and docs' examples and the report. One test binary: each links the whole crate.
mod adaptation;
mod adaptation_drift;
mod agree;
#[cfg(feature = "render")]
mod docs;
mod estimates_transients;
mod events;
mod kinematics;
mod lyapunov;
mod paper_scenes;
mod payload_chatter;
mod rapier_plant;
mod realism;
mod recording;
#[cfg(feature = "render")]
mod render_framing;
#[cfg(feature = "render")]
mod report_markdown;
#[cfg(feature = "render")]
mod screenshots;
mod snapshots;
mod teleop;
