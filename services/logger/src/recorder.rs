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
//! The walk starts at the predecessor's last [`Checkpoint`], saved with the pointer at
//! every flush, so a restart reads a tenth of a second of records, not the whole part.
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

use crate::disk::Syncer;
use crate::format::{Entry, FILE_HEADER_LEN, FileHeader, LogReader, LogWriter, RecordHeader, Tail};
use crate::payload::{EventKind, LoggerEvent, TopicId, encode};

/// The `[logger]` section of the match configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoggerConfig {
    /// Where logs go. Default: `recordings` in the stack's data directory
    /// ([`stack::paths::data_dir`], kept across reboots, not in RAM).
    pub directory: Option<PathBuf>,
    /// Log every Nth camera frame (by camera frame id); 0 logs none. A 1280 x 1024
    /// frame is 3.9 MB: 60 is one a second, about 14 GB an hour.
    pub camera_every: u32,
    /// Buffered records are written to the file at least this often, ms.
    pub flush_interval_ms: u64,
    /// The free space the log leaves on its file system, MB: below it the logger stops
    /// writing (with a note in the log), so the disk never fills.
    pub min_free_mb: u64,
    /// A log is cut into numbered parts of about this size, MB ([`crate::parts`]);
    /// 0: one file.
    pub max_file_mb: u64,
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
            min_free_mb: 512,
            max_file_mb: 2048,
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
        if self.max_file_mb != 0 && self.max_file_mb < 16 {
            anyhow::bail!(
                "logger.max_file_mb = {} is below 16 (a camera frame is 3.9 MB); 0 keeps one file",
                self.max_file_mb
            );
        }
        Ok(())
    }

    /// The directory logs go to.
    pub fn directory(&self) -> Result<PathBuf> {
        match &self.directory {
            Some(dir) => Ok(dir.clone()),
            None => Ok(stack::paths::data_dir()?.join("recordings")),
        }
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
    /// Not written: the recorder stopped ([`Recorder::stopped`]). Counted as lost.
    Lost,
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
    /// Where the walk over its records began: after the file header, or at the
    /// predecessor's last [`Checkpoint`].
    pub read_from: u64,
}

/// A part with fewer records than this (a few seconds of a match) was begun just
/// before a restart: the previous part holds the topics' history too.
const FEW_RECORDS: u64 = 5_000;

/// Why a recorder stopped writing its file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The file system's free space fell below `[logger] min_free_mb`.
    Reserve {
        /// Free bytes when the recorder stopped.
        free_bytes: u64,
    },
    /// Writing, flushing or starting a part failed (a full disk, a failing device).
    WriteFailed(String),
}

impl StopReason {
    /// The reason's number in a [`EventKind::Stopped`] event.
    pub fn code(&self) -> u32 {
        match self {
            Self::Reserve { .. } => 1,
            Self::WriteFailed(_) => 2,
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Reserve { free_bytes } => write!(
                f,
                "only {} MB free, below the logger.min_free_mb reserve",
                free_bytes >> 20
            ),
            Self::WriteFailed(error) => write!(f, "writing failed: {error}"),
        }
    }
}

/// Where a restarted logger finds the file to continue: a small file in the stack's
/// run directory naming the match, the part being written and, after its first flush,
/// where that part stood ([`Checkpoint`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pointer {
    /// The pointer file.
    pub file: PathBuf,
    /// The match it belongs to.
    pub token: String,
}

impl Pointer {
    /// Points at `log`, flushed as far as `checkpoint` says; a failure only means a
    /// restart starts a new file. Replaced whole (written beside, then renamed), so a
    /// logger killed while writing it leaves the last one.
    pub fn point_at(&self, log: &Path, checkpoint: Option<&Checkpoint>) {
        let mut text = format!("{}\n{}\n", self.token, log.display());
        if let Some(checkpoint) = checkpoint.and_then(|c| serde_json::to_string(c).ok()) {
            text.push_str(&checkpoint);
            text.push('\n');
        }
        let beside = self.file.with_extension("new");
        if let Err(error) =
            std::fs::write(&beside, text).and_then(|()| std::fs::rename(&beside, &self.file))
        {
            tracing::warn!(
                "a restarted logger will start a new file: writing {}: {error}",
                self.file.display()
            );
        }
    }
}

