//! Many environments stepped together ([`VecEnv`]), on every core when a step is worth handing
//! out: Gymnasium 1.x "next step" autoreset, observations and rewards in environment order.
//! Owns nothing of an episode itself: each is a [`KiwiEnv`].

use super::*;
use rayon::prelude::*;

/// N environments stepped together on every core. Gymnasium 1.x "next step" autoreset: the step
/// after an episode's end resets that environment and reports its first observation, with zero
/// reward and neither flag.
pub struct VecEnv {
    envs: Vec<KiwiEnv>,
    needs_reset: Vec<bool>,
    /// How long one environment's step takes on one thread (ns, smoothed): when to go parallel.
    step_ns: f64,
}

/// One vector step, in environment order.
#[derive(Debug, Clone, Default)]
pub struct VecStep {
    /// N × OBS_DIM, row-major.
    pub obs: Vec<f64>,
    /// One reward per environment (zero for one just reset).
    pub rewards: Vec<f64>,
    /// Per environment: its robot left the arena or the plant diverged.
    pub terminated: Vec<bool>,
    /// Per environment: the scene's duration is up.
    pub truncated: Vec<bool>,
}

impl VecEnv {
    /// `n` (1 to [`MAX_ENVS`]) environments of `config`; [`reset`](Self::reset) seeds them.
    pub fn new(config: EnvConfig, n: usize) -> Result<Self, EnvError> {
        if n == 0 || n > MAX_ENVS {
            return Err(EnvError::Config(format!(
                "num_envs must be from 1 to {MAX_ENVS}, got {n}"
            )));
        }
        let config = std::sync::Arc::new(config);
        let envs = (0..n)
            .map(|_| KiwiEnv::new(config.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            needs_reset: vec![false; n],
            envs,
            step_ns: 0.0,
        })
    }

    /// How many environments are stepped together.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether there are none (never, for one made by [`VecEnv::new`]).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The environments, in order.
    pub fn envs(&self) -> &[KiwiEnv] {
        &self.envs
    }

