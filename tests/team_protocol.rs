//! Match day against the built-in game controller, as whole matches: the team client
//! registers on the controller's team port, the keeper we ask for is granted when the
//! game allows and refused while it runs, our colour is the one the controller names
//! us, a substitution is carried out, a yellow card takes exactly one robot off, a robot
//! whose feedback stops is reported, and a controller that goes away mid-match is
//! reconnected to without any stage stalling. One at a time with the other
//! whole-pipeline tests (nextest group).

mod common;

use std::time::Duration;

use common::{Observer, Stack, Wakeups, supervisor};
use ipc_types::{
    RadioFrame, RefereeCommand, RefereeFrame, StageId, TeamColor, TeamLinkFrame, TeamLinkState,
    TruthFrame, WorldFrame,
};
use runtime::{Input, topics};

const START: Duration = Duration::from_secs(30);
/// A stoppage comes within this in any match (ball out, goal, no progress).
const STOPPAGE: Duration = Duration::from_secs(90);

/// What the test reads of the stack: the referee, the team link, the world, the radio.
struct Watch {
    referee: Input<RefereeFrame>,
    link: Input<TeamLinkFrame>,
    world: Input<WorldFrame>,
    radio: Input<RadioFrame>,
    truth: Input<TruthFrame>,
    wakeups: Wakeups,
    _node: iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
}

/// The newest of each, as seen at one wake-up.
#[derive(Clone, Copy)]
struct Seen {
    referee: Option<RefereeFrame>,
    link: Option<TeamLinkFrame>,
    world: Option<WorldFrame>,
    radio: Option<RadioFrame>,
    truth: Option<TruthFrame>,
}

impl Watch {
    fn new(stack: &Stack) -> Self {
        // The supervisor creates these topics as it starts; opening one at that very
        // moment can fail, so the watch waits until all open.
        let deadline = std::time::Instant::now() + START;
        loop {
            match Self::open(stack) {
                Ok(watch) => return watch,
                Err(error) if std::time::Instant::now() < deadline => {
                    eprintln!("opening the watch again: {error:#}");
                    std::thread::sleep(Duration::from_millis(50));
                }
                Err(error) => panic!("opening the watch: {error:#}"),
            }
        }
    }

    fn open(stack: &Stack) -> anyhow::Result<Self> {
        let node = stack.prefix.node("team-watch")?;
        Ok(Self {
            referee: Input::open(&node, &topics::REFEREE)?,
            link: Input::open(&node, &topics::TEAM_LINK)?,
            world: Input::open(&node, &topics::WORLD)?,
            radio: Input::open(&node, &topics::RADIO)?,
            truth: Input::open(&node, &topics::TRUTH)?,
            wakeups: Wakeups::default()
                .try_on(&node, &topics::REFEREE)?
                .try_on(&node, &topics::TEAM_LINK)?
                .try_on(&node, &topics::WORLD)?,
            _node: node,
        })
    }

    /// Waits until `done` holds of what is seen; returns that.
    fn until(
        &mut self,
        what: &str,
        timeout: Duration,
        mut done: impl FnMut(&Seen) -> bool,
    ) -> Seen {
        let mut seen = None;
        let (referee, link, world, radio, truth) = (
            &mut self.referee,
            &mut self.link,
            &mut self.world,
            &mut self.radio,
            &mut self.truth,
        );
        self.wakeups.until(what, timeout, || {
            let now = Seen {
                referee: referee.latest().expect("referee").copied(),
                link: link.latest().expect("link").copied(),
                world: world.latest().expect("world").copied(),
                radio: radio.latest().expect("radio").copied(),
                truth: truth.latest().expect("truth").copied(),
            };
            let holds = done(&now);
            seen = Some(now);
            holds
        });
        seen.expect("seen once")
    }
}

fn ours(seen: &Seen) -> Option<&ipc_types::TeamInfo> {
    seen.referee.as_ref().map(|r| &r.blue)
}