/// Where the part being written stood at the recorder's last flush, saved with the
/// [`Pointer`]: a restarted logger reads only the records written after it instead of
/// the whole part (a 2 GB part holds about a million records, 50 ms or more to walk).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The part's inode: a checkpoint of another file is not used.
    inode: u64,
    /// Bytes flushed; complete records end there.
    len: u64,
    /// Records in those bytes.
    records: u64,
    /// The newest frame of each stream: topic, key, sequence number, publish time.
    newest: Vec<(u16, u32, u64, u64)>,
}

impl Checkpoint {
    /// Whether this checkpoint describes the part at `path` as it is now: the same
    /// file, at least as long.
    fn describes(&self, path: &Path) -> bool {
        use std::os::unix::fs::MetadataExt as _;
        std::fs::metadata(path).is_ok_and(|meta| {
            meta.ino() == self.inode && meta.len() >= self.len && self.len >= FILE_HEADER_LEN as u64
        })
    }

    fn newest(&self) -> BTreeMap<StreamKey, Newest> {
        self.newest
            .iter()
            .filter_map(|&(topic, key, sequence, publish_time_ns)| {
                let topic = TopicId::from_u16(topic)?;
                Some((
                    (topic, key),
                    Newest {
                        sequence,
                        publish_time_ns,
                    },
                ))
            })
            .collect()
    }
}

/// The part being written.
struct Part {
    writer: LogWriter<BufWriter<File>>,
    path: PathBuf,
    /// Its number in the match's set ([`crate::parts`]).
    number: u32,
    /// Bytes that reached the file at the last successful flush.
    flushed_len: u64,
    /// Frames buffered since, by topic: lost if the next flush fails.
    unflushed: BTreeMap<TopicId, u64>,
    syncer: Syncer,
    /// Records in the part (found there and written since).
    records: u64,
    /// Its inode, for the [`Checkpoint`].
    inode: u64,
}

/// Writes frames to a log file, cut into parts of at most `max_file_mb`.
///
/// Nothing it meets stops the stage: when the disk fills (or the free space falls to
/// the reserve) it writes an [`EventKind::Stopped`] event if it still can, cuts the file
/// back to its last complete record, closes it and counts every frame after as lost.
pub struct Recorder {
    part: Option<Part>,
    stopped: Option<StopReason>,
    header: FileHeader,
    camera_every: u32,
    min_free_bytes: u64,
    max_file_bytes: u64,
    pointer: Option<Pointer>,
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
    /// off a torn tail), else creates it anew. Only a file that cannot be opened is an
    /// error; one that cannot be written gives a recorder that has stopped
    /// ([`Recorder::stopped`]).
    pub fn open(path: &Path, append: bool, config: &LoggerConfig) -> Result<(Self, Opened)> {
        Self::open_after(path, append, None, config)
    }

