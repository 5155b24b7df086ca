//! The vision stage: wakes on every camera frame, publishes its detections.

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use ipc_types::{CameraFrame, DetectionFrame, StageId};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};

#[derive(Parser)]
#[command(about = "Camera frames to detections")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

struct VisionStage {
    camera: Input<CameraFrame>,
    detections: Output<DetectionFrame>,
}

impl Handler for VisionStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        let Some(image) = self.camera.take(ctx)? else {
            return Ok(());
        };
        image.validate()?;
        let camera_id = image.camera_id;
        self.detections
            .publish(ctx, |detections| detections.camera_id = camera_id)
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(StageId::Vision, &args.stage, |stage| {
        stage.wake_on(&topics::CAMERA)?;
        Ok(VisionStage {
            camera: stage.subscribe(&topics::CAMERA)?,
            detections: stage.publish(&topics::DETECTIONS)?,
        })
    })
}
