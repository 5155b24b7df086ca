//! The vision stage: wakes on every camera frame, publishes its detections (and, when
//! `[vision.ssl_output]` is enabled, sends them as ssl-vision does). `vision calibrate`
//! makes the colour table the stage loads at start.

mod calibrate_command;

use std::net::{SocketAddr, UdpSocket};
use std::process::ExitCode;

use anyhow::{Context as _, Result, bail};
use clap::{Parser, Subcommand};
use field::camera::CameraModel;
use ipc_types::{CameraFrame, DetectionFrame, GeometryFrame, StageId};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};
use ssl_proto::udp::{self, MulticastAddress};
use stack::config::MatchConfig;
use vision::ssl_output::{Encoder, SslOutputConfig};
use vision::{ColorTable, Vision, VisionConfig};

#[derive(Parser)]
#[command(
    about = "Camera frames to detections; `vision calibrate` makes the colour table",
    args_conflicts_with_subcommands = true
)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    stage: StageArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Trains the colour classifier on a labelled-samples file (labelled by hand, or
    /// written by `sim samples`) and writes the table the stage loads (deploy it with
    /// `supervisor restart vision`).
    Calibrate(calibrate_command::CalibrateArgs),
}

/// The standard output: a socket, an encoder and when geometry was last sent.
struct SslOutput {
    socket: UdpSocket,
    to: SocketAddr,
    encoder: Encoder,
    /// Geometry from the configuration, for a stack whose geometry topic is empty.
    configured_geometry: Box<GeometryFrame>,
    interval_ns: u64,
    last_geometry_ns: Option<u64>,
    /// A detection packet encoded while publishing, sent right after.
    pending: bool,
}

impl SslOutput {
    fn open(config: &SslOutputConfig, geometry: Box<GeometryFrame>) -> Result<Self> {
        let address = MulticastAddress {
            group: config.group,
            port: config.port,
            interface: config.interface,
        };
        let (socket, to) = udp::multicast_sender(address).with_context(|| {
            format!(
                "opening the ssl output to {}:{} on {} (vision.ssl_output)",
                config.group, config.port, config.interface
            )
        })?;
        Ok(Self {
            socket,
            to,
            encoder: Encoder::new(),
            configured_geometry: geometry,
            interval_ns: config.geometry_interval_ms * 1_000_000,
            last_geometry_ns: None,
            pending: false,
        })
    }

    /// Sends the pending detection packet, then geometry if it is due.
    fn send(&mut self, geometry: Option<&GeometryFrame>) -> Result<()> {
        if std::mem::take(&mut self.pending) {
            self.socket
                .send_to(self.encoder.bytes(), self.to)
                .context("sending a detection packet (vision.ssl_output)")?;
        }
        let now = stack::clock::monotonic_ns();
        if self
            .last_geometry_ns
            .is_none_or(|last| now.saturating_sub(last) >= self.interval_ns)
        {
            self.last_geometry_ns = Some(now);
            let geometry = geometry.unwrap_or(&self.configured_geometry);
            let bytes = self.encoder.geometry(geometry);
            self.socket
                .send_to(bytes, self.to)
                .context("sending a geometry packet (vision.ssl_output)")?;
        }
        Ok(())
    }
}

struct VisionStage {
    vision: Vision,
    camera: Input<CameraFrame>,
    geometry: Input<GeometryFrame>,
    detections: Output<DetectionFrame>,
    ssl: Option<SslOutput>,
}

impl Handler for VisionStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        let Self {
            vision,
            camera,
            geometry,
            detections,
            ssl,
        } = self;
        let Some(image) = camera.take(ctx)? else {
            return Ok(());
        };
        // Bad input publishes nothing; the error is counted and logged.
        vision.check(image)?;
        let source = ctx.source();
        let mut result = Ok(());
        detections.publish(ctx, |out| {
            result = vision
                .process(image, source.capture_time_ns, out)
                .map(|_| ());
            if let (Ok(()), Some(ssl)) = (&result, ssl.as_mut()) {
                let now_ns = stack::clock::monotonic_ns();
                let t_sent = stack::clock::unix_us() as f64 / 1e6;
                let age_s = now_ns.saturating_sub(source.capture_time_ns) as f64 / 1e9;
                ssl.encoder
                    .detection(out, source.camera_frame_id as u32, t_sent - age_s, t_sent);
                ssl.pending = true;
            }
        })?;
        result?;
        if let Some(ssl) = ssl {
            ssl.send(geometry.latest()?)?;
        }
        Ok(())
    }
}