    /// Resets every environment; with a seed, environment i is seeded `seed + i`. Writes the
    /// observations into `obs` (N × OBS_DIM).
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        let seeds: Vec<Option<u64>> = (0..self.envs.len())
            .map(|i| seed.map(|s| s.wrapping_add(i as u64)))
            .collect();
        self.reset_each(&seeds, obs)
    }

    /// Resets environment i with `seeds[i]` (None: from its own generator), one seed each.
    pub fn reset_each(&mut self, seeds: &[Option<u64>], obs: &mut [f64]) -> Result<(), EnvError> {
        if seeds.len() != self.envs.len() {
            return Err(EnvError::Config(format!(
                "{} seeds for {} environments: give one each",
                seeds.len(),
                self.envs.len()
            )));
        }
        let results: Vec<Result<(), EnvError>> = self
            .envs
            .par_iter_mut()
            .zip(obs.par_chunks_mut(OBS_DIM))
            .zip(seeds.par_iter())
            .map(|((env, o), seed)| {
                o.copy_from_slice(&env.reset(*seed)?);
                Ok(())
            })
            .collect();
        self.needs_reset.iter_mut().for_each(|r| *r = false);
        results.into_iter().collect()
    }

    /// One control tick of every environment with `actions` (N × 3 volts); results go into `out`.
    pub fn step(&mut self, actions: &[f64], out: &mut VecStep) -> Result<(), EnvError> {
        let n = self.envs.len();
        if actions.len() != 3 * n {
            return Err(EnvError::Config(format!(
                "actions hold {} values, expected {n} × 3",
                actions.len()
            )));
        }
        out.obs.resize(n * OBS_DIM, 0.0);
        out.rewards.resize(n, 0.0);
        out.terminated.resize(n, false);
        out.truncated.resize(n, false);
        let threads = rayon::current_num_threads().max(1);
        // In parallel only when a step of them all outweighs handing work to other threads
        // (`step_ns`, measured as they run): two analytic environments are quicker on this thread alone. Each
        // environment is stepped alike either way, so the choice never changes a result.
        let parallel = threads > 1 && self.step_ns * n as f64 > PARALLEL_ABOVE_NS;
        let start = std::time::Instant::now();
        // One chunk per thread: the fewer hand-overs the better.
        let chunk = if parallel { n.div_ceil(threads) } else { n };
        let step_chunk = |((((((envs, resets), acts), obs), rew), term), trunc): Chunk<'_>|
         -> Result<(), EnvError> {
            for (k, env) in envs.iter_mut().enumerate() {
                let o = &mut obs[k * OBS_DIM..(k + 1) * OBS_DIM];
                if resets[k] {
                    o.copy_from_slice(&env.reset(None)?);
                    rew[k] = 0.0;
                    term[k] = false;
                    trunc[k] = false;
                    resets[k] = false;
                    continue;
                }
                let a = [acts[3 * k], acts[3 * k + 1], acts[3 * k + 2]];
                let s = env.step(a);
                o.copy_from_slice(&s.obs);
                rew[k] = s.reward;
                term[k] = s.terminated;
                trunc[k] = s.truncated;
                resets[k] = s.terminated || s.truncated;
            }
            Ok(())
        };
        let result = if parallel {
            let results: Vec<Result<(), EnvError>> = self
                .envs
                .par_chunks_mut(chunk)
                .zip(self.needs_reset.par_chunks_mut(chunk))
                .zip(actions.par_chunks(3 * chunk))
                .zip(out.obs.par_chunks_mut(OBS_DIM * chunk))
                .zip(out.rewards.par_chunks_mut(chunk))
                .zip(out.terminated.par_chunks_mut(chunk))
                .zip(out.truncated.par_chunks_mut(chunk))
                .map(step_chunk)
                .collect();
            results.into_iter().collect()
        } else {
            step_chunk((
                (
                    (
                        (
                            ((&mut self.envs[..], &mut self.needs_reset[..]), actions),
                            &mut out.obs[..],
                        ),
                        &mut out.rewards[..],
                    ),
                    &mut out.terminated[..],
                ),
                &mut out.truncated[..],
            ))
        };
        // The time one environment's step takes on one thread, smoothed over steps.
        let per_env_ns = start.elapsed().as_nanos() as f64
            * if parallel { threads as f64 } else { 1.0 }
            / n as f64;
        self.step_ns = if self.step_ns == 0.0 {
            per_env_ns
        } else {
            0.9 * self.step_ns + 0.1 * per_env_ns
        };
        result
    }
}

/// A vector step goes to other threads above this much work (ns on one thread).
const PARALLEL_ABOVE_NS: f64 = 30_000.0;

#[cfg(test)]
mod tests {
    use super::super::tests::config;
    use super::*;

    #[test]
    fn the_vector_env_resets_an_ended_episode_on_the_next_step() {
        let mut c = config();
        c.scene.duration_s = 0.01;
        let mut v = VecEnv::new(c, 3).unwrap();
        let mut first = vec![0.0; 3 * OBS_DIM];
        v.reset(Some(11), &mut first).unwrap();
        let mut out = VecStep::default();
        let actions = vec![1.0; 9];
        for _ in 0..10 {
            v.step(&actions, &mut out).unwrap();
        }
        assert!(out.truncated.iter().all(|t| *t));
        v.step(&actions, &mut out).unwrap();
        assert!(out.truncated.iter().all(|t| !*t) && out.terminated.iter().all(|t| !*t));
        assert!(out.rewards.iter().all(|r| *r == 0.0));
        // A fresh episode: at rest at its start, the clock back at zero.
        assert!(out.obs.iter().all(|o| *o == 0.0));
        assert!(
            v.envs
                .iter()
                .all(|e| e.ticks().0 == 0 && e.sim().time_s() == 0.0)
        );
        // The same seeds give the same vector run.
        let starts = |v: &VecEnv| -> Vec<_> {
            v.envs
                .iter()
                .map(|e| e.sim().robot_view(0).unwrap().state.pose)
                .collect()
        };
        let mut w = VecEnv::new(v.envs[0].config.as_ref().clone(), 3).unwrap();
        let mut again = vec![0.0; 3 * OBS_DIM];
        w.reset(Some(11), &mut again).unwrap();
        v.reset(Some(11), &mut first).unwrap();
        assert_eq!(starts(&v), starts(&w));
        assert_ne!(starts(&v)[0], starts(&v)[1]);
    }
}
