//! A logger that goes on with a damaged file (`Recorder::open` with `append`): it never
//! panics, cuts off whatever follows the last complete record, keeps every record
//! before the damage, and notes the torn bytes it cut in a `Resumed` event.

use std::io::Cursor;

use logger::format::FILE_HEADER_LEN;
use logger::{
    Entry, EventKind, FileHeader, LogReader, LogWriter, LoggerConfig, LoggerEvent, RecordHeader,
    Recorder, Tail, TopicId,
};
use proptest::prelude::*;

fn records() -> impl Strategy<Value = Vec<(RecordHeader, Vec<u8>)>> {
    let topic = prop_oneof![
        Just(TopicId::World as u16),
        Just(TopicId::Stats as u16),
        Just(TopicId::Referee as u16),
        any::<u16>(),
    ];
    let record = (
        topic,
        any::<u64>(),
        any::<u64>(),
        proptest::collection::vec(any::<u8>(), 0..120),
    )
        .prop_map(|(topic, sequence, publish_time_ns, payload)| {
            let header = RecordHeader {
                topic,
                sequence,
                publish_time_ns,
                ..RecordHeader::default()
            };
            (header, payload)
        });
    proptest::collection::vec(record, 0..12)
}

/// How the file was left: cut short, garbage after it, or a byte flipped.
#[derive(Clone, Debug)]
enum Left {
    Cut(u16),
    Garbage(Vec<u8>),
    Flipped(u16),
}

fn left() -> impl Strategy<Value = Left> {
    prop_oneof![
        any::<u16>().prop_map(Left::Cut),
        proptest::collection::vec(any::<u8>(), 1..200).prop_map(Left::Garbage),
        any::<u16>().prop_map(Left::Flipped),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn a_resumed_damaged_log_keeps_what_came_before_and_ends_clean(
        records in records(),
        left in left(),
    ) {
        let config = LoggerConfig::default();
        let header = FileHeader {
            layout_version: ipc_types::LAYOUT_VERSION,
            created_unix_ns: 1_700_000_000_000_000_000,
            created_monotonic_ns: 0,
            camera_every: config.camera_every,
        };
        let mut writer = LogWriter::create(Vec::new(), &header).expect("header");
        let mut ends = Vec::new();
        for (record, payload) in &records {
            writer.write(record, payload).expect("record");
            ends.push(writer.offset() as usize);
        }
        let mut log = writer.into_inner();
        let from = match &left {
            Left::Cut(at) => {
                let at = FILE_HEADER_LEN + usize::from(*at) % (log.len() - FILE_HEADER_LEN + 1);
                log.truncate(at);
                at
            }
            Left::Garbage(bytes) => {
                let at = log.len();
                log.extend(bytes);
                at
            }
            Left::Flipped(at) => {
                let at = FILE_HEADER_LEN + usize::from(*at) % (log.len() - FILE_HEADER_LEN).max(1);
                if let Some(byte) = log.get_mut(at) {
                    *byte ^= 0x20;
                }
                at
            }
        };
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("match.sslog");
        std::fs::write(&path, &log).expect("write");
        let (recorder, opened) = Recorder::open(&path, true, &config).expect("resumed");
        prop_assert!(opened.resumed);
        drop(recorder);

        let bytes = std::fs::read(&path).expect("read");
        let mut reader = LogReader::new(Cursor::new(&bytes)).expect("log");
        let mut read = Vec::new();
        while let Some(entry) = reader.next_entry().expect("read") {
            if let Entry::Record { header, payload, .. } = entry {
                read.push((header, payload.to_vec()));
            }
        }
        prop_assert_eq!(reader.tail(), Some(Tail::Clean));
        // Every record that ended before the damage is still there, first.
        let before = ends.iter().filter(|&&end| end <= from).count();
        prop_assert!(read.len() > before);
        prop_assert_eq!(&read[..before], &records[..before]);
        // Last, the resumption, with the torn bytes it cut.
        let (last, payload) = read.last().expect("the event");
        prop_assert_eq!(last.topic, TopicId::Event as u16);
        let event: LoggerEvent = bytemuck::pod_read_unaligned(payload);
        prop_assert_eq!(event.kind, EventKind::Resumed as u32);
        prop_assert_eq!(event.bytes, opened.torn_bytes);
        if let Left::Cut(_) = left {
            let last_end = ends[..before].last().copied().unwrap_or(FILE_HEADER_LEN);
            prop_assert_eq!(opened.torn_bytes, (from - last_end) as u64);
        }
    }
}
