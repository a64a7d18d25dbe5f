//! The `omnibot` binary as a user runs it: the CLI's commands and errors, hostile input, sweeps,
//! and fleets in lanes compared across thread counts (through `RAYON_NUM_THREADS`).
#[path = "../common/mod.rs"]
mod common;

mod cli;
mod cli_render;
mod fleets;
mod hostile;
mod lanes;
#[cfg(feature = "mcap")]
mod mcap;
mod serve;
mod snapshots;
mod sweep;
