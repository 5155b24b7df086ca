//! Roles, the top layer (paper section 6, Table 1), and who plays which.
//!
//! Every role chooses among its own skills only (Table 1):
//! - Attacker: DribbleToPosition, ShootToGoal, PassTo (floor), PassTo (lift), ReceivePass.
//! - Defender: DeltaDefense, TackleBall, PassTo (floor), PassTo (lift).
//! - MidFielder: DribbleToPosition, ShootToGoal, TackleBall, PassTo (floor), PassTo
//!   (lift), ReceivePass.
//! - GoalKeeper: DefendGoal, PassTo (floor), PassTo (lift).
//!
//! [`assign`] decides every frame which robot plays which role: the referee's goalkeeper
//! id is the goalkeeper; the other fielded robots fill slots in order of importance
//! (attacker, two defenders, then midfielders), matched by the Hungarian method
//! (`pathfinding`'s Kuhn–Munkres) on the time each robot needs to reach each slot's
//! place, weighted by the slot's importance. A robot keeps its last slot at a discount of
//! [`StrategyConfig::role_hysteresis_s`](crate::config::StrategyConfig), so roles do not
//! flicker with noise, while a real change (the ball on the other side) still reassigns.
//! A robot that is lost leaves its slot to be taken over; the team never fields more
//! than the referee's `max_allowed_bots`.

use ipc_types::{MAX_ROBOTS, Role};
use nalgebra::Point2;
use pathfinding::prelude::{Matrix, kuhn_munkres_min};

use crate::scene::RobotView;
use crate::skills::Situation;

/// A role and which of its kind (defender 0 or 1, midfielder 0..).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slot {
    /// The role.
    pub role: Role,
    /// Which of its kind.
    pub index: usize,
}

/// The slots for `count` field players (the goalkeeper not counted), most important
/// first.
pub fn slots(count: usize) -> Vec<Slot> {
    (0..count)
        .map(|k| match k {
            0 => Slot {
                role: Role::Attacker,
                index: 0,
            },
            1 | 2 => Slot {
                role: Role::Defender,
                index: k - 1,
            },
            _ => Slot {
                role: Role::MidFielder,
                index: k - 3,
            },
        })
        .collect()
}

/// How much more a slot's reach time counts than a midfielder's.
fn importance(slot: Slot) -> f64 {
    match slot.role {
        Role::Attacker => 3.0,
        Role::Defender => 1.5,
        _ => 1.0,
    }
}

/// The roles of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Assignment {
    /// Each robot's slot, by id (`None`: not fielded or not seen).
    pub slots: [Option<Slot>; MAX_ROBOTS],
    /// Robots seen but not fielded (over `max_allowed_bots`).
    pub benched: Vec<usize>,
}

impl Default for Assignment {
    fn default() -> Self {
        Self {
            slots: [None; MAX_ROBOTS],
            benched: Vec::new(),
        }
    }
}

impl Assignment {
    /// The role of robot `id`.
    pub fn role(&self, id: usize) -> Role {
        self.slots
            .get(id)
            .copied()
            .flatten()
            .map_or(Role::None, |s| s.role)
    }

    /// The robot in `slot`, if any.
    pub fn robot_in(&self, slot: Slot) -> Option<usize> {
        self.slots.iter().position(|s| *s == Some(slot))
    }
}

/// The place each slot's robot should be near, for the reach-time costs.
pub fn slot_places(s: &Situation, slots: &[Slot]) -> Vec<Point2<f64>> {
    let ball = s.scene.ball.map_or(Point2::origin(), |b| b.position);
    let delta = crate::skills::delta_positions(s);
    let midfielders = slots.iter().filter(|s| s.role == Role::MidFielder).count();
    slots
        .iter()
        .map(|slot| match slot.role {
            Role::Attacker => ball,
            Role::Defender => delta[slot.index.min(1)],
            _ => midfield_anchor(s, slot.index, midfielders),
        })
        .collect()
}

