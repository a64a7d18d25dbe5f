//! Learning environments: episodes of one robot driven by its wheel voltages, with an observation,
//! a reward and the ends of an episode, one by one ([`KiwiEnv`]) or many stepped together on every
//! core ([`VecEnv`], Gymnasium's "next step" autoreset). The Python package's `omnibot/Kiwi-v0` is
//! a thin layer over these.
//!
//! Owns episodes (seeded starts and goals, the tick count, termination) and what an agent sees;
//! the run itself is a [`Sim`] of the scene with the agent's robot under a [`Held`] controller.

use crate::control::{Held, HeldVoltages};
use crate::robot::wrap_angle;
use crate::scene::{PoseSpec, ReferenceSpec, Scene, SceneError};
use crate::sim::{PlantChoice, Sim, SimError};

mod vector;

pub use vector::{VecEnv, VecStep};

/// The most environments one [`VecEnv`] steps (each holds a whole run).
pub const MAX_ENVS: usize = 65_536;

/// Length of an observation (see [`KiwiEnv::observe`]).
pub const OBS_DIM: usize = 12;

/// The default scene of the environment (assets/scenes/kiwi-env.ron).
pub const DEFAULT_SCENE: &str = include_str!("../../assets/scenes/kiwi-env.ron");

/// Why an environment could not be made or reset.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The scene breaks a rule of its file (checked again when the environment is made).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The episode's run could not be built.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A setting out of range: a config field, the number of environments, or a count of seeds
    /// or actions.
    #[error("{0}")]
    Config(String),
}

/// What each episode asks of the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// Reach a goal pose drawn at each reset, along the scene's smooth-goal path (C², limited).
    Goal,
    /// Follow the scene's own reference from a start drawn near where it begins; an ellipse or a
    /// figure-eight is drawn at a random phase each episode.
    Track,
}

/// How episodes are drawn and scored.
#[derive(Debug, Clone)]
pub struct EnvConfig {
    /// Robot 0 is the agent; the others keep their controllers.
    pub scene: Scene,
    /// Which plant the runs go on.
    pub plant: PlantChoice,
    /// What each episode asks of the robot.
    pub task: Task,
    /// Starts are drawn uniformly within ± this of the scene's start, in x and y (m).
    pub start_range_m: f64,
    /// ... and within ± this of its heading (rad).
    pub heading_range_rad: f64,
    /// Goals (`Task::Goal`) are drawn within ± this of the origin in x and y (m), any heading.
    pub goal_range_m: f64,
    /// The episode ends (`terminated`) when the robot leaves |x|, |y| ≤ this (m).
    pub arena_half_m: f64,
    /// Weight of the voltage term of the reward.
    pub voltage_weight: f64,
}

impl EnvConfig {
    /// The default scene and a goal task.
    pub fn new(scene: Scene, plant: PlantChoice, task: Task) -> Self {
        Self {
            scene,
            plant,
            task,
            start_range_m: 0.5,
            heading_range_rad: std::f64::consts::PI,
            goal_range_m: 1.0,
            arena_half_m: 3.0,
            voltage_weight: 0.01,
        }
    }

    fn check(&self) -> Result<(), EnvError> {
        let bad = |what: &str, v: f64| {
            EnvError::Config(format!("{what} must be a finite number >= 0, got {v}"))
        };
        for (what, v) in [
            ("start_range_m", self.start_range_m),
            ("heading_range_rad", self.heading_range_rad),
            ("goal_range_m", self.goal_range_m),
            ("voltage_weight", self.voltage_weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(what, v));
            }
        }
        if !(self.arena_half_m.is_finite() && self.arena_half_m > 0.0) {
            return Err(EnvError::Config(format!(
                "arena_half_m must be a finite number > 0, got {}",
                self.arena_half_m
            )));
        }
        if self.task == Task::Goal && self.goal_range_m >= self.arena_half_m {
            return Err(EnvError::Config(format!(
                "goal_range_m ({}) must be smaller than arena_half_m ({}): goals outside the arena end every episode",
                self.goal_range_m, self.arena_half_m
            )));
        }
        Ok(())
    }
}

/// One step's outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The observation after the step (see [`KiwiEnv::observe`]).
    pub obs: [f64; OBS_DIM],
    /// The step's reward (see [`KiwiEnv::reward`]).
    pub reward: f64,
    /// The robot left the arena or the plant diverged.
    pub terminated: bool,
    /// The scene's duration is up.
    pub truncated: bool,
}