fn running(command: Option<RefereeCommand>) -> bool {
    matches!(
        command,
        Some(
            RefereeCommand::NormalStart
                | RefereeCommand::ForceStart
                | RefereeCommand::DirectFreeYellow
                | RefereeCommand::DirectFreeBlue
        )
    )
}

#[test]
fn pipeline_match_day_against_the_built_in_game_controller() {
    let port = common::own_ports(7);
    // Our configured colour is yellow, but the controller names us blue: we play blue.
    let config = format!(
        "{}\n[match]\nteam_name = \"RoboFEI\"\nteam_color = \"yellow\"\n\n\
         [sim.referee]\nyellow_name = \"Basic team\"\nblue_name = \"RoboFEI\"\nbot_substitution_s = 3.0\n\n\
         [sim.feedback]\nsilent_robots = [5]\nsilent_from_s = 2.0\n\n\
         [sim.team_server]\naddress = \"127.0.0.1:{port}\"\n\n\
         [team_client]\naddress = \"127.0.0.1:{port}\"\ndesired_keeper = 2\nreconnect_min_ms = 50\nreconnect_max_ms = 200\nkeeper_retry_ms = 500\n",
        common::TEST_CONFIG,
    );
    let stack = Stack::start_with("matchday", &config, &[]);
    let mut watch = Watch::new(&stack);

    // Registered, and the keeper asked for from the start granted before kickoff.
    let seen = watch.until("registration and keeper 2", START, |s| {
        s.link
            .is_some_and(|l| l.state() == Some(TeamLinkState::Registered))
            && ours(s).is_some_and(|t| t.goalkeeper == 2)
    });
    assert_eq!(ours(&seen).map(|t| t.name()), Some("RoboFEI"));

    // Our colour is the controller's: the world is blue's, the radio commands blue.
    let seen = watch.until("the world and the radio as blue", START, |s| {
        s.world.is_some()
            && s.radio
                .is_some_and(|r| r.robots.iter().any(|c| c.active != 0))
    });
    assert_eq!(
        seen.world.map(|w| w.our_color),
        Some(TeamColor::Blue as u32)
    );
    assert_eq!(
        seen.radio.map(|r| r.team_color),
        Some(TeamColor::Blue as u32)
    );

    // Robot 5's feedback stops (at 2 s): the radio reports it, and only it.
    let seen = watch.until("robot 5 reported silent", START, |s| {
        s.radio.is_some_and(|r| r.silent_robots != 0)
    });
    assert_eq!(seen.radio.map(|r| r.silent_robots), Some(1 << 5));

    // While the game runs, a keeper change is refused with the controller's reason...
    let mut asked = 3;
    let refused = loop {
        watch.until("the game running", STOPPAGE, |s| {
            running(s.referee.and_then(|r| r.command()))
        });
        let before = watch.until("the link", START, |s| s.link.is_some()).link;
        let rejections = before.map_or(0, |l| l.rejections);
        let output = supervisor(&[
            "keeper",
            &asked.to_string(),
            "--prefix",
            stack.prefix.as_str(),
        ]);
        assert!(output.status.success(), "{output:?}");
        let seen = watch.until("an answer to the keeper request", START, |s| {
            s.link.is_some_and(|l| l.rejections > rejections)
                || ours(s).is_some_and(|t| t.goalkeeper == asked)
        });
        match seen.link.filter(|l| l.rejections > rejections) {
            Some(link) => break link,
            // The game had just stopped: granted at once. Ask again while it runs.
            None => asked += 1,
        }
    };
    assert_eq!(
        refused.last_error(),
        "Can not change keeper while game is running."
    );
    assert_eq!(refused.desired_keeper, asked);
    // ...and granted at the next stoppage, the team client asking again.
    let seen = watch.until("the keeper granted at a stoppage", STOPPAGE, |s| {
        ours(s).is_some_and(|t| t.goalkeeper == asked)
    });
    assert!(
        !running(seen.referee.and_then(|r| r.command())),
        "granted while running"
    );

    let status = stack.status();
    assert_eq!(status["team_link"]["state"], "registered", "{status}");
    assert_eq!(status["team_link"]["desired_keeper"], asked, "{status}");

    // A substitution: asked while the game runs, granted as a HALT at the next
    // stoppage, in which our robot 4 leaves and its replacement enters behind our goal
    // line; then the game goes on.
    let output = supervisor(&["substitute", "4", "--prefix", stack.prefix.as_str()]);
    assert!(output.status.success(), "{output:?}");
    let seen = watch.until("the HALT for our substitution", STOPPAGE, |s| {
        ours(s).is_some_and(|t| t.bot_substitution_allowed != 0)
    });
    assert_eq!(
        seen.referee.and_then(|r| r.command()),
        Some(RefereeCommand::Halt)
    );
    assert_eq!(ours(&seen).map(|t| t.bot_substitutions_left), Some(4));
    let seen = watch.until("robot 4 at the substitution spot", START, |s| {
        s.truth.is_some_and(|t| t.blue[4].position[0].abs() > 4.5)
    });
    assert!(ours(&seen).is_some_and(|t| t.bot_substitution_allowed != 0));
    watch.until("the game on after the substitution", START, |s| {
        ours(s).is_some_and(|t| t.bot_substitution_allowed == 0)
            && s.referee.and_then(|r| r.command()) != Some(RefereeCommand::Halt)
    });

    // A yellow card for us from the referee's desk: the controller allows one robot
    // fewer, exactly one of ours leaves by the halfway line and is taken off, and the
    // controller never calls TOO_MANY_ROBOTS on us.
    let output = supervisor(&["yellow-card", "blue", "--prefix", stack.prefix.as_str()]);
    assert!(output.status.success(), "{output:?}");
    let blue_robots = |s: &Seen| {
        s.truth
            .map_or(0, |t| t.blue.iter().filter(|r| r.present != 0).count())
    };
    let seen = watch.until("one robot of ours taken off", STOPPAGE, |s| {
        ours(s).is_some_and(|t| t.max_allowed_bots == 5) && blue_robots(s) == 5
    });
    assert_eq!(ours(&seen).map(|t| t.yellow_cards), Some(1));
    let fouled = |s: &Seen| {
        s.referee.is_some_and(|r| {
            r.game_event_lines()
                .any(|line| line.starts_with("Too many robots: blue"))
        })
    };
    assert!(
        !fouled(&seen),
        "{:?}",
        seen.referee.map(|r| r.game_event_count)
    );

    // The controller goes away mid-match (its simulator restarted): the client
    // reconnects, no other stage restarts, and the granted keeper survives.
    let mut observer = Observer::new(&stack.prefix);
    observer.wait_until("stats from every stage", START, |o| {
        [
            StageId::Tracker,
            StageId::Strategy,
            StageId::Planner,
            StageId::Radio,
            StageId::TeamClient,
        ]
        .iter()
        .all(|&s| !o.pids(s).is_empty())
    });
    let registrations = watch
        .until("the link", START, |s| s.link.is_some())
        .link
        .map_or(0, |l| l.registrations);
    let output = supervisor(&["restart", "sim", "--prefix", stack.prefix.as_str()]);
    assert!(output.status.success(), "{output:?}");
    let seen = watch.until("a new registration after the restart", START, |s| {
        s.link.is_some_and(|l| {
            l.registrations > registrations
                && l.disconnects >= 1
                && l.state() == Some(TeamLinkState::Registered)
        })
    });
    assert_eq!(ours(&seen).map(|t| t.goalkeeper), Some(asked));
    observer.wait_until("frames flowing on after the restart", START, |o| {
        o.seen("radio").len() >= 120
    });
    for stage in [
        StageId::Tracker,
        StageId::Strategy,
        StageId::Planner,
        StageId::Radio,
        StageId::TeamClient,
    ] {
        assert_eq!(
            observer.pids(stage).len(),
            1,
            "{stage} restarted with the simulator"
        );
    }
}
