//! The log file format: a file header, then framed records, each checksummed.
//!
//! All integers are little-endian (the frames inside are the machine's own `#[repr(C)]`
//! layouts, which are little-endian on every platform the stack runs on).
//!
//! ## File header (48 bytes)
//!
//! | bytes  | content |
//! | ------ | ------- |
//! | 0..8   | magic, the ASCII text `SSLSTLOG` |
//! | 8..12  | `u32` format version, [`FORMAT_VERSION`] |
//! | 12..16 | `u32` frame layout version ([`ipc_types::LAYOUT_VERSION`]) of the frames inside |
//! | 16..24 | `u64` unix time when the file was created, ns |
//! | 24..32 | `u64` `CLOCK_MONOTONIC` at the same moment, ns (maps record times to unix time) |
//! | 32..36 | `u32` camera decimation: every Nth camera frame was logged, 0 = none |
//! | 36..44 | reserved, zero |
//! | 44..48 | `u32` CRC-32 (IEEE, as `crc32fast`) of bytes 0..44 |
//!
//! ## Record (64-byte header, then the payload)
//!
//! | bytes  | content |
//! | ------ | ------- |
//! | 0..4   | sync, the ASCII text `SREC` |
//! | 4..6   | `u16` topic ([`crate::TopicId`]) |
//! | 6..8   | `u16` flags, zero |
//! | 8..12  | `u32` payload length, bytes |
//! | 12..16 | `u32` CRC-32 of the payload |
//! | 16..24 | `u64` sequence number (the publisher's) |
//! | 24..32 | `u64` camera frame id |
//! | 32..40 | `u64` capture time, `CLOCK_MONOTONIC` ns |
//! | 40..48 | `u64` publish time, `CLOCK_MONOTONIC` ns |
//! | 48..56 | `u64` when the logger took the frame, `CLOCK_MONOTONIC` ns |
//! | 56..60 | reserved, zero |
//! | 60..64 | `u32` CRC-32 of bytes 0..60 |
//!
//! The header carries its own checksum, so a length is only believed when its header
//! checks out. The payload is the frame's bytes as published with its trailing zero
//! bytes left out (camera frames: only the rows of the image), see [`crate::payload`].
//!
//! ## Reading a damaged file
//!
//! A writer killed mid-record leaves a prefix of that record: [`LogReader`] yields every
//! complete record and then reports the rest as a torn tail ([`Tail::Torn`], with the
//! bytes lost), never as a record. A record whose payload fails its checksum is reported
//! ([`Entry::Corrupt`]) and skipped by its length; a header that fails its checksum is
//! reported and the reader searches forward for the next valid record header.

use std::fs::File;
use std::io::{self, BufReader, Read, Seek, SeekFrom, Write};
use std::path::Path;

/// The 8 bytes every log starts with.
pub const MAGIC: [u8; 8] = *b"SSLSTLOG";
/// This version of the format.
pub const FORMAT_VERSION: u32 = 1;
/// Bytes of the file header.
pub const FILE_HEADER_LEN: usize = 48;
/// Bytes of a record header.
pub const RECORD_HEADER_LEN: usize = 64;
/// The 4 bytes every record starts with.
pub const SYNC: [u8; 4] = *b"SREC";
/// The largest payload a record may have: the largest frame (a camera frame).
pub const MAX_PAYLOAD_LEN: usize = size_of::<ipc_types::CameraFrame>();