/// Where midfielder `index` of `count` waits for a pass: ahead of the ball, spread
/// across the field, the later ones deeper.
pub fn midfield_anchor(s: &Situation, index: usize, count: usize) -> Point2<f64> {
    let field = s.field;
    let ball = s.scene.ball.map_or(Point2::origin(), |b| b.position);
    let hl = field.half_length();
    let hw = field.half_width();
    let depth = f64::from(field.size.defense_area_depth);
    let per_row = 3usize;
    let row = index / per_row;
    let in_row = index % per_row;
    let row_count = (count.saturating_sub(row * per_row)).min(per_row).max(1);
    let lanes: Vec<f64> = match row_count {
        1 => vec![if ball.y > 0.0 { -0.5 } else { 0.5 }],
        2 => vec![0.55, -0.55],
        _ => vec![0.65, 0.0, -0.65],
    };
    let lane = lanes[in_row.min(lanes.len() - 1)];
    let x = (ball.x + 1.5 - 1.4 * row as f64).clamp(-hl * 0.4, hl - depth - 0.6);
    Point2::new(x, lane * hw)
}

/// Which robots play which role this frame. `goalkeeper` is the referee's id, `max` the
/// robots we may field, `previous` the last frame's roles.
pub fn assign(
    s: &Situation,
    goalkeeper: Option<usize>,
    max: usize,
    previous: &Assignment,
) -> Assignment {
    let mut out = Assignment::default();
    let seen: Vec<&RobotView> = s.scene.ours.iter().filter(|r| r.id < MAX_ROBOTS).collect();
    // Who is fielded: the goalkeeper, then those fielded last frame, the one on the
    // ball first; a robot too many is the one nearest the exit, and one on its way out
    // stays on its way.
    let exit = crate::rules::bench_spot(s, 0);
    let mut order: Vec<&RobotView> = seen.clone();
    order.sort_by(|a, b| {
        let rank = |r: &RobotView| {
            (
                Some(r.id) != goalkeeper,
                previous.benched.contains(&r.id),
                previous.slots[r.id].is_none(),
                !s.has_ball(r),
            )
        };
        let to_exit = |r: &RobotView| (r.position - exit).norm();
        rank(a)
            .cmp(&rank(b))
            .then_with(|| to_exit(b).total_cmp(&to_exit(a)))
            .then(a.id.cmp(&b.id))
    });
    let max = max.min(MAX_ROBOTS);
    let (fielded, benched) = order.split_at(order.len().min(max));
    out.benched = benched.iter().map(|r| r.id).collect();
    let mut players: Vec<&RobotView> = Vec::new();
    for robot in fielded {
        if Some(robot.id) == goalkeeper {
            out.slots[robot.id] = Some(Slot {
                role: Role::GoalKeeper,
                index: 0,
            });
        } else {
            players.push(robot);
        }
    }
    if players.is_empty() {
        return out;
    }
    players.sort_by_key(|r| r.id);
    let slots = slots(players.len());
    let places = slot_places(s, &slots);
    let hysteresis = s.config.role_hysteresis_s.max(0.0);
    let cost = |robot: &RobotView, k: usize| -> i64 {
        let slot = slots[k];
        let mut t = s.reach_time(robot, places[k]) * importance(slot);
        if previous.slots[robot.id] == Some(slot) {
            t -= hysteresis * importance(slot);
        }
        if !t.is_finite() {
            t = 1e6;
        }
        (t.clamp(-1e6, 1e6) * 1000.0) as i64
    };
    let weights = Matrix::from_fn(players.len(), slots.len(), |(i, k)| cost(players[i], k));
    let (_, chosen) = kuhn_munkres_min(&weights);
    for (i, k) in chosen.into_iter().enumerate() {
        out.slots[players[i].id] = slots.get(k).copied();
    }
    out
}
