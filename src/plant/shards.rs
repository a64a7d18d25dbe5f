//! Robots that cannot touch each other, on several cores: the robots are split into shards, each
//! a plant of its own (for Rapier, a world of its own), and a step steps the shards in parallel on
//! a small pool of threads. A plant step takes microseconds and waking a sleeping thread costs
//! tens of them here, so the pool's threads wait for the next step by spinning for a while before
//! they sleep.
//!
//! How the robots are split depends on the robot count alone, never on the threads: the same scene
//! gives the same telemetry on one thread or many. Owns its shards and threads; sees robots only
//! through the `Plant` interface.

use super::{ContactMark, Friction, Obstacle, PayloadBox, Plant, PlantError, RobotState, Zone};
use super::{RollerLayout, WheelModel, rapier::RapierPlant, rapier::RapierSettings};
use crate::robot::RobotParams;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};

/// The most shards a plant is split into.
pub const MAX_SHARDS: usize = 8;
/// How long a pool thread spins for the next step before it sleeps: the steps of a run follow
/// each other far faster; a window between its frames, or a paused one, does not.
const SPIN_BEFORE_SLEEP: std::time::Duration = std::time::Duration::from_micros(200);

/// Which shard each of `robots` robots goes in: contiguous blocks of about `per_shard` robots
/// (at least one), at most MAX_SHARDS of them.
pub fn shard_of(robots: usize, per_shard: usize) -> Vec<usize> {
    let shards = robots.div_ceil(per_shard.max(1)).clamp(1, MAX_SHARDS);
    (0..robots).map(|i| i * shards / robots.max(1)).collect()
}

/// Robots per shard for a wheel model: a world of its own costs about as much as a robot on
/// contact wheels (measured: 8 worlds of one robot step 28 % slower than one world of eight), and
/// little beside a robot on rollers.
fn robots_per_shard(wheels: WheelModel) -> usize {
    match wheels {
        WheelModel::Contact => 4,
        WheelModel::Rollers => 1,
    }
}

/// A Rapier plant with a world per shard of robots, for robots that do not collide with each
/// other; `threads` pool threads besides the caller's (0: the shards are stepped in turn).
pub fn rapier_shards(
    settings: RapierSettings,
    dt_s: f64,
    robots: Vec<(RobotParams, Friction, RobotState)>,
    threads: usize,
) -> ShardedPlant {
    let owner = shard_of(robots.len(), robots_per_shard(settings.wheels));
    let shards = owner.iter().copied().max().map_or(0, |s| s + 1);
    let mut groups: Vec<Vec<(RobotParams, Friction, RobotState)>> = vec![Vec::new(); shards];
    for (r, s) in robots.into_iter().zip(&owner) {
        groups[*s].push(r);
    }
    let plants = groups
        .into_iter()
        .map(|g| Box::new(RapierPlant::new(settings.clone(), dt_s, g)) as Box<dyn Plant>)
        .collect();
    ShardedPlant::new(plants, threads)
}

/// Several plants stepped together as one.
pub struct ShardedPlant {
    shared: Arc<Shared>,
    /// Robot i is robot `local` of shard `shard`: (shard, local).
    robots: Vec<(usize, usize)>,
    /// The robots of each shard, by their index in this plant.
    members: Vec<Vec<usize>>,
    pool: Vec<std::thread::JoinHandle<()>>,
    name: &'static str,
}

/// What the caller and the pool's threads share.
struct Shared {
    shards: Vec<Mutex<Box<dyn Plant>>>,
    results: Vec<Mutex<Result<(), PlantError>>>,
    /// Bumped by each step; a pool thread works when it changes.
    epoch: AtomicU64,
    dt_bits: AtomicU64,
    /// The next shard to claim, and how many of this step's are done.
    next: AtomicUsize,
    done: AtomicUsize,
    stop: AtomicBool,
    /// Pool threads asleep, and where they sleep.
    sleeping: AtomicUsize,
    bell: (Mutex<()>, Condvar),
}

