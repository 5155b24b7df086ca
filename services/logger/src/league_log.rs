//! The league's game logs (`SSL_LOG_FILE`, see [`ssl_proto::log_file`]) to and from
//! this stack's logs.
//!
//! **Export** writes detections and geometry as `SSL_WrapperPacket`s (message type 4,
//! `SSL_VISION_2014`) and referee frames as `Referee` messages (type 3,
//! `SSL_REFBOX_2013`), stamped with the unix time they were published (the log's file
//! header pairs the clocks). Millimetres on the wire; `t_capture` and `t_sent` in unix
//! seconds. Other topics have no league message and are left out (counted).
//!
//! **Import** reads such a file, gzipped or not (told by its first bytes), decodes every
//! vision and referee message with `ssl_proto::decode`'s checked decoders (the same
//! that judge the tracker's network packets) and writes detections, geometry and referee frames, on a monotonic
//! timeline that keeps the file's receive times apart as recorded. The result replays
//! into the tracker and strategy with `supervisor replay`. Type 2 (`SSL_VISION_2010`)
//! payloads are tried as wrapper packets too (the detection part is the same message);
//! other types are skipped and counted, bad messages rejected and counted with the
//! offset of their record, and a torn tail is reported.

use std::fmt;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

use anyhow::{Context as _, Result, bail};
use field::Field;
use ipc_types::{DetectionFrame, FrameHeader, GeometryFrame, RefereeFrame};
use ssl_proto::decode::{RefereeDecoder, VisionDecoder};
use ssl_proto::log_file::{self, LogError as LeagueError, MessageType};
use ssl_proto::vision::{SslDetectionFrame, SslWrapperPacket};
use ssl_proto::{Message, encode};

use crate::format::{Entry, FileHeader, LogReader, LogWriter, RecordHeader};
use crate::payload::{TopicId, decode, encode};

/// Errors kept word for word in a report; the rest are counted.
const ERRORS_KEPT: usize = 10;

fn unix_s(header: &FileHeader, monotonic_ns: u64) -> f64 {
    header.unix_ns(monotonic_ns) as f64 / 1e9
}

/// A detection frame as ssl-vision's wrapper packet.
pub fn detection_packet(frame: &DetectionFrame, header: &FileHeader) -> SslWrapperPacket {
    let mut detection = SslDetectionFrame::default();
    encode::fill_detection(
        &mut detection,
        frame,
        frame.header.camera_frame_id as u32,
        unix_s(header, frame.header.capture_time_ns),
        unix_s(header, frame.header.publish_time_ns),
    );
    SslWrapperPacket {
        detection: Some(detection),
        geometry: None,
    }
}

/// A geometry frame as ssl-vision's geometry packet.
pub fn geometry_packet(frame: &GeometryFrame) -> SslWrapperPacket {
    SslWrapperPacket {
        detection: None,
        geometry: Some(encode::geometry_data(frame)),
    }
}

/// What an export wrote.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ExportReport {
    /// Vision messages (detections and geometry).
    pub vision: u64,
    /// Referee messages.
    pub referee: u64,
    /// Records of other topics, which have no league message.
    pub skipped: u64,
    /// Records that failed to decode.
    pub bad: u64,
}

impl fmt::Display for ExportReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "exported {} vision and {} referee messages; {} records of other topics left out, {} bad records",
            self.vision, self.referee, self.skipped, self.bad
        )
    }
}

/// Writes the league messages of the log at `input` (every part of it,
/// [`crate::parts`]) as an SSL_LOG_FILE at `output` (gzipped if its name ends in
/// `.gz`).
pub fn export_file(input: &Path, output: &Path) -> Result<ExportReport> {
    let parts = crate::parts::log_set(input)?;
    let readers = parts
        .iter()
        .map(|part| LogReader::open(part))
        .collect::<Result<Vec<_>>>()?;
    let file = File::create(output).with_context(|| format!("creating {}", output.display()))?;
    let writer: Box<dyn Write> = if output.extension().is_some_and(|e| e == "gz") {
        Box::new(flate2::write::GzEncoder::new(
            BufWriter::new(file),
            flate2::Compression::default(),
        ))
    } else {
        Box::new(BufWriter::new(file))
    };
    let (report, writer) =
        export(readers, writer).with_context(|| format!("exporting {}", input.display()))?;
    finish(writer).with_context(|| format!("writing {}", output.display()))?;
    Ok(report)
}

