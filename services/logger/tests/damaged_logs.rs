//! The log reader on arbitrary bytes and on damaged logs: it never panics, every
//! complete record before the damage is still read, no record is made up, and what is
//! wrong is named (see the `format` module's "Reading a damaged file"). The summary
//! (`logger inspect`) reads the same logs, including valid records of garbage frames.

use std::io::Cursor;

use logger::format::{Corruption, FILE_HEADER_LEN, LogError};
use logger::{Entry, FileHeader, LogReader, LogWriter, LoggerEvent, RecordHeader, Summary, Tail};
use proptest::prelude::*;

/// A record as written: where it starts and ends, its header and payload.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Written {
    start: u64,
    end: u64,
    header: RecordHeader,
    payload: Vec<u8>,
}

/// What reading a whole log gave.
#[derive(Debug)]
struct Read {
    records: Vec<(u64, RecordHeader, Vec<u8>)>,
    damage: Vec<Corruption>,
    tail: Tail,
}

fn file_header() -> FileHeader {
    FileHeader {
        layout_version: ipc_types::LAYOUT_VERSION,
        created_unix_ns: 1_700_000_000_000_000_000,
        created_monotonic_ns: 5_000,
        camera_every: 1,
    }
}

fn write_log(header: &FileHeader, records: &[(RecordHeader, Vec<u8>)]) -> (Vec<u8>, Vec<Written>) {
    let mut writer = LogWriter::create(Vec::new(), header).expect("header");
    let mut written = Vec::new();
    for (record, payload) in records {
        let start = writer.offset();
        writer.write(record, payload).expect("record");
        written.push(Written {
            start,
            end: writer.offset(),
            header: *record,
            payload: payload.clone(),
        });
    }
    (writer.into_inner(), written)
}

/// Reads every entry of `bytes`; fails the test if the reader does not end (each entry
/// must move it forward).
fn read_all(bytes: &[u8]) -> Result<Read, LogError> {
    let mut reader = LogReader::new(Cursor::new(bytes))?;
    let (mut records, mut damage) = (Vec::new(), Vec::new());
    let mut entries = 0;
    while let Some(entry) = reader.next_entry()? {
        entries += 1;
        assert!(entries <= bytes.len(), "the reader does not move on");
        match entry {
            Entry::Record {
                offset,
                header,
                payload,
            } => records.push((offset, header, payload.to_vec())),
            Entry::Corrupt(corruption) => {
                assert!(!corruption.to_string().is_empty());
                damage.push(corruption);
            }
        }
    }
    let tail = reader.tail().expect("at the end, the tail is known");
    // The header walk goes over the same file without reading payloads.
    let mut walk = LogReader::new(Cursor::new(bytes))?;
    let mut walked = 0;
    while walk.next_header()?.is_some() {
        walked += 1;
        assert!(walked <= bytes.len(), "the header walk does not move on");
    }
    assert_eq!(walk.tail(), Some(tail));
    Ok(Read {
        records,
        damage,
        tail,
    })
}

/// A u64 at the extremes as often as in between.
fn extreme() -> impl Strategy<Value = u64> {
    prop_oneof![
        Just(0),
        Just(1),
        Just(u64::MAX),
        Just(u64::MAX - 1),
        Just(1 << 63),
        0..1_000u64,
        any::<u64>(),
    ]
}

fn record_header() -> impl Strategy<Value = RecordHeader> {
    (
        prop_oneof![0..16u16, any::<u16>()],
        extreme(),
        extreme(),
        extreme(),
        extreme(),
        extreme(),
    )
        .prop_map(
            |(topic, sequence, camera_frame_id, capture_time_ns, publish_time_ns, logged)| {
                RecordHeader {
                    topic,
                    sequence,
                    camera_frame_id,
                    capture_time_ns,
                    publish_time_ns,
                    logged_time_ns: logged,
                }
            },
        )
}

/// A record with any header: a payload of random bytes, or (for the logger's events)
/// an event of any kind with counts at the extremes.
fn record() -> impl Strategy<Value = (RecordHeader, Vec<u8>)> {
    (
        record_header(),
        proptest::collection::vec(any::<u8>(), 0..200),
        prop_oneof![Just(None), (0..4u32, extreme(), extreme()).prop_map(Some)],
    )
        .prop_map(|(mut header, payload, event)| match event {
            Some((kind, count, bytes)) => {
                header.topic = 0;
                let event = LoggerEvent {
                    kind,
                    count,
                    bytes,
                    ..LoggerEvent::default()
                };
                (header, bytemuck::bytes_of(&event).to_vec())
            }
            None => (header, payload),
        })
}

/// Damage done to a log: at a position given as a fraction of its length.
#[derive(Clone, Debug)]
enum Damage {
    Flip { at: u16, xor: u8 },
    Truncate { at: u16 },
    Insert { at: u16, bytes: Vec<u8> },
    Overwrite { at: u16, bytes: Vec<u8> },
}

