//! Writing a log during a match: decimation, buffering, regular flushes, and going on
//! with the same file after a restart without duplicating or silently losing frames.
//!
//! The [`Recorder`] is pure file work; the stage hands it every frame it takes.
//!
//! **One file a match.** A logger that starts while the supervisor that ran its
//! predecessor still runs (a hot restart, or a restart after a crash) appends to the
//! predecessor's file; otherwise it starts a new one. Before appending it walks the
//! record headers, cuts off a torn tail (noting the bytes in a [`EventKind::Resumed`]
//! event), and remembers the newest publish time and sequence number of every topic.
//!
//! **The restart window.** The topics keep their last frames as iceoryx2 history
//! ([`runtime::topics::LOGGER_CATCH_UP`] frames, one second at 60 Hz; stats: the last
//! [`runtime::topics::STATS_CATCH_UP`] heartbeats of each stage), which the logger's
//! subscribers ([`runtime::Input::open_catching_up`]) get at once; other stages ask
//! only for the topic's usual history. So a logger back within that window finds every frame it missed.
//! Frames it already has (published no later than the newest it has of that topic) are
//! dropped; a gap in a publisher's sequence numbers is counted as lost, warned about and
//! noted in an [`EventKind::Lost`] event. A sequence number that goes back means the
//! publisher restarted: its count starts anew. Camera frames are outside the window (no
//! history: 3.9 MB each) and, decimated, are not counted.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use ipc_types::FrameHeader;
use serde::{Deserialize, Serialize};

use crate::format::{Entry, FileHeader, LogReader, LogWriter, RecordHeader, Tail};
use crate::payload::{EventKind, LoggerEvent, TopicId, encode};

/// The `[logger]` section of the match configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoggerConfig {
    /// Where logs go. Default: `$TMPDIR/ssl-stack/<prefix>/recordings`, next to the
    /// match's other run files; set it (e.g. `"logs"`) to keep logs.
    pub directory: Option<PathBuf>,
    /// Log every Nth camera frame (by camera frame id); 0 logs none. A 1280 x 1024
    /// frame is 3.9 MB: 60 is one a second, about 14 GB an hour.
    pub camera_every: u32,
    /// Buffered records are written to the file at least this often, ms.
    pub flush_interval_ms: u64,
}

impl stack::StageConfig for LoggerConfig {
    const SECTION: &'static str = "logger";

    fn validate(&self) -> anyhow::Result<()> {
        Self::validate(self)
    }
}

impl Default for LoggerConfig {
    fn default() -> Self {
        Self {
            directory: None,
            camera_every: 0,
            flush_interval_ms: 100,
        }
    }
}

impl LoggerConfig {
    /// Checks the values; errors name the key.
    pub fn validate(&self) -> Result<()> {
        if !(1..=1000).contains(&self.flush_interval_ms) {
            anyhow::bail!(
                "logger.flush_interval_ms = {} is outside 1..=1000 (a restarted logger recovers at most a second of frames)",
                self.flush_interval_ms
            );
        }
        Ok(())
    }

    /// The directory logs of the stack under `prefix` go to.
    pub fn directory(&self, prefix: &str) -> PathBuf {
        self.directory.clone().unwrap_or_else(|| {
            std::env::temp_dir()
                .join("ssl-stack")
                .join(prefix)
                .join("recordings")
        })
    }
}

/// The newest frame of one publisher stream in the log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Newest {
    sequence: u64,
    publish_time_ns: u64,
}

/// A stream of frames: a topic, and for stats the stage (each stage publishes its own).
pub type StreamKey = (TopicId, u32);

/// What became of a frame offered to the recorder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Offer {
    /// Written (buffered).
    Written,
    /// Already in the log (history after a restart).
    Duplicate,
    /// A camera frame left out by decimation.
    Decimated,
}

/// What [`Recorder::open`] found and did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Opened {
    /// The file.
    pub path: PathBuf,
    /// True if an existing file was continued.
    pub resumed: bool,
    /// Torn bytes cut off its end.
    pub torn_bytes: u64,
    /// Records it held.
    pub records: u64,
}