fn finish(mut writer: Box<dyn Write>) -> std::io::Result<()> {
    writer.flush()
}

/// Exports a log (its parts in order) to any writer; gives the writer back
/// (unflushed). A part of another frame layout is refused.
pub fn export<R: Read + std::io::Seek, W: Write>(
    readers: impl IntoIterator<Item = LogReader<R>>,
    out: W,
) -> Result<(ExportReport, W)> {
    let mut writer = log_file::LogWriter::new(out)?;
    let mut report = ExportReport::default();
    for reader in readers {
        export_part(reader, &mut writer, &mut report)?;
    }
    Ok((report, writer.into_inner()))
}

fn export_part<R: Read + std::io::Seek, W: Write>(
    mut reader: LogReader<R>,
    writer: &mut log_file::LogWriter<W>,
    report: &mut ExportReport,
) -> Result<()> {
    let header = *reader.header();
    header.check_layout()?;
    while let Some(entry) = reader.next_entry()? {
        let Entry::Record {
            header: record,
            payload,
            ..
        } = entry
        else {
            report.bad += 1;
            continue;
        };
        let time = header.unix_ns(record.publish_time_ns);
        let message = match TopicId::from_u16(record.topic) {
            Some(TopicId::Detections) => decode::<DetectionFrame>(TopicId::Detections, payload)
                .map(|frame| {
                    (
                        MessageType::Vision2014,
                        detection_packet(&frame, &header).encode_to_vec(),
                    )
                }),
            Some(TopicId::Geometry) => {
                decode::<GeometryFrame>(TopicId::Geometry, payload).map(|frame| {
                    (
                        MessageType::Vision2014,
                        geometry_packet(&frame).encode_to_vec(),
                    )
                })
            }
            Some(TopicId::Referee) => {
                decode::<RefereeFrame>(TopicId::Referee, payload).map(|frame| {
                    (
                        MessageType::Refbox2013,
                        encode::referee_message(&frame).encode_to_vec(),
                    )
                })
            }
            _ => {
                report.skipped += 1;
                continue;
            }
        };
        match message {
            Ok((kind, bytes)) => {
                writer.write(time, kind, &bytes)?;
                match kind {
                    MessageType::Refbox2013 => report.referee += 1,
                    _ => report.vision += 1,
                }
            }
            Err(_) => report.bad += 1,
        }
    }
    Ok(())
}

/// What an import read and wrote.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ImportReport {
    /// Detection frames written.
    pub detections: u64,
    /// Geometry frames written.
    pub geometry: u64,
    /// Referee frames written.
    pub referee: u64,
    /// Records of types with no frame here (tracker packets, index, blank...).
    pub skipped: u64,
    /// Messages rejected by the decoders.
    pub rejected: u64,
    /// Balls and robots the decoder dropped from messages it took (each named in
    /// `errors` while there is room).
    pub dropped: u64,
    /// The first rejections, with the offset of their record.
    pub errors: Vec<String>,
    /// A torn tail: the unfinished record's description.
    pub torn_tail: Option<String>,
}

impl fmt::Display for ImportReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "imported {} detection, {} geometry and {} referee frames; {} records of other types skipped, {} rejected, {} balls and robots dropped",
            self.detections, self.geometry, self.referee, self.skipped, self.rejected, self.dropped
        )?;
        for error in &self.errors {
            write!(f, "\n  {error}")?;
        }
        if let Some(torn) = &self.torn_tail {
            write!(f, "\n{torn}")?;
        }
        Ok(())
    }
}

/// Opens a league log, gunzipping it if it starts with the gzip magic.
pub fn open_league(path: &Path) -> Result<Box<dyn Read>> {
    let mut file =
        BufReader::new(File::open(path).with_context(|| format!("opening {}", path.display()))?);
    let magic = {
        use std::io::BufRead;
        let buffer = file
            .fill_buf()
            .with_context(|| format!("reading {}", path.display()))?;
        buffer.len() >= 2 && buffer[0] == 0x1f && buffer[1] == 0x8b
    };
    Ok(if magic {
        Box::new(flate2::read::MultiGzDecoder::new(file))
    } else {
        Box::new(file)
    })
}