fn damage() -> impl Strategy<Value = Damage> {
    let bytes = || proptest::collection::vec(any::<u8>(), 1..100);
    prop_oneof![
        (any::<u16>(), 1..=255u8).prop_map(|(at, xor)| Damage::Flip { at, xor }),
        any::<u16>().prop_map(|at| Damage::Truncate { at }),
        (any::<u16>(), bytes()).prop_map(|(at, bytes)| Damage::Insert { at, bytes }),
        (any::<u16>(), bytes()).prop_map(|(at, bytes)| Damage::Overwrite { at, bytes }),
    ]
}

impl Damage {
    /// Damages `log`; returns the damaged byte range of the original (empty at the
    /// position of an insertion; to the end for a truncation).
    fn apply(&self, log: &mut Vec<u8>) -> (usize, usize) {
        let position = |at: u16, len: usize| usize::from(at) * len / usize::from(u16::MAX);
        match self {
            Self::Flip { at, xor } => {
                let at = position(*at, log.len() - 1);
                log[at] ^= xor;
                (at, at + 1)
            }
            Self::Truncate { at } => {
                let at = position(*at, log.len());
                let len = log.len();
                log.truncate(at);
                (at, len)
            }
            Self::Insert { at, bytes } => {
                let at = position(*at, log.len());
                log.splice(at..at, bytes.iter().copied());
                (at, at)
            }
            Self::Overwrite { at, bytes } => {
                let at = position(*at, log.len() - 1);
                let end = (at + bytes.len()).min(log.len());
                log[at..end].copy_from_slice(&bytes[..end - at]);
                (at, end)
            }
        }
    }
}

/// True if `records` are some of `written`, in order, each exactly as written.
fn made_up_none(records: &[(u64, RecordHeader, Vec<u8>)], written: &[Written]) -> bool {
    let mut rest = written.iter();
    records
        .iter()
        .all(|(_, header, payload)| rest.any(|w| w.header == *header && w.payload == *payload))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_bytes_give_records_or_an_error_naming_what_is_wrong(
        with_header in any::<bool>(),
        bytes in proptest::collection::vec(any::<u8>(), 0..2_000),
    ) {
        let mut log = if with_header { file_header().to_bytes().to_vec() } else { Vec::new() };
        log.extend(&bytes);
        match read_all(&log) {
            Ok(read) => {
                prop_assert!(log.len() >= FILE_HEADER_LEN);
                // Whatever was found lies inside the file, in order.
                let mut at = FILE_HEADER_LEN as u64;
                for (offset, _, _) in &read.records {
                    prop_assert!(*offset >= at && *offset < log.len() as u64);
                    at = *offset;
                }
                if let Tail::Torn { offset, bytes } = read.tail {
                    prop_assert_eq!(offset + bytes, log.len() as u64);
                }
            }
            Err(error) => prop_assert!(!error.to_string().is_empty()),
        }
    }

    #[test]
    fn a_damaged_log_still_reads_every_record_outside_the_damage_and_makes_up_none(
        records in proptest::collection::vec(record(), 1..16),
        damage in damage(),
    ) {
        let (mut log, written) = write_log(&file_header(), &records);
        let (from, to) = damage.apply(&mut log);
        let read = match read_all(&log) {
            Ok(read) => read,
            Err(error) => {
                // Only a damaged file header makes the file unreadable.
                prop_assert!(from < FILE_HEADER_LEN, "{error}");
                return Ok(());
            }
        };
        prop_assert!(made_up_none(&read.records, &written), "{:?}", read.records);
        // Every record ending before the damage comes first, as written.
        let before: Vec<&Written> = written.iter().filter(|w| w.end as usize <= from).collect();
        prop_assert!(read.records.len() >= before.len());
        for (w, (offset, header, payload)) in before.iter().zip(&read.records) {
            prop_assert_eq!((w.start, &w.header, &w.payload), (*offset, header, payload));
        }
        if from >= FILE_HEADER_LEN {
            // Every record the damage did not touch is read: the reader skips a bad
            // payload by its length and searches past a bad header for the next one.
            let untouched = written.iter().filter(|w| {
                let (start, end) = (w.start as usize, w.end as usize);
                if let Damage::Truncate { .. } = damage {
                    end <= from
                } else if from == to {
                    end <= from || start >= from
                } else {
                    end <= from || start >= to
                }
            });
            for w in untouched {
                prop_assert!(
                    read.records.iter().any(|(_, h, p)| *h == w.header && *p == w.payload),
                    "record at {} lost: {:?}",
                    w.start,
                    read.damage
                );
            }
        }
        if let Damage::Truncate { .. } = damage {
            prop_assert_eq!(read.records.len(), before.len());
            prop_assert!(read.damage.is_empty(), "{:?}", read.damage);
            let last_end = before.last().map_or(FILE_HEADER_LEN as u64, |w| w.end);
            let expected = if last_end as usize == from {
                Tail::Clean
            } else {
                Tail::Torn { offset: last_end, bytes: from as u64 - last_end }
            };
            prop_assert_eq!(read.tail, expected);
        }
    }

    #[test]
    fn the_summary_of_any_log_never_panics_and_counts_what_the_reader_reads(
        records in proptest::collection::vec(record(), 0..24),
        damage in proptest::option::of(damage()),
    ) {
        let (mut log, _) = write_log(&file_header(), &records);
        if let Some(damage) = &damage {
            damage.apply(&mut log);
        }
        let Ok(read) = read_all(&log) else {
            return Ok(());
        };
        let reader = LogReader::new(Cursor::new(&log)).expect("read before");
        let summary = Summary::of_reader(reader).expect("read before");
        prop_assert_eq!(summary.records, read.records.len() as u64);
        let _ = (summary.lost(), summary.span_ns(), summary.to_json(), summary.to_string());
        prop_assert!(summary.topics.values().all(|t| t.first_publish_ns <= t.last_publish_ns));
    }
}

