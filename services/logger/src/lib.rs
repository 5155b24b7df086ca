//! The logger: every topic to an append-only, crash-safe log of framed records; the
//! log inspected, replayed into the topics, and exchanged with the league's
//! `SSL_LOG_FILE` format.
//!
//! - [`format`]: the file layout (file header, records with topic, sequence, times,
//!   length and CRC-32 checksums), [`format::LogWriter`] and [`format::LogReader`],
//!   which reads up to the last complete record and reports a torn tail, never
//!   misreading it.
//! - [`payload`]: which topic a record holds, and frames to payloads and back.
//! - [`recorder`]: what the stage does with each frame: camera decimation, buffered
//!   writes flushed every `flush_interval_ms`, and going on with the same file after a
//!   restart, dropping the history frames it already has and counting lost ones;
//!   stopping cleanly at a full disk or the free-space reserve.
//! - [`disk`]: `fdatasync` and the free space, measured off the stage's thread.
//! - [`parts`]: the numbered files a long log is cut into, read as one set.
//! - [`inspect`]: topics, counts, time span, gaps, checksum errors, torn tail.
//! - [`league_log`]: export to and import from the league's `SSL_LOG_FILE` (gzipped or not).
//! - [`replay`]: publishes a log back into the topics of a stack (the one part with
//!   IPC), and [`replay::Schedule`], the pure timing of it.
//!
//! The binary `logger` is the stage (`logger run`, the default, which the supervisor
//! starts) and the offline tools: `logger inspect FILE`, `logger export FILE OUT`,
//! `logger import FILE OUT`. `supervisor replay FILE` plays a log back.

#![forbid(unsafe_code)]

pub mod disk;
pub mod format;
pub mod inspect;
pub mod league_log;
pub mod parts;
pub mod payload;
pub mod recorder;
pub mod replay;

pub use format::{Entry, FileHeader, LogReader, LogWriter, RecordHeader, Tail};
pub use inspect::Summary;
pub use payload::{EventKind, LoggerEvent, TopicId};
pub use recorder::{LoggerConfig, Offer, Recorder};
