//! The radio stage: wakes on every command frame, sends it within the safety limits and
//! marks the camera frame it derives from as having reached the robots (as commands or
//! as stops); between frames it watches for commands that stopped coming.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context as _, Result};
use clap::Parser;
use ipc_types::{
    CommandFrame, FrameHeader, MAX_ROBOTS, OperatorFrame, RadioFrame, RefereeCommand, RefereeFrame,
    RobotCommand, RobotFeedbackFrame, StageId, TeamColor,
};
use radio::{FeedbackWatch, RadioConfig, RadioLink, SafetyLimits, StopReasons, Watchdog, outgoing};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};
use stack::clock::{monotonic_ns, unix_us};
use stack::config::GameConfig;

/// How often the stage checks the watchdog between command frames.
const WATCH_PERIOD: Duration = Duration::from_millis(10);

/// While stopping without commands, stops are repeated this often, ns (60 Hz).
const STOP_REPEAT_NS: u64 = 16_666_667;

#[derive(Parser)]
#[command(about = "Robot commands to the robots")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

struct RadioStage {
    /// Our colour now: the one the game controller names us, else the configured one.
    team_color: TeamColor,
    game: GameConfig,
    config: RadioConfig,
    limits: SafetyLimits,
    watchdog: Watchdog,
    link: RadioLink,
    last_stop_ns: u64,
    commands: Input<CommandFrame>,
    referee: Input<RefereeFrame>,
    operator: Input<OperatorFrame>,
    radio: Output<RadioFrame>,
    /// Our robots' feedback, and which of them answer.
    feedback: Input<RobotFeedbackFrame>,
    feedback_watch: FeedbackWatch,
    silent: u32,
}

impl RadioStage {
    /// The stop reasons that hold regardless of commands arriving.
    fn standing_reasons(&mut self) -> Result<StopReasons> {
        let halted = self
            .referee
            .latest()?
            .is_some_and(|r| r.command() == Some(RefereeCommand::Halt));
        let operator_stop = self.operator.latest()?.is_some_and(|o| o.stop != 0);
        Ok(StopReasons {
            halted,
            operator_stop,
            watchdog: false,
        })
    }

    /// The robots commanded in `robots` that stopped answering; a change is logged.
    fn silent_robots(&mut self, robots: &[RobotCommand; MAX_ROBOTS]) -> Result<u32> {
        let now = monotonic_ns();
        let watch = &mut self.feedback_watch;
        self.feedback.drain(|feedback| watch.heard(feedback, now))?;
        let silent = watch.silent(robots, now);
        let changed = silent ^ self.silent;
        for id in (0..MAX_ROBOTS).filter(|&id| changed & 1 << id != 0) {
            if silent & 1 << id != 0 {
                tracing::warn!("robot {id} stopped answering");
            } else {
                tracing::info!("robot {id} answers again");
            }
        }
        self.silent = silent;
        Ok(silent)
    }

    /// Sends `robots` on the link, then publishes what was sent: derived from the frame
    /// `ctx` handles, or from none (`ctx` is `None`) for the watchdog's stops.
    fn transmit(
        &mut self,
        ctx: Option<&mut Context>,
        robots: &[RobotCommand; MAX_ROBOTS],
        reasons: StopReasons,
    ) -> Result<()> {
        let color = self.game.our_color(self.referee.latest()?);
        if color != self.team_color {
            tracing::info!("the game controller names us {color}: commanding the {color} robots");
            self.link = RadioLink::open(&self.config, color)
                .with_context(|| format!("opening the {:?} output", self.config.output))?;
            self.team_color = color;
        }
        let sent = self.link.send(robots, unix_us() as f64 / 1e6);
        let silent = self.silent_robots(robots)?;
        let (team_color, output) = (self.team_color as u32, self.link.output() as u32);
        let fill = |frame: &mut RadioFrame| {
            frame.silent_robots = silent;
            frame.team_color = team_color;
            frame.output = output;
            frame.flags = reasons.flags();
            frame.robots = *robots;
        };
        match ctx {
            Some(ctx) => self.radio.publish(ctx, fill)?,
            None => self.radio.send(FrameHeader::default(), fill)?,
        }
        Ok(sent?)
    }
}

impl Handler for RadioStage {
    fn on_wake(&mut self, ctx: &mut Context, wake: Wake) -> Result<()> {
        let reasons = self.standing_reasons()?;
        let now = monotonic_ns();
        match wake {
            Wake::Input(_) => {
                let Some(frame) = self.commands.take(ctx)? else {
                    return Ok(());
                };
                let commands = frame.robots;
                self.watchdog.feed(now);
                let robots = outgoing(&self.limits, Some(&commands), reasons);
                self.transmit(Some(&mut *ctx), &robots, reasons)?;
                // The camera frame reached the robots, as commands or as stops.
                ctx.mark_end_to_end();
                if reasons.any() {
                    self.last_stop_ns = now;
                }
            }
            Wake::Tick => {
                if self.watchdog.expired(now)
                    && now.saturating_sub(self.last_stop_ns) >= STOP_REPEAT_NS
                {
                    let reasons = StopReasons {
                        watchdog: true,
                        ..reasons
                    };
                    self.last_stop_ns = now;
                    let robots = outgoing(&self.limits, None, reasons);
                    self.transmit(None, &robots, reasons)?;
                }
            }
        }
        Ok(())
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(StageId::Radio, &args.stage, |stage, config: RadioConfig| {
        let game = stage.config().game.clone();
        let mut referee: Input<RefereeFrame> = stage.subscribe(&topics::REFEREE)?;
        let team_color = game.our_color(referee.latest()?);
        let link = RadioLink::open(&config, team_color)
            .with_context(|| format!("opening the {:?} output", config.output))?;
        stage.wake_on(&topics::COMMANDS)?;
        stage.wake_every(WATCH_PERIOD);
        Ok(RadioStage {
            team_color,
            game,
            limits: SafetyLimits::new(stage.config().robot.clone()),
            watchdog: Watchdog::new(config.watchdog_ns()),
            config,
            link,
            last_stop_ns: 0,
            commands: stage.subscribe(&topics::COMMANDS)?,
            referee,
            operator: stage.subscribe(&topics::OPERATOR)?,
            radio: stage.publish(&topics::RADIO)?,
            feedback: stage.subscribe(&topics::FEEDBACK)?,
            feedback_watch: FeedbackWatch::default(),
            silent: 0,
        })
    })
}
