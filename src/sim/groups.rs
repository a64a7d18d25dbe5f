//! Which robots share a lane: robots that never act on one another are packed into lanes once
//! for the run; robots that can collide are grouped before every stretch by whether they can
//! reach each other within it (a bound on their speed × the stretch, plus their size), and a group
//! always shares a lane, so robots that meet meet in one world. Groups and lanes follow from the
//! robots' places and speeds alone, never from the threads. Moving a robot to another lane moves
//! its components and rebuilds its bodies in that lane's world (`RapierPlant::take_robot`).

use super::*;
use crate::plant::RapierPlant;
use lanes::LanePlant;

/// How far ahead grouping looks (s): a stretch of a run whose robots can collide is this long at
/// most, then the robots are grouped again.
pub(super) const REACH_HORIZON_S: f64 = 0.2;
/// Added to every robot's size (m).
const REACH_MARGIN_M: f64 = 0.05;

/// How the lanes of a run whose robots can collide are made, stretch by stretch.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub(super) struct Regroup {
    pub(super) per_lane: usize,
    pub(super) max_lanes: usize,
    /// The tick by which the robots are grouped again (sooner after an event, which may have
    /// shoved one).
    pub(super) due_step: u64,
}

/// A robot now, as far as reaching others goes.
#[derive(Debug, Clone, Copy)]
pub(super) struct Reach {
    pub(super) position_m: [f64; 2],
    pub(super) speed_mps: f64,
    /// The most its motors can accelerate it (m/s²).
    pub(super) accel_mps2: f64,
    /// The radius of a circle about its centre that holds all of it (m).
    pub(super) radius_m: f64,
}

impl Reach {
    /// How far it can get within `horizon_s`: its speed, what its motors add, and twice that for
    /// what a collision within its own group can give it (an elastic hit by a much heavier robot).
    fn distance_m(&self, horizon_s: f64) -> f64 {
        2.0 * (self.speed_mps + self.accel_mps2 * horizon_s) * horizon_s
    }
}