/// What went wrong reading a log; offsets count bytes from the start of the file.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// Reading or writing failed.
    #[error("log I/O error at byte offset {offset}: {source}")]
    Io {
        /// Where.
        offset: u64,
        /// What the OS said.
        #[source]
        source: io::Error,
    },
    /// The file is shorter than its header.
    #[error(
        "not a complete log: the file has {len} bytes, less than the {FILE_HEADER_LEN}-byte file header"
    )]
    TruncatedHeader {
        /// The file's length.
        len: u64,
    },
    /// The file does not start with [`MAGIC`].
    #[error(
        "not a log of this stack: bytes 0..8 are {found:?}, expected \"SSLSTLOG\" \
         (league SSL_LOG_FILE logs are read by `logger import`)"
    )]
    BadMagic {
        /// The first 8 bytes.
        found: String,
    },
    /// The file header fails its checksum.
    #[error(
        "corrupt file header: checksum at byte offset 44 is {found:#010x}, the header's bytes give {computed:#010x}"
    )]
    HeaderChecksum {
        /// Stored.
        found: u32,
        /// Computed.
        computed: u32,
    },
    /// Another format version.
    #[error(
        "unsupported log format version {version} at byte offset 8 (this build reads version {FORMAT_VERSION})"
    )]
    UnsupportedVersion {
        /// Found.
        version: u32,
    },
}

fn io_at(offset: u64) -> impl FnOnce(io::Error) -> LogError {
    move |source| LogError::Io { offset, source }
}

/// The file header's content.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FileHeader {
    /// Frame layout version of the records.
    pub layout_version: u32,
    /// Unix time at creation, ns.
    pub created_unix_ns: u64,
    /// `CLOCK_MONOTONIC` at creation, ns.
    pub created_monotonic_ns: u64,
    /// Every Nth camera frame was logged; 0: none.
    pub camera_every: u32,
}

impl FileHeader {
    /// A header for a file created now.
    pub fn now(camera_every: u32) -> Self {
        let unix = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        Self {
            layout_version: ipc_types::LAYOUT_VERSION,
            created_unix_ns: unix,
            created_monotonic_ns: stack::clock::monotonic_ns(),
            camera_every,
        }
    }

    /// Refuses a log whose frames have another layout than this build's: their bytes
    /// would be read as the wrong fields.
    pub fn check_layout(&self) -> anyhow::Result<()> {
        if self.layout_version != ipc_types::LAYOUT_VERSION {
            anyhow::bail!(
                "the log's frames have layout version {}, this build's have version {}: replay or export it with the build that recorded it (`logger inspect` reads any)",
                self.layout_version,
                ipc_types::LAYOUT_VERSION
            );
        }
        Ok(())
    }

    /// Unix time, ns, of a `CLOCK_MONOTONIC` time of the recording; saturates at the
    /// ends of `i64` (the times are the file's, and may be anything).
    pub fn unix_ns(&self, monotonic_ns: u64) -> i64 {
        let unix = i128::from(self.created_unix_ns) + i128::from(monotonic_ns)
            - i128::from(self.created_monotonic_ns);
        unix.clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64
    }

    /// The header's 48 bytes.
    pub fn to_bytes(&self) -> [u8; FILE_HEADER_LEN] {
        let mut b = [0u8; FILE_HEADER_LEN];
        b[0..8].copy_from_slice(&MAGIC);
        b[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
        b[12..16].copy_from_slice(&self.layout_version.to_le_bytes());
        b[16..24].copy_from_slice(&self.created_unix_ns.to_le_bytes());
        b[24..32].copy_from_slice(&self.created_monotonic_ns.to_le_bytes());
        b[32..36].copy_from_slice(&self.camera_every.to_le_bytes());
        let crc = crc32fast::hash(&b[..44]);
        b[44..48].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Parses and checks a file header.
    pub fn parse(b: &[u8]) -> Result<Self, LogError> {
        if b.len() < FILE_HEADER_LEN {
            return Err(LogError::TruncatedHeader {
                len: b.len() as u64,
            });
        }
        if b[0..8] != MAGIC {
            return Err(LogError::BadMagic {
                found: String::from_utf8_lossy(&b[0..8]).into_owned(),
            });
        }
        let found = u32_at(b, 44);
        let computed = crc32fast::hash(&b[..44]);
        if found != computed {
            return Err(LogError::HeaderChecksum { found, computed });
        }
        let version = u32_at(b, 8);
        if version != FORMAT_VERSION {
            return Err(LogError::UnsupportedVersion { version });
        }
        Ok(Self {
            layout_version: u32_at(b, 12),
            created_unix_ns: u64_at(b, 16),
            created_monotonic_ns: u64_at(b, 24),
            camera_every: u32_at(b, 32),
        })
    }
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut bytes = [0u8; 8];
    bytes.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(bytes)
}

/// A record's header, without the length and checksums the writer computes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RecordHeader {
    /// A [`crate::TopicId`] number.
    pub topic: u16,
    /// The publisher's sequence number.
    pub sequence: u64,
    /// Id of the camera frame the frame derives from.
    pub camera_frame_id: u64,
    /// Capture time of that camera frame, `CLOCK_MONOTONIC` ns.
    pub capture_time_ns: u64,
    /// When the frame was published, `CLOCK_MONOTONIC` ns.
    pub publish_time_ns: u64,
    /// When the logger took it, `CLOCK_MONOTONIC` ns.
    pub logged_time_ns: u64,
}

impl RecordHeader {
    /// The header of a record of `topic` carrying a frame with `header`.
    pub fn of(topic: u16, header: &ipc_types::FrameHeader, logged_time_ns: u64) -> Self {
        Self {
            topic,
            sequence: header.sequence,
            camera_frame_id: header.camera_frame_id,
            capture_time_ns: header.capture_time_ns,
            publish_time_ns: header.publish_time_ns,
            logged_time_ns,
        }
    }

