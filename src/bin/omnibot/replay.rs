//! `omnibot replay`: a recorded window session played back — headless, its telemetry and
//! pictures as `run` writes them; or in the window, with the timeline.

use crate::args::Replay as Args;
use crate::run::{Runner, run_with};
use crate::{Failure, bad_input, pictures};
use omnibot::recording::replay::{Applied, Replay};
use omnibot::recording::{Recording, RecordingError};
use omnibot::scene::Scene;
use omnibot::sim::{Row, Sim};

/// A recording played back, for `run_with`.
struct Played {
    replay: Replay,
    end_step: u64,
    span_s: f64,
}

impl Runner for Played {
    fn sim(&self) -> &Sim {
        self.replay.sim()
    }

    fn done(&self) -> bool {
        self.replay.is_done()
    }

    fn progress(&self) -> (u64, u64) {
        (self.replay.sim().progress().0, self.end_step.max(1))
    }

    fn span_s(&self) -> f64 {
        self.span_s
    }

    fn advance(
        &mut self,
        steps: u64,
        record: &mut dyn FnMut(&Row),
    ) -> Result<Option<Scene>, Failure> {
        let mut loaded = None;
        for _ in 0..steps {
            if self.replay.is_done() {
                break;
            }
            for applied in self.replay.tick(record).map_err(replay_failure)? {
                if let Applied::Loaded(scene) = applied {
                    loaded = Some(*scene);
                }
            }
            if loaded.is_some() {
                break;
            }
        }
        Ok(loaded)
    }
}

fn replay_failure(e: RecordingError) -> Failure {
    bad_input(anyhow::Error::new(e))
}

pub fn replay(args: Args) -> Result<(), Failure> {
    let recording = Recording::read(&args.recording).map_err(replay_failure)?;
    if args.window {
        if let Some(p) = &args.state_file {
            pictures::check_writable(p)?;
        }
        eprintln!("{}", omnibot::app::HELP);
        return crate::drive::window(omnibot::app::DriveOptions {
            scene: Some(recording.scene.clone()),
            scene_path: None,
            plant: recording.plant,
            adapter: pictures::adapter_choice(args.pictures.adapter.as_deref()),
            size: args.pictures.size,
            top: false,
            state_file: args.state_file,
            screenshot_dir: args.screenshot_dir,
            quit_after_s: args.quit_after,
            record: None,
            telemetry: None,
            playback: Some(recording),
        });
    }
    let scene = recording.scene.clone();
    let dt_s = scene.dt_s;
    let end_step = recording.end_step;
    let replay = Replay::new(recording).map_err(replay_failure)?;
    let mut played = Played {
        replay,
        end_step,
        span_s: (end_step as f64 * dt_s).max(dt_s),
    };
    run_with(
        &mut played,
        scene,
        args.out.as_deref(),
        args.mcap.as_deref(),
        args.json,
        &args.pictures,
    )
}
