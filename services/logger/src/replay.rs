//! Replay: a log published back into the topics of a stack, so that the stages
//! downstream of the replayed topics run again on recorded data.
//!
//! Every replayed frame is published as recorded, except its header: the sequence
//! number is the replay's own, the publish time is now, and the capture time is moved
//! by the time between the recording and the replay (so ages and latencies downstream
//! mean what they meant live); camera frame ids stay. With [`Speed::Recorded`] frames
//! go out at their recorded publish times (relative to the first); with [`Speed::Fast`]
//! as fast as the replay can publish, and stages that fall behind skip frames (they
//! count them). A topic takes one publisher: replay into a stack where nothing else
//! publishes the replayed topics (by default detections, geometry and referee: the
//! inputs of the tracker and strategy, whose stages then run on them).
//!
//! This is the pure part: reading, choosing and timing the frames. `logger replay`
//! (the binary) publishes them through a [`ReplaySink`] of the stack's topics.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context as _, Result, bail};
use ipc_types::FrameHeader;

use crate::format::{Entry, LogReader, Tail};
use crate::payload::TopicId;

/// How fast a log is replayed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Speed {
    /// With the recorded time between frames.
    #[default]
    Recorded,
    /// As fast as possible.
    Fast,
}

/// The topics replayed unless others are asked for: the inputs of the tracker.
pub const DEFAULT_TOPICS: [TopicId; 3] = [TopicId::Geometry, TopicId::Detections, TopicId::Referee];

/// Topics that reach robots: the planner's commands, the radio's output and the
/// operator's halt and stop. Replayed into a stack with a live radio they drive its
/// robots, so they are replayed only when asked for by name ([`check_topics`]).
pub const COMMAND_TOPICS: [TopicId; 3] = [TopicId::Commands, TopicId::Radio, TopicId::Operator];

/// Refuses the [`COMMAND_TOPICS`] among `topics` unless `drive_robots`.
pub fn check_topics(topics: &[TopicId], drive_robots: bool) -> Result<()> {
    let commands: Vec<&str> = topics
        .iter()
        .filter(|t| COMMAND_TOPICS.contains(t))
        .map(|t| t.name())
        .collect();
    if !commands.is_empty() && !drive_robots {
        bail!(
            "replaying {} sends recorded commands to any live radio of the stack, and through it to robots; add --drive-robots to mean it",
            commands.join(", ")
        );
    }
    Ok(())
}

/// Parses a comma-separated list of topic names (`all`: every topic but stats and
/// events).
pub fn parse_topics(list: &str) -> Result<Vec<TopicId>> {
    use strum::IntoEnumIterator;
    if list == "all" {
        return Ok(TopicId::iter()
            .filter(|t| !matches!(t, TopicId::Event | TopicId::Stats))
            .collect());
    }
    list.split(',')
        .map(|name| {
            let name = name.trim();
            match TopicId::from_name(name) {
                Some(TopicId::Event) | None => {
                    let known: Vec<&str> = TopicId::iter()
                        .filter(|t| *t != TopicId::Event)
                        .map(TopicId::name)
                        .collect();
                    bail!(
                        "unknown topic {name:?}: expected all or some of {}",
                        known.join(", ")
                    )
                }
                Some(topic) => Ok(topic),
            }
        })
        .collect()
}

/// The longest pause a recorded-speed replay keeps between two frames: a longer gap
/// (a machine that slept, a damaged time) is shortened to this.
pub const MAX_PAUSE_NS: u64 = 5_000_000_000;

/// When each frame goes out: the pure timing of a replay.
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    speed: Speed,
    first_publish_ns: Option<u64>,
    previous_publish_ns: Option<u64>,
    /// Recorded time left out of the replay: gaps beyond [`MAX_PAUSE_NS`].
    skipped_ns: u64,
    start_ns: u64,
}

impl Schedule {
    /// A replay starting at `start_ns` (`CLOCK_MONOTONIC`).
    pub fn new(speed: Speed, start_ns: u64) -> Self {
        Self {
            speed,
            first_publish_ns: None,
            previous_publish_ns: None,
            skipped_ns: 0,
            start_ns,
        }
    }