    /// The 64 header bytes of a record with this header and `payload`.
    pub fn to_bytes(&self, payload: &[u8]) -> [u8; RECORD_HEADER_LEN] {
        let mut b = [0u8; RECORD_HEADER_LEN];
        b[0..4].copy_from_slice(&SYNC);
        b[4..6].copy_from_slice(&self.topic.to_le_bytes());
        b[8..12].copy_from_slice(&(payload.len() as u32).to_le_bytes());
        b[12..16].copy_from_slice(&crc32fast::hash(payload).to_le_bytes());
        b[16..24].copy_from_slice(&self.sequence.to_le_bytes());
        b[24..32].copy_from_slice(&self.camera_frame_id.to_le_bytes());
        b[32..40].copy_from_slice(&self.capture_time_ns.to_le_bytes());
        b[40..48].copy_from_slice(&self.publish_time_ns.to_le_bytes());
        b[48..56].copy_from_slice(&self.logged_time_ns.to_le_bytes());
        let crc = crc32fast::hash(&b[..60]);
        b[60..64].copy_from_slice(&crc.to_le_bytes());
        b
    }
}

/// A record header that checked out: its fields, payload length and payload checksum.
#[derive(Clone, Copy, Debug)]
struct Parsed {
    header: RecordHeader,
    len: usize,
    crc: u32,
}

/// Parses 64 bytes as a record header; `None` unless sync, checksum and length hold.
fn parse_record_header(b: &[u8]) -> Option<Parsed> {
    if b.len() < RECORD_HEADER_LEN || b[0..4] != SYNC {
        return None;
    }
    if crc32fast::hash(&b[..60]) != u32_at(b, 60) {
        return None;
    }
    let len = u32_at(b, 8) as usize;
    if len > MAX_PAYLOAD_LEN {
        return None;
    }
    Some(Parsed {
        header: RecordHeader {
            topic: u16_at(b, 4),
            sequence: u64_at(b, 16),
            camera_frame_id: u64_at(b, 24),
            capture_time_ns: u64_at(b, 32),
            publish_time_ns: u64_at(b, 40),
            logged_time_ns: u64_at(b, 48),
        },
        len,
        crc: u32_at(b, 12),
    })
}

/// Writes records to any [`Write`] (wrap files in a [`std::io::BufWriter`]).
#[derive(Debug)]
pub struct LogWriter<W: Write> {
    inner: W,
    offset: u64,
}

impl<W: Write> LogWriter<W> {
    /// Starts a new log: writes the file header.
    pub fn create(mut inner: W, header: &FileHeader) -> io::Result<Self> {
        inner.write_all(&header.to_bytes())?;
        Ok(Self {
            inner,
            offset: FILE_HEADER_LEN as u64,
        })
    }

    /// Continues a log whose complete records end at `offset`.
    pub fn append(inner: W, offset: u64) -> Self {
        Self { inner, offset }
    }