    /// [`Recorder::open`], continuing from `checkpoint` where it describes the file:
    /// only the records after it are read.
    pub fn open_after(
        path: &Path,
        append: bool,
        checkpoint: Option<&Checkpoint>,
        config: &LoggerConfig,
    ) -> Result<(Self, Opened)> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let pid = std::process::id();
        let mut recorder = Self {
            part: None,
            stopped: None,
            header: FileHeader::now(config.camera_every),
            camera_every: config.camera_every,
            min_free_bytes: config.min_free_mb.saturating_mul(1 << 20),
            max_file_bytes: config.max_file_mb.saturating_mul(1 << 20),
            pointer: None,
            newest: BTreeMap::new(),
            lost: BTreeMap::new(),
            last_flush_ns: stack::clock::monotonic_ns(),
            flush_interval_ns: config.flush_interval_ms.saturating_mul(1_000_000),
            pid,
            records: 0,
            bytes: 0,
        };
        let number = crate::parts::part_of(path).map_or(1, |(_, n)| n);
        if append && path.is_file() {
            let scan = Scan::of(path, checkpoint)?;
            if scan.header.camera_every == config.camera_every
                && scan.header.layout_version == ipc_types::LAYOUT_VERSION
            {
                let mut file = OpenOptions::new()
                    .write(true)
                    .open(path)
                    .with_context(|| format!("opening {} to append", path.display()))?;
                file.set_len(scan.valid_len)
                    .with_context(|| format!("cutting the torn tail of {}", path.display()))?;
                std::io::Seek::seek(&mut file, std::io::SeekFrom::End(0))
                    .with_context(|| format!("seeking in {}", path.display()))?;
                recorder.header = scan.header;
                recorder.newest = scan.newest;
                // A checkpoint carries the newest frames of the parts before too.
                if scan.records < FEW_RECORDS && scan.read_from == FILE_HEADER_LEN as u64 {
                    recorder.remember_previous_part(path, number);
                }
                let writer =
                    LogWriter::append(BufWriter::with_capacity(1 << 20, file), scan.valid_len);
                recorder.start_part(writer, path, number, scan.records)?;
                recorder.event(LoggerEvent {
                    kind: EventKind::Resumed as u32,
                    pid,
                    bytes: scan.torn_bytes,
                    ..LoggerEvent::default()
                });
                recorder.flush();
                let opened = Opened {
                    path: path.to_owned(),
                    resumed: true,
                    torn_bytes: scan.torn_bytes,
                    records: scan.records,
                    read_from: scan.read_from,
                };
                return Ok((recorder, opened));
            }
        }
        let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        match LogWriter::create(BufWriter::with_capacity(1 << 20, file), &recorder.header) {
            Ok(writer) => recorder.begin_part(writer, path, number)?,
            Err(error) => recorder.stop(StopReason::WriteFailed(format!(
                "writing the header of {}: {error}",
                path.display()
            ))),
        }
        let opened = Opened {
            path: path.to_owned(),
            resumed: false,
            torn_bytes: 0,
            records: 0,
            read_from: 0,
        };
        Ok((recorder, opened))
    }

    /// Takes the newest frames of part `number - 1` too: a part begun just before a
    /// restart holds less than the topics' history, whose frames are in that part.
    fn remember_previous_part(&mut self, path: &Path, number: u32) {
        let (Some((base, _)), Some(dir)) = (crate::parts::part_of(path), path.parent()) else {
            return;
        };
        if number < 2 {
            return;
        }
        let previous = crate::parts::part_path(dir, &base, number - 1);
        if let Ok(scan) = Scan::of(&previous, None) {
            for (stream, newest) in scan.newest {
                self.newest
                    .entry(stream)
                    .and_modify(|n| {
                        if newest.publish_time_ns > n.publish_time_ns {
                            *n = newest;
                        }
                    })
                    .or_insert(newest);
            }
        }
    }

    /// Starts a new part (`writer` has written its file header) with its
    /// [`EventKind::Created`] event.
    fn begin_part(
        &mut self,
        writer: LogWriter<BufWriter<File>>,
        path: &Path,
        number: u32,
    ) -> Result<()> {
        self.start_part(writer, path, number, 0)?;
        self.event(LoggerEvent {
            kind: EventKind::Created as u32,
            pid: self.pid,
            count: u64::from(number),
            ..LoggerEvent::default()
        });
        self.flush();
        Ok(())
    }

    /// Writes on from `writer`, at the end of the part at `path`, which holds `records`.
    fn start_part(
        &mut self,
        writer: LogWriter<BufWriter<File>>,
        path: &Path,
        number: u32,
        records: u64,
    ) -> Result<()> {
        use std::os::unix::fs::MetadataExt as _;
        let handle = writer
            .get_ref()
            .get_ref()
            .try_clone()
            .with_context(|| format!("a second handle of {}", path.display()))?;
        let inode = handle
            .metadata()
            .with_context(|| format!("reading the metadata of {}", path.display()))?
            .ino();
        let syncer =
            Syncer::start(handle, path).with_context(|| format!("syncing {}", path.display()))?;
        self.part = Some(Part {
            flushed_len: writer.offset(),
            writer,
            path: path.to_owned(),
            number,
            unflushed: BTreeMap::new(),
            syncer,
            records,
            inode,
        });
        if let Some(pointer) = &self.pointer {
            pointer.point_at(path, None);
        }
        Ok(())
    }

    /// Keeps `pointer` at the part being written from the next part on
    /// ([`choose_file`] pointed it at the file opened).
    pub fn follow_with(&mut self, pointer: Pointer) {
        self.pointer = Some(pointer);
    }

    /// The file header.
    pub fn header(&self) -> &FileHeader {
        &self.header
    }

    /// The part being written, if the recorder has not stopped.
    pub fn path(&self) -> Option<&Path> {
        self.part.as_ref().map(|p| p.path.as_path())
    }

    /// Why the recorder stopped writing, if it did.
    pub fn stopped(&self) -> Option<&StopReason> {
        self.stopped.as_ref()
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
    ) -> Offer {
        let stream = (topic, key);
        let previous = self.newest.get(&stream).copied();
        if previous.is_some_and(|p| header.publish_time_ns <= p.publish_time_ns) {
            return Offer::Duplicate;
        }
        let decimating = topic == TopicId::Camera && self.camera_every != 1;
        if !decimating
            && let Some(p) = previous
            && header.sequence > p.sequence.saturating_add(1)
        {
            let count = header.sequence - p.sequence - 1;
            self.count_lost(topic, count);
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
            });
        }
        if topic == TopicId::Camera
            && (self.camera_every == 0
                || !header
                    .camera_frame_id
                    .is_multiple_of(u64::from(self.camera_every)))
        {
            return Offer::Decimated;
        }
        self.newest.insert(
            stream,
            Newest {
                sequence: header.sequence,
                publish_time_ns: header.publish_time_ns,
            },
        );
        let Some(part) = self.part.as_mut() else {
            self.count_lost(topic, 1);
            return Offer::Lost;
        };
        let record = RecordHeader::of(topic as u16, header, now_ns);
        match part.writer.write(&record, encode(topic, frame)) {
            Ok(len) => {
                self.bytes += len;
                self.records += 1;
                part.records += 1;
                *part.unflushed.entry(topic).or_default() += 1;
            }
            Err(error) => {
                self.count_lost(topic, 1);
                self.stop(StopReason::WriteFailed(format!(
                    "writing a record: {error}"
                )));
                return Offer::Lost;
            }
        }
        if self.max_file_bytes > 0 && part.writer.offset() >= self.max_file_bytes {
            self.next_part();
        } else {
            self.flush_if_due(now_ns);
        }
        if self.part.is_none() {
            // The flush that would have written it failed.
            return Offer::Lost;
        }
        Offer::Written
    }

    fn count_lost(&mut self, topic: TopicId, count: u64) {
        let lost = self.lost.entry(topic).or_default();
        *lost = lost.saturating_add(count);
    }

    /// Buffers an event record (events are not counted as lost).
    fn event(&mut self, event: LoggerEvent) {
        let Some(part) = self.part.as_mut() else {
            return;
        };
        match part
            .writer
            .write(&event_record(), bytemuck::bytes_of(&event))
        {
            Ok(len) => {
                self.bytes += len;
                part.records += 1;
            }
            Err(error) => self.stop(StopReason::WriteFailed(format!(
                "writing an event record: {error}"
            ))),
        }
    }

    /// Flushes if the flush interval passed since the last flush.
    pub fn flush_if_due(&mut self, now_ns: u64) {
        if now_ns.saturating_sub(self.last_flush_ns) >= self.flush_interval_ns {
            self.flush();
        }
    }

    /// Writes everything buffered to the file, then checks the free-space reserve and
    /// what the sync thread found.
    pub fn flush(&mut self) {
        self.last_flush_ns = stack::clock::monotonic_ns();
        let Some(part) = self.part.as_mut() else {
            return;
        };
        if let Err(error) = part.writer.flush() {
            self.stop(StopReason::WriteFailed(format!("flushing: {error}")));
            return;
        }
        part.flushed_len = part.writer.offset();
        part.unflushed.clear();
        if let Some(pointer) = &self.pointer {
            let checkpoint = Checkpoint {
                inode: part.inode,
                len: part.flushed_len,
                records: part.records,
                newest: self
                    .newest
                    .iter()
                    .map(|(&(topic, key), newest)| {
                        (topic as u16, key, newest.sequence, newest.publish_time_ns)
                    })
                    .collect(),
            };
            pointer.point_at(&part.path, Some(&checkpoint));
        }
        if let Some(error) = part.syncer.take_error() {
            tracing::error!("{error}");
        }
        let free_bytes = part.syncer.free_bytes();
        if free_bytes < self.min_free_bytes {
            self.stop(StopReason::Reserve { free_bytes });
        }
    }

    /// Closes the part with a note of the next one and starts that one.
    fn next_part(&mut self) {
        let Some(number) = self.part.as_ref().map(|p| p.number + 1) else {
            return;
        };
        self.event(LoggerEvent {
            kind: EventKind::Continued as u32,
            pid: self.pid,
            count: u64::from(number),
            ..LoggerEvent::default()
        });
        self.flush();
        let Some(part) = self.part.take() else {
            return;
        };
        let (base, dir) = match (crate::parts::part_of(&part.path), part.path.parent()) {
            (Some((base, _)), Some(dir)) => (base, dir.to_path_buf()),
            _ => {
                self.part = Some(part);
                return;
            }
        };
        drop(part);
        let path = crate::parts::part_path(&dir, &base, number);
        let header = FileHeader::now(self.camera_every);
        let created = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
            .and_then(|file| LogWriter::create(BufWriter::with_capacity(1 << 20, file), &header))
            .map_err(anyhow::Error::from)
            .and_then(|writer| {
                self.header = header;
                self.begin_part(writer, &path, number)
            });
        match created {
            Ok(()) => tracing::info!("logging to {} (part {number})", path.display()),
            Err(error) => self.stop(StopReason::WriteFailed(format!(
                "starting part {number}, {}: {error:#}",
                path.display()
            ))),
        }
    }

    /// Stops writing: notes why in the file if it can, leaves only complete records
    /// in it, closes it and says so once.
    fn stop(&mut self, reason: StopReason) {
        let Some(mut part) = self.part.take() else {
            return;
        };
        let event = LoggerEvent {
            kind: EventKind::Stopped as u32,
            pid: self.pid,
            reason: reason.code(),
            bytes: match reason {
                StopReason::Reserve { free_bytes } => free_bytes,
                StopReason::WriteFailed(_) => 0,
            },
            ..LoggerEvent::default()
        };
        let header = event_record();
        let noted = match reason {
            // A failed write may have left part of a record, and the buffer holds more.
            StopReason::WriteFailed(_) => {
                for (topic, count) in std::mem::take(&mut part.unflushed) {
                    self.count_lost(topic, count);
                }
                let (mut file, _discarded) = part.writer.into_inner().into_parts();
                let _ = file.set_len(part.flushed_len);
                let _ = std::io::Seek::seek(&mut file, std::io::SeekFrom::End(0));
                let mut writer = LogWriter::append(file, part.flushed_len);
                let noted = writer
                    .write(&header, bytemuck::bytes_of(&event))
                    .and_then(|_| writer.get_mut().sync_data());
                if noted.is_err() {
                    let _ = writer.get_mut().set_len(part.flushed_len);
                }
                noted
            }
            StopReason::Reserve { .. } => part
                .writer
                .write(&header, bytemuck::bytes_of(&event))
                .and_then(|_| part.writer.flush())
                .and_then(|()| part.writer.get_ref().get_ref().sync_data()),
        };
        tracing::error!(
            "stopped logging to {} after {} records: {reason}; every later frame is counted as lost{}",
            part.path.display(),
            self.records,
            if noted.is_ok() {
                " (noted in the log)"
            } else {
                ""
            }
        );
        self.stopped = Some(reason);
    }

    /// Frames found lost so far, by topic (gaps, and frames offered after the
    /// recorder stopped).
    pub fn lost(&self) -> &BTreeMap<TopicId, u64> {
        &self.lost
    }

    /// Records and bytes written by this recorder.
    pub fn written(&self) -> (u64, u64) {
        (self.records, self.bytes)
    }
}