fn lock<T: ?Sized>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A shard whose step panicked poisons its lock; its state is still a plant's state.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Shared {
    /// Claims shards and steps them until none is left.
    fn work(&self) {
        let n = self.shards.len();
        loop {
            let i = self.next.fetch_add(1, Ordering::AcqRel);
            if i >= n {
                return;
            }
            let dt_s = f64::from_bits(self.dt_bits.load(Ordering::Acquire));
            let result = lock(&self.shards[i]).step(dt_s);
            *lock(&self.results[i]) = result;
            self.done.fetch_add(1, Ordering::AcqRel);
        }
    }

    fn pool_thread(&self) {
        let mut seen = self.epoch.load(Ordering::Acquire);
        loop {
            let mut spins = 0u32;
            let mut since = std::time::Instant::now();
            loop {
                if self.stop.load(Ordering::Acquire) {
                    return;
                }
                let e = self.epoch.load(Ordering::Acquire);
                if e != seen {
                    seen = e;
                    break;
                }
                spins = spins.wrapping_add(1);
                // The clock is read every 64 spins only.
                if !spins.is_multiple_of(64) || since.elapsed() < SPIN_BEFORE_SLEEP {
                    std::hint::spin_loop();
                } else {
                    let guard = lock(&self.bell.0);
                    self.sleeping.fetch_add(1, Ordering::SeqCst);
                    // Checked again after saying so: a step that began meanwhile rings. (Were a
                    // ring missed, the caller steps every shard itself; nothing waits on this.)
                    if self.epoch.load(Ordering::SeqCst) == seen
                        && !self.stop.load(Ordering::Acquire)
                    {
                        let _unused = self
                            .bell
                            .1
                            .wait_timeout(guard, std::time::Duration::from_millis(50));
                    }
                    self.sleeping.fetch_sub(1, Ordering::AcqRel);
                    since = std::time::Instant::now();
                }
            }
            self.work();
        }
    }
}

impl ShardedPlant {
    /// `plants` stepped together; their robots are numbered in order.
    pub fn new(plants: Vec<Box<dyn Plant>>, threads: usize) -> Self {
        let name = plants.first().map_or("sharded", |p| p.name());
        let mut robots = Vec::new();
        let mut members = Vec::new();
        for (s, p) in plants.iter().enumerate() {
            let first = robots.len();
            robots.extend((0..p.robot_count()).map(|j| (s, j)));
            members.push((first..robots.len()).collect());
        }
        let n = plants.len();
        let shared = Arc::new(Shared {
            results: (0..n).map(|_| Mutex::new(Ok(()))).collect(),
            shards: plants.into_iter().map(Mutex::new).collect(),
            epoch: AtomicU64::new(0),
            dt_bits: AtomicU64::new(0),
            next: AtomicUsize::new(n),
            done: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            sleeping: AtomicUsize::new(0),
            bell: (Mutex::new(()), Condvar::new()),
        });
        let pool = (0..threads.min(n.saturating_sub(1)))
            .filter_map(|k| {
                let shared = shared.clone();
                std::thread::Builder::new()
                    .name(format!("omnibot-shard-{k}"))
                    .spawn(move || shared.pool_thread())
                    .ok()
            })
            .collect();
        ShardedPlant {
            shared,
            robots,
            members,
            pool,
            name,
        }
    }

    /// How many threads besides the caller's step the shards.
    pub fn pool_threads(&self) -> usize {
        self.pool.len()
    }

    fn shard(&self, robot: usize) -> (MutexGuard<'_, Box<dyn Plant>>, usize) {
        let (s, local) = self.robots[robot];
        (lock(&self.shared.shards[s]), local)
    }
}

impl Drop for ShardedPlant {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        {
            let _guard = lock(&self.shared.bell.0);
            self.shared.bell.1.notify_all();
        }
        for t in self.pool.drain(..) {
            let _unused = t.join();
        }
    }
}