    /// Writes one record; returns its length in bytes.
    pub fn write(&mut self, header: &RecordHeader, payload: &[u8]) -> io::Result<u64> {
        if payload.len() > MAX_PAYLOAD_LEN {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "payload of {} bytes exceeds the {MAX_PAYLOAD_LEN}-byte limit",
                    payload.len()
                ),
            ));
        }
        self.inner.write_all(&header.to_bytes(payload))?;
        self.inner.write_all(payload)?;
        let len = (RECORD_HEADER_LEN + payload.len()) as u64;
        self.offset += len;
        Ok(len)
    }

    /// Bytes of the log so far (what a reader will find once flushed).
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Flushes the underlying writer.
    pub fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }

    /// The underlying writer.
    pub fn get_ref(&self) -> &W {
        &self.inner
    }

    /// The underlying writer.
    pub fn get_mut(&mut self) -> &mut W {
        &mut self.inner
    }

    /// Gives back the underlying writer (unflushed).
    pub fn into_inner(self) -> W {
        self.inner
    }
}

/// Damage found while reading.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Corruption {
    /// A record whose payload fails its checksum; skipped by its (checked) length.
    PayloadChecksum {
        /// Where the record starts.
        offset: u64,
        /// Its topic number.
        topic: u16,
        /// Stored checksum.
        found: u32,
        /// Computed checksum.
        computed: u32,
    },
    /// Bytes that are no valid record header; the reader went on at the next one.
    BadBytes {
        /// Where they start.
        offset: u64,
        /// How many were skipped.
        len: u64,
    },
}

impl std::fmt::Display for Corruption {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::PayloadChecksum {
                offset,
                topic,
                found,
                computed,
            } => write!(
                f,
                "checksum error: record at byte offset {offset} (topic {topic}) stores {found:#010x}, its payload gives {computed:#010x}; skipped"
            ),
            Self::BadBytes { offset, len } => write!(
                f,
                "corrupt: {len} bytes at byte offset {offset} are no valid record header; skipped to the next record"
            ),
        }
    }
}

/// How the file ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tail {
    /// Right after a complete record (or the file header).
    Clean,
    /// In the middle of a record a writer did not finish.
    Torn {
        /// Where the unfinished record starts (the end of the complete ones).
        offset: u64,
        /// Bytes after it, lost.
        bytes: u64,
    },
}

/// One thing read from a log.
#[derive(Debug)]
pub enum Entry<'a> {
    /// A complete record whose checksums hold.
    Record {
        /// Where it starts.
        offset: u64,
        /// Its header.
        header: RecordHeader,
        /// Its payload (empty when read with [`LogReader::next_header`]).
        payload: &'a [u8],
    },
    /// Damage, skipped.
    Corrupt(Corruption),
}

/// Reads a log: every complete record, damage reported, then how the file ends.
pub struct LogReader<R> {
    inner: BufReader<R>,
    header: FileHeader,
    offset: u64,
    len: u64,
    payload: Vec<u8>,
    tail: Option<Tail>,
}

impl LogReader<File> {
    /// Opens a log file.
    pub fn open(path: &Path) -> anyhow::Result<Self> {
        use anyhow::Context as _;
        let file = File::open(path).with_context(|| format!("opening {}", path.display()))?;
        Self::new(file).with_context(|| format!("reading {}", path.display()))
    }
}

impl<R: Read + Seek> LogReader<R> {
    /// Reads and checks the file header.
    pub fn new(mut inner: R) -> Result<Self, LogError> {
        let len = inner.seek(SeekFrom::End(0)).map_err(io_at(0))?;
        inner.seek(SeekFrom::Start(0)).map_err(io_at(0))?;
        let mut inner = BufReader::with_capacity(1 << 20, inner);
        let mut head = [0u8; FILE_HEADER_LEN];
        let got = read_full(&mut inner, &mut head).map_err(io_at(0))?;
        let header = FileHeader::parse(&head[..got])?;
        Ok(Self {
            inner,
            header,
            offset: FILE_HEADER_LEN as u64,
            len,
            payload: Vec::new(),
            tail: None,
        })
    }

