//! The bare spine: one binary that acts as any stage, named by the file it is started
//! as (a link called `vision` is the vision relay), and forwards frame headers through
//! that stage's real topics without doing the stage's work.
//!
//! The pipeline benchmark runs the supervisor over a directory of such links: the
//! latency it measures is the floor that the stages' own work adds to.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context as _, Result};
use clap::Parser;
use ipc_types::{
    CameraFrame, CommandFrame, DebugFrame, DetectionFrame, Frame, FrameHeader, GeometryFrame,
    RadioFrame, RefereeFrame, StageId, StatsFrame, TaskFrame, TruthFrame, WorldFrame,
};
use runtime::{Context, Handler, Input, Output, Stage, StageArgs, Topic, Wake, topics};

#[derive(Parser)]
#[command(about = "Acts as the stage it is named after, doing no work")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
    /// Accepted like the simulator's, and ignored: the relay keeps no state.
    #[arg(long)]
    resume: Option<PathBuf>,
}

/// Publishes an empty frame derived from the current one.
trait Emit {
    fn emit(&mut self, ctx: &mut Context) -> Result<()>;
}

impl<T: Frame> Emit for Output<T> {
    fn emit(&mut self, ctx: &mut Context) -> Result<()> {
        self.publish(ctx, |_| {})
    }
}

/// Takes the frames of one topic, whatever their type.
trait Take {
    /// Takes the newest frame; true if there was one.
    fn take_newest(&mut self, ctx: &mut Context) -> Result<bool>;
    /// Takes every new frame.
    fn take_all(&mut self, ctx: &mut Context) -> Result<usize>;
}

impl<T: Frame> Take for Input<T> {
    fn take_newest(&mut self, ctx: &mut Context) -> Result<bool> {
        Ok(self.take(ctx)?.is_some())
    }
    fn take_all(&mut self, ctx: &mut Context) -> Result<usize> {
        self.take_each(ctx, |_, _| Ok(()))
    }
}

enum Relay {
    /// The world: a camera frame id every period.
    Source {
        next_id: u64,
        outputs: Vec<Box<dyn Emit>>,
    },
    /// One trigger topic in, the stage's outputs out.
    Hop {
        trigger: Box<dyn Take>,
        outputs: Vec<Box<dyn Emit>>,
        end_to_end: bool,
    },
    /// Every topic in, nothing out.
    Sink { inputs: Vec<Box<dyn Take>> },
}

impl Handler for Relay {
    fn on_wake(&mut self, ctx: &mut Context, wake: Wake) -> Result<()> {
        match self {
            Self::Source { next_id, outputs } => {
                ctx.begin_source(*next_id, stack::clock::monotonic_ns());
                *next_id += 1;
                outputs.iter_mut().try_for_each(|output| output.emit(ctx))
            }
            Self::Hop {
                trigger,
                outputs,
                end_to_end,
            } => {
                if trigger.take_newest(ctx)? {
                    outputs.iter_mut().try_for_each(|output| output.emit(ctx))?;
                    if *end_to_end {
                        ctx.mark_end_to_end();
                    }
                }
                Ok(())
            }
            Self::Sink { inputs } => {
                if let Wake::Input(index) = wake
                    && let Some(input) = inputs.get_mut(index)
                {
                    input.take_all(ctx)?;
                }
                Ok(())
            }
        }
    }
}

fn output<T: Frame>(stage: &Stage, topic: &Topic<T>) -> Result<Box<dyn Emit>> {
    Ok(Box::new(stage.publish(topic)?))
}

/// Subscribes to `topic` and wakes on it.
fn tap<T: Frame>(stage: &mut Stage, topic: &Topic<T>) -> Result<Box<dyn Take>> {
    stage.wake_on(topic)?;
    Ok(Box::new(stage.subscribe(topic)?))
}

fn hop(trigger: Box<dyn Take>, outputs: Vec<Box<dyn Emit>>) -> Relay {
    Relay::Hop {
        trigger,
        outputs,
        end_to_end: false,
    }
}