impl Plant for ShardedPlant {
    fn name(&self) -> &'static str {
        self.name
    }

    fn robot_count(&self) -> usize {
        self.robots.len()
    }

    fn state(&self, robot: usize) -> RobotState {
        let (p, i) = self.shard(robot);
        p.state(i)
    }

    fn set_voltages(&mut self, robot: usize, u_v: [f64; 3]) {
        let (mut p, i) = self.shard(robot);
        p.set_voltages(i, u_v);
    }

    fn step(&mut self, dt_s: f64) -> Result<(), PlantError> {
        let s = &self.shared;
        let n = s.shards.len();
        s.dt_bits.store(dt_s.to_bits(), Ordering::Release);
        s.done.store(0, Ordering::Release);
        s.next.store(0, Ordering::Release);
        s.epoch.fetch_add(1, Ordering::SeqCst);
        if s.sleeping.load(Ordering::SeqCst) > 0 {
            let _guard = lock(&s.bell.0);
            s.bell.1.notify_all();
        }
        s.work();
        while s.done.load(Ordering::Acquire) < n {
            std::hint::spin_loop();
        }
        // The first shard's error, in robot order, whichever thread met it first.
        for (k, r) in s.results.iter().enumerate() {
            let r = std::mem::replace(&mut *lock(r), Ok(()));
            if let Err(PlantError::Diverged { robot, t_s, detail }) = r {
                return Err(PlantError::Diverged {
                    robot: self.members[k].get(robot).copied().unwrap_or(robot),
                    t_s,
                    detail,
                });
            }
        }
        Ok(())
    }

    fn mass_properties(&self, robot: usize) -> (f64, f64) {
        let (p, i) = self.shard(robot);
        p.mass_properties(i)
    }

    fn set_mass_properties(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64) {
        let (mut p, i) = self.shard(robot);
        p.set_mass_properties(i, mass_kg, inertia_kg_m2);
    }

    fn add_payload(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64) {
        let (mut p, i) = self.shard(robot);
        p.add_payload(i, mass_kg, inertia_kg_m2);
    }

    fn payloads(&self, robot: usize) -> Vec<PayloadBox> {
        let (p, i) = self.shard(robot);
        p.payloads(i)
    }

    fn wheel_mass_kg(&self) -> Option<f64> {
        let (p, _) = self.shard(0);
        p.wheel_mass_kg()
    }

    fn set_friction(&mut self, robot: usize, friction: Friction) {
        let (mut p, i) = self.shard(robot);
        p.set_friction(i, friction);
    }

    fn contacts(&self) -> Vec<ContactMark> {
        self.shared
            .shards
            .iter()
            .flat_map(|p| lock(p).contacts())
            .collect()
    }

    fn friction(&self, robot: usize) -> Friction {
        let (p, i) = self.shard(robot);
        p.friction(i)
    }

    fn wheel_angles_rad(&self, robot: usize) -> [f64; 3] {
        let (p, i) = self.shard(robot);
        p.wheel_angles_rad(i)
    }

    fn roller_angles_rad(&self, robot: usize) -> Vec<Vec<f64>> {
        let (p, i) = self.shard(robot);
        p.roller_angles_rad(i)
    }

    fn roller_layout(&self, robot: usize) -> Option<RollerLayout> {
        let (p, i) = self.shard(robot);
        p.roller_layout(i)
    }

    fn apply_impulse(&mut self, robot: usize, impulse_n_s: [f64; 2]) {
        let (mut p, i) = self.shard(robot);
        p.apply_impulse(i, impulse_n_s);
    }

    fn obstacles(&self) -> Vec<Obstacle> {
        self.shared
            .shards
            .first()
            .map_or_else(Vec::new, |p| lock(p).obstacles())
    }

    fn zones(&self) -> Vec<Zone> {
        self.shared
            .shards
            .first()
            .map_or_else(Vec::new, |p| lock(p).zones())
    }

    fn set_zones(&mut self, zones: Vec<Zone>) -> bool {
        // Every shard gets them, whatever the first says.
        let taken: Vec<bool> = self
            .shared
            .shards
            .iter()
            .map(|p| lock(p).set_zones(zones.clone()))
            .collect();
        taken.iter().all(|&t| t)
    }

    fn chassis_height_m(&self, robot: usize) -> Option<f64> {
        let (p, i) = self.shard(robot);
        p.chassis_height_m(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robots_go_in_contiguous_shards_whatever_the_threads() {
        assert_eq!(shard_of(1, 1), vec![0]);
        assert_eq!(shard_of(3, 1), vec![0, 1, 2]);
        assert_eq!(shard_of(8, 1), (0..8).collect::<Vec<_>>());
        assert_eq!(shard_of(8, 4), vec![0, 0, 0, 0, 1, 1, 1, 1]);
        assert_eq!(shard_of(5, 4), vec![0, 0, 0, 1, 1]);
        assert_eq!(shard_of(3, 4), vec![0, 0, 0]);
        let twenty = shard_of(20, 1);
        assert_eq!(twenty.iter().max(), Some(&7));
        assert!(twenty.windows(2).all(|w| w[1] == w[0] || w[1] == w[0] + 1));
    }
}
