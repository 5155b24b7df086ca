//! The radio stage: wakes on every command frame, sends it within the safety limits and
//! marks the camera frame it derives from as having reached the robots (as commands or
//! as stops); between frames it watches for commands that stopped coming. Every wake it
//! also takes the replies waiting on the link; with an external output it publishes
//! them as the `feedback` topic, one frame with each frame sent (the built-in simulator
//! publishes its own, so the topic has one publisher either way).

use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context as _, Result};
use clap::Parser;
use ipc_types::{
    CommandFrame, FrameHeader, MAX_ROBOTS, OperatorFrame, RadioFrame, RefereeCommand, RefereeFrame,
    RobotCommand, RobotFeedbackFrame, StageId, TeamColor,
};
use radio::{
    FeedbackWatch, Gathered, RadioConfig, RadioLink, SafetyLimits, StopReasons, Watchdog, outgoing,
};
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
    feedback: Feedback,
    feedback_watch: FeedbackWatch,
    silent: u32,
}

/// Where our robots' feedback comes from.
enum Feedback {
    /// The built-in simulator publishes it.
    Topic(Input<RobotFeedbackFrame>),
    /// The link's replies, which this stage publishes.
    Replies(Box<Replies>),
}

/// The feedback this stage publishes, and what the link heard for the next frame.
struct Replies {
    output: Output<RobotFeedbackFrame>,
    gathered: Gathered,
}

impl RadioStage {
    /// The stop reasons that hold regardless of commands arriving. An input that cannot
    /// be read is a fault, never a reason to send nothing: it is counted and the robots
    /// are stopped.
    fn standing_reasons(&mut self, ctx: &mut Context) -> StopReasons {
        let mut fault = false;
        let halted = match self.referee.latest() {
            Ok(referee) => referee.is_some_and(|r| r.command() == Some(RefereeCommand::Halt)),
            Err(error) => {
                ctx.reject(&error.context("reading the referee: the robots are stopped"));
                fault = true;
                false
            }
        };
        let operator_stop = match self.operator.latest() {
            Ok(operator) => operator.is_some_and(|o| o.stop != 0),
            Err(error) => {
                ctx.reject(&error.context("reading the operator: the robots are stopped"));
                fault = true;
                false
            }
        };
        StopReasons {
            halted,
            operator_stop,
            watchdog: false,
            fault,
        }
    }

    /// Takes the replies waiting on the link; bad ones and the simulator's errors are
    /// counted as rejected and logged (at most once a second), and so is a failing
    /// socket: the commands still go out.
    fn receive_replies(&mut self, ctx: &mut Context) {
        let Feedback::Replies(replies) = &mut self.feedback else {
            return;
        };
        let gathered = &mut replies.gathered;
        let received = self.link.receive(|reply| match reply {
            Ok(reply) => {
                for robot in &reply.robots {
                    gathered.heard(robot);
                }
                for error in &reply.simulator_errors {
                    ctx.reject(&anyhow::anyhow!("the simulator reports {error}"));
                }
            }
            Err(bad) => ctx.reject(&bad.into()),
        });
        if let Err(error) = received {
            ctx.reject(&error.into());
        }
    }

    /// Publishes what the replies said since the last frame, derived from the frame
    /// `ctx` handles (or from none), and hands it to the watch where the output answers
    /// every command.
    fn publish_feedback(&mut self, ctx: Option<&mut Context>, now: u64) -> Result<()> {
        match &mut self.feedback {
            Feedback::Topic(input) => {
                let watch = &mut self.feedback_watch;
                input.drain(|feedback| watch.heard(feedback, now))?;
            }
            Feedback::Replies(replies) => {
                let Replies { output, gathered } = &mut **replies;
                let mut sent = None;
                let fill = |frame: &mut RobotFeedbackFrame| {
                    gathered.write_frame(frame);
                    sent = Some(*frame);
                };
                match ctx {
                    Some(ctx) => output.publish(ctx, fill)?,
                    None => output.send(FrameHeader::default(), fill)?,
                }
                if let Some(frame) = sent.filter(|_| self.link.answers_every_command()) {
                    self.feedback_watch.heard(&frame, now);
                }
            }
        }
        Ok(())
    }

