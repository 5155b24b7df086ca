//! The team-client stage: wakes on every world (and on its clock without one), keeps
//! our connection to the game controller's team port (its own thread), asks for the
//! keeper the operator or the configuration wants until it is granted, sends our
//! advantage choice as the world changes, and publishes the connection's state for the
//! supervisor and the viewer.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Result;
use clap::Parser;
use ipc_types::{
    AdvantageChoice, FrameHeader, NO_KEEPER, OperatorFrame, RefereeFrame, StageId, TeamLinkFrame,
    TeamLinkState, TeamVerification, WorldFrame,
};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};
use stack::config::GameConfig;
use team_client::{LinkEvent, Request, TeamClientConfig, TeamConnection, advantage_choice};

#[derive(Parser)]
#[command(about = "Our side of the game controller's team protocol")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

/// How often the stage looks at the referee and the connection between worlds.
const PERIOD: Duration = Duration::from_millis(20);

/// The link is published at least this often.
const PUBLISH_EVERY: Duration = Duration::from_secs(1);

struct TeamClientStage {
    settings: TeamClientConfig,
    game: GameConfig,
    connection: TeamConnection,
    link: TeamLinkFrame,
    registered: bool,
    /// The advantage choice the controller has, as far as we know.
    advantage_sent: Option<AdvantageChoice>,
    /// A keeper request in flight, or when (and at which command) the last was refused.
    keeper_pending: bool,
    keeper_refused: Option<(Instant, u32)>,
    /// The operator's substitution requests passed on.
    substitutions_asked: u32,
    last_published: Option<Instant>,
    world: Input<WorldFrame>,
    referee: Input<RefereeFrame>,
    operator: Input<OperatorFrame>,
    out: Output<TeamLinkFrame>,
}

impl TeamClientStage {
    /// Takes what the connection thread reports; true if the link changed.
    fn take_events(&mut self) -> bool {
        let events = self.connection.events();
        let changed = !events.is_empty();
        for event in events {
            let link = &mut self.link;
            match event {
                LinkEvent::Connecting => link.state = TeamLinkState::Connecting as u32,
                LinkEvent::Registering => link.state = TeamLinkState::Registering as u32,
                LinkEvent::Registered(verification) => {
                    link.state = TeamLinkState::Registered as u32;
                    link.verification = verification as u32;
                    link.registrations += 1;
                    tracing::info!(
                        "registered with the game controller at {}",
                        link.controller()
                    );
                    self.registered = true;
                    // A new connection knows nothing we asked before.
                    self.advantage_sent = None;
                    self.keeper_pending = false;
                    self.keeper_refused = None;
                }
                LinkEvent::Replied { request, outcome } => {
                    link.replies += 1;
                    if let Request::DesiredKeeper(_) = request {
                        self.keeper_pending = false;
                    }
                    if let Err(reason) = outcome {
                        link.rejections += 1;
                        tracing::info!("game controller refused {request:?}: {reason}");
                        ipc_types::write_text(&mut link.last_error, &reason);
                        if let Request::DesiredKeeper(_) = request {
                            let counter = self
                                .referee
                                .latest()
                                .ok()
                                .flatten()
                                .map_or(0, |r| r.command_counter);
                            self.keeper_refused = Some((Instant::now(), counter));
                        }
                    }
                }
                LinkEvent::Failed(reason) => {
                    if self.registered {
                        tracing::warn!("game controller connection lost: {reason}");
                    }
                    link.state = TeamLinkState::Backoff as u32;
                    link.verification = TeamVerification::Unknown as u32;
                    link.disconnects += 1;
                    ipc_types::write_text(&mut link.last_error, &reason);
                    self.registered = false;
                }
            }
        }
        changed
    }

