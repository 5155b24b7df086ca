//! `logger`: the stage that logs every topic (`logger run`, the default, as the
//! supervisor starts it), `logger replay` (a log back into the topics of a stack, as
//! `supervisor replay` runs it) and the offline tools: `logger inspect`, `logger
//! export` (to the league's SSL_LOG_FILE) and `logger import` (from it).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, Result, bail};
use clap::{Parser, Subcommand};
use ipc_types::{
    CameraFrame, CommandFrame, DebugFrame, DetectionFrame, Frame, FrameHeader, GeometryFrame,
    OperatorFrame, RadioFrame, RefereeFrame, RobotFeedbackFrame, StageId, StatsFrame, TaskFrame,
    TeamLinkFrame, TruthFrame, WorldFrame,
};
use logger::payload::decode_into;
use logger::recorder::{LoggerConfig, Offer, Recorder, choose_file};
use logger::replay::{self, ReplaySink, Speed};
use logger::{Summary, TopicId, league_log};
use runtime::{Context, Handler, Input, Output, Prefix, Stage, StageArgs, Topic, Wake, topics};

#[derive(Parser)]
#[command(
    about = "Every topic to a crash-safe log; inspect, export and import logs",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    stage: StageArgs,
}

#[derive(Subcommand)]
enum Command {
    /// The stage: logs every topic of the stack (the default).
    Run(StageArgs),
    /// Topics, counts, time span, lost frames, checksum errors and torn tail of a log
    /// (every part of it).
    Inspect {
        /// The log (any part of it).
        file: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Writes the detections, geometry and referee of a log as a league SSL_LOG_FILE.
    Export {
        /// The log.
        file: PathBuf,
        /// The league log to write (gzipped if it ends in .gz).
        out: PathBuf,
    },
    /// Plays a log back into the topics of a stack: the stages downstream of the
    /// replayed topics run on recorded data.
    Replay {
        /// The log (`*.sslog`; `logger import` makes one from a league log).
        file: PathBuf,
        /// With the recorded timing, or as fast as possible.
        #[arg(long, value_enum, default_value = "recorded")]
        speed: Speed,
        /// Topics to replay, comma-separated, or `all` [default: geometry,detections,referee].
        #[arg(long)]
        topics: Option<String>,
        /// Allows replaying commands, radio and operator: recorded commands then reach
        /// any live radio of the stack, and its robots.
        #[arg(long)]
        drive_robots: bool,
        /// Name that isolates the stack's shared memory.
        #[arg(long, env = stack::config::PREFIX_ENV, default_value = stack::config::DEFAULT_PREFIX)]
        prefix: String,
    },
    /// Turns a league SSL_LOG_FILE (gzipped or not) into a log for `logger replay`.
    Import {
        /// The league log.
        file: PathBuf,
        /// The log to write.
        out: PathBuf,
        /// Match configuration whose field bounds the positions (default: built in).
        #[arg(long)]
        config: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => return run_stage(&cli.stage),
        Some(Command::Run(stage)) => return run_stage(&stage),
        Some(Command::Inspect { file, json }) => inspect(&file, json),
        Some(Command::Export { file, out }) => league_log::export_file(&file, &out).map(|report| {
            println!("{report}");
        }),
        Some(Command::Import { file, out, config }) => import(&file, &out, config.as_deref()),
        Some(Command::Replay {
            file,
            speed,
            topics,
            drive_robots,
            prefix,
        }) => replay_into(&file, speed, topics.as_deref(), drive_robots, &prefix),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

fn inspect(file: &Path, json: bool) -> Result<()> {
    let summary = Summary::of_set(&logger::parts::log_set(file)?)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&summary.to_json())?);
    } else {
        print!("{summary}");
    }
    Ok(())
}

fn import(
    file: &std::path::Path,
    out: &std::path::Path,
    config: Option<&std::path::Path>,
) -> Result<()> {
    let config = match config {
        Some(path) => stack::MatchConfig::load(path)?,
        None => stack::MatchConfig::default(),
    };
    let report = league_log::import_file(file, out, &config.field.field())?;
    println!("{report}");
    Ok(())
}

/// The replay's publishers, one a replayed topic.
struct Publishers {
    prefix: Prefix,
    node: iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    outputs: Vec<(TopicId, Box<dyn Publish>)>,
}

/// A topic's publisher, whatever its frame type.
trait Publish {
    fn publish(&mut self, topic: TopicId, payload: &[u8], source: FrameHeader) -> Result<()>;
}