fn relay(id: StageId, stage: &mut Stage) -> Result<Relay> {
    Ok(match id {
        StageId::Sim => {
            let mut geometry = stage.publish(&topics::GEOMETRY)?;
            geometry.send(FrameHeader::default(), |_: &mut GeometryFrame| {})?;
            stage.wake_every(Duration::from_nanos(stage.config().camera.deadline_ns()));
            Relay::Source {
                next_id: 0,
                outputs: vec![
                    output::<RefereeFrame>(stage, &topics::REFEREE)?,
                    output::<TruthFrame>(stage, &topics::TRUTH)?,
                    output::<CameraFrame>(stage, &topics::CAMERA)?,
                ],
            }
        }
        StageId::Vision => hop(
            tap::<CameraFrame>(stage, &topics::CAMERA)?,
            vec![output::<DetectionFrame>(stage, &topics::DETECTIONS)?],
        ),
        StageId::Tracker => hop(
            tap::<DetectionFrame>(stage, &topics::DETECTIONS)?,
            vec![output::<WorldFrame>(stage, &topics::WORLD)?],
        ),
        StageId::Strategy => hop(
            tap::<WorldFrame>(stage, &topics::WORLD)?,
            vec![output::<TaskFrame>(stage, &topics::TASKS)?],
        ),
        StageId::Planner => hop(
            tap::<TaskFrame>(stage, &topics::TASKS)?,
            vec![
                output::<CommandFrame>(stage, &topics::COMMANDS)?,
                output::<DebugFrame>(stage, &topics::DEBUG)?,
            ],
        ),
        StageId::Radio => Relay::Hop {
            trigger: tap::<CommandFrame>(stage, &topics::COMMANDS)?,
            outputs: vec![output::<RadioFrame>(stage, &topics::RADIO)?],
            end_to_end: true,
        },
        StageId::Logger => Relay::Sink {
            inputs: vec![
                tap::<CameraFrame>(stage, &topics::CAMERA)?,
                tap::<TruthFrame>(stage, &topics::TRUTH)?,
                tap::<GeometryFrame>(stage, &topics::GEOMETRY)?,
                tap::<DetectionFrame>(stage, &topics::DETECTIONS)?,
                tap::<WorldFrame>(stage, &topics::WORLD)?,
                tap::<RefereeFrame>(stage, &topics::REFEREE)?,
                tap::<TaskFrame>(stage, &topics::TASKS)?,
                tap::<CommandFrame>(stage, &topics::COMMANDS)?,
                tap::<RadioFrame>(stage, &topics::RADIO)?,
                tap::<DebugFrame>(stage, &topics::DEBUG)?,
                tap::<StatsFrame>(stage, &topics::STATS)?,
            ],
        },
        // Reads what the viewer reads; serves nothing.
        StageId::Viewer => Relay::Sink {
            inputs: vec![
                tap::<WorldFrame>(stage, &topics::WORLD)?,
                tap::<StatsFrame>(stage, &topics::STATS)?,
            ],
        },
        // Reads the world as the team client does; talks to no controller.
        StageId::TeamClient => Relay::Sink {
            inputs: vec![
                tap::<WorldFrame>(stage, &topics::WORLD)?,
                tap::<RefereeFrame>(stage, &topics::REFEREE)?,
            ],
        },
    })
}

fn stage_named_by_program() -> Result<StageId> {
    let program = std::env::args_os()
        .next()
        .map(PathBuf::from)
        .context("no program name")?;
    let name = program
        .file_name()
        .and_then(|name| name.to_str())
        .context("program name is not UTF-8")?;
    name.parse().with_context(|| {
        format!("start the relay through a link named after a stage, not {name:?}")
    })
}

fn main() -> ExitCode {
    let id = match stage_named_by_program() {
        Ok(id) => id,
        Err(error) => {
            eprintln!("error: {error:#}");
            return ExitCode::FAILURE;
        }
    };
    let args = Args::parse();
    runtime::run_stage_without_section(id, &args.stage, |stage| relay(id, stage))
}