/// The summary of a log of `records`.
fn summary_of(records: &[(RecordHeader, Vec<u8>)]) -> Summary {
    let (log, _) = write_log(&file_header(), records);
    Summary::of_reader(LogReader::new(Cursor::new(log)).expect("log")).expect("summary")
}

/// One stream's records of `sequences`, one topic's.
fn stream(
    topic: logger::TopicId,
    sequences: &[u64],
    publish_time_ns: u64,
) -> Vec<(RecordHeader, Vec<u8>)> {
    sequences
        .iter()
        .map(|&sequence| {
            let header = RecordHeader {
                topic: topic as u16,
                sequence,
                publish_time_ns,
                ..RecordHeader::default()
            };
            (header, vec![1])
        })
        .collect()
}

/// The sequences of one stream and the lost frames the summary counts in them.
fn lost_in(sequences: &[u64]) -> (u64, u64) {
    let summary = summary_of(&stream(logger::TopicId::World, sequences, 1_000));
    let world = &summary.topics[&logger::TopicId::World];
    (world.lost, world.publisher_restarts)
}

#[test]
fn a_sequence_after_u64_max_is_a_restart_not_an_overflow() {
    // Unchecked, last + 1 overflows (debug) or wraps to 0 and counts 5 lost (release).
    assert_eq!(lost_in(&[u64::MAX, 5]), (0, 1));
    assert_eq!(lost_in(&[u64::MAX - 2, u64::MAX]), (1, 0));
}

#[test]
fn lost_frames_summing_past_u64_max_saturate() {
    // Two gaps of nearly 2^64 each, a restart between them.
    let (lost, restarts) = lost_in(&[0, u64::MAX, 0, u64::MAX]);
    assert_eq!((lost, restarts), (u64::MAX, 1));
}

#[test]
fn logger_events_counting_past_u64_max_saturate() {
    let event = |kind: logger::EventKind, count: u64, bytes: u64| {
        let header = RecordHeader::default();
        let event = LoggerEvent {
            kind: kind as u32,
            count,
            bytes,
            ..LoggerEvent::default()
        };
        (header, bytemuck::bytes_of(&event).to_vec())
    };
    let records = [
        event(logger::EventKind::Resumed, 0, u64::MAX),
        event(logger::EventKind::Resumed, 0, 7),
        event(logger::EventKind::Lost, u64::MAX, 0),
        event(logger::EventKind::Lost, 3, 0),
    ];
    let summary = summary_of(&records);
    assert_eq!(
        (summary.resumes, summary.torn_bytes_cut, summary.lost_events),
        (2, u64::MAX, u64::MAX)
    );
}

#[test]
fn lost_frames_over_topics_summing_past_u64_max_saturate() {
    let records: Vec<(RecordHeader, Vec<u8>)> = [logger::TopicId::World, logger::TopicId::Tasks]
        .into_iter()
        .flat_map(|topic| stream(topic, &[0, u64::MAX - 1], 0))
        .collect();
    let summary = summary_of(&records);
    assert_eq!(summary.lost(), u64::MAX);
}

#[test]
fn unix_time_of_any_monotonic_time_saturates_instead_of_wrapping() {
    let header = file_header();
    let created = header.created_unix_ns as i64;
    assert_eq!(header.unix_ns(5_000), created);
    assert_eq!(header.unix_ns(0), created - 5_000);
    // Unchecked, these overflow i64 (debug) or wrap to times before the recording.
    assert_eq!(header.unix_ns(u64::MAX), i64::MAX);
    assert_eq!(header.unix_ns(1 << 63), i64::MAX);
    let late = FileHeader {
        created_unix_ns: u64::MAX,
        created_monotonic_ns: 0,
        ..header
    };
    assert_eq!(late.unix_ns(0), i64::MAX);
    let early = FileHeader {
        created_unix_ns: 0,
        created_monotonic_ns: u64::MAX,
        ..header
    };
    assert_eq!(early.unix_ns(0), i64::MIN);
    // Later monotonic times are never earlier unix times.
    let times = [0, 1, 5_000, 1 << 62, i64::MAX as u64, 1 << 63, u64::MAX];
    for pair in times.windows(2) {
        assert!(
            header.unix_ns(pair[0]) <= header.unix_ns(pair[1]),
            "{pair:?}"
        );
    }
}