impl<T: Frame> Publish for Output<T> {
    fn publish(&mut self, topic: TopicId, payload: &[u8], source: FrameHeader) -> Result<()> {
        if payload.len() > size_of::<T>() {
            bail!(
                "{} payload of {} bytes is longer than its {}-byte frame",
                topic.name(),
                payload.len(),
                size_of::<T>()
            );
        }
        self.send(source, |frame| {
            // Checked above: the payload fits.
            let _fits = decode_into(topic, payload, bytemuck::bytes_of_mut(frame));
        })
    }
}

impl Publishers {
    fn open(prefix: Prefix, topics: &[TopicId]) -> Result<Self> {
        let node = prefix.node("replay")?;
        let mut publishers = Self {
            prefix,
            node,
            outputs: Vec::new(),
        };
        for &id in topics {
            let output = match id {
                TopicId::Camera => publishers.output::<CameraFrame>(&topics::CAMERA)?,
                TopicId::Truth => publishers.output::<TruthFrame>(&topics::TRUTH)?,
                TopicId::Geometry => publishers.output::<GeometryFrame>(&topics::GEOMETRY)?,
                TopicId::Detections => publishers.output::<DetectionFrame>(&topics::DETECTIONS)?,
                TopicId::World => publishers.output::<WorldFrame>(&topics::WORLD)?,
                TopicId::Referee => publishers.output::<RefereeFrame>(&topics::REFEREE)?,
                TopicId::Tasks => publishers.output::<TaskFrame>(&topics::TASKS)?,
                TopicId::Commands => publishers.output::<CommandFrame>(&topics::COMMANDS)?,
                TopicId::Radio => publishers.output::<RadioFrame>(&topics::RADIO)?,
                TopicId::Operator => publishers.output::<OperatorFrame>(&topics::OPERATOR)?,
                TopicId::Debug => publishers.output::<DebugFrame>(&topics::DEBUG)?,
                TopicId::Stats => publishers.output::<StatsFrame>(&topics::STATS)?,
                TopicId::TeamLink => publishers.output::<TeamLinkFrame>(&topics::TEAM_LINK)?,
                TopicId::Feedback => publishers.output::<RobotFeedbackFrame>(&topics::FEEDBACK)?,
                TopicId::Event => bail!("logger events are not a topic to replay"),
            };
            publishers.outputs.push((id, output));
        }
        Ok(publishers)
    }

    fn output<T: Frame>(&self, topic: &Topic<T>) -> Result<Box<dyn Publish>> {
        let output = Output::open(&self.node, topic).with_context(|| {
            format!(
                "replaying {}: does another process publish it under prefix {}? A replayed topic takes the only publisher",
                topic.name, self.prefix
            )
        })?;
        Ok(Box::new(output))
    }
}

impl ReplaySink for Publishers {
    fn publish(&mut self, topic: TopicId, payload: &[u8], source: FrameHeader) -> Result<()> {
        match self.outputs.iter_mut().find(|(id, _)| *id == topic) {
            Some((_, output)) => output.publish(topic, payload, source),
            None => bail!("{} is not a replayed topic", topic.name()),
        }
    }
}

fn replay_into(
    file: &Path,
    speed: Speed,
    topics: Option<&str>,
    drive_robots: bool,
    prefix: &str,
) -> Result<()> {
    let topics = match topics {
        Some(list) => replay::parse_topics(list)?,
        None => replay::DEFAULT_TOPICS.to_vec(),
    };
    replay::check_topics(&topics, drive_robots)?;
    let log = replay::ReplayLog::open(file)?;
    let mut publishers = Publishers::open(Prefix::new(prefix)?, &topics)?;
    let report = replay::replay(log, speed, &topics, &mut publishers)?;
    println!("{report}");
    Ok(())
}

/// A subscription whose frames go to the recorder.
trait Tap {
    fn record(&mut self, ctx: &mut Context, recorder: &mut Recorder) -> Result<()>;
}

struct Tapped<T: Frame> {
    topic: TopicId,
    input: Input<T>,
    /// For stats: which publisher stream a frame belongs to (each stage has its own).
    key: fn(&T) -> u32,
}

impl<T: Frame> Tap for Tapped<T> {
    fn record(&mut self, ctx: &mut Context, recorder: &mut Recorder) -> Result<()> {
        let (topic, key) = (self.topic, self.key);
        let mut lost = 0u64;
        self.input.take_each(ctx, |_, frame| {
            let now = stack::clock::monotonic_ns();
            let offer = recorder.offer(
                topic,
                key(frame),
                frame.header(),
                bytemuck::bytes_of(frame),
                now,
            );
            lost += u64::from(offer == Offer::Lost);
            Ok(())
        })?;
        if lost > 0
            && let Some(reason) = recorder.stopped()
        {
            // Counted among the stage's rejected inputs, so the match report shows it.
            for _ in 0..lost {
                ctx.reject(&anyhow::anyhow!(
                    "{} frame not logged: {reason}",
                    topic.name()
                ));
            }
        }
        Ok(())
    }
}