/// Writes frames to a log file.
pub struct Recorder {
    writer: LogWriter<BufWriter<File>>,
    header: FileHeader,
    camera_every: u32,
    newest: BTreeMap<StreamKey, Newest>,
    lost: BTreeMap<TopicId, u64>,
    last_flush_ns: u64,
    flush_interval_ns: u64,
    pid: u32,
    records: u64,
    bytes: u64,
}

impl Recorder {
    /// Opens `path`: continues it if `append` and it is a log of this format (cutting
    /// off a torn tail), else creates it anew.
    pub fn open(path: &Path, append: bool, config: &LoggerConfig) -> Result<(Self, Opened)> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let flush_interval_ns = config.flush_interval_ms * 1_000_000;
        let pid = std::process::id();
        if append && path.is_file() {
            let scan = Scan::of(path)?;
            if scan.header.camera_every == config.camera_every
                && scan.header.layout_version == ipc_types::LAYOUT_VERSION
            {
                let file = OpenOptions::new()
                    .write(true)
                    .open(path)
                    .with_context(|| format!("opening {} to append", path.display()))?;
                file.set_len(scan.valid_len)
                    .with_context(|| format!("cutting the torn tail of {}", path.display()))?;
                let mut file = file;
                std::io::Seek::seek(&mut file, std::io::SeekFrom::End(0))
                    .with_context(|| format!("seeking in {}", path.display()))?;
                let mut recorder = Self {
                    writer: LogWriter::append(
                        BufWriter::with_capacity(1 << 20, file),
                        scan.valid_len,
                    ),
                    header: scan.header,
                    camera_every: config.camera_every,
                    newest: scan.newest,
                    lost: BTreeMap::new(),
                    last_flush_ns: stack::clock::monotonic_ns(),
                    flush_interval_ns,
                    pid,
                    records: 0,
                    bytes: 0,
                };
                recorder.event(LoggerEvent {
                    kind: EventKind::Resumed as u32,
                    pid,
                    bytes: scan.torn_bytes,
                    ..LoggerEvent::default()
                })?;
                recorder.flush()?;
                let opened = Opened {
                    path: path.to_owned(),
                    resumed: true,
                    torn_bytes: scan.torn_bytes,
                    records: scan.records,
                };
                return Ok((recorder, opened));
            }
        }
        let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let header = FileHeader::now(config.camera_every);
        let writer = LogWriter::create(BufWriter::with_capacity(1 << 20, file), &header)
            .with_context(|| format!("writing the header of {}", path.display()))?;
        let mut recorder = Self {
            writer,
            header,
            camera_every: config.camera_every,
            newest: BTreeMap::new(),
            lost: BTreeMap::new(),
            last_flush_ns: stack::clock::monotonic_ns(),
            flush_interval_ns,
            pid,
            records: 0,
            bytes: 0,
        };
        recorder.event(LoggerEvent {
            kind: EventKind::Created as u32,
            pid,
            ..LoggerEvent::default()
        })?;
        recorder.flush()?;
        let opened = Opened {
            path: path.to_owned(),
            resumed: false,
            torn_bytes: 0,
            records: 0,
        };
        Ok((recorder, opened))
    }

    /// The file header.
    pub fn header(&self) -> &FileHeader {
        &self.header
    }

    /// Offers one frame of `topic` (its bytes, its header); `key` tells the publisher
    /// streams of a topic apart (the stage for stats, else 0). Returns what became of
    /// it, and writes a [`EventKind::Lost`] event for a gap before it.
    pub fn offer(
        &mut self,
        topic: TopicId,
        key: u32,
        header: &FrameHeader,
        frame: &[u8],
        now_ns: u64,
    ) -> Result<Offer> {
        let stream = (topic, key);
        let previous = self.newest.get(&stream).copied();
        if previous.is_some_and(|p| header.publish_time_ns <= p.publish_time_ns) {
            return Ok(Offer::Duplicate);
        }
        let decimating = topic == TopicId::Camera && self.camera_every != 1;
        if !decimating
            && let Some(p) = previous
            && header.sequence > p.sequence + 1
        {
            let count = header.sequence - p.sequence - 1;
            *self.lost.entry(topic).or_default() += count;
            tracing::warn!(
                "{count} {} frames never reached the log (sequence {} to {})",
                topic.name(),
                p.sequence + 1,
                header.sequence - 1
            );
            self.event(LoggerEvent {
                kind: EventKind::Lost as u32,
                pid: self.pid,
                topic: u32::from(topic as u16),
                count,
                ..LoggerEvent::default()
            })?;
        }
        if topic == TopicId::Camera
            && (self.camera_every == 0
                || !header
                    .camera_frame_id
                    .is_multiple_of(u64::from(self.camera_every)))
        {
            return Ok(Offer::Decimated);
        }
        self.newest.insert(
            stream,
            Newest {
                sequence: header.sequence,
                publish_time_ns: header.publish_time_ns,
            },
        );
        let record = RecordHeader::of(topic as u16, header, now_ns);
        self.bytes += self
            .writer
            .write(&record, encode(topic, frame))
            .context("writing a record")?;
        self.records += 1;
        self.flush_if_due(now_ns)?;
        Ok(Offer::Written)
    }

    fn event(&mut self, event: LoggerEvent) -> Result<()> {
        let now = stack::clock::monotonic_ns();
        let header = FrameHeader {
            publish_time_ns: now,
            ..FrameHeader::default()
        };
        let record = RecordHeader::of(TopicId::Event as u16, &header, now);
        self.bytes += self
            .writer
            .write(&record, bytemuck::bytes_of(&event))
            .context("writing an event record")?;
        Ok(())
    }

    /// Flushes if the flush interval passed since the last flush.
    pub fn flush_if_due(&mut self, now_ns: u64) -> Result<()> {
        if now_ns.saturating_sub(self.last_flush_ns) >= self.flush_interval_ns {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes everything buffered to the file.
    pub fn flush(&mut self) -> Result<()> {
        self.writer.flush().context("flushing the log")?;
        self.last_flush_ns = stack::clock::monotonic_ns();
        Ok(())
    }

    /// Frames found lost so far, by topic.
    pub fn lost(&self) -> &BTreeMap<TopicId, u64> {
        &self.lost
    }

    /// Records and bytes written by this recorder.
    pub fn written(&self) -> (u64, u64) {
        (self.records, self.bytes)
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if let Err(error) = self.writer.flush() {
            tracing::error!("flushing the log at exit: {error}");
        }
    }
}

/// What a walk over an existing log's record headers found.
struct Scan {
    header: FileHeader,
    valid_len: u64,
    torn_bytes: u64,
    records: u64,
    newest: BTreeMap<StreamKey, Newest>,
}

impl Scan {
    fn of(path: &Path) -> Result<Self> {
        let mut reader = LogReader::open(path)?;
        let header = *reader.header();
        let mut newest = BTreeMap::new();
        let mut records = 0;
        let mut end = reader.offset();
        let mut stats_keys: Vec<(u64, u64)> = Vec::new();
        while let Some(entry) = reader
            .next_header()
            .with_context(|| format!("reading {}", path.display()))?
        {
            let Entry::Record { offset, header, .. } = entry else {
                continue;
            };
            records += 1;
            end = reader.offset();
            let Some(topic) = TopicId::from_u16(header.topic) else {
                continue;
            };
            if topic == TopicId::Stats {
                stats_keys.push((offset, header.publish_time_ns));
                continue;
            }
            newest.insert(
                (topic, 0),
                Newest {
                    sequence: header.sequence,
                    publish_time_ns: header.publish_time_ns,
                },
            );
        }
        let torn_bytes = match reader.tail() {
            Some(Tail::Torn { bytes, .. }) => bytes,
            _ => 0,
        };
        // Stats streams are told apart by the stage inside the payload: read the
        // newest few seconds of them.
        let recent: Vec<u64> = stats_keys
            .iter()
            .rev()
            .take(64)
            .map(|(offset, _)| *offset)
            .collect();
        if !recent.is_empty() {
            read_stats_keys(path, &recent, &mut newest)?;
        }
        Ok(Self {
            header,
            valid_len: end,
            torn_bytes,
            records,
            newest,
        })
    }
}

/// Reads the stats records at `offsets` (newest first) for their stage.
fn read_stats_keys(
    path: &Path,
    offsets: &[u64],
    newest: &mut BTreeMap<StreamKey, Newest>,
) -> Result<()> {
    use std::io::{Read, Seek, SeekFrom};
    let mut file = File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let stage_at = std::mem::offset_of!(ipc_types::StatsFrame, stage);
    let mut head = [0u8; crate::format::RECORD_HEADER_LEN + 64];
    for &offset in offsets {
        file.seek(SeekFrom::Start(offset))
            .and_then(|_| file.read(&mut head))
            .with_context(|| format!("reading {} at byte offset {offset}", path.display()))?;
        let field = |at: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&head[at..at + 8]);
            u64::from_le_bytes(b)
        };
        let payload = &head[crate::format::RECORD_HEADER_LEN..];
        let stage = u32::from_le_bytes([
            payload[stage_at],
            payload[stage_at + 1],
            payload[stage_at + 2],
            payload[stage_at + 3],
        ]);
        newest.entry((TopicId::Stats, stage)).or_insert(Newest {
            sequence: field(16),
            publish_time_ns: field(40),
        });
    }
    Ok(())
}

