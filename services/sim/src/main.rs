//! The simulator stage: on every camera period it applies the newest radio frame to our
//! robots, steps the world, and publishes the camera frame, the ground truth and the
//! referee state; the geometry is kept available to every stage that joins.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context as _, Result};
use clap::Parser;
use field::camera::CameraModel;
use ipc_types::{
    CameraFrame, FrameHeader, GeometryFrame, RadioFrame, RefereeFrame, SimSnapshot, StageId,
    TruthFrame,
};
use runtime::{Context, Handler, Input, MatchConfig, Output, StageArgs, Wake, topics};
use sim::{Setup, SimConfig, Simulation};

#[derive(Parser)]
#[command(about = "The built-in world: physics, both teams, referee and camera")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
    /// Resume after the truth and referee state in this snapshot (written by the
    /// supervisor when it restarts the simulator).
    #[arg(long)]
    resume: Option<PathBuf>,
}

struct SimStage {
    simulation: Simulation,
    cameras: Vec<CameraModel>,
    radio: Input<RadioFrame>,
    last_radio: Option<u64>,
    camera: Output<CameraFrame>,
    truth: Output<TruthFrame>,
    referee: Output<RefereeFrame>,
    geometry: Output<GeometryFrame>,
}

impl Handler for SimStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        let capture_time_ns = runtime::clock::monotonic_ns();
        // Only a radio frame not applied before is a new command.
        let radio = self
            .radio
            .latest()?
            .filter(|radio| Some(radio.header.publish_time_ns) != self.last_radio);
        self.last_radio = radio.map(|r| r.header.publish_time_ns).or(self.last_radio);
        let frame_id = self.simulation.step(radio);
        ctx.begin_source(frame_id, capture_time_ns);
        self.geometry.update_connections()?;
        self.referee
            .publish(ctx, |referee| self.simulation.write_referee(referee))?;
        self.truth
            .publish(ctx, |truth| self.simulation.write_truth(truth))?;
        for camera in &self.cameras {
            self.camera.publish(ctx, |image| {
                image.camera_id = camera.camera_id;
                image.set_rgb8_layout(camera.width, camera.height);
            })?;
        }
        Ok(())
    }
}

fn load_snapshot(path: &Path) -> Result<SimSnapshot> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    SimSnapshot::from_bytes(&bytes).with_context(|| format!("in {}", path.display()))
}

/// The simulation the match configuration describes.
fn setup(config: &MatchConfig) -> Result<Setup> {
    Ok(Setup {
        field: config.field.field(),
        robot: config.robot.clone(),
        our_color: config.game.team_color,
        tick_s: config.camera.deadline_ns() as f64 / 1e9,
        config: config.section::<SimConfig>("sim")?,
    })
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(StageId::Sim, &args.stage, |stage| {
        let config = stage.config().clone();
        let setup = setup(&config)?;
        let simulation = match &args.resume {
            Some(path) => {
                let snapshot = load_snapshot(path)?;
                let simulation = Simulation::resume(setup, &snapshot.truth, &snapshot.referee);
                tracing::info!(
                    "resuming after camera frame {}",
                    simulation.last_frame_id().unwrap_or_default()
                );
                simulation
            }
            None => Simulation::new(setup, runtime::clock::unix_us()),
        };
        let camera = &config.camera;
        let cameras = CameraModel::layout(
            &simulation.setup().field,
            1,
            camera.width,
            camera.height,
            camera.height_m,
        );
        let mut geometry = stage.publish(&topics::GEOMETRY)?;
        geometry.send(FrameHeader::default(), |frame| {
            simulation.write_geometry(frame, &cameras)
        })?;
        stage.wake_every(Duration::from_nanos(camera.deadline_ns()));
        Ok(SimStage {
            simulation,
            cameras,
            radio: stage.subscribe(&topics::RADIO)?,
            last_radio: None,
            camera: stage.publish(&topics::CAMERA)?,
            truth: stage.publish(&topics::TRUTH)?,
            referee: stage.publish(&topics::REFEREE)?,
            geometry,
        })
    })
}
