//! What a log holds: topics, counts, time span, frames lost, damage, torn tail.

use std::collections::BTreeMap;
use std::fmt;
use std::io::{Read, Seek};
use std::path::Path;

use anyhow::{Context as _, Result};
use serde_json::{Value, json};

use crate::format::{Corruption, Entry, FileHeader, LogReader, Tail};
use crate::payload::{EventKind, LoggerEvent, TopicId};

/// Damage kept for the report; the rest is only counted.
const DAMAGE_KEPT: usize = 20;

/// One topic of a log.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TopicSummary {
    /// Records.
    pub records: u64,
    /// Payload bytes.
    pub payload_bytes: u64,
    /// Earliest and latest publish time, `CLOCK_MONOTONIC` ns.
    pub first_publish_ns: u64,
    /// See `first_publish_ns`.
    pub last_publish_ns: u64,
    /// Frames missing: gaps in the publishers' sequence numbers (camera frames, when
    /// decimated, are not counted).
    pub lost: u64,
    /// Times a sequence number went back: the publisher restarted.
    pub publisher_restarts: u64,
}

/// A log as a whole.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// The file header.
    pub header: Option<FileHeader>,
    /// File length, bytes.
    pub file_bytes: u64,
    /// Complete, valid records.
    pub records: u64,
    /// Per topic.
    pub topics: BTreeMap<TopicId, TopicSummary>,
    /// Valid records of topic numbers this version does not know.
    pub unknown_topic_records: u64,
    /// Records whose payload failed its checksum.
    pub checksum_errors: u64,
    /// Bytes skipped as no valid record.
    pub corrupt_bytes: u64,
    /// The first damage found, described.
    pub damage: Vec<String>,
    /// A torn tail: where it starts and the bytes lost.
    pub torn_tail: Option<(u64, u64)>,
    /// Logger processes that went on with the file.
    pub resumes: u64,
    /// Torn bytes those processes cut off before going on.
    pub torn_bytes_cut: u64,
    /// Frames the logger reported lost while recording.
    pub lost_events: u64,
    /// Why the logger stopped writing, if it did: 1 the free-space reserve, 2 a failed
    /// write ([`EventKind::Stopped`]).
    pub stopped: Option<u32>,
    /// Files read: the parts of the log ([`crate::parts`]).
    pub parts: u64,
}

impl Summary {
    /// Reads the one file at `path`, checking every checksum.
    pub fn of_file(path: &Path) -> Result<Self> {
        Self::of_reader(LogReader::open(path)?)
    }

    /// Reads every part of a log, in order ([`crate::parts::log_set`]), as one log.
    pub fn of_set(parts: &[std::path::PathBuf]) -> Result<Self> {
        let mut summary = Self::default();
        let mut last_sequence = BTreeMap::new();
        for part in parts {
            let reader = LogReader::open(part)?;
            summary
                .add(reader, &mut last_sequence)
                .with_context(|| format!("reading {}", part.display()))?;
        }
        Ok(summary)
    }

    /// Reads a whole log.
    pub fn of_reader<R: Read + Seek>(reader: LogReader<R>) -> Result<Self> {
        let mut summary = Self::default();
        summary.add(reader, &mut BTreeMap::new())?;
        Ok(summary)
    }

