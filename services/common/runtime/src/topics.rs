//! The pipeline's topics, each sized for its real fan-out.
//!
//! A publisher preallocates `max_subscribers * (buffer + borrowed) + history + loaned`
//! samples, so iceoryx2's defaults would cost ~130 MB for one camera topic. Every topic
//! here states what it needs instead. Each publish-subscribe service is paired with an
//! event service of the same name that wakes its subscribers.

use std::marker::PhantomData;

use ipc_types::{
    CameraFrame, CommandFrame, DebugFrame, DetectionFrame, Frame, GeometryFrame, OperatorFrame,
    RadioFrame, RefereeFrame, RobotFeedbackFrame, StatsFrame, TaskFrame, TeamLinkFrame, TruthFrame,
    WorldFrame,
};

/// A named stream of frames of one type, with its sizing.
#[derive(Debug)]
pub struct Topic<T: Frame> {
    /// Name of the service, without the version prefix.
    pub name: &'static str,
    /// Frames kept for subscribers that connect later.
    pub history: usize,
    /// Frames kept for a logger that connects later ([`crate::Input::open_catching_up`]):
    /// it gets up to this many, other subscribers only `history`.
    pub catch_up: usize,
    /// Frames queued per subscriber; the oldest is dropped when full.
    pub buffer: usize,
    /// Frames a subscriber may hold at once.
    pub borrowed: usize,
    /// Subscribers the topic accepts.
    pub max_subscribers: usize,
    /// Publishers the topic accepts at once.
    pub max_publishers: usize,
    frame: PhantomData<fn() -> T>,
}

/// Frames every topic but the camera keeps for a restarted logger (one second at 60
/// Hz): a logger back within that window gets every frame it missed. Only the logger
/// asks for them; every other subscriber gets the topic's `history`.
pub const LOGGER_CATCH_UP: usize = 60;

/// Stats heartbeats each stage's publisher keeps for a restarted logger: a few seconds
/// at 1 Hz.
pub const STATS_CATCH_UP: usize = 4;

impl<T: Frame> Topic<T> {
    /// A topic with one publisher (and a slot for its successor, while a dead one's
    /// port is still being removed), no history ([`LOGGER_CATCH_UP`] frames for a
    /// logger), a buffer of 2 and room for 4 subscribers.
    const fn new(name: &'static str) -> Self {
        Self {
            name,
            history: 0,
            catch_up: LOGGER_CATCH_UP,
            buffer: 2,
            borrowed: 2,
            max_subscribers: 4,
            max_publishers: 2,
            frame: PhantomData,
        }
    }

    const fn history(mut self, frames: usize) -> Self {
        self.history = frames;
        self
    }

    const fn catch_up(mut self, frames: usize) -> Self {
        self.catch_up = frames;
        self
    }

    const fn buffer(mut self, frames: usize) -> Self {
        self.buffer = frames;
        self
    }

    const fn borrowed(mut self, frames: usize) -> Self {
        self.borrowed = frames;
        self
    }

    const fn publishers(mut self, count: usize) -> Self {
        self.max_publishers = count;
        self
    }

    const fn subscribers(mut self, count: usize) -> Self {
        self.max_subscribers = count;
        self
    }

    /// History the service keeps: enough for the logger's catch-up.
    pub const fn kept(&self) -> usize {
        if self.catch_up > self.history {
            self.catch_up
        } else {
            self.history
        }
    }

    /// The largest buffer a subscriber may ask for: the logger's holds its catch-up.
    pub const fn max_buffer(&self) -> usize {
        let kept = self.kept();
        if kept > self.buffer {
            kept
        } else {
            self.buffer
        }
    }

    /// Samples a publisher of this topic preallocates (with `loaned` loans in flight).
    pub const fn preallocated_samples(&self, loaned: usize) -> usize {
        self.max_subscribers * (self.max_buffer() + self.borrowed) + self.kept() + loaned
    }
}

/// Images from the camera: vision, its standby and the logger read them, plus one
/// spare reader (a viewer or a test). Buffer 1: a stage that falls behind only ever
/// wants the newest. No history: 3.9 MB a frame (the logger logs it decimated anyway).
pub const CAMERA: Topic<CameraFrame> = Topic::new("camera")
    .catch_up(0)
    .buffer(1)
    .borrowed(1)
    .subscribers(4);

/// The simulator's ground truth, for tests and experiments only. They judge every
/// frame, so a reader may queue a few.
pub const TRUTH: Topic<TruthFrame> = Topic::new("truth").history(1).buffer(8);

/// Field and camera geometry; late joiners get the last one.
pub const GEOMETRY: Topic<GeometryFrame> = Topic::new("geometry").history(1).subscribers(8);

/// What vision saw: the tracker, the logger, the standbys of both (the tracker's holds
/// its trigger, vision's watches its output: [`crate::handover`]) and spare readers.
pub const DETECTIONS: Topic<DetectionFrame> = Topic::new("detections").subscribers(6);

