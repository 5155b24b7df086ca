//! The simulator stage: on every camera period, steps the world and publishes the
//! camera frame, the ground truth and the referee state; the geometry is kept
//! available to every stage that joins.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context as _, Result};
use clap::Parser;
use ipc_types::{
    CameraFrame, FrameHeader, GeometryFrame, RefereeFrame, SimSnapshot, StageId, TruthFrame,
};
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
    /// Resume after the truth and referee state in this snapshot (written by the
    /// supervisor when it restarts the simulator).
    #[arg(long)]
    resume: Option<PathBuf>,
}

struct SimStage {
    world: World,
    period_ns: u64,
    image_size: (u32, u32),
    camera: Output<CameraFrame>,
    truth: Output<TruthFrame>,
    referee: Output<RefereeFrame>,
    geometry: Output<GeometryFrame>,
}

impl Handler for SimStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        let capture_time_ns = runtime::clock::monotonic_ns();
        let frame_id = self.world.step(self.period_ns);
        ctx.begin_source(frame_id, capture_time_ns);
        self.geometry.update_connections()?;
        self.referee
            .publish(ctx, |referee| self.world.write_referee(referee))?;
        self.truth
            .publish(ctx, |truth| self.world.write_truth(truth))?;
        let (width, height) = self.image_size;
        self.camera.publish(ctx, |image| {
            image.camera_id = 0;
            image.set_rgb8_layout(width, height);
        })
    }
}

fn load_snapshot(path: &Path) -> Result<SimSnapshot> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    SimSnapshot::from_bytes(&bytes).with_context(|| format!("in {}", path.display()))
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(StageId::Sim, &args.stage, |stage| {
        let config = stage.config().clone();
        let division = config.field.division;
        let world = match &args.resume {
            Some(path) => {
                let world = World::resume(division, &load_snapshot(path)?);
                tracing::info!(
                    "resuming after camera frame {}",
                    world.last_frame_id().unwrap_or_default()
                );
                world
            }
            None => World::new(division, args.seed),
        };
        let mut geometry = stage.publish(&topics::GEOMETRY)?;
        geometry.send(FrameHeader::default(), |frame| world.write_geometry(frame))?;
        stage.wake_every(Duration::from_nanos(config.camera.deadline_ns()));
        Ok(SimStage {
            world,
            period_ns: config.camera.deadline_ns(),
            image_size: (config.camera.width, config.camera.height),
            camera: stage.publish(&topics::CAMERA)?,
            truth: stage.publish(&topics::TRUTH)?,
            referee: stage.publish(&topics::REFEREE)?,
            geometry,
        })
    })
}