    /// Adds one file to the summary; `last_sequence` carries the publishers' sequence
    /// numbers from one part to the next.
    fn add<R: Read + Seek>(
        &mut self,
        mut reader: LogReader<R>,
        last_sequence: &mut BTreeMap<(TopicId, u32), u64>,
    ) -> Result<()> {
        let summary = self;
        summary.header.get_or_insert(*reader.header());
        summary.file_bytes += reader.len();
        summary.parts += 1;
        let decimated = reader.header().camera_every != 1;
        let stage_at = std::mem::offset_of!(ipc_types::StatsFrame, stage);
        while let Some(entry) = reader.next_entry()? {
            let (header, payload) = match entry {
                Entry::Record {
                    header, payload, ..
                } => (header, payload),
                Entry::Corrupt(corruption) => {
                    match &corruption {
                        Corruption::PayloadChecksum { .. } => summary.checksum_errors += 1,
                        Corruption::BadBytes { len, .. } => summary.corrupt_bytes += len,
                    }
                    if summary.damage.len() < DAMAGE_KEPT {
                        summary.damage.push(corruption.to_string());
                    }
                    continue;
                }
            };
            summary.records += 1;
            let Some(topic) = TopicId::from_u16(header.topic) else {
                summary.unknown_topic_records += 1;
                continue;
            };
            if topic == TopicId::Event {
                let mut event = LoggerEvent::default();
                let n = payload.len().min(size_of::<LoggerEvent>());
                bytemuck::bytes_of_mut(&mut event)[..n].copy_from_slice(&payload[..n]);
                match EventKind::from_repr(event.kind) {
                    // The counts are the file's: saturate rather than overflow.
                    Some(EventKind::Resumed) => {
                        summary.resumes += 1;
                        summary.torn_bytes_cut = summary.torn_bytes_cut.saturating_add(event.bytes);
                    }
                    Some(EventKind::Lost) => {
                        summary.lost_events = summary.lost_events.saturating_add(event.count);
                    }
                    Some(EventKind::Stopped) => summary.stopped = Some(event.reason),
                    _ => {}
                }
            }
            let entry = summary.topics.entry(topic).or_default();
            if entry.records == 0 || header.publish_time_ns < entry.first_publish_ns {
                entry.first_publish_ns = header.publish_time_ns;
            }
            entry.last_publish_ns = entry.last_publish_ns.max(header.publish_time_ns);
            entry.records += 1;
            entry.payload_bytes += payload.len() as u64;
            if topic == TopicId::Event || (topic == TopicId::Camera && decimated) {
                continue;
            }
            let key = if topic == TopicId::Stats {
                payload
                    .get(stage_at..stage_at + 4)
                    .map_or(0, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            } else {
                0
            };
            if let Some(last) = last_sequence.insert((topic, key), header.sequence) {
                // A sequence after u64::MAX can only have gone back: a restart.
                if header.sequence > last.saturating_add(1) {
                    entry.lost = entry.lost.saturating_add(header.sequence - last - 1);
                } else if header.sequence <= last {
                    entry.publisher_restarts += 1;
                }
            }
        }
        if let Some(Tail::Torn { offset, bytes }) = reader.tail() {
            summary.torn_tail = Some((offset, bytes));
        }
        Ok(())
    }

    /// Frames lost over every topic.
    pub fn lost(&self) -> u64 {
        self.topics
            .values()
            .fold(0, |sum, t| sum.saturating_add(t.lost))
    }

    /// Earliest and latest publish time over the frames (events left out), ns.
    pub fn span_ns(&self) -> Option<(u64, u64)> {
        let frames = self
            .topics
            .iter()
            .filter(|(topic, _)| **topic != TopicId::Event)
            .map(|(_, t)| t);
        let first = frames.clone().map(|t| t.first_publish_ns).min()?;
        let last = frames.map(|t| t.last_publish_ns).max()?;
        Some((first, last))
    }

    /// The summary as JSON.
    pub fn to_json(&self) -> Value {
        let topics: serde_json::Map<String, Value> = self
            .topics
            .iter()
            .map(|(topic, t)| {
                (
                    topic.name().to_owned(),
                    json!({
                        "records": t.records,
                        "payload_bytes": t.payload_bytes,
                        "first_publish_ns": t.first_publish_ns,
                        "last_publish_ns": t.last_publish_ns,
                        "lost": t.lost,
                        "publisher_restarts": t.publisher_restarts,
                    }),
                )
            })
            .collect();
        let span = self.span_ns().map(|(a, b)| (b - a) as f64 / 1e9);
        json!({
            "file_bytes": self.file_bytes,
            "records": self.records,
            "span_s": span,
            "created_unix_ns": self.header.map(|h| h.created_unix_ns),
            "camera_every": self.header.map(|h| h.camera_every),
            "topics": topics,
            "lost": self.lost(),
            "lost_reported_by_logger": self.lost_events,
            "unknown_topic_records": self.unknown_topic_records,
            "checksum_errors": self.checksum_errors,
            "corrupt_bytes": self.corrupt_bytes,
            "damage": self.damage,
            "torn_tail": self.torn_tail.map(|(offset, bytes)| json!({"offset": offset, "bytes": bytes})),
            "resumes": self.resumes,
            "torn_bytes_cut_on_resume": self.torn_bytes_cut,
            "stopped": self.stopped.map(stop_reason),
            "parts": self.parts,
        })
    }
}

/// A [`EventKind::Stopped`] reason in words.
fn stop_reason(code: u32) -> &'static str {
    match code {
        1 => "the free-space reserve (logger.min_free_mb) was reached",
        2 => "writing failed (a full or failing disk)",
        _ => "an unknown reason",
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let span = self.span_ns().map_or(0.0, |(a, b)| (b - a) as f64 / 1e9);
        let parts = match self.parts {
            0 | 1 => String::new(),
            n => format!(" in {n} parts"),
        };
        writeln!(
            f,
            "{} bytes{parts}, {} records over {span:.3} s",
            self.file_bytes, self.records
        )?;
        if let Some(code) = self.stopped {
            writeln!(f, "the logger stopped writing: {}", stop_reason(code))?;
        }
        if let Some(header) = &self.header {
            let camera = match header.camera_every {
                0 => "not logged".to_owned(),
                1 => "every frame".to_owned(),
                n => format!("every {n}th frame"),
            };
            writeln!(
                f,
                "frame layout v{}, camera {camera}",
                header.layout_version
            )?;
        }
        writeln!(
            f,
            "{:<12} {:>9} {:>13} {:>10} {:>7} {:>9}",
            "topic", "records", "bytes", "span s", "lost", "restarts"
        )?;
        for (topic, t) in &self.topics {
            writeln!(
                f,
                "{:<12} {:>9} {:>13} {:>10.3} {:>7} {:>9}",
                topic.name(),
                t.records,
                t.payload_bytes,
                (t.last_publish_ns - t.first_publish_ns) as f64 / 1e9,
                t.lost,
                t.publisher_restarts
            )?;
        }
        writeln!(
            f,
            "lost frames: {} (the logger reported {}); logger resumed the file {} times, cutting {} torn bytes",
            self.lost(),
            self.lost_events,
            self.resumes,
            self.torn_bytes_cut
        )?;
        if self.unknown_topic_records > 0 {
            writeln!(
                f,
                "{} records of unknown topics",
                self.unknown_topic_records
            )?;
        }
        writeln!(
            f,
            "checksum errors: {}, corrupt bytes skipped: {}",
            self.checksum_errors, self.corrupt_bytes
        )?;
        for damage in &self.damage {
            writeln!(f, "  {damage}")?;
        }
        match self.torn_tail {
            Some((offset, bytes)) => writeln!(
                f,
                "torn tail: {bytes} bytes from byte offset {offset} (an unfinished record, not read)"
            ),
            None => writeln!(f, "tail: clean"),
        }
    }
}