fn no_key<T>(_: &T) -> u32 {
    0
}

/// Subscribes to `topic` and wakes on it; the tap's index is its wake-up's index.
fn tap<T: Frame>(
    stage: &mut Stage,
    topic: &Topic<T>,
    id: TopicId,
    key: fn(&T) -> u32,
) -> Result<Box<dyn Tap>> {
    stage.wake_on(topic)?;
    Ok(Box::new(Tapped {
        topic: id,
        input: stage.subscribe_catching_up(topic)?,
        key,
    }))
}

struct LoggerStage {
    taps: Vec<Box<dyn Tap>>,
    recorder: Recorder,
}

impl Handler for LoggerStage {
    fn on_wake(&mut self, ctx: &mut Context, wake: Wake) -> Result<()> {
        match wake {
            Wake::Input(index) => {
                if let Some(tap) = self.taps.get_mut(index) {
                    tap.record(ctx, &mut self.recorder)?;
                }
            }
            Wake::Tick => self.recorder.flush_if_due(stack::clock::monotonic_ns()),
        }
        Ok(())
    }
}

/// Names the match this logger belongs to: the supervisor process running it (its pid
/// and start time), so that a restarted logger continues the match's file.
fn match_token(prefix: &runtime::Prefix) -> Option<String> {
    let (_, pid) = prefix
        .live_nodes()
        .ok()?
        .into_iter()
        .find(|(name, _)| name == "supervisor")?;
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Field 22, start time; fields after the command name (which may hold spaces).
    let started = stat.rsplit_once(')')?.1.split_whitespace().nth(19)?;
    Some(format!("supervisor {pid} started {started}"))
}

fn run_stage(args: &StageArgs) -> ExitCode {
    runtime::run_stage(
        StageId::Logger,
        args,
        |_, config: LoggerConfig| {
            let directory = config.directory()?;
            Ok((config, directory))
        },
        logger_stage,
    )
}

/// Opens the log (continuing the one a predecessor of this match left) and the taps.
fn logger_stage(
    stage: &mut runtime::Stage,
    (config, directory): (LoggerConfig, PathBuf),
) -> Result<LoggerStage> {
    let prefix = stage.prefix().clone();
    let run_dir = prefix.private_run_dir()?;
    let token = match_token(&prefix);
    let choice = choose_file(&directory, &run_dir, prefix.as_str(), token.as_deref());
    let (mut recorder, opened) = Recorder::open_after(
        &choice.path,
        choice.append,
        choice.checkpoint.as_ref(),
        &config,
    )?;
    if let Some(pointer) = choice.pointer {
        recorder.follow_with(pointer);
    }
    if opened.resumed {
        tracing::info!(
            "continuing {} ({} records, read from byte {}; cut a torn tail of {} bytes)",
            opened.path.display(),
            opened.records,
            opened.read_from,
            opened.torn_bytes
        );
    } else {
        tracing::info!("logging to {}", opened.path.display());
    }
    let taps = vec![
        tap(stage, &topics::CAMERA, TopicId::Camera, no_key)?,
        tap(stage, &topics::TRUTH, TopicId::Truth, no_key)?,
        tap(stage, &topics::GEOMETRY, TopicId::Geometry, no_key)?,
        tap(stage, &topics::DETECTIONS, TopicId::Detections, no_key)?,
        tap(stage, &topics::WORLD, TopicId::World, no_key)?,
        tap(stage, &topics::REFEREE, TopicId::Referee, no_key)?,
        tap(stage, &topics::TASKS, TopicId::Tasks, no_key)?,
        tap(stage, &topics::COMMANDS, TopicId::Commands, no_key)?,
        tap(stage, &topics::RADIO, TopicId::Radio, no_key)?,
        tap(stage, &topics::OPERATOR, TopicId::Operator, no_key)?,
        tap(stage, &topics::DEBUG, TopicId::Debug, no_key)?,
        tap(stage, &topics::STATS, TopicId::Stats, |s| s.stage)?,
        tap(stage, &topics::TEAM_LINK, TopicId::TeamLink, no_key)?,
        tap(stage, &topics::FEEDBACK, TopicId::Feedback, no_key)?,
    ];
    stage.wake_every(std::time::Duration::from_millis(config.flush_interval_ms));
    Ok(LoggerStage { taps, recorder })
}
