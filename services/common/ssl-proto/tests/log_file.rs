//! The log file format: round trip, torn tails, bad headers, hand-made logs.

use ssl_proto::Message;
use ssl_proto::log_file::{
    FILE_HEADER_LEN, LogError, LogReader, LogRecord, LogWriter, MAX_PAYLOAD_SIZE, MessageType,
    RECORD_HEADER_LEN,
};
use ssl_proto::referee::Referee;
use ssl_proto::vision::SslWrapperPacket;

mod common;
use common::{REFEREE, WRAPPER, join};

fn sample_records() -> Vec<LogRecord> {
    vec![
        LogRecord {
            receive_time_ns: 1_700_000_000_000_000_000,
            message_type: MessageType::Vision2014,
            payload: join(WRAPPER),
        },
        LogRecord {
            receive_time_ns: 1_700_000_000_016_000_000,
            message_type: MessageType::Refbox2013,
            payload: join(REFEREE),
        },
        LogRecord {
            receive_time_ns: -1,
            message_type: MessageType::Blank,
            payload: Vec::new(),
        },
        LogRecord {
            receive_time_ns: 7,
            message_type: MessageType::Other(42),
            payload: b"xyz".to_vec(),
        },
    ]
}

fn write_log(records: &[LogRecord]) -> Vec<u8> {
    let mut writer = LogWriter::new(Vec::new()).expect("header");
    for record in records {
        writer.write_record(record).expect("record");
    }
    writer.into_inner()
}

fn read_all(bytes: &[u8]) -> Result<Vec<LogRecord>, LogError> {
    LogReader::new(bytes)?.collect()
}

#[test]
fn round_trip() {
    let records = sample_records();
    let bytes = write_log(&records);
    let expected_len: usize = 16 + records.iter().map(|r| 16 + r.payload.len()).sum::<usize>();
    assert_eq!(bytes.len(), expected_len);
    let read = read_all(&bytes).expect("read");
    assert_eq!(read, records);

    let packet = SslWrapperPacket::decode(read[0].payload.as_slice()).expect("vision");
    assert_eq!(packet.detection.expect("detection").frame_number, 300);
    let referee = Referee::decode(read[1].payload.as_slice()).expect("referee");
    assert_eq!(referee.blue.name, "TIGERs Mannheim");
}

#[test]
fn every_truncation_reads_whole_records_then_stops_or_reports_a_torn_tail() {
    let records = sample_records();
    let bytes = write_log(&records);
    // Start offset of each record, and the end of the file.
    let mut starts = vec![FILE_HEADER_LEN as usize];
    for record in &records {
        let last = starts.last().copied().expect("non-empty");
        starts.push(last + RECORD_HEADER_LEN as usize + record.payload.len());
    }

    for cut in 0..=bytes.len() {
        let cut_bytes = &bytes[..cut];
        if cut < FILE_HEADER_LEN as usize {
            match LogReader::new(cut_bytes) {
                Err(LogError::TruncatedHeader { len }) => assert_eq!(len, cut as u64),
                other => panic!("cut at {cut}: expected a truncated header, got {other:?}"),
            }
            continue;
        }
        let mut reader = LogReader::new(cut_bytes).expect("whole header");
        let whole = starts[1..].iter().filter(|&&end| end <= cut).count();
        for (i, expected) in records[..whole].iter().enumerate() {
            let record = reader.next_record();
            assert_eq!(
                record.as_ref().ok().and_then(Option::as_ref),
                Some(expected),
                "cut at {cut}: record {i}: {record:?}"
            );
        }
        let tail = reader.next_record();
        if starts.contains(&cut) {
            assert!(
                matches!(tail, Ok(None)),
                "cut at {cut} is a record boundary: {tail:?}"
            );
        } else {
            let start = starts[whole];
            match tail {
                Err(LogError::TruncatedRecord {
                    offset,
                    available,
                    needed,
                }) => {
                    assert_eq!(offset, start as u64, "cut at {cut}");
                    assert_eq!(available, (cut - start) as u64, "cut at {cut}");
                    assert!(needed > available, "cut at {cut}");
                }
                other => panic!("cut at {cut}: expected a torn tail, got {other:?}"),
            }
        }
    }
}

#[test]
fn iterator_stops_after_a_torn_tail() {
    let bytes = write_log(&sample_records());
    let cut = &bytes[..bytes.len() - 1];
    let items: Vec<_> = LogReader::new(cut).expect("header").collect();
    assert_eq!(items.len(), 4);
    assert!(items[..3].iter().all(Result::is_ok));
    let err = items[3].as_ref().expect_err("torn tail");
    assert!(err.to_string().contains("torn tail"), "{err}");
}