/// Imports the league log at `input` into a log at `output`; `field` bounds positions
/// until the log's own geometry arrives.
pub fn import_file(input: &Path, output: &Path, field: &Field) -> Result<ImportReport> {
    let reader = open_league(input)?;
    let file = File::create(output).with_context(|| format!("creating {}", output.display()))?;
    let (report, mut writer) = import(reader, BufWriter::new(file), field)
        .with_context(|| format!("importing {}", input.display()))?;
    writer
        .flush()
        .with_context(|| format!("writing {}", output.display()))?;
    Ok(report)
}

/// Per-topic sequence numbers of imported frames.
#[derive(Default)]
struct Sequences {
    detections: u64,
    geometry: u64,
    referee: u64,
}

/// Imports a league log from any reader into a log written to `out`.
pub fn import<R: Read, W: Write>(input: R, out: W, field: &Field) -> Result<(ImportReport, W)> {
    let mut reader = log_file::LogReader::new(input)?;
    let mut report = ImportReport::default();
    let mut vision = VisionDecoder::new(field);
    let mut referee = RefereeDecoder::new(field);
    let mut sequences = Sequences::default();
    let base_ns = stack::clock::monotonic_ns();
    let mut writer: Option<(LogWriter<W>, FileHeader)> = None;
    let mut out = Some(out);
    loop {
        let offset = reader.offset();
        let record = match reader.next_record() {
            Ok(Some(record)) => record,
            Ok(None) => break,
            Err(error @ LeagueError::TruncatedRecord { .. }) => {
                report.torn_tail = Some(error.to_string());
                break;
            }
            Err(error) => return Err(error.into()),
        };
        if writer.is_none() {
            let header = FileHeader {
                layout_version: ipc_types::LAYOUT_VERSION,
                created_unix_ns: record.receive_time_ns.max(0) as u64,
                created_monotonic_ns: base_ns,
                camera_every: 0,
            };
            let Some(out) = out.take() else {
                bail!("the output was already used");
            };
            writer = Some((LogWriter::create(out, &header)?, header));
        }
        let Some((writer, header)) = writer.as_mut() else {
            bail!("no output");
        };
        // In i128: the file's times may be any i64, and far apart.
        let received_ns = (i128::from(header.created_monotonic_ns)
            + i128::from(record.receive_time_ns)
            - i128::from(header.created_unix_ns))
        .clamp(0, i128::from(u64::MAX)) as u64;
        let reject = |report: &mut ImportReport, error: String| {
            report.rejected += 1;
            if report.errors.len() < ERRORS_KEPT {
                report
                    .errors
                    .push(format!("record at byte offset {offset}: {error}"));
            }
        };
        match record.message_type {
            MessageType::Vision2014 | MessageType::Vision2010 => {
                match vision.decode(&record.payload, received_ns) {
                    Ok(packet) => {
                        report.dropped += packet.dropped.len() as u64;
                        for error in &packet.dropped {
                            if report.errors.len() < ERRORS_KEPT {
                                report.errors.push(format!(
                                    "record at byte offset {offset}: dropped {error}"
                                ));
                            }
                        }
                        if let Some(geometry) = packet.geometry {
                            referee.set_field(vision.field());
                            let mut frame = geometry;
                            frame.header = FrameHeader {
                                sequence: sequences.geometry,
                                publish_time_ns: received_ns,
                                ..FrameHeader::default()
                            };
                            sequences.geometry += 1;
                            write_frame(writer, TopicId::Geometry, &frame, received_ns)?;
                            report.geometry += 1;
                        }
                        if let Some(mut frame) = packet.detections {
                            frame.header.sequence = sequences.detections;
                            frame.header.publish_time_ns = received_ns;
                            sequences.detections += 1;
                            write_frame(writer, TopicId::Detections, &frame, received_ns)?;
                            report.detections += 1;
                        }
                    }
                    Err(error) => reject(&mut report, error.to_string()),
                }
            }
            MessageType::Refbox2013 => match referee.decode(&record.payload) {
                Ok(mut frame) => {
                    frame.header = FrameHeader {
                        sequence: sequences.referee,
                        publish_time_ns: received_ns,
                        ..FrameHeader::default()
                    };
                    sequences.referee += 1;
                    write_frame(writer, TopicId::Referee, &frame, received_ns)?;
                    report.referee += 1;
                }
                Err(error) => reject(&mut report, error.to_string()),
            },
            _ => report.skipped += 1,
        }
    }
    let writer = match (writer, out) {
        (Some((writer, _)), _) => writer.into_inner(),
        (None, Some(out)) => {
            // An empty league log: an empty log.
            LogWriter::create(out, &FileHeader::now(0))?.into_inner()
        }
        (None, None) => bail!("no output"),
    };
    Ok((report, writer))
}