/// The colour table the configuration names, or the built-in one. The error names
/// the file and what is wrong with it.
fn load_table(settings: &VisionConfig) -> Result<ColorTable> {
    match &settings.color_table {
        Some(path) => {
            let table = settings.load_table().with_context(|| {
                format!(
                    "loading the colour table {} (vision.color_table)",
                    path.display()
                )
            })?;
            let Some(table) = table else {
                bail!("vision.color_table is set but no table was loaded");
            };
            tracing::info!(
                "colour table {} ({} table)",
                path.display(),
                settings.table_kind
            );
            Ok(table)
        }
        None if settings.table_kind != vision::builtin::KIND => bail!(
            "vision.table_kind = \"{}\" needs vision.color_table: the built-in table is {}; \
             make one with `vision calibrate --kind {} --output FILE`",
            settings.table_kind,
            vision::builtin::KIND,
            settings.table_kind
        ),
        None => {
            let table = vision::builtin::table().context("the built-in colour table")?;
            tracing::info!("built-in colour table (the simulator's camera)");
            Ok(table)
        }
    }
}

/// The cameras the match configuration describes (`[camera]`, over `[field]`).
fn cameras(config: &MatchConfig) -> Vec<CameraModel> {
    let camera = &config.camera;
    CameraModel::layout(
        &config.field.field(),
        camera.count,
        camera.width,
        camera.height,
        camera.height_m,
    )
}

/// Geometry from the configuration: field and cameras (no ball model).
fn configured_geometry(config: &MatchConfig, cameras: &[CameraModel]) -> Box<GeometryFrame> {
    let mut geometry: Box<GeometryFrame> = bytemuck::zeroed_box();
    geometry.field = config.field.field().size;
    geometry.camera_count = cameras.len().min(geometry.cameras.len()) as u32;
    for (slot, camera) in geometry.cameras.iter_mut().zip(cameras) {
        *slot = camera.calibration();
    }
    geometry
}

fn run(args: &Args) -> ExitCode {
    runtime::run_stage(
        StageId::Vision,
        &args.stage,
        |stage, settings: VisionConfig| {
            stage.hold_trigger(&topics::CAMERA, &topics::DETECTIONS)?;
            let config = stage.config().clone();
            let table = load_table(&settings)?;
            let cameras = cameras(&config);
            let geometry = configured_geometry(&config, &cameras);
            let vision = Vision::new(
                &settings,
                table,
                cameras,
                config.game.patterns.table(),
                &config.robot,
                &config.field.field(),
            )?;
            Ok((vision, settings, geometry))
        },
        |stage, (vision, settings, geometry)| {
            let ssl = settings
                .ssl_output
                .enabled
                .then(|| SslOutput::open(&settings.ssl_output, geometry))
                .transpose()?;
            if let Some(ssl) = &ssl {
                tracing::info!("ssl output to {}", ssl.to);
            }
            stage.wake_on(&topics::CAMERA)?;
            Ok(VisionStage {
                vision,
                camera: stage.subscribe(&topics::CAMERA)?,
                geometry: stage.subscribe(&topics::GEOMETRY)?,
                detections: stage.publish(&topics::DETECTIONS)?,
                ssl,
            })
        },
    )
}

fn main() -> ExitCode {
    let args = Args::try_parse().unwrap_or_else(|mut error| {
        calibrate_command::explain(&mut error);
        error.exit()
    });
    match &args.command {
        Some(Command::Calibrate(calibrate)) => calibrate_command::run(calibrate),
        None => run(&args),
    }
}