    /// The robots commanded in `robots` that stopped answering; a change is logged.
    fn silent_robots(&mut self, robots: &[RobotCommand; MAX_ROBOTS]) -> Result<u32> {
        let now = monotonic_ns();
        let silent = self.feedback_watch.silent(robots, now);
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
        // A referee that cannot be read leaves our colour as it was.
        let color = match self.referee.latest() {
            Ok(referee) => self.game.our_color(referee),
            Err(_) => self.team_color,
        };
        if color != self.team_color {
            tracing::info!("the game controller names us {color}: commanding the {color} robots");
            self.link = RadioLink::open(&self.config, color)
                .with_context(|| format!("opening the {:?} output", self.config.output))?;
            self.team_color = color;
        }
        let sent = self.link.send(robots, unix_us() as f64 / 1e6);
        let mut ctx = ctx;
        self.publish_feedback(ctx.as_deref_mut(), monotonic_ns())?;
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

/// Stops sent when the radio exits, a camera period apart: one lost datagram does not
/// leave a robot driving on its last command.
const EXIT_STOPS: u32 = 3;
/// Time between the exit's stops.
const EXIT_STOP_GAP: Duration = Duration::from_millis(10);

impl Handler for RadioStage {
    /// A burst of stops on the output (and the radio topic) before the radio goes.
    fn on_exit(&mut self) -> Result<()> {
        let reasons = StopReasons {
            fault: true,
            ..StopReasons::default()
        };
        let stops = outgoing(&self.limits, None, reasons);
        for k in 0..EXIT_STOPS {
            if k > 0 {
                std::thread::sleep(EXIT_STOP_GAP);
            }
            self.transmit(None, &stops, reasons)?;
        }
        tracing::info!("sent {EXIT_STOPS} stops to every robot before stopping");
        Ok(())
    }

    fn on_wake(&mut self, ctx: &mut Context, wake: Wake) -> Result<()> {
        self.receive_replies(ctx);
        let reasons = self.standing_reasons(ctx);
        let now = monotonic_ns();
        match wake {
            Wake::Input(_) => {
                let commands = match self.commands.take(ctx) {
                    Ok(Some(frame)) => frame.robots,
                    Ok(None) => return Ok(()),
                    Err(error) => {
                        // Commands that cannot be read: stops, then the error counted.
                        let reasons = StopReasons {
                            fault: true,
                            ..reasons
                        };
                        self.last_stop_ns = now;
                        self.transmit(None, &outgoing(&self.limits, None, reasons), reasons)?;
                        return Err(error.context("reading the commands: the robots are stopped"));
                    }
                };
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
    runtime::run_stage(
        StageId::Radio,
        &args.stage,
        |stage, config: RadioConfig| {
            stage.hold_trigger(&topics::COMMANDS, &topics::RADIO)?;
            Ok(config)
        },
        radio_stage,
    )
}

/// Opens the radio's output (its sockets or serial device) and its topics.
fn radio_stage(stage: &mut runtime::Stage, config: RadioConfig) -> Result<RadioStage> {
    // Held since the load step: a replacement's first command is the one its
    // predecessor did not send.
    stage.wake_on(&topics::COMMANDS)?;
    let commands = stage.subscribe(&topics::COMMANDS)?;
    let game = stage.config().game.clone();
    let mut referee: Input<RefereeFrame> = stage.subscribe(&topics::REFEREE)?;
    let team_color = game.our_color(referee.latest()?);
    let link = RadioLink::open(&config, team_color)
        .with_context(|| format!("opening the {:?} output", config.output))?;
    // One publisher of feedback: this stage for an external output, else the
    // built-in simulator.
    let feedback = if link.has_replies() {
        Feedback::Replies(Box::new(Replies {
            output: stage.publish(&topics::FEEDBACK)?,
            gathered: Gathered::default(),
        }))
    } else {
        Feedback::Topic(stage.subscribe(&topics::FEEDBACK)?)
    };
    stage.wake_every(WATCH_PERIOD);
    Ok(RadioStage {
        team_color,
        game,
        limits: SafetyLimits::new(stage.config().robot.clone()),
        watchdog: Watchdog::new(config.watchdog_ns()),
        config,
        link,
        last_stop_ns: 0,
        commands,
        referee,
        operator: stage.subscribe(&topics::OPERATOR)?,
        radio: stage.publish(&topics::RADIO)?,
        feedback,
        feedback_watch: FeedbackWatch::default(),
        silent: 0,
    })
}