    /// The file header.
    pub fn header(&self) -> &FileHeader {
        &self.header
    }

    /// The file's length, bytes.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// True if the file holds only its header.
    pub fn is_empty(&self) -> bool {
        self.len <= FILE_HEADER_LEN as u64
    }

    /// Where the next record starts.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Goes on reading at `offset`, which must be where a record starts (the file's
    /// length at a flush: [`crate::recorder::Checkpoint`]).
    pub fn seek_to(&mut self, offset: u64) -> Result<(), LogError> {
        self.inner
            .seek(SeekFrom::Start(offset))
            .map_err(io_at(offset))?;
        self.offset = offset;
        self.tail = None;
        Ok(())
    }

    /// How the file ends; `None` until the reader got there.
    pub fn tail(&self) -> Option<Tail> {
        self.tail
    }

    /// The next record with its payload checked, or damage; `None` at the end (see
    /// [`LogReader::tail`]).
    pub fn next_entry(&mut self) -> Result<Option<Entry<'_>>, LogError> {
        self.advance(true)
    }

    /// Like [`LogReader::next_entry`] without reading payloads (empty in the entries, not
    /// checked): a fast walk over the records' headers.
    pub fn next_header(&mut self) -> Result<Option<Entry<'_>>, LogError> {
        self.advance(false)
    }

    fn advance(&mut self, payloads: bool) -> Result<Option<Entry<'_>>, LogError> {
        if self.tail.is_some() {
            return Ok(None);
        }
        let start = self.offset;
        let left = self.len - start;
        if left == 0 {
            self.tail = Some(Tail::Clean);
            return Ok(None);
        }
        if left < RECORD_HEADER_LEN as u64 {
            self.tail = Some(Tail::Torn {
                offset: start,
                bytes: left,
            });
            return Ok(None);
        }
        let mut head = [0u8; RECORD_HEADER_LEN];
        read_exact_at(&mut self.inner, &mut head, start)?;
        let Some(parsed) = parse_record_header(&head) else {
            return self.resync(start).map(Some);
        };
        let end = start + (RECORD_HEADER_LEN + parsed.len) as u64;
        if end > self.len {
            self.tail = Some(Tail::Torn {
                offset: start,
                bytes: left,
            });
            return Ok(None);
        }
        self.offset = end;
        if !payloads {
            self.inner
                .seek_relative(parsed.len as i64)
                .map_err(io_at(start))?;
            return Ok(Some(Entry::Record {
                offset: start,
                header: parsed.header,
                payload: &[],
            }));
        }
        self.payload.resize(parsed.len, 0);
        read_exact_at(
            &mut self.inner,
            &mut self.payload,
            start + RECORD_HEADER_LEN as u64,
        )?;
        let computed = crc32fast::hash(&self.payload);
        if computed != parsed.crc {
            return Ok(Some(Entry::Corrupt(Corruption::PayloadChecksum {
                offset: start,
                topic: parsed.header.topic,
                found: parsed.crc,
                computed,
            })));
        }
        Ok(Some(Entry::Record {
            offset: start,
            header: parsed.header,
            payload: &self.payload,
        }))
    }

    /// The header at `start` is invalid: finds the next valid one and reports the bytes
    /// in between (to the end of the file if there is none).
    fn resync(&mut self, start: u64) -> Result<Entry<'static>, LogError> {
        let mut window = vec![0u8; 1 << 16];
        let mut base = start + 1;
        self.inner
            .seek(SeekFrom::Start(base))
            .map_err(io_at(base))?;
        loop {
            let want = ((self.len - base) as usize).min(window.len());
            if want < RECORD_HEADER_LEN {
                break;
            }
            read_full(&mut self.inner, &mut window[..want]).map_err(io_at(base))?;
            let found = (0..=want - RECORD_HEADER_LEN).find(|&i| {
                window[i..i + 4] == SYNC
                    && parse_record_header(&window[i..i + RECORD_HEADER_LEN]).is_some()
            });
            if let Some(i) = found {
                let next = base + i as u64;
                self.inner
                    .seek(SeekFrom::Start(next))
                    .map_err(io_at(next))?;
                self.offset = next;
                return Ok(Entry::Corrupt(Corruption::BadBytes {
                    offset: start,
                    len: next - start,
                }));
            }
            // Keep the last bytes: a header may straddle two windows.
            base += (want - RECORD_HEADER_LEN + 1) as u64;
            self.inner
                .seek(SeekFrom::Start(base))
                .map_err(io_at(base))?;
        }
        self.offset = self.len;
        self.tail = Some(Tail::Clean);
        Ok(Entry::Corrupt(Corruption::BadBytes {
            offset: start,
            len: self.len - start,
        }))
    }
}