/// Where the logger of the stack under `prefix` writes, and whether it continues a file:
/// `token` names the match (the supervisor's process and start), `None` without one.
pub fn choose_file(
    directory: &Path,
    run_dir: &Path,
    prefix: &str,
    token: Option<&str>,
) -> (PathBuf, bool) {
    let pointer = run_dir.join("logger-file");
    if let Some(token) = token
        && let Ok(text) = std::fs::read_to_string(&pointer)
        && let Some((saved, path)) = text.split_once('\n')
        && saved == token
    {
        let path = PathBuf::from(path.trim_end());
        if path.is_file() {
            return (path, true);
        }
    }
    let stamp = utc_stamp();
    let mut path = directory.join(format!("{prefix}-{stamp}.sslog"));
    let mut n = 1;
    while path.exists() {
        path = directory.join(format!("{prefix}-{stamp}-{n}.sslog"));
        n += 1;
    }
    if let Some(token) = token {
        let _ = std::fs::create_dir_all(run_dir);
        if let Err(error) = std::fs::write(&pointer, format!("{token}\n{}\n", path.display())) {
            tracing::warn!(
                "a restarted logger will start a new file: writing {}: {error}",
                pointer.display()
            );
        }
    }
    (path, false)
}

/// Now as `YYYYmmdd-HHMMSS`, UTC.
pub fn utc_stamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rest) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inspect::Summary;

    fn frame_header(sequence: u64, publish: u64) -> FrameHeader {
        FrameHeader {
            sequence,
            camera_frame_id: sequence,
            capture_time_ns: publish - 1,
            publish_time_ns: publish,
        }
    }

    fn world(sequence: u64) -> Vec<u8> {
        let mut frame: ipc_types::WorldFrame = bytemuck::Zeroable::zeroed();
        frame.header = frame_header(sequence, 1_000 + sequence);
        bytemuck::bytes_of(&frame).to_vec()
    }

    #[test]
    fn a_resumed_file_drops_what_it_has_and_counts_what_it_lost() {
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("a.sslog");
        let config = LoggerConfig::default();
        {
            let (mut recorder, opened) = Recorder::open(&path, true, &config).expect("open");
            assert!(!opened.resumed);
            for n in 0..10 {
                let offer = recorder
                    .offer(TopicId::World, 0, &frame_header(n, 1_000 + n), &world(n), 5)
                    .expect("offer");
                assert_eq!(offer, Offer::Written);
            }
        }
        // A torn tail, as a killed logger leaves.
        let mut bytes = std::fs::read(&path).expect("read");
        bytes.extend_from_slice(&[b'S', b'R', b'E', b'C', 1, 2, 3]);
        std::fs::write(&path, &bytes).expect("write");

        let (mut recorder, opened) = Recorder::open(&path, true, &config).expect("reopen");
        assert!(opened.resumed);
        assert_eq!(opened.torn_bytes, 7);
        // History: frames 5..=9 again, then 10 and 11, then a gap of 3.
        for n in 5..12 {
            let expected = if n < 10 {
                Offer::Duplicate
            } else {
                Offer::Written
            };
            let offer = recorder
                .offer(TopicId::World, 0, &frame_header(n, 1_000 + n), &world(n), 6)
                .expect("offer");
            assert_eq!(offer, expected, "frame {n}");
        }
        recorder
            .offer(TopicId::World, 0, &frame_header(15, 1_015), &world(15), 7)
            .expect("offer");
        assert_eq!(recorder.lost().get(&TopicId::World), Some(&3));
        // A restarted publisher starts its count anew: no loss.
        recorder
            .offer(TopicId::World, 0, &frame_header(0, 2_000), &world(0), 8)
            .expect("offer");
        assert_eq!(recorder.lost().get(&TopicId::World), Some(&3));
        drop(recorder);

        let summary = Summary::of_file(&path).expect("inspect");
        let world = &summary.topics[&TopicId::World];
        assert_eq!(world.records, 14);
        assert_eq!(world.lost, 3);
        assert_eq!(summary.torn_tail, None);
        assert_eq!(summary.resumes, 1);
        assert_eq!(summary.torn_bytes_cut, 7);
        assert_eq!(summary.lost_events, 3);
    }

    #[test]
    fn camera_frames_are_decimated_by_frame_id() {
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("c.sslog");
        let config = LoggerConfig {
            camera_every: 3,
            ..LoggerConfig::default()
        };
        let (mut recorder, _) = Recorder::open(&path, false, &config).expect("open");
        let mut camera: Box<ipc_types::CameraFrame> = bytemuck::zeroed_box();
        camera.set_rgb8_layout(2, 2);
        let written: Vec<u64> = (0..10)
            .filter(|&n| {
                let header = frame_header(n, 10 + n);
                recorder
                    .offer(
                        TopicId::Camera,
                        0,
                        &header,
                        bytemuck::bytes_of(camera.as_ref()),
                        0,
                    )
                    .expect("offer")
                    == Offer::Written
            })
            .collect();
        assert_eq!(written, vec![0, 3, 6, 9]);
        assert!(recorder.lost().is_empty());
    }

    #[test]
    fn a_new_match_starts_a_new_file_and_a_restart_continues_it() {
        let dir = tempfile::tempdir().expect("dir");
        let run = dir.path().join("run");
        let logs = dir.path().join("logs");
        let (first, append) = choose_file(&logs, &run, "p", Some("match-1"));
        assert!(!append);
        std::fs::create_dir_all(&logs).expect("dir");
        std::fs::write(&first, b"x").expect("file");
        assert_eq!(
            choose_file(&logs, &run, "p", Some("match-1")),
            (first.clone(), true)
        );
        let (second, append) = choose_file(&logs, &run, "p", Some("match-2"));
        assert!(!append);
        assert_ne!(second, first);
        let (lone, append) = choose_file(&logs, &run, "p", None);
        assert!(!append && lone != first);
    }

    #[test]
    fn config_is_checked() {
        let config = LoggerConfig {
            flush_interval_ms: 0,
            ..LoggerConfig::default()
        };
        assert!(
            config
                .validate()
                .expect_err("zero")
                .to_string()
                .contains("logger.flush_interval_ms")
        );
        assert!(utc_stamp().len() == 15, "{}", utc_stamp());
    }
}