/// The tracked world: strategy, planner, logger, viewer, team client, the standbys of
/// the strategy and the tracker, and spare readers (tests).
pub const WORLD: Topic<WorldFrame> = Topic::new("world").subscribers(10);

/// The referee's state; exactly one publisher per stack, late joiners get the last one.
pub const REFEREE: Topic<RefereeFrame> = Topic::new("referee").history(1).subscribers(10);

/// The team client's connection to the game controller: the supervisor, the viewer and
/// spare readers; late joiners get the last one.
pub const TEAM_LINK: Topic<TeamLinkFrame> = Topic::new("team_link").history(1).subscribers(4);

/// The strategy's tasks: planner, logger, viewer, the standbys of the planner and the
/// strategy, and a spare reader.
pub const TASKS: Topic<TaskFrame> = Topic::new("tasks").subscribers(7);

/// The planner's robot commands: the radio, the logger, the standbys of both and spare
/// readers.
pub const COMMANDS: Topic<CommandFrame> = Topic::new("commands").subscribers(6);

/// What the radio sent; the built-in simulator obeys it. Also read by the logger, the
/// radio's standby, the supervisor and the viewer (which judge the deadline from it)
/// and spare readers.
pub const RADIO: Topic<RadioFrame> = Topic::new("radio").subscribers(7);

/// Our robots' feedback: the radio, the strategy, the viewer and spare readers.
pub const FEEDBACK: Topic<RobotFeedbackFrame> = Topic::new("feedback").history(1).subscribers(6);

/// The operator's stop from the supervisor, read by the radio, the simulator, the team
/// client and the logger, with room for a restarted one's successor (while the dead
/// one's port is still being removed) and a spare reader; a restarted radio gets the
/// last one.
pub const OPERATOR: Topic<OperatorFrame> = Topic::new("operator").history(1).subscribers(6);

/// Paths and trees for viewers.
pub const DEBUG: Topic<DebugFrame> = Topic::new("debug");

/// Every stage's stats heartbeat. A restarting stage briefly has a second, dead
/// publisher until its resources are removed, hence the spare publisher slots. Read by
/// the supervisor, the logger, the viewer and spare readers (tests).
pub const STATS: Topic<StatsFrame> = Topic::new("stats")
    .catch_up(STATS_CATCH_UP)
    .buffer(16)
    .publishers(2 * ipc_types::StageId::COUNT + 2)
    .subscribers(6);

/// What [`each`] calls with every topic.
pub trait Visit {
    /// Called once per topic.
    fn topic<T: Frame>(&mut self, topic: &Topic<T>);
}

/// Calls `visit` with every topic of the stack.
pub fn each(visit: &mut impl Visit) {
    visit.topic(&CAMERA);
    visit.topic(&TRUTH);
    visit.topic(&GEOMETRY);
    visit.topic(&DETECTIONS);
    visit.topic(&WORLD);
    visit.topic(&REFEREE);
    visit.topic(&TEAM_LINK);
    visit.topic(&TASKS);
    visit.topic(&COMMANDS);
    visit.topic(&RADIO);
    visit.topic(&FEEDBACK);
    visit.topic(&OPERATOR);
    visit.topic(&DEBUG);
    visit.topic(&STATS);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_visits_every_declared_topic_once() {
        struct Names(Vec<&'static str>);
        impl Visit for Names {
            fn topic<T: Frame>(&mut self, topic: &Topic<T>) {
                self.0.push(topic.name);
            }
        }
        let mut names = Names(Vec::new());
        each(&mut names);
        let declared = include_str!("topics.rs")
            .lines()
            .filter(|line| line.starts_with("pub const ") && line.contains(": Topic<"))
            .count();
        let mut unique = names.0.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), names.0.len(), "{:?}", names.0);
        assert_eq!(names.0.len(), declared, "{:?}", names.0);
    }

    #[test]
    fn camera_topic_stays_small() {
        let bytes = CAMERA.preallocated_samples(1) * size_of::<CameraFrame>();
        assert!(bytes < 40 << 20, "camera topic preallocates {bytes} bytes");
    }

    #[test]
    fn history_for_the_logger_stays_small() {
        fn bytes<T: Frame>(topic: &Topic<T>) -> usize {
            topic.preallocated_samples(1) * size_of::<T>()
        }
        let publishers = [
            bytes(&TRUTH),
            bytes(&GEOMETRY),
            bytes(&DETECTIONS),
            bytes(&WORLD),
            bytes(&REFEREE),
            bytes(&TASKS),
            bytes(&COMMANDS),
            bytes(&RADIO),
            bytes(&OPERATOR),
            bytes(&DEBUG),
            bytes(&STATS) * ipc_types::StageId::COUNT,
        ];
        let total: usize = publishers.iter().sum();
        assert!(
            total < 48 << 20,
            "history costs {total} bytes: {publishers:?}"
        );
    }
}
