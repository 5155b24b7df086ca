//! The radio stage: wakes on every command frame, sends it, and marks the camera
//! frame it derives from as having reached the robots.

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use ipc_types::{CommandFrame, RadioFrame, RadioOutput, RefereeFrame, StageId};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};

#[derive(Parser)]
#[command(about = "Robot commands to the robots")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

struct RadioStage {
    team_color: u32,
    commands: Input<CommandFrame>,
    referee: Input<RefereeFrame>,
    radio: Output<RadioFrame>,
}

impl Handler for RadioStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        let Some(commands) = self.commands.take(ctx)? else {
            return Ok(());
        };
        let robots = commands.robots;
        self.referee.latest()?;
        let team_color = self.team_color;
        self.radio.publish(ctx, |sent| {
            sent.team_color = team_color;
            sent.output = RadioOutput::Simulator as u32;
            sent.robots = robots;
        })?;
        ctx.mark_end_to_end();
        Ok(())
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(StageId::Radio, &args.stage, |stage| {
        stage.wake_on(&topics::COMMANDS)?;
        Ok(RadioStage {
            team_color: stage.config().game.team_color as u32,
            commands: stage.subscribe(&topics::COMMANDS)?,
            referee: stage.subscribe(&topics::REFEREE)?,
            radio: stage.publish(&topics::RADIO)?,
        })
    })
}