/// Groups of robots (their indices, ascending; groups ordered by their first) such that robots
/// of different groups cannot touch within `horizon_s`: two robots join a group when their
/// reaches and sizes overlap, and so on through every pair.
pub(super) fn reach_groups(robots: &[Reach], horizon_s: f64) -> Vec<Vec<usize>> {
    let mut root: Vec<usize> = (0..robots.len()).collect();
    fn find(root: &mut [usize], mut i: usize) -> usize {
        while root[i] != i {
            root[i] = root[root[i]];
            i = root[i];
        }
        i
    }
    for (i, a) in robots.iter().enumerate() {
        for (j, b) in robots.iter().enumerate().skip(i + 1) {
            let gap = (a.position_m[0] - b.position_m[0]).hypot(a.position_m[1] - b.position_m[1]);
            let reach = a.distance_m(horizon_s)
                + b.distance_m(horizon_s)
                + a.radius_m
                + b.radius_m
                + 2.0 * REACH_MARGIN_M;
            // A NaN gap (a diverging robot) joins: never split what cannot be judged.
            if gap.is_nan() || gap <= reach {
                let (ri, rj) = (find(&mut root, i), find(&mut root, j));
                root[ri.max(rj)] = ri.min(rj);
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut group_of: Vec<Option<usize>> = vec![None; robots.len()];
    for i in 0..robots.len() {
        let r = find(&mut root, i);
        match group_of[r] {
            Some(g) => groups[g].push(i),
            None => {
                group_of[r] = Some(groups.len());
                groups.push(vec![i]);
            }
        }
    }
    groups
}

/// Groups packed into lanes in their order: a lane takes whole groups while it holds fewer than
/// `per_lane` robots (more where that would make over `max_lanes` lanes); each lane's robots in
/// ascending order.
pub(super) fn pack(groups: Vec<Vec<usize>>, per_lane: usize, max_lanes: usize) -> Vec<Vec<usize>> {
    let robots: usize = groups.iter().map(Vec::len).sum();
    let per_lane = per_lane.max(robots.div_ceil(max_lanes.max(1))).max(1);
    let mut lanes: Vec<Vec<usize>> = Vec::new();
    for g in groups {
        match lanes.last_mut() {
            Some(lane) if lane.len() + g.len() <= per_lane => lane.extend(g),
            _ => lanes.push(g),
        }
    }
    for lane in &mut lanes {
        lane.sort_unstable();
    }
    lanes
}

impl Sim {
    /// Robot `i` now, for grouping.
    fn reach_of(&self, i: usize, looks: &[crate::plant::Looks]) -> Reach {
        let (plant, k) = self.plant_of(i);
        let robot = self.robot(i);
        let p = &robot.params;
        let state = plant.state(k);
        let (mass_kg, _) = plant.mass_properties(k);
        // Three wheels pushing at once, at the supply's voltage.
        let force_n = 3.0 * p.alpha_n_per_v * robot.drive.voltage_limit_v.abs();
        let payload_m = looks[self.at[i].0]
            .robots
            .get(k)
            .map_or(&[][..], |r| &r.payloads[..])
            .iter()
            .map(|b| {
                let c = (b.center_m[0] - state.pose.x).hypot(b.center_m[1] - state.pose.y);
                c + 0.5 * b.size_m[0].hypot(b.size_m[1])
            })
            .fold(0.0, f64::max);
        Reach {
            position_m: [state.pose.x, state.pose.y],
            speed_mps: state.twist.xy().norm(),
            accel_mps2: force_n / mass_kg.max(1e-9),
            radius_m: (p.base_radius_m + p.wheel_radius_m).max(payload_m),
        }
    }

    /// Before a stretch of a run whose robots can collide, once every [`REACH_HORIZON_S`] (and
    /// after every event): the lanes its reach groups make, robots moved where they changed (lanes
    /// whose robots stay together keep their worlds). Returns the most ticks the stretch may run.
    pub(super) fn regroup(&mut self) -> u64 {
        let Some(rule) = &mut self.regroup else {
            return u64::MAX;
        };
        let step = self.clock.step;
        if step < rule.due_step {
            return rule.due_step - step;
        }
        let steps = ((REACH_HORIZON_S / self.clock.dt_s).ceil() as u64).max(1);
        rule.due_step = step + steps;
        let rule = *rule;
        let looks: Vec<crate::plant::Looks> =
            self.lanes.iter().map(|l| l.plant.get().looks()).collect();
        let reach: Vec<Reach> = (0..self.at.len())
            .map(|i| self.reach_of(i, &looks))
            .collect();
        let horizon_s = steps as f64 * self.clock.dt_s;
        let wanted = pack(
            reach_groups(&reach, horizon_s),
            rule.per_lane,
            rule.max_lanes,
        );
        let now: Vec<Vec<usize>> = self
            .lanes
            .iter()
            .map(|l| l.robots.iter().map(|r| r.id).collect())
            .collect();
        if wanted == now {
            return steps;
        }
        let changes = |ids: &Vec<usize>| !wanted.contains(ids);
        // Only Rapier worlds can hand robots over.
        if self
            .lanes
            .iter()
            .zip(&now)
            .any(|(l, ids)| changes(ids) && !matches!(l.plant, LanePlant::Rapier(_)))
        {
            return steps;
        }
        let mut kept: Vec<(Vec<usize>, Lane)> = Vec::new();
        let mut loose: Vec<Option<(Robot, crate::plant::RobotCargo)>> =
            (0..self.at.len()).map(|_| None).collect();
        let mut template: Option<RapierPlant> = None;
        for (lane, ids) in std::mem::take(&mut self.lanes).into_iter().zip(now) {
            match &lane.plant {
                LanePlant::Rapier(plant) if changes(&ids) => {
                    if template.is_none() {
                        template = Some(plant.empty_like());
                    }
                    let cargo: Vec<_> = (0..lane.robots.len())
                        .map(|k| plant.take_robot(k))
                        .collect();
                    for (robot, cargo) in lane.robots.into_iter().zip(cargo) {
                        let id = robot.id;
                        loose[id] = Some((robot, cargo));
                    }
                }
                _ => kept.push((ids, lane)),
            }
        }
        for ids in &wanted {
            if let Some(k) = kept.iter().position(|(kept_ids, _)| kept_ids == ids) {
                self.lanes.push(kept.swap_remove(k).1);
                continue;
            }
            let Some(template) = &template else {
                continue;
            };
            let mut plant = template.empty_like();
            let mut robots = Vec::with_capacity(ids.len());
            for &i in ids {
                if let Some((robot, cargo)) = loose[i].take() {
                    plant.put_robot(&cargo);
                    robots.push(robot);
                }
            }
            self.lanes.push(Lane {
                robots,
                plant: LanePlant::Rapier(Box::new(plant)),
            });
        }
        self.locate();
        steps
    }

    /// `at` from the lanes.
    pub(super) fn locate(&mut self) {
        for (l, lane) in self.lanes.iter().enumerate() {
            for (k, robot) in lane.robots.iter().enumerate() {
                self.at[robot.id] = (l, k);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, y: f64, speed_mps: f64) -> Reach {
        Reach {
            position_m: [x, y],
            speed_mps,
            accel_mps2: 1.5,
            radius_m: 0.3,
        }
    }

    #[test]
    fn robots_far_apart_group_alone_and_robots_within_reach_together_through_chains() {
        let robots = [at(0.0, 0.0, 0.0), at(3.0, 0.0, 0.0), at(6.0, 0.0, 0.0)];
        assert_eq!(reach_groups(&robots, 0.2), [[0], [1], [2]]);
        // Fast enough to close 3 m within the horizon: 0 and 1 join, 2 through 1.
        let robots = [at(0.0, 0.0, 6.0), at(3.0, 0.0, 0.0), at(3.8, 0.3, 0.0)];
        assert_eq!(reach_groups(&robots, 0.2), [vec![0, 1, 2]]);
        // Touching robots at rest join; a NaN position joins everything it is compared with.
        let robots = [at(0.0, 0.0, 0.0), at(9.0, 0.0, 0.0), at(0.65, 0.0, 0.0)];
        assert_eq!(reach_groups(&robots, 0.2), [vec![0, 2], vec![1]]);
        let robots = [at(0.0, 0.0, 0.0), at(f64::NAN, 0.0, 0.0), at(9.0, 0.0, 0.0)];
        assert_eq!(reach_groups(&robots, 0.2), [vec![0, 1, 2]]);
    }

    #[test]
    fn lanes_take_whole_groups_whatever_the_threads() {
        let singles = |n: usize| (0..n).map(|i| vec![i]).collect::<Vec<_>>();
        assert_eq!(pack(singles(9), 4, usize::MAX).len(), 3);
        assert_eq!(pack(singles(9), 4, usize::MAX)[2], [8]);
        assert_eq!(pack(singles(3), 1, 8), [[0], [1], [2]]);
        // Over the cap: fewer, fuller lanes.
        let twenty = pack(singles(20), 1, 8);
        assert_eq!(twenty.len(), 7);
        assert!(twenty.iter().all(|l| l.len() <= 3));
        // A group is never split; robots in a lane ascend.
        let lanes = pack(vec![vec![0, 5], vec![1], vec![2, 3, 4, 6]], 2, 8);
        assert_eq!(lanes, [vec![0, 5], vec![1], vec![2, 3, 4, 6]]);
        let lanes = pack(vec![vec![0, 5], vec![1], vec![2]], 4, 8);
        assert_eq!(lanes, [vec![0, 1, 2, 5]]);
    }
}