/// Episodes of one robot driven by wheel voltages, one control tick per step.
pub struct KiwiEnv {
    config: std::sync::Arc<EnvConfig>,
    sim: Sim,
    volts: HeldVoltages,
    rng: fastrand::Rng,
    voltage_limit_v: f64,
    ticks: u64,
    max_ticks: u64,
    steps_per_tick: u64,
    last_obs: [f64; OBS_DIM],
    over: bool,
}

impl KiwiEnv {
    /// An environment at the scene's start (call [`reset`](Self::reset) to draw an episode).
    pub fn new(config: std::sync::Arc<EnvConfig>) -> Result<Self, EnvError> {
        config.check()?;
        config.scene.check()?;
        let steps_per_tick = config.scene.steps_per_control();
        let max_ticks = (config.scene.duration_s * config.scene.control_rate_hz)
            .round()
            .max(1.0) as u64;
        let mut env = Self {
            sim: Self::build(&config, &config.scene)?,
            voltage_limit_v: config.scene.robots[0].params.to_params().voltage_limit_v,
            config,
            volts: HeldVoltages::default(),
            rng: fastrand::Rng::with_seed(0),
            ticks: 0,
            max_ticks,
            steps_per_tick,
            last_obs: [0.0; OBS_DIM],
            over: false,
        };
        env.install();
        env.last_obs = env.observe();
        Ok(env)
    }

    fn build(config: &EnvConfig, scene: &Scene) -> Result<Sim, EnvError> {
        // A little past the duration, so that the last tick is never cut short by the Sim.
        let duration = scene.duration_s + 2.0 / scene.control_rate_hz;
        Ok(Sim::new(scene, config.plant, Some(duration))?)
    }

    fn install(&mut self) {
        let name = self.sim.robot_names()[0].to_string();
        let held = Held::new(self.volts.clone(), self.voltage_limit_v);
        // Robot 0 exists: the scene has at least one robot.
        let _ = self.sim.set_controller(&name, Box::new(held));
    }

