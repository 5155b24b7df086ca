//! Importing the league's logs (`SSL_LOG_FILE`) from arbitrary bytes and from damaged
//! logs: it never panics; a bad file is an error naming its byte offset; the records
//! before a torn tail import as they would without it; and the imported frames keep
//! the order of the file's receive times, however far apart they are. Exporting a log
//! of garbage frames gives a league log of whole records.

use std::io::Cursor;

use field::Field;
use ipc_types::{DetectionFrame, GeometryFrame, RefereeFrame};
use logger::league_log::{ImportReport, detection_packet, geometry_packet, import};
use logger::{Entry, FileHeader, LogReader, RecordHeader};
use proptest::prelude::*;
use ssl_proto::Message;
use ssl_proto::log_file::{LogWriter, MessageType};

fn field() -> Field {
    field::FieldConfig::default().field()
}

/// A referee message the decoder takes.
fn referee_payload(counter: u32) -> Vec<u8> {
    let mut referee: RefereeFrame = bytemuck::Zeroable::zeroed();
    referee.packet_timestamp_us = 1_700_000_000_200_000;
    referee.command = 1;
    referee.command_counter = counter;
    referee.next_command = ipc_types::NO_COMMAND;
    referee.yellow.max_allowed_bots = 6;
    referee.blue.max_allowed_bots = 6;
    ssl_proto::encode::referee_message(&referee).encode_to_vec()
}

/// A wrapper packet with one ball at `x` m, which the decoder takes.
fn detection_payload(x: f32) -> Vec<u8> {
    let mut frame: DetectionFrame = bytemuck::Zeroable::zeroed();
    frame.ball_count = 1;
    frame.balls[0].position = [x, -0.25];
    frame.balls[0].confidence = 0.8;
    let header = FileHeader {
        layout_version: ipc_types::LAYOUT_VERSION,
        created_unix_ns: 1_700_000_000_000_000_000,
        created_monotonic_ns: 0,
        camera_every: 0,
    };
    detection_packet(&frame, &header).encode_to_vec()
}

fn geometry_payload() -> Vec<u8> {
    let mut geometry: GeometryFrame = bytemuck::Zeroable::zeroed();
    geometry.field = field().size;
    geometry.set_ball_model(&ipc_types::BallModel::default());
    geometry_packet(&geometry).encode_to_vec()
}

/// One league record: its receive time, type and payload.
type Record = (i64, MessageType, Vec<u8>);

fn any_time() -> impl Strategy<Value = i64> {
    prop_oneof![
        Just(0),
        Just(-1),
        Just(i64::MAX),
        Just(i64::MIN),
        1_700_000_000_000_000_000..1_700_000_100_000_000_000i64,
        any::<i64>(),
    ]
}

/// Records the importer takes (referee, detections, geometry), messages it rejects
/// (random bytes as vision or referee), and types it skips.
fn record() -> impl Strategy<Value = Record> {
    let bytes = || proptest::collection::vec(any::<u8>(), 0..120);
    (
        any_time(),
        prop_oneof![
            any::<u32>().prop_map(|c| (MessageType::Refbox2013, referee_payload(c))),
            (-4.0f32..4.0).prop_map(|x| (MessageType::Vision2014, detection_payload(x))),
            Just((MessageType::Vision2014, geometry_payload())),
            bytes().prop_map(|b| (MessageType::Vision2014, b)),
            bytes().prop_map(|b| (MessageType::Refbox2013, b)),
            (any::<i32>(), bytes()).prop_map(|(t, b)| (MessageType::from(t), b)),
        ],
    )
        .prop_map(|(time, (kind, payload))| (time, kind, payload))
}

/// The league log of `records`, and where each record ends.
fn league_log(records: &[Record]) -> (Vec<u8>, Vec<usize>) {
    let mut writer = LogWriter::new(Vec::new()).expect("header");
    let mut ends = Vec::new();
    for (time, kind, payload) in records {
        writer.write(*time, *kind, payload).expect("record");
        ends.push(writer.offset() as usize);
    }
    (writer.into_inner(), ends)
}

/// What an import wrote: topic, sequence, and each frame's bytes after its header (the
/// header holds times on this machine's clock).
fn imported(bytes: Vec<u8>) -> Vec<(u16, u64, Vec<u8>)> {
    let header_len = size_of::<ipc_types::FrameHeader>();
    frames(bytes)
        .into_iter()
        .map(|(header, payload)| {
            let body = payload.get(header_len..).unwrap_or_default().to_vec();
            (header.topic, header.sequence, body)
        })
        .collect()
}

fn frames(bytes: Vec<u8>) -> Vec<(RecordHeader, Vec<u8>)> {
    let mut reader = LogReader::new(Cursor::new(bytes)).expect("an import writes a log");
    let mut out = Vec::new();
    while let Some(entry) = reader.next_entry().expect("an import writes a valid log") {
        match entry {
            Entry::Record {
                header, payload, ..
            } => out.push((header, payload.to_vec())),
            Entry::Corrupt(corruption) => panic!("an import wrote damage: {corruption}"),
        }
    }
    out
}