fn read_exact_at<R: Read>(reader: &mut R, buf: &mut [u8], offset: u64) -> Result<(), LogError> {
    reader.read_exact(buf).map_err(io_at(offset))
}

/// Reads as many bytes as `buf` holds, fewer only at the end of input.
pub(crate) fn read_full<R: Read>(reader: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn header() -> FileHeader {
        FileHeader {
            layout_version: 2,
            created_unix_ns: 1_700_000_000_000_000_000,
            created_monotonic_ns: 5_000,
            camera_every: 3,
        }
    }

    fn record(n: u64) -> (RecordHeader, Vec<u8>) {
        let header = RecordHeader {
            topic: (n % 5) as u16 + 1,
            sequence: n,
            camera_frame_id: 100 + n,
            capture_time_ns: 1_000 * n,
            publish_time_ns: 1_000 * n + 7,
            logged_time_ns: 1_000 * n + 9,
        };
        let payload = (0..(n as usize * 7) % 23)
            .map(|i| (i as u8) ^ (n as u8))
            .collect();
        (header, payload)
    }

    fn small_log(count: u64) -> (Vec<u8>, Vec<u64>) {
        let mut writer = LogWriter::create(Vec::new(), &header()).expect("header");
        let mut ends = vec![writer.offset()];
        for n in 0..count {
            let (h, p) = record(n);
            writer.write(&h, &p).expect("write");
            ends.push(writer.offset());
        }
        (writer.into_inner(), ends)
    }

    type Read = (Vec<(RecordHeader, Vec<u8>)>, Vec<Corruption>, Tail);

    fn read_all(bytes: &[u8]) -> Result<Read, LogError> {
        let mut reader = LogReader::new(Cursor::new(bytes))?;
        assert_eq!(*reader.header(), header());
        let (mut records, mut damage) = (Vec::new(), Vec::new());
        while let Some(entry) = reader.next_entry()? {
            match entry {
                Entry::Record {
                    header, payload, ..
                } => records.push((header, payload.to_vec())),
                Entry::Corrupt(c) => damage.push(c),
            }
        }
        Ok((records, damage, reader.tail().expect("at the end")))
    }

    #[test]
    fn round_trip() {
        let (bytes, ends) = small_log(12);
        assert_eq!(*ends.last().expect("end") as usize, bytes.len());
        let (records, damage, tail) = read_all(&bytes).expect("read");
        assert_eq!(records.len(), 12);
        for (n, got) in records.iter().enumerate() {
            assert_eq!(*got, record(n as u64));
        }
        assert!(damage.is_empty());
        assert_eq!(tail, Tail::Clean);
    }

    #[test]
    fn truncation_at_every_byte_reads_whole_records_then_reports_the_torn_tail() {
        let (bytes, ends) = small_log(6);
        for cut in 0..=bytes.len() {
            let result = read_all(&bytes[..cut]);
            if cut < FILE_HEADER_LEN {
                let error = result.expect_err("no header").to_string();
                assert!(error.contains("file header"), "{cut}: {error}");
                continue;
            }
            let (records, damage, tail) = result.expect("readable");
            let complete = ends.iter().filter(|&&end| end as usize <= cut).count() - 1;
            assert_eq!(records.len(), complete, "cut at {cut}");
            for (n, got) in records.iter().enumerate() {
                assert_eq!(*got, record(n as u64), "cut at {cut}");
            }
            assert!(damage.is_empty(), "cut at {cut}: {damage:?}");
            let last_end = ends[complete];
            if last_end as usize == cut {
                assert_eq!(tail, Tail::Clean, "cut at {cut}");
            } else {
                assert_eq!(
                    tail,
                    Tail::Torn {
                        offset: last_end,
                        bytes: cut as u64 - last_end
                    },
                    "cut at {cut}"
                );
            }
        }
    }

    #[test]
    fn a_flipped_payload_byte_is_a_checksum_error_and_the_rest_still_reads() {
        let (mut bytes, ends) = small_log(6);
        // Record 3 has a payload; flip its first byte.
        let at = ends[3] as usize + RECORD_HEADER_LEN;
        bytes[at] ^= 0xff;
        let (records, damage, tail) = read_all(&bytes).expect("read");
        assert_eq!(records.len(), 5);
        assert_eq!(damage.len(), 1);
        assert!(
            matches!(damage[0], Corruption::PayloadChecksum { offset, .. } if offset == ends[3]),
            "{damage:?}"
        );
        assert!(
            damage[0]
                .to_string()
                .contains(&format!("offset {}", ends[3]))
        );
        assert_eq!(tail, Tail::Clean);
    }

    #[test]
    fn a_damaged_header_is_skipped_to_the_next_record() {
        let (mut bytes, ends) = small_log(6);
        bytes[ends[2] as usize + 9] ^= 0x40; // the length field of record 2
        let (records, damage, tail) = read_all(&bytes).expect("read");
        assert_eq!(records.len(), 5);
        assert_eq!(
            damage,
            vec![Corruption::BadBytes {
                offset: ends[2],
                len: ends[3] - ends[2]
            }]
        );
        assert_eq!(records[2], record(3));
        assert_eq!(tail, Tail::Clean);
        // Garbage to the end of the file is damage, not a torn tail.
        let mut garbage = bytes[..ends[4] as usize].to_vec();
        garbage.extend(std::iter::repeat_n(0x55, 300));
        let (records, damage, _) = read_all(&garbage).expect("read");
        assert_eq!(records.len(), 3);
        assert_eq!(
            damage.last(),
            Some(&Corruption::BadBytes {
                offset: ends[4],
                len: 300
            })
        );
    }

    #[test]
    fn wrong_files_give_errors_naming_what_is_wrong() {
        let error = read_all(b"SSL_LOG_FILE\0\0\0\x01 and then some more bytes ...........")
            .expect_err("league log")
            .to_string();
        assert!(
            error.contains("SSLSTLOG") && error.contains("import"),
            "{error}"
        );
        let (mut bytes, _) = small_log(1);
        bytes[20] ^= 1;
        let error = read_all(&bytes).expect_err("header").to_string();
        assert!(
            error.contains("file header") && error.contains("offset 44"),
            "{error}"
        );
        let mut other = header().to_bytes();
        other[8] = 9;
        let crc = crc32fast::hash(&other[..44]);
        other[44..48].copy_from_slice(&crc.to_le_bytes());
        let error = read_all(&other).expect_err("version").to_string();
        assert!(error.contains("version 9"), "{error}");
    }

    #[test]
    fn header_walk_sees_the_same_records() {
        let (bytes, ends) = small_log(9);
        let mut reader = LogReader::new(Cursor::new(&bytes[..bytes.len() - 3])).expect("open");
        let mut offsets = Vec::new();
        while let Some(entry) = reader.next_header().expect("walk") {
            if let Entry::Record { offset, .. } = entry {
                offsets.push(offset);
            }
        }
        assert_eq!(offsets, ends[..8].to_vec());
        assert_eq!(
            reader.tail(),
            Some(Tail::Torn {
                offset: ends[8],
                bytes: ends[9] - ends[8] - 3
            })
        );
    }

    #[test]
    fn unix_time_follows_the_monotonic_clock() {
        let h = header();
        assert_eq!(h.unix_ns(5_000), 1_700_000_000_000_000_000);
        assert_eq!(h.unix_ns(6_000), 1_700_000_000_000_001_000);
    }
}