    /// Starts an episode: a start near the scene's, and a goal (or the scene's reference), drawn
    /// from `seed` or, without one, from where the environment's generator stands.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<[f64; OBS_DIM], EnvError> {
        if let Some(s) = seed {
            self.rng = fastrand::Rng::with_seed(s);
        }
        let c = &self.config;
        let mut scene = c.scene.clone();
        let mut draw = |range: f64| (2.0 * self.rng.f64() - 1.0) * range;
        let robot = &mut scene.robots[0];
        // Where the episode's start is drawn around: the scene's start, or for a periodic
        // reference (ellipse, figure-eight) drawn at a random phase, where it begins.
        let mut base = robot.start;
        match (&c.task, &mut robot.reference) {
            (
                Task::Track,
                Some(r @ (ReferenceSpec::Ellipse { .. } | ReferenceSpec::FigureEight { .. })),
            ) => {
                if let ReferenceSpec::Ellipse { phase_rad, .. }
                | ReferenceSpec::FigureEight { phase_rad, .. } = r
                {
                    *phase_rad = draw(std::f64::consts::PI);
                }
                if let Ok(built) = r.build(robot.start.to_vec()) {
                    let z = built.sample(0.0).z;
                    base = PoseSpec {
                        x: z.x,
                        y: z.y,
                        theta: z.z,
                    };
                }
            }
            (Task::Goal, reference) => {
                let limits = match reference {
                    Some(ReferenceSpec::Goal { limits, .. }) => *limits,
                    _ => Default::default(),
                };
                *reference = Some(ReferenceSpec::Goal {
                    pose: PoseSpec {
                        x: draw(c.goal_range_m),
                        y: draw(c.goal_range_m),
                        theta: draw(std::f64::consts::PI),
                    },
                    limits,
                    start_s: 0.0,
                });
            }
            _ => {}
        }
        robot.start = PoseSpec {
            x: base.x + draw(c.start_range_m),
            y: base.y + draw(c.start_range_m),
            theta: base.theta + draw(c.heading_range_rad),
        };
        scene.seed = self.rng.u64(..);
        self.sim = Self::build(c, &scene)?;
        self.volts.set([0.0; 3]);
        self.install();
        self.ticks = 0;
        self.over = false;
        self.last_obs = self.observe();
        Ok(self.last_obs)
    }

    /// Applies `action_v` (wheel voltages, scaled into the robot's limit) for one control tick.
    /// After an episode's end it returns the last observation, zero reward and the same flags
    /// until [`reset`](Self::reset).
    pub fn step(&mut self, action_v: [f64; 3]) -> Step {
        if self.over {
            return Step {
                obs: self.last_obs,
                reward: 0.0,
                terminated: self.ticks < self.max_ticks,
                truncated: self.ticks >= self.max_ticks,
            };
        }
        // A NaN action would poison the plant: it counts as no voltage.
        let action_v = action_v.map(|u| if u.is_finite() { u } else { 0.0 });
        self.volts.set(action_v);
        let mut diverged = false;
        for _ in 0..self.steps_per_tick {
            if self.sim.advance(&mut |_| {}).is_err() {
                diverged = true;
                break;
            }
        }
        self.ticks += 1;
        let obs = self.observe();
        let finite = obs.iter().all(|v| v.is_finite());
        let pose = self.sim.robot_view(0).map(|v| v.state.pose);
        let outside = pose.is_none_or(|p| {
            !(p.x.abs() <= self.config.arena_half_m && p.y.abs() <= self.config.arena_half_m)
        });
        let terminated = diverged || !finite || outside;
        let truncated = !terminated && self.ticks >= self.max_ticks;
        if finite {
            self.last_obs = obs;
        }
        self.over = terminated || truncated;
        let applied = crate::control::limited(action_v, self.voltage_limit_v).applied_v;
        Step {
            obs: self.last_obs,
            reward: self.reward(&self.last_obs, applied),
            terminated,
            truncated,
        }
    }

    /// What the agent sees, in the robot's body frame (x forward at θ = 0, y to its left):
    /// `[0..3]` the pose error Z − Z_r (x, y turned into the body frame; heading wrapped, rad),
    /// `[3..6]` the twist (body-frame m/s, rad/s), `[6..9]` the reference velocity Ż_r and
    /// `[9..12]` the reference acceleration Z̈_r (body frame).
    pub fn observe(&self) -> [f64; OBS_DIM] {
        let Some(v) = self.sim.robot_view(0) else {
            return [0.0; OBS_DIM];
        };
        let (p, tw, r) = (v.state.pose, v.state.twist, v.reference);
        let (s, c) = p.z.sin_cos();
        let body = |x: f64, y: f64| [c * x + s * y, c * y - s * x];
        let e = body(p.x - r.z.x, p.y - r.z.y);
        let t = body(tw.x, tw.y);
        let rv = body(r.dz.x, r.dz.y);
        let ra = body(r.ddz.x, r.ddz.y);
        [
            e[0],
            e[1],
            wrap_angle(p.z - r.z.z),
            t[0],
            t[1],
            tw.z,
            rv[0],
            rv[1],
            r.dz.z,
            ra[0],
            ra[1],
            r.ddz.z,
        ]
    }

    /// 1 − tanh(‖e_xy‖ / 0.1 m) − 0.1·tanh(|e_θ| / 0.2 rad) − w·mean((U_i/U_max)²): up to 1 on the
    /// reference, never below −0.1 − w, so that ending an episode early never pays.
    pub fn reward(&self, obs: &[f64; OBS_DIM], applied_v: [f64; 3]) -> f64 {
        let e_xy = obs[0].hypot(obs[1]);
        let u2 = applied_v
            .iter()
            .map(|u| (u / self.voltage_limit_v).powi(2))
            .sum::<f64>()
            / 3.0;
        1.0 - (e_xy / 0.1).tanh()
            - 0.1 * (obs[2].abs() / 0.2).tanh()
            - self.config.voltage_weight * u2
    }

    /// The run of the current episode (for pictures and inspection).
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// The agent robot's supply limit (V): actions are limited to ±this, and the reward's
    /// voltage term is relative to it.
    pub fn voltage_limit_v(&self) -> f64 {
        self.voltage_limit_v
    }

    /// Control ticks of the episode so far, and the most it may take.
    pub fn ticks(&self) -> (u64, u64) {
        (self.ticks, self.max_ticks)
    }
}

/// One worker's share of a vector step, as the zipped chunks give it: (((((((environments,
/// reset flags), actions), observations), rewards), terminated), truncated).
type Chunk<'a> = (
    (
        (
            (
                ((&'a mut [KiwiEnv], &'a mut [bool]), &'a [f64]),
                &'a mut [f64],
            ),
            &'a mut [f64],
        ),
        &'a mut [bool],
    ),
    &'a mut [bool],
);