/// A report without its torn tail, to compare with an import of the records before it.
fn counts(report: &ImportReport) -> ImportReport {
    ImportReport {
        torn_tail: None,
        ..report.clone()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_bytes_import_or_give_an_error_naming_the_offset(
        with_header in any::<bool>(),
        bytes in proptest::collection::vec(any::<u8>(), 0..1_500),
    ) {
        let mut log = if with_header { league_log(&[]).0 } else { Vec::new() };
        log.extend(&bytes);
        match import(log.as_slice(), Vec::new(), &field()) {
            Ok((_, out)) => {
                let _ = frames(out);
            }
            Err(error) => {
                let error = format!("{error:#}");
                prop_assert!(error.contains("offset"), "{error}");
            }
        }
    }

    #[test]
    fn a_torn_league_log_imports_every_record_before_the_tear(
        records in proptest::collection::vec(record(), 1..12),
        cut in any::<u16>(),
    ) {
        let (log, ends) = league_log(&records);
        let cut = 16 + usize::from(cut) % (log.len() - 15);
        let whole = ends.iter().filter(|&&end| end <= cut).count();
        let (torn, torn_out) = match import(&log[..cut], Vec::new(), &field()) {
            Ok(done) => done,
            Err(error) => {
                // Only a bad size field is fatal; the records were written whole.
                return Err(TestCaseError::fail(format!("{error:#}")));
            }
        };
        let (prefix, _) = league_log(&records[..whole]);
        let (clean, clean_out) = import(prefix.as_slice(), Vec::new(), &field()).expect("valid");
        prop_assert_eq!(counts(&torn), counts(&clean));
        prop_assert_eq!(torn.torn_tail.is_some(), cut != ends[..whole].last().copied().unwrap_or(16));
        prop_assert_eq!(imported(torn_out), imported(clean_out));
    }

    #[test]
    fn a_damaged_league_log_imports_or_names_the_offset_and_keeps_what_came_before(
        records in proptest::collection::vec(record(), 1..12),
        at in any::<u16>(),
        damage in proptest::collection::vec(any::<u8>(), 1..40),
        insert in any::<bool>(),
    ) {
        let (mut log, ends) = league_log(&records);
        let at = usize::from(at) % log.len();
        if insert {
            log.splice(at..at, damage.iter().copied());
        } else {
            let end = (at + damage.len()).min(log.len());
            log[at..end].copy_from_slice(&damage[..end - at]);
        }
        match import(log.as_slice(), Vec::new(), &field()) {
            Ok((_, out)) => {
                let whole = ends.iter().filter(|&&end| end <= at).count();
                if at >= 16 {
                    let (prefix, _) = league_log(&records[..whole]);
                    let (_, before) = import(prefix.as_slice(), Vec::new(), &field()).expect("valid");
                    let before = imported(before);
                    let after = imported(out);
                    prop_assert!(after.len() >= before.len());
                    prop_assert_eq!(&after[..before.len()], &before[..]);
                }
            }
            Err(error) => {
                let error = format!("{error:#}");
                prop_assert!(error.contains("offset"), "{error}");
            }
        }
    }

    #[test]
    fn any_log_of_garbage_frames_exports_a_league_log_of_whole_records(
        created in (any::<u64>(), any::<u64>()),
        records in proptest::collection::vec(
            (
                prop_oneof![Just(3u16), Just(4), Just(6), any::<u16>()],
                any::<u64>(),
                proptest::collection::vec(any::<u8>(), 0..600),
            ),
            0..10,
        ),
    ) {
        let header = FileHeader {
            layout_version: ipc_types::LAYOUT_VERSION,
            created_unix_ns: created.0,
            created_monotonic_ns: created.1,
            camera_every: 0,
        };
        let mut writer = logger::LogWriter::create(Vec::new(), &header).expect("header");
        for (topic, publish_time_ns, payload) in &records {
            let record = RecordHeader { topic: *topic, publish_time_ns: *publish_time_ns, ..RecordHeader::default() };
            writer.write(&record, payload).expect("record");
        }
        let reader = LogReader::new(Cursor::new(writer.into_inner())).expect("log");
        let (report, league) = logger::league_log::export([reader], Vec::new()).expect("export");
        let written = report.vision + report.referee;
        prop_assert_eq!(written + report.skipped + report.bad, records.len() as u64);
        let mut reader = ssl_proto::log_file::LogReader::new(league.as_slice()).expect("league log");
        let mut read = 0;
        while reader.next_record().expect("whole records").is_some() {
            read += 1;
        }
        prop_assert_eq!(read, written);
    }

    #[test]
    fn imported_frames_keep_the_order_of_any_receive_times(
        mut times in proptest::collection::vec(any_time(), 1..12),
    ) {
        times.sort_unstable();
        let published = publish_times(&times);
        prop_assert_eq!(published.len(), times.len());
        prop_assert!(published.windows(2).all(|w| w[0] <= w[1]), "{:?} from {:?}", published, times);
    }
}

/// The publish times an import gives referee messages received at `times`.
fn publish_times(times: &[i64]) -> Vec<u64> {
    let records: Vec<Record> = times
        .iter()
        .enumerate()
        .map(|(i, &time)| (time, MessageType::Refbox2013, referee_payload(i as u32)))
        .collect();
    let (log, _) = league_log(&records);
    let (_, out) = import(log.as_slice(), Vec::new(), &field()).expect("valid");
    frames(out).iter().map(|(h, _)| h.publish_time_ns).collect()
}

#[test]
fn receive_times_far_apart_import_in_order_instead_of_wrapping() {
    // Unchecked, i64::MAX after -5 overflows the time base (debug) or wraps to the
    // clamp at 0, before the first frame (release).
    let times = publish_times(&[-5, i64::MAX]);
    assert!(times[0] < times[1], "{times:?}");
    // One received 2^62 ns before the first is clamped to the start of the timeline;
    // unchecked, its difference wraps to 2^62 ns after it.
    let times = publish_times(&[i64::MAX, -(1 << 62)]);
    assert_eq!(times[1], 0, "{times:?}");
    // The receive times the property test first shrank to.
    let times = publish_times(&[i64::MIN, 1_700_000_000_000_000_000, i64::MAX]);
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
}
