//! The interactive window under Xvfb, driven by xdotool: clicks, keys, the panel, screenshots.
//! A binary of its own, so that its timed sessions do not share the cores with other tests.
#[path = "../common/mod.rs"]
mod common;

mod app_xvfb;
mod harness;
mod recorded;
mod video;
