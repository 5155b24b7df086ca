//! The viewer stage: wakes on every world frame and sends it, with the newest tasks,
//! paths and referee state, to the connected browsers; merges every stage's stats into
//! the latency panel on a short tick. Read-only: it publishes nothing but its own stats.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::Result;
use clap::Parser;
use ipc_types::{
    DebugFrame, GeometryFrame, RadioFrame, RefereeFrame, RobotFeedbackFrame, StageId, StatsFrame,
    TaskFrame, TeamLinkFrame, WorldFrame,
};
use runtime::{Context, Handler, Input, StageArgs, Wake, topics};
use stack::clock::monotonic_ns;
use tracing::warn;
use viewer::encode::{LatencyBoard, Scene};
use viewer::server::ServerConfig;
use viewer::{Hub, Kind, ViewerConfig, encode};

#[derive(Parser)]
#[command(about = "Serves the live field view and latency panel to browsers")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

/// How often stats are merged and the geometry is checked.
const TICK: Duration = Duration::from_millis(100);

/// The panel goes out this often.
const STATS_PERIOD_NS: u64 = 1_000_000_000;

/// The geometry is re-sent this often (a client whose queue dropped it gets it back).
const GEOMETRY_PERIOD_NS: u64 = 5_000_000_000;

/// The search tree goes out with one world frame in this many.
const TREE_EVERY: u64 = 6;

struct ViewerStage {
    hub: std::sync::Arc<Hub>,
    world: Input<WorldFrame>,
    tasks: Input<TaskFrame>,
    debug: Input<DebugFrame>,
    referee: Input<RefereeFrame>,
    team_link: Input<TeamLinkFrame>,
    feedback: Input<RobotFeedbackFrame>,
    geometry: Input<GeometryFrame>,
    stats: Input<StatsFrame>,
    /// What the radio sent, for the deadline.
    radio: Input<RadioFrame>,
    board: LatencyBoard,
    tree: bool,
    min_period_ns: u64,
    last_world_ns: u64,
    worlds_sent: u64,
    last_stats_ns: u64,
    last_geometry_ns: u64,
    geometry_sequence: Option<u64>,
    buffer: String,
    stats_frames: Vec<StatsFrame>,
}

impl ViewerStage {
    fn on_world(&mut self, ctx: &mut Context) -> Result<()> {
        let Some(world) = self.world.take(ctx)?.copied() else {
            return Ok(());
        };
        let now = monotonic_ns();
        if !self.hub.has_clients() || now.saturating_sub(self.last_world_ns) < self.min_period_ns {
            return Ok(());
        }
        self.last_world_ns = now;
        let tree = self.tree && self.worlds_sent.is_multiple_of(TREE_EVERY);
        self.worlds_sent += 1;
        let tasks = self.tasks.latest()?.copied();
        let referee = self.referee.latest()?.copied();
        let team_link = self.team_link.latest()?.copied();
        let feedback = self.feedback.latest()?.copied();
        let debug = self.debug.latest()?;
        encode::world(
            &mut self.buffer,
            &Scene {
                world: &world,
                tasks: tasks.as_ref(),
                debug,
                referee: referee.as_ref(),
                team_link: team_link.as_ref(),
                feedback: feedback.as_ref(),
                tree,
                now_ns: now,
            },
        );
        self.hub.publish(Kind::World, self.buffer.clone());
        Ok(())
    }

    fn on_tick(&mut self) -> Result<()> {
        let now = monotonic_ns();
        let frames = &mut self.stats_frames;
        frames.clear();
        self.stats.drain(|frame| frames.push(*frame))?;
        let board = &mut self.board;
        self.radio.drain(|frame| board.sent(&frame.header))?;
        for frame in &self.stats_frames {
            if let Err(error) = self.board.merge(frame, now) {
                warn!("stats refused: {error:#}");
            }
        }
        if let Some(referee) = self.referee.latest()? {
            self.board.referee(referee, now);
        }
        let geometry = self.geometry.latest()?.copied();
        if let Some(geometry) = geometry {
            let changed = self.geometry_sequence != Some(geometry.header.sequence);
            if changed || now.saturating_sub(self.last_geometry_ns) >= GEOMETRY_PERIOD_NS {
                self.geometry_sequence = Some(geometry.header.sequence);
                self.last_geometry_ns = now;
                self.hub
                    .publish(Kind::Geometry, encode::geometry(&geometry));
            }
        }
        if now.saturating_sub(self.last_stats_ns) >= STATS_PERIOD_NS {
            self.last_stats_ns = now;
            let message = self
                .board
                .message(now, self.hub.client_count(), self.hub.dropped());
            self.hub.publish(Kind::Stats, message);
        }
        Ok(())
    }
}

impl Handler for ViewerStage {
    fn on_wake(&mut self, ctx: &mut Context, wake: Wake) -> Result<()> {
        match wake {
            Wake::Input(_) => self.on_world(ctx),
            Wake::Tick => self.on_tick(),
        }
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(
        StageId::Viewer,
        &args.stage,
        |_, viewer: ViewerConfig| {
            let server = ServerConfig {
                address: viewer.socket_address()?,
                max_rate_hz: viewer.max_rate_hz,
                allowed_hosts: viewer.allowed_hosts()?,
                ..ServerConfig::default()
            };
            Ok((viewer, server))
        },
        |stage, (viewer, server)| {
            let config = stage.config();
            let board = LatencyBoard::new(
                config.camera.deadline_ns(),
                config.game.source_stage(),
                monotonic_ns(),
            );
            let hub = Hub::new(viewer.max_clients);
            viewer::server::spawn(server, std::sync::Arc::clone(&hub))?;
            stage.wake_on(&topics::WORLD)?;
            stage.wake_every(TICK);
            Ok(ViewerStage {
                hub,
                world: stage.subscribe(&topics::WORLD)?,
                tasks: stage.subscribe(&topics::TASKS)?,
                debug: stage.subscribe(&topics::DEBUG)?,
                referee: stage.subscribe(&topics::REFEREE)?,
                team_link: stage.subscribe(&topics::TEAM_LINK)?,
                feedback: stage.subscribe(&topics::FEEDBACK)?,
                geometry: stage.subscribe(&topics::GEOMETRY)?,
                stats: stage.subscribe(&topics::STATS)?,
                radio: stage.subscribe_catching_up(&topics::RADIO)?,
                board,
                tree: viewer.tree,
                min_period_ns: (1e9 / viewer.max_rate_hz) as u64 - 2_000_000,
                last_world_ns: 0,
                worlds_sent: 0,
                last_stats_ns: 0,
                last_geometry_ns: 0,
                geometry_sequence: None,
                buffer: String::with_capacity(64 * 1024),
                stats_frames: Vec::with_capacity(64),
            })
        },
    )
}