fn write_frame<W: Write, T: ipc_types::Frame>(
    writer: &mut LogWriter<W>,
    topic: TopicId,
    frame: &T,
    now_ns: u64,
) -> Result<()> {
    let record = RecordHeader::of(topic as u16, ipc_types::Frame::header(frame), now_ns);
    writer.write(&record, encode(topic, bytemuck::bytes_of(frame)))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn field() -> Field {
        field::FieldConfig::default().field()
    }

    /// Protobuf by hand: a tag, then the value.
    fn tag(field: u32, wire: u32) -> Vec<u8> {
        varint(u64::from(field << 3 | wire))
    }

    fn varint(mut value: u64) -> Vec<u8> {
        let mut out = Vec::new();
        loop {
            let byte = (value & 0x7f) as u8;
            value >>= 7;
            if value == 0 {
                out.push(byte);
                return out;
            }
            out.push(byte | 0x80);
        }
    }

    fn fixed32(field: u32, value: f32) -> Vec<u8> {
        [tag(field, 5), value.to_le_bytes().to_vec()].concat()
    }

    fn fixed64(field: u32, value: f64) -> Vec<u8> {
        [tag(field, 1), value.to_le_bytes().to_vec()].concat()
    }

    fn uint(field: u32, value: u64) -> Vec<u8> {
        [tag(field, 0), varint(value)].concat()
    }

    fn message(field: u32, body: &[u8]) -> Vec<u8> {
        [tag(field, 2), varint(body.len() as u64), body.to_vec()].concat()
    }

    /// A league log assembled byte by byte from the documented layout: big-endian
    /// header and record headers, hand-encoded protobuf payloads.
    fn hand_made_league_log() -> Vec<u8> {
        let ball = [
            fixed32(1, 0.9),    // confidence
            fixed32(3, 1500.0), // x, mm
            fixed32(4, -250.0), // y, mm
            fixed32(6, 320.0),  // pixel_x
            fixed32(7, 200.0),  // pixel_y
        ]
        .concat();
        let robot = [
            fixed32(1, 1.0), // confidence
            uint(2, 3),      // robot_id
            fixed32(3, -1000.0),
            fixed32(4, 500.0),
            fixed32(5, 1.25), // orientation
            fixed32(6, 10.0),
            fixed32(7, 20.0),
        ]
        .concat();
        let detection = [
            uint(1, 77),                   // frame_number
            fixed64(2, 1_700_000_000.000), // t_capture
            fixed64(3, 1_700_000_000.004), // t_sent
            uint(4, 1),                    // camera_id
            message(5, &ball),
            message(7, &robot), // robots_blue
        ]
        .concat();
        let wrapper = message(1, &detection);
        let team = |name: &str| {
            [
                message(1, name.as_bytes()),
                uint(2, 1), // score
                uint(3, 0),
                uint(5, 0),
                uint(6, 4),
                uint(7, 300_000_000),
                uint(8, 0), // goalkeeper
            ]
            .concat()
        };
        let referee = [
            uint(1, 1_700_000_000_010_000), // packet_timestamp, µs
            uint(2, 1),                     // stage NORMAL_FIRST_HALF
            uint(4, 2),                     // command NORMAL_START
            uint(5, 9),                     // command_counter
            uint(6, 1_699_999_999_000_000),
            message(7, &team("A")),
            message(8, &team("B")),
        ]
        .concat();
        let mut log = b"SSL_LOG_FILE".to_vec();
        log.extend(1i32.to_be_bytes());
        for (time, kind, payload) in [
            (1_700_000_000_005_000_000i64, 4i32, &wrapper),
            (1_700_000_000_010_000_000, 3, &referee),
            (1_700_000_000_011_000_000, 5, &vec![1, 2, 3]),
        ] {
            log.extend(time.to_be_bytes());
            log.extend(kind.to_be_bytes());
            log.extend((payload.len() as i32).to_be_bytes());
            log.extend(payload);
        }
        log
    }

    fn frames(bytes: Vec<u8>) -> Vec<(RecordHeader, Vec<u8>)> {
        let mut reader = LogReader::new(Cursor::new(bytes)).expect("our log");
        let mut out = Vec::new();
        while let Some(entry) = reader.next_entry().expect("read") {
            if let Entry::Record {
                header, payload, ..
            } = entry
            {
                out.push((header, payload.to_vec()));
            }
        }
        out
    }

    #[test]
    fn a_hand_made_league_log_imports() {
        let (report, bytes) =
            import(hand_made_league_log().as_slice(), Vec::new(), &field()).expect("import");
        assert_eq!(
            (
                report.detections,
                report.referee,
                report.skipped,
                report.rejected
            ),
            (1, 1, 1, 0),
            "{report}"
        );
        let records = frames(bytes);
        assert_eq!(records.len(), 2);
        let (header, payload) = &records[0];
        assert_eq!(header.topic, TopicId::Detections as u16);
        assert_eq!(header.camera_frame_id, 77);
        // Received 5 ms after the first record's time; vision took 4 ms.
        // (Unix seconds as doubles resolve about 0.2 µs.)
        let delay = header.publish_time_ns - header.capture_time_ns;
        assert!(delay.abs_diff(4_000_000) < 1_000, "{delay}");
        let frame = decode::<DetectionFrame>(TopicId::Detections, payload).expect("frame");
        assert_eq!(frame.camera_id, 1);
        assert_eq!(frame.ball_count, 1);
        assert!((frame.balls[0].position[0] - 1.5).abs() < 1e-6);
        assert!((frame.balls[0].confidence - 0.9).abs() < 1e-6);
        assert_eq!((frame.blue_count, frame.yellow_count), (1, 0));
        assert_eq!(frame.blue[0].id, 3);
        assert!((frame.blue[0].heading - 1.25).abs() < 1e-6);
        let (header, payload) = &records[1];
        assert_eq!(header.topic, TopicId::Referee as u16);
        assert_eq!(
            header.publish_time_ns - records[0].0.publish_time_ns,
            5_000_000
        );
        let referee = decode::<RefereeFrame>(TopicId::Referee, payload).expect("frame");
        assert_eq!(referee.command_counter, 9);
        assert_eq!(referee.command, 2);
        assert_eq!(referee.yellow.score, 1);
        assert_eq!(referee.yellow.timeouts, 4);
    }

    #[test]
    fn gzipped_and_torn_league_logs_import() {
        let dir = tempfile::tempdir().expect("dir");
        let gz = dir.path().join("match.log.gz");
        let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        encoder.write_all(&hand_made_league_log()).expect("gzip");
        std::fs::write(&gz, encoder.finish().expect("gzip")).expect("write");
        let out = dir.path().join("match.sslog");
        let report = import_file(&gz, &out, &field()).expect("import");
        assert_eq!((report.detections, report.referee), (1, 1));
        assert_eq!(crate::Summary::of_file(&out).expect("inspect").records, 2);

        let mut torn = hand_made_league_log();
        torn.truncate(torn.len() - 2);
        let (report, _) = import(torn.as_slice(), Vec::new(), &field()).expect("import");
        assert_eq!(
            (report.detections, report.referee, report.skipped),
            (1, 1, 0)
        );
        assert!(
            report
                .torn_tail
                .as_deref()
                .is_some_and(|t| t.contains("torn tail")),
            "{report}"
        );
    }

    #[test]
    fn bad_league_files_and_messages_are_named() {
        let error = import(&b"NOT_A_LOG_FILE_AT_ALL"[..], Vec::new(), &field())
            .map(|_| ())
            .expect_err("not a log");
        assert!(
            format!("{error:#}").contains("not an SSL log file"),
            "{error:#}"
        );
        let mut log = b"SSL_LOG_FILE".to_vec();
        log.extend(1i32.to_be_bytes());
        log.extend(5i64.to_be_bytes());
        log.extend(4i32.to_be_bytes());
        log.extend(3i32.to_be_bytes());
        log.extend([0xff, 0xff, 0xff]);
        let (report, _) = import(log.as_slice(), Vec::new(), &field()).expect("import");
        assert_eq!(report.rejected, 1);
        assert!(report.errors[0].contains("byte offset 16"), "{report}");
    }

    #[test]
    fn export_then_import_round_trips() {
        let header = FileHeader {
            layout_version: ipc_types::LAYOUT_VERSION,
            created_unix_ns: 1_700_000_000_000_000_000,
            created_monotonic_ns: 1_000_000_000,
            camera_every: 0,
        };
        let mut writer = LogWriter::create(Cursor::new(Vec::new()), &header).expect("log");
        let mut geometry: GeometryFrame = bytemuck::Zeroable::zeroed();
        geometry.field = field().size;
        geometry.set_ball_model(&ipc_types::BallModel::default());
        geometry.header.publish_time_ns = 1_000_000_000;
        write_frame(&mut writer, TopicId::Geometry, &geometry, 0).expect("write");
        let mut detections = Vec::new();
        for n in 0..5u64 {
            let mut frame: DetectionFrame = bytemuck::Zeroable::zeroed();
            frame.header = FrameHeader {
                sequence: n,
                camera_frame_id: 10 + n,
                capture_time_ns: 1_100_000_000 + n * 16_666_667,
                publish_time_ns: 1_102_000_000 + n * 16_666_667,
            };
            frame.ball_count = 1;
            frame.balls[0].position = [0.5 + n as f32 * 0.01, -0.25];
            frame.balls[0].confidence = 0.8;
            frame.yellow_count = 1;
            frame.yellow[0] = ipc_types::DetectedRobot {
                id: 5,
                confidence: 0.9,
                position: [-1.0, 1.0],
                heading: 0.5,
                height: 0.15,
                pixel: [1.0, 2.0],
                no_heading: 0,
            };
            write_frame(&mut writer, TopicId::Detections, &frame, 0).expect("write");
            detections.push(frame);
        }
        let mut referee: RefereeFrame = bytemuck::Zeroable::zeroed();
        referee.packet_timestamp_us = 1_700_000_000_200_000;
        referee.command = 1;
        referee.command_counter = 3;
        referee.next_command = ipc_types::NO_COMMAND;
        referee.yellow.max_allowed_bots = 6;
        referee.blue.max_allowed_bots = 6;
        referee.header.publish_time_ns = 1_200_000_000;
        write_frame(&mut writer, TopicId::Referee, &referee, 0).expect("write");
        let bytes = writer.into_inner().into_inner();

        let reader = LogReader::new(Cursor::new(bytes)).expect("reader");
        let (report, league) = export([reader], Vec::new()).expect("export");
        assert_eq!((report.vision, report.referee), (6, 1));
        let (report, ours) = import(league.as_slice(), Vec::new(), &field()).expect("import");
        assert_eq!(
            (
                report.geometry,
                report.detections,
                report.referee,
                report.rejected
            ),
            (1, 5, 1, 0),
            "{report}"
        );
        let records = frames(ours);
        let back: Vec<Box<DetectionFrame>> = records
            .iter()
            .filter(|(h, _)| h.topic == TopicId::Detections as u16)
            .map(|(_, p)| decode(TopicId::Detections, p).expect("frame"))
            .collect();
        for (sent, got) in detections.iter().zip(&back) {
            assert_eq!(got.header.camera_frame_id, sent.header.camera_frame_id);
            let delay = |h: &FrameHeader| h.publish_time_ns - h.capture_time_ns;
            assert!(delay(&got.header).abs_diff(delay(&sent.header)) < 1_000);
            assert!((got.balls[0].position[0] - sent.balls[0].position[0]).abs() < 1e-4);
            assert_eq!(got.yellow[0].id, 5);
            assert!((got.yellow[0].heading - 0.5).abs() < 1e-6);
        }
        // Time between frames is kept.
        let publish: Vec<u64> = records.iter().map(|(h, _)| h.publish_time_ns).collect();
        assert!(publish.windows(2).all(|w| w[1] >= w[0]));
        assert!(
            (publish[2] - publish[1]).abs_diff(16_666_667) < 1_000,
            "{publish:?}"
        );
        let geometry_back = records
            .iter()
            .find(|(h, _)| h.topic == TopicId::Geometry as u16)
            .map(|(_, p)| decode::<GeometryFrame>(TopicId::Geometry, p).expect("frame"))
            .expect("geometry");
        assert!((geometry_back.field.field_length - geometry.field.field_length).abs() < 1e-3);
        assert!((geometry_back.ball_model.acc_roll - geometry.ball_model.acc_roll).abs() < 1e-4);
        let referee_back = records
            .iter()
            .find(|(h, _)| h.topic == TopicId::Referee as u16)
            .map(|(_, p)| decode::<RefereeFrame>(TopicId::Referee, p).expect("frame"))
            .expect("referee");
        assert_eq!(referee_back.command_counter, 3);
        assert_eq!(
            referee_back.packet_timestamp_us,
            referee.packet_timestamp_us
        );
    }
}
