//! The simulator stage: on every camera period, steps the world and publishes the
//! camera frame, the ground truth and the referee state; the geometry once.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::Result;
use clap::Parser;
use ipc_types::{CameraFrame, FrameHeader, RefereeFrame, SimSnapshot, StageId, TruthFrame};
use runtime::snapshot::{SIM_SNAPSHOT, Snapshot};
use runtime::{Context, Handler, Output, StageArgs, Wake, topics};
use sim::World;

#[derive(Parser)]
#[command(about = "The built-in world: camera, ground truth and referee")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
    /// Seed of the simulation's random numbers.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// The referee is published with every this many ticks, and whenever it changes.
const REFEREE_EVERY_TICKS: u64 = 6;

struct SimStage {
    world: World,
    period_ns: u64,
    image_size: (u32, u32),
    snapshot: Option<Snapshot<SimSnapshot>>,
    camera: Output<CameraFrame>,
    truth: Output<TruthFrame>,
    referee: Output<RefereeFrame>,
}

impl Handler for SimStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        let capture_time_ns = runtime::clock::monotonic_ns();
        let frame_id = self.world.step(self.period_ns);
        ctx.begin_source(frame_id, capture_time_ns);
        // Saved before publishing: a restarted simulator never repeats a frame id.
        if let Some(snapshot) = &self.snapshot {
            snapshot.save(self.world.snapshot());
        }
        self.truth
            .publish(ctx, |truth| self.world.write_truth(truth))?;
        let (width, height) = self.image_size;
        self.camera.publish(ctx, |image| {
            image.camera_id = 0;
            image.set_rgb8_layout(width, height);
        })?;
        if frame_id % REFEREE_EVERY_TICKS == 0 {
            self.referee
                .publish(ctx, |referee| self.world.write_referee(referee))?;
        }
        Ok(())
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(StageId::Sim, &args.stage, |stage| {
        let config = stage.config().clone();
        let division = config.game.division;
        let snapshot = Snapshot::<SimSnapshot>::open(stage.node(), SIM_SNAPSHOT)?;
        let world = match &snapshot {
            Some(saved) => World::resume(division, args.seed, &saved.load()),
            None => World::new(division, args.seed),
        };
        if let Some(id) = world.last_frame_id() {
            tracing::info!("resuming after camera frame {id}");
        }
        let mut geometry = stage.publish(&topics::GEOMETRY)?;
        geometry.send(FrameHeader::default(), |frame| world.write_geometry(frame))?;
        let mut referee = stage.publish(&topics::REFEREE)?;
        referee.send(FrameHeader::default(), |frame| world.write_referee(frame))?;
        stage.wake_every(Duration::from_nanos(config.camera.deadline_ns()));
        Ok(SimStage {
            world,
            period_ns: config.camera.deadline_ns(),
            image_size: (config.camera.width, config.camera.height),
            snapshot,
            camera: stage.publish(&topics::CAMERA)?,
            truth: stage.publish(&topics::TRUTH)?,
            referee,
        })
    })
}