    /// When a frame recorded as published at `publish_ns` is due (the first is due at
    /// once); `None` for a fast replay.
    pub fn due_ns(&mut self, publish_ns: u64) -> Option<u64> {
        let first = *self.first_publish_ns.get_or_insert(publish_ns);
        let previous = self.previous_publish_ns.replace(publish_ns);
        let gap = publish_ns.saturating_sub(previous.unwrap_or(publish_ns));
        self.skipped_ns = self
            .skipped_ns
            .saturating_add(gap.saturating_sub(MAX_PAUSE_NS));
        match self.speed {
            Speed::Fast => None,
            Speed::Recorded => Some(
                self.start_ns.saturating_add(
                    publish_ns
                        .saturating_sub(first)
                        .saturating_sub(self.skipped_ns),
                ),
            ),
        }
    }

    /// The header a recorded frame is republished with (the output stamps sequence and
    /// publish time): its capture time moved to the replay's clock.
    pub fn source(&mut self, recorded: &FrameHeader) -> FrameHeader {
        let first = *self
            .first_publish_ns
            .get_or_insert(recorded.publish_time_ns);
        let capture_time_ns = if recorded.capture_time_ns == 0 {
            0
        } else {
            (i128::from(recorded.capture_time_ns) + i128::from(self.start_ns)
                - i128::from(first)
                - i128::from(self.skipped_ns))
            .clamp(1, i128::from(u64::MAX)) as u64
        };
        FrameHeader {
            camera_frame_id: recorded.camera_frame_id,
            capture_time_ns,
            ..FrameHeader::default()
        }
    }
}

/// Where a replay sends its frames: a publisher for each replayed topic.
pub trait ReplaySink {
    /// Publishes `payload`, a frame of `topic` as recorded, with the header `source`
    /// (the publisher stamps sequence and publish time).
    fn publish(&mut self, topic: TopicId, payload: &[u8], source: FrameHeader) -> Result<()>;
}

/// What a replay published.
#[derive(Clone, Debug, Default)]
pub struct ReplayReport {
    /// Frames published, by topic.
    pub published: BTreeMap<TopicId, u64>,
    /// Records of other topics, not replayed.
    pub left_out: u64,
    /// Damaged records skipped.
    pub damaged: u64,
    /// Bytes of a torn tail, not replayed.
    pub torn_bytes: u64,
    /// How long it took.
    pub duration: Duration,
}

impl std::fmt::Display for ReplayReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let total: u64 = self.published.values().sum();
        write!(
            f,
            "replayed {total} frames in {:.3} s (",
            self.duration.as_secs_f64()
        )?;
        for (i, (topic, count)) in self.published.iter().enumerate() {
            write!(
                f,
                "{}{} {count}",
                if i > 0 { ", " } else { "" },
                topic.name()
            )?;
        }
        write!(
            f,
            "); {} records of other topics left out, {} damaged records skipped",
            self.left_out, self.damaged
        )?;
        if self.torn_bytes > 0 {
            write!(f, ", torn tail of {} bytes not replayed", self.torn_bytes)?;
        }
        Ok(())
    }
}

/// A log opened for replay: every part of it ([`crate::parts`]), each checked to hold
/// frames of this build's layout.
pub struct ReplayLog {
    parts: Vec<(PathBuf, LogReader<std::fs::File>)>,
}

impl ReplayLog {
    /// Opens the log at `path` (any part of it) and checks every part, before anything
    /// is published.
    pub fn open(path: &Path) -> Result<Self> {
        let mut parts = Vec::new();
        for part in crate::parts::log_set(path)? {
            let reader = LogReader::open(&part)?;
            reader
                .header()
                .check_layout()
                .with_context(|| format!("replaying {}", part.display()))?;
            parts.push((part, reader));
        }
        Ok(Self { parts })
    }
}

/// Sends the `topics` of `log` to `sink`, timed by `speed`.
pub fn replay(
    log: ReplayLog,
    speed: Speed,
    topics: &[TopicId],
    sink: &mut impl ReplaySink,
) -> Result<ReplayReport> {
    let started = std::time::Instant::now();
    let mut schedule = Schedule::new(speed, stack::clock::monotonic_ns());
    let mut report = ReplayReport::default();
    for (part, mut reader) in log.parts {
        replay_part(&mut reader, &part, &mut schedule, topics, sink, &mut report)?;
    }
    report.duration = started.elapsed();
    Ok(report)
}

