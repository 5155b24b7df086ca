//! The strategy stage: wakes on every world frame, reads the newest referee and geometry
//! frames, publishes the tasks. All the work is the library's [`strategy::Strategy`].

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use field::Field;
use ipc_types::{GeometryFrame, RefereeFrame, StageId, TaskFrame, WorldFrame};
use runtime::{Context, Handler, Input, Output, StageArgs, Wake, topics};
use strategy::{Strategy, StrategyConfig};

#[derive(Parser)]
#[command(about = "World and referee to tasks")]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

struct StrategyStage {
    strategy: Strategy,
    world: Input<WorldFrame>,
    referee: Input<RefereeFrame>,
    geometry: Input<GeometryFrame>,
    tasks: Output<TaskFrame>,
}

/// A geometry frame's field, if its dimensions make sense.
fn field_of(geometry: &GeometryFrame, robots_per_team: u32) -> Option<Field> {
    let mut size = geometry.field;
    let lengths = [
        size.field_length,
        size.field_width,
        size.goal_width,
        size.defense_area_depth,
        size.defense_area_width,
    ];
    if !lengths
        .iter()
        .all(|v| v.is_finite() && *v > 0.0 && *v < 100.0)
    {
        return None;
    }
    if size.robots_per_team == 0 {
        size.robots_per_team = robots_per_team;
    }
    Some(Field::new(size))
}

impl Handler for StrategyStage {
    fn on_wake(&mut self, ctx: &mut Context, _wake: Wake) -> Result<()> {
        let Some(world) = self.world.take(ctx)? else {
            return Ok(());
        };
        let robots = self.strategy.field().size.robots_per_team;
        if let Some(field) = self.geometry.latest()?.and_then(|g| field_of(g, robots)) {
            self.strategy.set_field(field);
        }
        let referee = self.referee.latest()?;
        let strategy = &mut self.strategy;
        self.tasks
            .publish(ctx, |tasks| strategy.tick(world, referee, tasks))
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    runtime::run_stage(
        StageId::Strategy,
        &args.stage,
        |stage, settings: StrategyConfig| {
            let config = stage.config();
            let strategy = Strategy::new(settings, config.field.field(), config.robot.clone());
            stage.wake_on(&topics::WORLD)?;
            Ok(StrategyStage {
                strategy,
                world: stage.subscribe(&topics::WORLD)?,
                referee: stage.subscribe(&topics::REFEREE)?,
                geometry: stage.subscribe(&topics::GEOMETRY)?,
                tasks: stage.publish(&topics::TASKS)?,
            })
        },
    )
}