    /// Asks for what we want and the controller does not have yet.
    fn ask(&mut self) -> Result<()> {
        if !self.registered {
            return Ok(());
        }
        let operator_keeper = self
            .operator
            .latest()?
            .map(|o| o.desired_keeper)
            .filter(|&k| k != NO_KEEPER);
        if let Some(operator) = self.operator.latest()?
            && operator.substitutions != self.substitutions_asked
        {
            self.substitutions_asked = operator.substitutions;
            self.connection.send(Request::SubstituteBot(true));
        }
        let desired = operator_keeper.or(self.settings.desired_keeper);
        self.link.desired_keeper = desired.unwrap_or(NO_KEEPER);
        let referee = self.referee.latest()?.copied();
        if let (Some(keeper), Some(referee)) = (desired, referee) {
            let ours = self.game.our_color(Some(&referee));
            let retry = self.keeper_refused.is_none_or(|(at, counter)| {
                at.elapsed() >= Duration::from_millis(self.settings.keeper_retry_ms)
                    || counter != referee.command_counter
            });
            if referee.team(ours).goalkeeper != keeper && !self.keeper_pending && retry {
                self.connection.send(Request::DesiredKeeper(keeper));
                self.keeper_pending = true;
            }
        }
        Ok(())
    }

    /// Sends our advantage choice in `world` when it changed.
    fn choose_advantage(&mut self, world: &WorldFrame) {
        let choice = advantage_choice(world);
        if self.registered && self.advantage_sent != Some(choice) {
            self.connection.send(Request::Advantage(choice));
            self.advantage_sent = Some(choice);
            self.link.advantage = choice as u32;
        }
    }
}

impl Handler for TeamClientStage {
    fn on_wake(&mut self, ctx: &mut Context, wake: Wake) -> Result<()> {
        let changed = self.take_events();
        self.ask()?;
        if let Wake::Input(_) = wake
            && let Some(world) = self.world.take(ctx)?.copied()
        {
            self.choose_advantage(&world);
        }
        let due = self
            .last_published
            .is_none_or(|at| at.elapsed() >= PUBLISH_EVERY);
        if changed || due {
            let link = self.link;
            self.out
                .send(FrameHeader::default(), |frame| *frame = link)?;
            self.last_published = Some(Instant::now());
        }
        Ok(())
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(
        StageId::TeamClient,
        &args.stage,
        |_, settings: TeamClientConfig| {
            let key = settings
                .private_key
                .as_deref()
                .map(ssl_proto::team::TeamKey::read)
                .transpose()?;
            Ok((settings, key))
        },
        |stage, (settings, key)| {
            let game = stage.config().game.clone();
            let mut referee: Input<RefereeFrame> = stage.subscribe(&topics::REFEREE)?;
            // Both teams under our name (a team against itself): claim our colour.
            let team = referee
                .latest()?
                .filter(|r| r.yellow.name() == game.team_name && r.blue.name() == game.team_name)
                .map(|_| match game.team_color {
                    ipc_types::TeamColor::Yellow => ssl_proto::team::Team::Yellow,
                    ipc_types::TeamColor::Blue => ssl_proto::team::Team::Blue,
                });
            let mut link: TeamLinkFrame = bytemuck::Zeroable::zeroed();
            ipc_types::write_text(&mut link.controller, &settings.address);
            link.desired_keeper = settings.desired_keeper.unwrap_or(NO_KEEPER);
            let connection =
                TeamConnection::spawn(settings.settings(), game.team_name.clone(), team, key)?;
            let mut operator: Input<OperatorFrame> = stage.subscribe(&topics::OPERATOR)?;
            // A restarted client does not ask again for what its predecessor asked.
            let substitutions_asked = operator.latest()?.map_or(0, |o| o.substitutions);
            stage.wake_on(&topics::WORLD)?;
            stage.wake_every(PERIOD);
            Ok(TeamClientStage {
                settings,
                game,
                connection,
                link,
                registered: false,
                advantage_sent: None,
                keeper_pending: false,
                keeper_refused: None,
                substitutions_asked,
                last_published: None,
                world: stage.subscribe(&topics::WORLD)?,
                referee,
                operator,
                out: stage.publish(&topics::TEAM_LINK)?,
            })
        },
    )
}