#[test]
fn bad_header_names_the_offset() {
    let mut bytes = write_log(&[]);
    bytes[11] = b'F'; // "SSL_LOG_FILF"
    let err = LogReader::new(bytes.as_slice()).expect_err("bad magic");
    assert!(
        matches!(
            err,
            LogError::BadMagic {
                offset: 11,
                found: b'F',
                expected: b'E'
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("offset 11"), "{err}");

    // A short file with the wrong bytes is a bad header, not a short one.
    let err = LogReader::new(&b"GIF8"[..]).expect_err("bad magic");
    assert!(
        matches!(err, LogError::BadMagic { offset: 0, .. }),
        "{err:?}"
    );

    let err = LogReader::new(&b"SSL_LOG"[..]).expect_err("short");
    assert!(
        matches!(err, LogError::TruncatedHeader { len: 7 }),
        "{err:?}"
    );
    assert!(err.to_string().contains("offset 7"), "{err}");
}

#[test]
fn unknown_version_names_the_offset() {
    let mut bytes = write_log(&[]);
    bytes[12..16].copy_from_slice(&2i32.to_be_bytes());
    let err = LogReader::new(bytes.as_slice()).expect_err("bad version");
    assert!(
        matches!(
            err,
            LogError::UnsupportedVersion {
                offset: 12,
                version: 2
            }
        ),
        "{err:?}"
    );
    let message = err.to_string();
    assert!(
        message.contains("version 2") && message.contains("offset 12"),
        "{message}"
    );
}

#[test]
fn negative_or_absurd_payload_sizes_are_refused() {
    let records = sample_records();
    let bytes = write_log(&records[..1]);
    let second = bytes.len() as u64;
    for size in [-1i32, i32::MIN, MAX_PAYLOAD_SIZE as i32 + 1, i32::MAX] {
        let mut log = bytes.clone();
        log.extend_from_slice(&0i64.to_be_bytes());
        log.extend_from_slice(&3i32.to_be_bytes());
        log.extend_from_slice(&size.to_be_bytes());
        log.extend_from_slice(&[0; 64]);
        let mut reader = LogReader::new(log.as_slice()).expect("header");
        assert_eq!(
            reader.next_record().expect("first record"),
            Some(records[0].clone())
        );
        let err = reader.next_record().expect_err("bad size");
        match &err {
            LogError::BadPayloadSize {
                offset,
                size_offset,
                size: found,
            } => {
                assert_eq!(*offset, second);
                assert_eq!(*size_offset, second + 12);
                assert_eq!(*found, size);
            }
            other => panic!("size {size}: {other:?}"),
        }
        assert!(
            err.to_string()
                .contains(&format!("byte offset {}", second + 12)),
            "{err}"
        );
    }
}

#[test]
fn writer_refuses_oversized_payloads() {
    let mut writer = LogWriter::new(Vec::new()).expect("header");
    let payload = vec![0; MAX_PAYLOAD_SIZE + 1];
    let err = writer
        .write(0, MessageType::Unknown, &payload)
        .expect_err("too large");
    assert!(matches!(err, LogError::PayloadTooLarge { .. }), "{err:?}");
    assert_eq!(writer.offset(), FILE_HEADER_LEN);
    // The largest allowed payload is fine.
    writer
        .write(0, MessageType::Unknown, &payload[1..])
        .expect("at the cap");
}

#[test]
fn hand_made_log_reads() {
    let bytes: Vec<u8> = [
        &b"SSL_LOG_FILE"[..],
        &[0x00, 0x00, 0x00, 0x01], // version 1
        // record 1: 1_700_000_000_123_456_789 ns, type 3 (referee), 5 bytes
        &[0x17, 0x97, 0x9C, 0xFE, 0x3D, 0x85, 0xCD, 0x15],
        &[0x00, 0x00, 0x00, 0x03],
        &[0x00, 0x00, 0x00, 0x05],
        b"hello",
        // record 2: 256 ns, type 4 (vision 2014), empty
        &[0, 0, 0, 0, 0, 0, 0x01, 0x00],
        &[0x00, 0x00, 0x00, 0x04],
        &[0x00, 0x00, 0x00, 0x00],
        // record 3: -2 ns, type 0x0102 (unknown to this crate), 1 byte
        &[0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFE],
        &[0x00, 0x00, 0x01, 0x02],
        &[0x00, 0x00, 0x00, 0x01],
        &[0xAB],
    ]
    .concat();
    let records = read_all(&bytes).expect("read");
    assert_eq!(
        records,
        [
            LogRecord {
                receive_time_ns: 1_700_000_000_123_456_789,
                message_type: MessageType::Refbox2013,
                payload: b"hello".to_vec(),
            },
            LogRecord {
                receive_time_ns: 256,
                message_type: MessageType::Vision2014,
                payload: Vec::new(),
            },
            LogRecord {
                receive_time_ns: -2,
                message_type: MessageType::Other(258),
                payload: vec![0xAB],
            },
        ]
    );
    // The writer produces exactly the same bytes.
    assert_eq!(write_log(&records), bytes);
}

#[test]
fn message_type_numbers() {
    let known = [
        (0, MessageType::Blank),
        (1, MessageType::Unknown),
        (2, MessageType::Vision2010),
        (3, MessageType::Refbox2013),
        (4, MessageType::Vision2014),
        (5, MessageType::VisionTracker2020),
        (6, MessageType::Index2021),
    ];
    for (number, message_type) in known {
        assert_eq!(MessageType::from(number), message_type);
        assert_eq!(i32::from(message_type), number);
    }
    for number in [-1, 7, 1000] {
        assert_eq!(MessageType::from(number), MessageType::Other(number));
        assert_eq!(i32::from(MessageType::from(number)), number);
    }
}
