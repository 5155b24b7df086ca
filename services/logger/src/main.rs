//! The logger stage: wakes on every topic and takes each new frame.

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use ipc_types::{Frame, StageId};
use runtime::{Context, Handler, Input, Stage, StageArgs, Topic, Wake, topics};

#[derive(Parser)]
#[command(about = "Every topic to a log")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

/// A subscription whose frames are taken as bytes, whatever their type.
trait Tap {
    /// Hands every frame since the last call to `each` as its bytes.
    fn take_each_bytes(&mut self, ctx: &mut Context, each: &mut dyn FnMut(&[u8])) -> Result<()>;
}

impl<T: Frame> Tap for Input<T> {
    fn take_each_bytes(&mut self, ctx: &mut Context, each: &mut dyn FnMut(&[u8])) -> Result<()> {
        self.take_each(ctx, |_, frame| {
            each(bytemuck::bytes_of(frame));
            Ok(())
        })?;
        Ok(())
    }
}

/// Subscribes to `topic` and wakes on it; the tap's index is its wake-up's index.
fn tap<T: Frame>(stage: &mut Stage, topic: &Topic<T>) -> Result<Box<dyn Tap>> {
    stage.wake_on(topic)?;
    Ok(Box::new(stage.subscribe(topic)?))
}

struct LoggerStage {
    taps: Vec<Box<dyn Tap>>,
}

impl Handler for LoggerStage {
    fn on_wake(&mut self, ctx: &mut Context, wake: Wake) -> Result<()> {
        if let Wake::Input(index) = wake
            && let Some(tap) = self.taps.get_mut(index)
        {
            tap.take_each_bytes(ctx, &mut |_bytes| {})?;
        }
        Ok(())
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(StageId::Logger, &args.stage, |stage| {
        let taps = vec![
            tap(stage, &topics::CAMERA)?,
            tap(stage, &topics::TRUTH)?,
            tap(stage, &topics::GEOMETRY)?,
            tap(stage, &topics::DETECTIONS)?,
            tap(stage, &topics::WORLD)?,
            tap(stage, &topics::REFEREE)?,
            tap(stage, &topics::TASKS)?,
            tap(stage, &topics::COMMANDS)?,
            tap(stage, &topics::RADIO)?,
            tap(stage, &topics::DEBUG)?,
            tap(stage, &topics::STATS)?,
        ];
        Ok(LoggerStage { taps })
    })
}