fn replay_part(
    reader: &mut LogReader<std::fs::File>,
    path: &Path,
    schedule: &mut Schedule,
    topics: &[TopicId],
    sink: &mut impl ReplaySink,
    report: &mut ReplayReport,
) -> Result<()> {
    while let Some(entry) = reader
        .next_entry()
        .with_context(|| format!("reading {}", path.display()))?
    {
        let (header, payload) = match entry {
            Entry::Record {
                header, payload, ..
            } => (header, payload),
            Entry::Corrupt(_) => {
                report.damaged += 1;
                continue;
            }
        };
        let Some(topic) = TopicId::from_u16(header.topic) else {
            report.left_out += 1;
            continue;
        };
        if !topics.contains(&topic) {
            report.left_out += 1;
            continue;
        }
        let recorded = FrameHeader {
            sequence: header.sequence,
            camera_frame_id: header.camera_frame_id,
            capture_time_ns: header.capture_time_ns,
            publish_time_ns: header.publish_time_ns,
        };
        if let Some(due) = schedule.due_ns(header.publish_time_ns) {
            let now = stack::clock::monotonic_ns();
            if due > now {
                std::thread::sleep(Duration::from_nanos(due - now));
            }
        }
        let source = schedule.source(&recorded);
        sink.publish(topic, payload, source).with_context(|| {
            format!(
                "replaying the record at byte offset {} of {}",
                reader.offset(),
                path.display()
            )
        })?;
        *report.published.entry(topic).or_default() += 1;
    }
    if let Some(Tail::Torn { bytes, .. }) = reader.tail() {
        report.torn_bytes += bytes;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recorded_speed_keeps_the_gaps_and_capture_times_move_to_now() {
        let mut schedule = Schedule::new(Speed::Recorded, 10_000);
        assert_eq!(schedule.due_ns(500), Some(10_000));
        assert_eq!(schedule.due_ns(1_500), Some(11_000));
        let recorded = FrameHeader {
            sequence: 4,
            camera_frame_id: 9,
            capture_time_ns: 1_400,
            publish_time_ns: 1_500,
        };
        let source = schedule.source(&recorded);
        assert_eq!(source.capture_time_ns, 10_900);
        assert_eq!(source.camera_frame_id, 9);
        let no_capture = FrameHeader {
            capture_time_ns: 0,
            ..recorded
        };
        assert_eq!(schedule.source(&no_capture).capture_time_ns, 0);
        let mut fast = Schedule::new(Speed::Fast, 10_000);
        assert_eq!(fast.due_ns(500), None);
    }

    #[test]
    fn a_huge_gap_in_recorded_times_is_a_short_pause_not_years_or_an_overflow() {
        let mut schedule = Schedule::new(Speed::Recorded, 10_000);
        assert_eq!(schedule.due_ns(500), Some(10_000));
        assert_eq!(schedule.due_ns(u64::MAX), Some(10_000 + MAX_PAUSE_NS));
        // Later frames keep their spacing after the shortened pause.
        assert_eq!(schedule.due_ns(u64::MAX), Some(10_000 + MAX_PAUSE_NS));
        let late = FrameHeader {
            capture_time_ns: u64::MAX - 10,
            publish_time_ns: u64::MAX,
            ..FrameHeader::default()
        };
        assert_eq!(
            schedule.source(&late).capture_time_ns,
            10_000 + MAX_PAUSE_NS - 10
        );
    }

    #[test]
    fn topic_lists_are_checked() {
        assert_eq!(
            parse_topics("detections, referee").expect("valid"),
            vec![TopicId::Detections, TopicId::Referee]
        );
        assert!(
            parse_topics("all")
                .expect("valid")
                .contains(&TopicId::Camera)
        );
        check_topics(&DEFAULT_TOPICS, false).expect("no commands by default");
        let all = parse_topics("all").expect("valid");
        let error = check_topics(&all, false).expect_err("all holds commands");
        assert!(
            error.to_string().contains("commands, radio, operator")
                && error.to_string().contains("--drive-robots"),
            "{error}"
        );
        check_topics(&all, true).expect("asked for");
        let error = parse_topics("detections,wrld")
            .expect_err("typo")
            .to_string();
        assert!(error.contains("wrld") && error.contains("world"), "{error}");
    }
}
