//! The built-in world: what the camera sees, the ground truth and the referee.
//!
//! This is the simulator's skeleton: it keeps the match clock, numbers camera frames,
//! reports the field of the configured division and a referee that holds the game in
//! its initial state, and it can resume from a snapshot after a restart. Physics, the
//! two teams, the game controller and the camera renderer are not implemented yet: no
//! robots or ball are on the field and camera images carry no pixels.

use bytemuck::Zeroable;
pub use field::Division;
use ipc_types::{
    GeometryFrame, RefereeCommand, RefereeFrame, RefereeSource, RefereeStage, SimSnapshot,
    TruthFrame, flag,
};

/// The world's state between ticks.
#[derive(Clone, Debug)]
pub struct World {
    division: Division,
    seed: u64,
    last_frame_id: Option<u64>,
    sim_time_ns: u64,
    referee: RefereeFrame,
}

impl World {
    /// A new match in `division`, with random numbers seeded by `seed`.
    pub fn new(division: Division, seed: u64) -> Self {
        let mut referee = RefereeFrame::zeroed();
        referee.stage = RefereeStage::NormalFirstHalfPre as u32;
        referee.command = RefereeCommand::Halt as u32;
        referee.next_command = ipc_types::NO_COMMAND;
        referee.source = RefereeSource::Simulator as u32;
        let robots = division.field().robots_per_team;
        for team in [&mut referee.yellow, &mut referee.blue] {
            team.max_allowed_bots = robots;
            team.timeouts = 4;
            team.timeout_time_us = 300_000_000;
            team.can_place_ball = flag(true);
        }
        Self {
            division,
            seed,
            last_frame_id: None,
            sim_time_ns: 0,
            referee,
        }
    }

    /// Resumes after the truth and referee state in `snapshot`: the next tick continues
    /// its frame ids and match clock.
    pub fn resume(division: Division, snapshot: &SimSnapshot) -> Self {
        let mut world = Self::new(division, snapshot.truth.seed);
        world.last_frame_id = Some(snapshot.truth.header.camera_frame_id);
        world.sim_time_ns = snapshot.truth.sim_time_ns;
        world.referee = snapshot.referee;
        world
    }

    /// Advances the world by `dt_ns`; returns the id of the camera frame of this tick.
    pub fn step(&mut self, dt_ns: u64) -> u64 {
        let id = self.last_frame_id.map_or(0, |last| last + 1);
        self.last_frame_id = Some(id);
        self.sim_time_ns += dt_ns;
        id
    }

    /// Id of the last tick's camera frame, if any tick ran.
    pub fn last_frame_id(&self) -> Option<u64> {
        self.last_frame_id
    }

    /// Writes the ground truth of the last tick (all but the header).
    pub fn write_truth(&self, truth: &mut TruthFrame) {
        truth.sim_time_ns = self.sim_time_ns;
        truth.seed = self.seed;
        truth.luminance_lux = 1000.0;
    }

    /// Writes the referee state (all but the header).
    pub fn write_referee(&self, referee: &mut RefereeFrame) {
        let header = referee.header;
        *referee = self.referee;
        referee.header = header;
    }

    /// Writes the venue's geometry (all but the header).
    pub fn write_geometry(&self, geometry: &mut GeometryFrame) {
        geometry.field = self.division.field();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_ids_count_ticks() {
        let mut world = World::new(Division::B, 1);
        assert_eq!(world.last_frame_id(), None);
        assert_eq!(world.step(16), 0);
        assert_eq!(world.step(16), 1);
        assert_eq!(world.last_frame_id(), Some(1));
    }

    /// What the stage publishes after the last tick, as the supervisor saves it.
    fn published(world: &World) -> SimSnapshot {
        let mut truth = TruthFrame::zeroed();
        world.write_truth(&mut truth);
        truth.header.camera_frame_id = world.last_frame_id().unwrap_or(0);
        let mut referee = RefereeFrame::zeroed();
        world.write_referee(&mut referee);
        SimSnapshot::new(&truth, &referee)
    }

    #[test]
    fn resume_continues_ids_clock_and_referee() {
        let mut world = World::new(Division::A, 7);
        for _ in 0..10 {
            world.step(1_000);
        }
        world.referee.yellow.score = 2;
        let mut resumed = World::resume(Division::A, &published(&world));
        assert_eq!(resumed.step(1_000), 10);
        assert_eq!(resumed.sim_time_ns, 11_000);
        assert_eq!(resumed.seed, 7);
        assert_eq!(resumed.referee.yellow.score, 2);
    }

    #[test]
    fn referee_allows_the_division_team_size() {
        let world = World::new(Division::B, 0);
        assert_eq!(world.referee.blue.max_allowed_bots, 6);
    }
}
