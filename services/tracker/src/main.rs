//! The tracker stage: wakes on every detection frame, publishes the world.

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use ipc_types::{DetectionFrame, GeometryFrame, RefereeFrame, StageId, WorldFrame};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};

#[derive(Parser)]
#[command(about = "Detections to the tracked world")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

struct TrackerStage {
    our_color: u32,
    detections: Input<DetectionFrame>,
    referee: Input<RefereeFrame>,
    geometry: Input<GeometryFrame>,
    world: Output<WorldFrame>,
}

impl Handler for TrackerStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        if self.detections.take(ctx)?.is_none() {
            return Ok(());
        }
        // Read so the newest state is at hand; the filters will use them.
        self.referee.latest()?;
        self.geometry.latest()?;
        let our_color = self.our_color;
        self.world.publish(ctx, |world| world.our_color = our_color)
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(StageId::Tracker, &args.stage, |stage| {
        stage.wake_on(&topics::DETECTIONS)?;
        Ok(TrackerStage {
            our_color: stage.config().game.team_color as u32,
            detections: stage.subscribe(&topics::DETECTIONS)?,
            referee: stage.subscribe(&topics::REFEREE)?,
            geometry: stage.subscribe(&topics::GEOMETRY)?,
            world: stage.publish(&topics::WORLD)?,
        })
    })
}