/// The header of an event record written now.
fn event_record() -> RecordHeader {
    let now = stack::clock::monotonic_ns();
    let header = FrameHeader {
        publish_time_ns: now,
        ..FrameHeader::default()
    };
    RecordHeader::of(TopicId::Event as u16, &header, now)
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if let Some(part) = self.part.as_mut() {
            // At exit the sync happens here: the sync thread may not outlive us.
            let synced = part
                .writer
                .flush()
                .and_then(|()| part.writer.get_ref().get_ref().sync_data());
            if let Err(error) = synced {
                tracing::error!("flushing the log at exit: {error}");
            }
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
    /// Where the walk began.
    read_from: u64,
}

impl Scan {
    /// Walks the log at `path`, from `checkpoint` on if it describes the file.
    fn of(path: &Path, checkpoint: Option<&Checkpoint>) -> Result<Self> {
        let mut reader = LogReader::open(path)?;
        let header = *reader.header();
        let (mut newest, mut records) = (BTreeMap::new(), 0);
        if let Some(checkpoint) = checkpoint.filter(|c| c.describes(path)) {
            reader
                .seek_to(checkpoint.len)
                .with_context(|| format!("reading {}", path.display()))?;
            newest = checkpoint.newest();
            records = checkpoint.records;
        }
        let read_from = reader.offset();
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
            // Newer than any a checkpoint has.
            let mut stats = BTreeMap::new();
            read_stats_keys(path, &recent, &mut stats)?;
            newest.extend(stats);
        }
        Ok(Self {
            header,
            valid_len: end,
            torn_bytes,
            records,
            newest,
            read_from,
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

/// The file a logger writes, as [`choose_file`] chose it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Choice {
    /// The file.
    pub path: PathBuf,
    /// True to continue it (a logger of the same match wrote it).
    pub append: bool,
    /// Where a restarted logger will look for it (with a match only).
    pub pointer: Option<Pointer>,
    /// Where the predecessor's part stood at its last flush, when continuing it.
    pub checkpoint: Option<Checkpoint>,
}

/// Where the logger of the stack under `prefix` writes, and whether it continues a file:
/// `token` names the match (the supervisor's process and start), `None` without one.
/// A match's logger continues the part its predecessor wrote last.
pub fn choose_file(directory: &Path, run_dir: &Path, prefix: &str, token: Option<&str>) -> Choice {
    let pointer = token.map(|token| Pointer {
        file: run_dir.join("logger-file"),
        token: token.to_owned(),
    });
    if let Some(pointer) = &pointer
        && let Ok(text) = std::fs::read_to_string(&pointer.file)
        && let mut lines = text.lines()
        && lines.next() == Some(pointer.token.as_str())
        && let Some(path) = lines.next().map(PathBuf::from)
        && path.is_file()
    {
        // A checkpoint that does not parse is only a slower restart.
        let checkpoint = lines
            .next()
            .and_then(|line| serde_json::from_str(line).ok());
        return Choice {
            path,
            append: true,
            pointer: Some(pointer.clone()),
            checkpoint,
        };
    }
    let stamp = stack::clock::utc_stamp();
    let mut path = directory.join(format!("{prefix}-{stamp}.sslog"));
    let mut n = 1;
    while path.exists() {
        path = directory.join(format!("{prefix}-{stamp}-{n}.sslog"));
        n += 1;
    }
    if let Some(pointer) = &pointer {
        let _ = std::fs::create_dir_all(run_dir);
        pointer.point_at(&path, None);
    }
    Choice {
        path,
        append: false,
        pointer,
        checkpoint: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::{Entry, LogReader};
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
                let offer =
                    recorder.offer(TopicId::World, 0, &frame_header(n, 1_000 + n), &world(n), 5);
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
            let offer =
                recorder.offer(TopicId::World, 0, &frame_header(n, 1_000 + n), &world(n), 6);
            assert_eq!(offer, expected, "frame {n}");
        }
        recorder.offer(TopicId::World, 0, &frame_header(15, 1_015), &world(15), 7);
        assert_eq!(recorder.lost().get(&TopicId::World), Some(&3));
        // A restarted publisher starts its count anew: no loss.
        recorder.offer(TopicId::World, 0, &frame_header(0, 2_000), &world(0), 8);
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

    /// Every event record of the log at `path`.
    fn events(path: &Path) -> Vec<LoggerEvent> {
        let mut reader = LogReader::open(path).expect("open");
        let mut events = Vec::new();
        while let Some(entry) = reader.next_entry().expect("read") {
            if let Entry::Record {
                header, payload, ..
            } = entry
                && header.topic == TopicId::Event as u16
            {
                events.push(*bytemuck::from_bytes::<LoggerEvent>(payload));
            }
        }
        events
    }

    fn kinds(path: &Path) -> Vec<Option<EventKind>> {
        events(path)
            .iter()
            .map(|e| EventKind::from_repr(e.kind))
            .collect()
    }

    #[test]
    fn lost_frames_of_huge_sequence_gaps_saturate() {
        let dir = tempfile::tempdir().expect("dir");
        let (mut recorder, _) =
            Recorder::open(&dir.path().join("g.sslog"), false, &LoggerConfig::default())
                .expect("open");
        // Twice from 0 to the last sequence number, the publisher restarting between.
        for (n, sequence) in [0, u64::MAX, 0, u64::MAX].into_iter().enumerate() {
            let header = frame_header(sequence, 1_000 + n as u64);
            recorder.offer(TopicId::World, 0, &header, &world(0), 5);
        }
        assert_eq!(recorder.lost().get(&TopicId::World), Some(&u64::MAX));
    }

    /// Writes worlds `0..flushed` and flushes (a checkpoint), then worlds up to
    /// `written`, which reach the file as the recorder closes but no checkpoint does.
    fn log_of_a_match(logs: &Path, run: &Path, flushed: u64, written: u64) -> PathBuf {
        let choice = choose_file(logs, run, "c", Some("match"));
        let (mut recorder, _) =
            Recorder::open(&choice.path, false, &LoggerConfig::default()).expect("open");
        recorder.follow_with(choice.pointer.clone().expect("a match"));
        for n in 0..written {
            if n == flushed {
                recorder.flush();
            }
            let offer =
                recorder.offer(TopicId::World, 0, &frame_header(n, 1_000 + n), &world(n), 5);
            assert_eq!(offer, Offer::Written);
        }
        choice.path
    }

    #[test]
    fn a_restarted_logger_reads_only_what_followed_the_last_flush() {
        let dir = tempfile::tempdir().expect("dir");
        let (logs, run) = (dir.path().join("logs"), dir.path().join("run"));
        let path = log_of_a_match(&logs, &run, 50, 60);
        let full = Scan::of(&path, None).expect("full walk");

        let again = choose_file(&logs, &run, "c", Some("match"));
        assert!(again.append);
        let checkpoint = again.checkpoint.clone().expect("a checkpoint");
        let (mut recorder, opened) = Recorder::open_after(
            &again.path,
            true,
            Some(&checkpoint),
            &LoggerConfig::default(),
        )
        .expect("resume");
        assert_eq!(opened.read_from, checkpoint.len);
        assert!(opened.read_from > full.read_from);
        assert_eq!(opened.records, full.records);
        // Frames from before the checkpoint and after it are both known.
        for (n, offer) in [
            (45, Offer::Duplicate),
            (59, Offer::Duplicate),
            (60, Offer::Written),
        ] {
            let got = recorder.offer(TopicId::World, 0, &frame_header(n, 1_000 + n), &world(n), 6);
            assert_eq!(got, offer, "world {n}");
        }
    }

    #[test]
    fn a_checkpoint_of_another_file_is_not_used() {
        let dir = tempfile::tempdir().expect("dir");
        let (logs, run) = (dir.path().join("logs"), dir.path().join("run"));
        let path = log_of_a_match(&logs, &run, 50, 60);
        // The same bytes in another file (a copy put back): walked from the start.
        let copy = path.with_extension("copy");
        std::fs::copy(&path, &copy).expect("copy");
        std::fs::rename(&copy, &path).expect("put back");
        let full = Scan::of(&path, None).expect("full walk");
        let again = choose_file(&logs, &run, "c", Some("match"));
        let (_, opened) = Recorder::open_after(
            &again.path,
            true,
            again.checkpoint.as_ref(),
            &LoggerConfig::default(),
        )
        .expect("resume");
        assert_eq!(opened.read_from, FILE_HEADER_LEN as u64);
        assert_eq!(opened.records, full.records);
    }

    #[test]
    fn a_full_disk_stops_the_log_cleanly_and_counts_what_it_lost() {
        let config = LoggerConfig::default();
        let (mut recorder, opened) =
            Recorder::open(Path::new("/dev/full"), false, &config).expect("opened");
        assert!(!opened.resumed);
        assert!(
            matches!(recorder.stopped(), Some(StopReason::WriteFailed(error)) if error.contains("flushing")),
            "{:?}",
            recorder.stopped()
        );
        assert_eq!(recorder.path(), None);
        for n in 0..5 {
            let offer =
                recorder.offer(TopicId::World, 0, &frame_header(n, 1_000 + n), &world(n), 5);
            assert_eq!(offer, Offer::Lost);
        }
        // History offered again is still known as such, not lost twice.
        let offer = recorder.offer(TopicId::World, 0, &frame_header(4, 1_004), &world(4), 6);
        assert_eq!(offer, Offer::Duplicate);
        assert_eq!(recorder.lost().get(&TopicId::World), Some(&5));
        recorder.flush();
    }

    #[test]
    fn the_free_space_reserve_stops_the_log_with_a_note_and_keeps_every_record() {
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("r.sslog");
        let roomy = LoggerConfig {
            min_free_mb: 0,
            ..LoggerConfig::default()
        };
        {
            let (mut recorder, _) = Recorder::open(&path, false, &roomy).expect("open");
            for n in 0..20 {
                let offer =
                    recorder.offer(TopicId::World, 0, &frame_header(n, 1_000 + n), &world(n), 5);
                assert_eq!(offer, Offer::Written);
            }
        }
        let free_mb = crate::disk::free_bytes(dir.path()).expect("statvfs") >> 20;
        let tight = LoggerConfig {
            min_free_mb: free_mb + 1_000_000,
            ..LoggerConfig::default()
        };
        let (mut recorder, opened) = Recorder::open(&path, true, &tight).expect("resume");
        assert!(opened.resumed);
        assert!(
            matches!(recorder.stopped(), Some(StopReason::Reserve { .. })),
            "{:?}",
            recorder.stopped()
        );
        let offer = recorder.offer(TopicId::World, 0, &frame_header(20, 1_020), &world(20), 6);
        assert_eq!(offer, Offer::Lost);
        assert_eq!(recorder.lost().get(&TopicId::World), Some(&1));
        drop(recorder);

        let summary = Summary::of_file(&path).expect("inspect");
        assert_eq!(summary.topics[&TopicId::World].records, 20);
        assert!(summary.damage.is_empty() && summary.torn_tail.is_none());
        assert_eq!(summary.stopped, Some(1));
        assert_eq!(
            kinds(&path),
            [EventKind::Created, EventKind::Resumed, EventKind::Stopped].map(Some)
        );
    }

    #[test]
    fn a_long_log_is_cut_into_parts_and_a_restart_continues_the_last() {
        let dir = tempfile::tempdir().expect("dir");
        let run = dir.path().join("run");
        let logs = dir.path().join("logs");
        // Parts of 1 MB (the configuration allows 16 and more): one 3.9 MB camera frame
        // fills a part.
        let config = LoggerConfig {
            camera_every: 1,
            max_file_mb: 1,
            min_free_mb: 0,
            ..LoggerConfig::default()
        };
        let mut camera: Box<ipc_types::CameraFrame> = bytemuck::zeroed_box();
        camera.set_rgb8_layout(1280, 1024);
        camera.pixels.fill(7);
        let mut offer_camera = |recorder: &mut Recorder, n: u64| {
            camera.header = frame_header(n, 1_000 + n);
            recorder.offer(
                TopicId::Camera,
                0,
                &camera.header,
                bytemuck::bytes_of(camera.as_ref()),
                n,
            )
        };
        let choice = choose_file(&logs, &run, "m", Some("match"));
        {
            let (mut recorder, _) =
                Recorder::open(&choice.path, choice.append, &config).expect("open");
            recorder.follow_with(choice.pointer.clone().expect("a match"));
            for n in 0..3 {
                assert_eq!(offer_camera(&mut recorder, n), Offer::Written);
            }
            assert_eq!(
                recorder
                    .path()
                    .and_then(crate::parts::part_of)
                    .map(|(_, n)| n),
                Some(4)
            );
        }
        // A restart of the same match continues part 4, and numbering goes on.
        let again = choose_file(&logs, &run, "m", Some("match"));
        assert!(again.append);
        assert_eq!(crate::parts::part_of(&again.path).map(|(_, n)| n), Some(4));
        {
            let (mut recorder, opened) =
                Recorder::open(&again.path, true, &config).expect("resume");
            assert!(opened.resumed);
            recorder.follow_with(again.pointer.clone().expect("a match"));
            // Part 4 is new: the history frames in part 3 are known as duplicates.
            assert_eq!(offer_camera(&mut recorder, 2), Offer::Duplicate);
            assert_eq!(offer_camera(&mut recorder, 3), Offer::Written);
        }
        let set = crate::parts::log_set(&again.path).expect("set");
        assert_eq!(set.len(), 5, "{set:?}");
        assert_eq!(set[0], choice.path);
        let frames: Vec<u64> = set
            .iter()
            .map(|part| {
                Summary::of_file(part)
                    .expect("part")
                    .topics
                    .get(&TopicId::Camera)
                    .map_or(0, |t| t.records)
            })
            .collect();
        assert_eq!(frames, vec![1, 1, 1, 1, 0]);
        assert_eq!(
            kinds(&set[0]),
            [EventKind::Created, EventKind::Continued].map(Some)
        );
        assert_eq!(
            kinds(&set[3]),
            [EventKind::Created, EventKind::Resumed, EventKind::Continued].map(Some)
        );
        assert_eq!(events(&set[4])[0].count, 5);
        let whole = Summary::of_set(&set).expect("inspect the set");
        assert_eq!(whole.parts, 5);
        assert_eq!(whole.topics[&TopicId::Camera].records, 4);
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
                recorder.offer(
                    TopicId::Camera,
                    0,
                    &header,
                    bytemuck::bytes_of(camera.as_ref()),
                    0,
                ) == Offer::Written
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
        let Choice {
            path: first,
            append,
            ..
        } = choose_file(&logs, &run, "p", Some("match-1"));
        assert!(!append);
        std::fs::create_dir_all(&logs).expect("dir");
        std::fs::write(&first, b"x").expect("file");
        let again = choose_file(&logs, &run, "p", Some("match-1"));
        assert_eq!((again.path, again.append), (first.clone(), true));
        let Choice {
            path: second,
            append,
            ..
        } = choose_file(&logs, &run, "p", Some("match-2"));
        assert!(!append);
        assert_ne!(second, first);
        let Choice {
            path: lone, append, ..
        } = choose_file(&logs, &run, "p", None);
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
    }
}