#[cfg(test)]
mod tests {
    use super::*;

    /// The default scene's goal task (the vector env's tests use it too).
    pub(in crate::env) fn config() -> EnvConfig {
        let scene = Scene::parse(DEFAULT_SCENE, "kiwi-env.ron").expect("the default scene parses");
        EnvConfig::new(scene, PlantChoice::Scene, Task::Goal)
    }

    #[test]
    fn seeded_resets_repeat_and_differ_between_seeds() {
        let c = std::sync::Arc::new(config());
        let mut a = KiwiEnv::new(c.clone()).unwrap();
        let mut b = KiwiEnv::new(c).unwrap();
        // The observation at a reset is zero (the path sets off from the start, at rest): the
        // episode's draw shows in the start and the goal.
        let start = |e: &KiwiEnv| e.sim().robot_view(0).unwrap().state.pose;
        a.reset(Some(7)).unwrap();
        b.reset(Some(7)).unwrap();
        assert_eq!(start(&a), start(&b));
        for k in 0..200 {
            let u = [3.0, -2.0 + 0.01 * k as f64, 1.0];
            assert_eq!(a.step(u), b.step(u));
        }
        let after = a.step([0.0; 3]).obs;
        assert_ne!(after, [0.0; OBS_DIM]);
        b.reset(Some(8)).unwrap();
        a.reset(Some(7)).unwrap();
        assert_ne!(start(&a), start(&b));
        // Unseeded resets go on from the generator: a second episode starts elsewhere.
        let first = start(&a);
        a.reset(None).unwrap();
        assert_ne!(start(&a), first);
    }

    #[test]
    fn tracking_episodes_start_on_the_ellipse_at_a_drawn_phase() {
        let text = include_str!("../../assets/scenes/paper-ellipse.ron");
        let scene = Scene::parse(text, "paper-ellipse.ron").unwrap();
        let mut c = EnvConfig::new(scene, PlantChoice::Scene, Task::Track);
        c.start_range_m = 0.0;
        c.heading_range_rad = 0.0;
        let mut env = KiwiEnv::new(std::sync::Arc::new(c)).unwrap();
        let mut starts = Vec::new();
        for seed in 0..4 {
            let obs = env.reset(Some(seed)).unwrap();
            // On the reference at t = 0: no pose error.
            assert!(obs[..3].iter().all(|e| e.abs() < 1e-12), "{obs:?}");
            let p = env.sim().robot_view(0).unwrap().state.pose;
            // On the ellipse x²/0.2² + y²/0.3² = 1.
            assert!(((p.x / 0.2).powi(2) + (p.y / 0.3).powi(2) - 1.0).abs() < 1e-9);
            starts.push(p);
        }
        assert!(starts.windows(2).all(|w| (w[0] - w[1]).norm() > 1e-3));
    }

    #[test]
    fn an_episode_is_truncated_at_the_scene_duration() {
        let mut c = config();
        c.scene.duration_s = 0.05;
        let mut env = KiwiEnv::new(std::sync::Arc::new(c)).unwrap();
        env.reset(Some(1)).unwrap();
        for tick in 1..=50 {
            let s = env.step([0.0; 3]);
            assert!(!s.terminated);
            assert_eq!(s.truncated, tick == 50, "tick {tick}");
        }
        assert_eq!(env.ticks(), (50, 50));
    }

    #[test]
    fn leaving_the_arena_terminates_the_episode() {
        let mut c = config();
        c.arena_half_m = 0.6;
        c.goal_range_m = 0.5;
        c.start_range_m = 0.0;
        c.heading_range_rad = 0.0;
        let mut env = KiwiEnv::new(std::sync::Arc::new(c)).unwrap();
        env.reset(Some(3)).unwrap();
        // Full voltage on wheels 2 and 3 in opposition: a straight run along +x.
        let mut ended = None;
        for tick in 0..10_000 {
            let s = env.step([0.0, -24.0, 24.0]);
            if s.terminated || s.truncated {
                ended = Some((tick, s));
                break;
            }
        }
        let (tick, s) = ended.expect("the episode ends");
        assert!(s.terminated && !s.truncated);
        assert!(tick < 5_000, "left the arena after {tick} ticks");
        assert!(env.sim().robot_view(0).unwrap().state.pose.x > 0.6);
        assert!(s.reward < 1.0 && s.reward > -0.2);
    }
}
