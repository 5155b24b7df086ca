//! Frames to the JSON messages of the stream. World messages are written by hand into a
//! reused buffer (they go out at up to 60 Hz); positions are integer millimetres and
//! headings integer milliradians, which keeps them small.

use std::collections::VecDeque;
use std::fmt::Write as _;

use anyhow::Result;
use ipc_types::{
    DebugFrame, GeometryFrame, RefereeFrame, Role, Skill, StageId, StatsFrame, TaskFrame,
    WorldFrame, stats_flags,
};
use serde_json::json;
use stack::accounting::Accounting;
use stack::stats::LatencySummary;
use strum::IntoEnumIterator;

fn mm(metres: f32) -> i64 {
    if metres.is_finite() {
        (f64::from(metres) * 1000.0).round() as i64
    } else {
        0
    }
}

/// Metres to the millimetre, as f64 (f32 prints as long decimals in JSON).
fn metres(value: f32) -> f64 {
    mm(value) as f64 / 1000.0
}

/// The geometry message: field dimensions in metres.
pub fn geometry(frame: &GeometryFrame) -> String {
    let f = &frame.field;
    json!({
        "type": "geometry",
        "field": {
            "length": metres(f.field_length),
            "width": metres(f.field_width),
            "goal_width": metres(f.goal_width),
            "goal_depth": metres(f.goal_depth),
            "boundary": metres(f.boundary_width),
            "defense_depth": metres(f.defense_area_depth),
            "defense_width": metres(f.defense_area_width),
            "center_radius": metres(f.center_circle_radius),
            "line": metres(f.line_thickness),
            "penalty_mark": metres(f.goal_center_to_penalty_mark),
            "ball_radius": metres(f.ball_radius),
            "robot_radius": metres(f.max_robot_radius),
        }
    })
    .to_string()
}

/// Everything a world message is made of.
pub struct Scene<'a> {
    /// The tracked world (our frame).
    pub world: &'a WorldFrame,
    /// The newest tasks.
    pub tasks: Option<&'a TaskFrame>,
    /// The newest paths and tree.
    pub debug: Option<&'a DebugFrame>,
    /// The newest referee state.
    pub referee: Option<&'a RefereeFrame>,
    /// The team client's connection to the game controller.
    pub team_link: Option<&'a ipc_types::TeamLinkFrame>,
    /// Our robots' feedback.
    pub feedback: Option<&'a ipc_types::RobotFeedbackFrame>,
    /// Include the search tree.
    pub tree: bool,
    /// Now, CLOCK_MONOTONIC ns (for the age shown).
    pub now_ns: u64,
}

fn role_name(role: u32) -> &'static str {
    match Role::from_repr(role) {
        Some(Role::GoalKeeper) => "goalkeeper",
        Some(Role::Defender) => "defender",
        Some(Role::MidFielder) => "midfielder",
        Some(Role::Attacker) => "attacker",
        Some(Role::None) | None => "",
    }
}

fn skill_name(skill: u32) -> &'static str {
    match Skill::from_repr(skill) {
        Some(Skill::DribbleToPosition) => "dribble",
        Some(Skill::ShootToGoal) => "shoot",
        Some(Skill::PassToFloor) => "pass",
        Some(Skill::PassToLift) => "chip-pass",
        Some(Skill::ReceivePass) => "receive",
        Some(Skill::DeltaDefense) => "delta-defense",
        Some(Skill::TackleBall) => "tackle",
        Some(Skill::DefendGoal) => "defend-goal",
        Some(Skill::MoveTo) => "move",
        Some(Skill::Stop) => "stop",
        Some(Skill::None) | None => "",
    }
}

fn robots(out: &mut String, robots: &[ipc_types::RobotState]) {
    out.push('[');
    let mut first = true;
    for (id, robot) in robots.iter().enumerate() {
        if robot.valid == 0 {
            continue;
        }
        if !first {
            out.push(',');
        }
        first = false;
        let _ = write!(
            out,
            "[{id},{},{},{},{},{}]",
            mm(robot.position[0]),
            mm(robot.position[1]),
            mm(robot.heading),
            mm(robot.velocity[0]),
            mm(robot.velocity[1])
        );
    }
    out.push(']');
}

/// Writes the world message for `scene` into `out` (cleared first).
pub fn world(out: &mut String, scene: &Scene<'_>) {
    out.clear();
    let world = scene.world;
    let header = &world.header;
    let age_us = if header.capture_time_ns != 0 {
        scene.now_ns.saturating_sub(header.capture_time_ns) / 1_000
    } else {
        0
    };
    let _ = write!(
        out,
        "{{\"type\":\"world\",\"frame\":{},\"age_us\":{age_us},\"our_color\":\"{}\",\"ball\":",
        header.camera_frame_id,
        if world.our_color == 1 {
            "blue"
        } else {
            "yellow"
        }
    );
    let ball = &world.ball;
    if ball.valid != 0 {
        let _ = write!(
            out,
            "[{},{},{},{}]",
            mm(ball.position[0]),
            mm(ball.position[1]),
            mm(ball.velocity[0]),
            mm(ball.velocity[1])
        );
    } else {
        out.push_str("null");
    }
    out.push_str(",\"ours\":");
    robots(out, &world.ours);
    out.push_str(",\"theirs\":");
    robots(out, &world.theirs);

    out.push_str(",\"tasks\":[");
    if let Some(tasks) = scene.tasks {
        let mut first = true;
        for (id, task) in tasks.robots.iter().enumerate() {
            if task.active == 0 {
                continue;
            }
            if !first {
                out.push(',');
            }
            first = false;
            let _ = write!(
                out,
                "[{id},\"{}\",\"{}\",{},{},{}]",
                role_name(task.role),
                skill_name(task.skill),
                mm(task.target_position[0]),
                mm(task.target_position[1]),
                mm(task.target_heading)
            );
        }
    }
    out.push_str("],\"paths\":[");
    if let Some(debug) = scene.debug {
        let count = (debug.path_count as usize).min(debug.paths.len());
        for (i, path) in debug.paths[..count].iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            let _ = write!(out, "[{},[", path.robot_id);
            let points = (path.point_count as usize).min(path.points.len());
            for (j, point) in path.points[..points].iter().enumerate() {
                if j > 0 {
                    out.push(',');
                }
                let _ = write!(out, "{},{}", mm(point[0]), mm(point[1]));
            }
            out.push_str("]]");
        }
    }
    out.push(']');
    if scene.tree
        && let Some(debug) = scene.debug
    {
        let edges = (debug.tree_edge_count as usize).min(debug.tree_edges.len());
        let _ = write!(out, ",\"tree\":[{},[", debug.tree_robot_id);
        for (i, edge) in debug.tree_edges[..edges].iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            let _ = write!(
                out,
                "{},{},{},{}",
                mm(edge[0]),
                mm(edge[1]),
                mm(edge[2]),
                mm(edge[3])
            );
        }
        out.push_str("]]");
    }
    out.push_str(",\"referee\":");
    match scene.referee {
        Some(referee) => {
            let stage = referee
                .stage()
                .map_or_else(|| "unknown".to_owned(), |s| format!("{s:?}"));
            let command = referee
                .command()
                .map_or_else(|| "unknown".to_owned(), |c| format!("{c:?}"));
            let next = ipc_types::RefereeCommand::from_repr(referee.next_command)
                .map(|c| format!("{c:?}"));
            let team = |t: &ipc_types::TeamInfo| {
                json!({
                    "name": t.name(),
                    "goalkeeper": t.goalkeeper,
                    "yellow_cards": t.yellow_cards,
                    "card_times_s": t
                        .yellow_card_times_us
                        .iter()
                        .filter(|&&us| us > 0)
                        .map(|&us| us / 1_000_000)
                        .collect::<Vec<_>>(),
                    "fouls": t.foul_counter,
                    "max_allowed_bots": t.max_allowed_bots,
                    "substituting": t.bot_substitution_allowed != 0,
                })
            };
            let _ = write!(
                out,
                "{{\"stage\":\"{stage}\",\"command\":\"{command}\",\"yellow\":{},\"blue\":{},\"time_left_s\":{},\"blue_positive\":{},\"next_command\":{},\"action_time_left_s\":{},\"status_message\":{},\"teams\":{}}}",
                referee.yellow.score,
                referee.blue.score,
                referee.stage_time_left_us / 1_000_000,
                referee.blue_team_on_positive_half != 0,
                json!(next),
                referee.action_time_remaining_us / 1_000_000,
                json!(ipc_types::read_text(&referee.status_message)),
                json!({"yellow": team(&referee.yellow), "blue": team(&referee.blue)}),
            );
        }
        None => out.push_str("null"),
    }
    // Per answering robot: id, battery %, kicker charged, ball contact, error bits.
    out.push_str(",\"feedback\":[");
    if let Some(feedback) = scene.feedback {
        let answering = feedback
            .robots
            .iter()
            .enumerate()
            .filter(|(_, r)| r.answered != 0);
        for (i, (id, robot)) in answering.enumerate() {
            let _ = write!(
                out,
                "{}[{id},{},{},{},{}]",
                if i == 0 { "" } else { "," },
                (robot.battery * 100.0).round() as i64,
                robot.kicker_charged != 0,
                robot.ball_contact != 0,
                robot.errors
            );
        }
    }
    out.push(']');
    out.push_str(",\"team_link\":");
    match scene
        .team_link
        .filter(|l| l.state() != Some(ipc_types::TeamLinkState::Off))
    {
        Some(link) => {
            let state = link.state().unwrap_or_default();
            let _ = write!(
                out,
                "{}",
                json!({
                    "state": state.to_string(),
                    "controller": link.controller(),
                    "registrations": link.registrations,
                    "rejections": link.rejections,
                    "last_error": link.last_error(),
                })
            );
        }
        None => out.push_str("null"),
    }
    out.push('}');
}

/// Points of the latency chart kept (one a second).
pub const SERIES_POINTS: usize = 120;

/// Restart events kept for the panel.
pub const EVENTS_KEPT: usize = 20;

/// The latency panel: the supervisor's accounts over the stats topic, plus the stage
/// processes seen (a new process of a stage is a restart), a time series of the
/// end-to-end latency and the restart events.
pub struct LatencyBoard {
    accounts: Accounting,
    started_ns: u64,
    pids: [u32; StageId::COUNT],
    restarts: [u32; StageId::COUNT],
    series: VecDeque<[f64; 3]>,
    events: VecDeque<(f64, String)>,
    refused: u64,
    /// The referee's game events seen so far in its current list.
    game_events_seen: u32,
}

impl LatencyBoard {
    /// An empty board judging against `deadline_ns`, counting camera frames at `source`.
    pub fn new(deadline_ns: u64, source: StageId, now_ns: u64) -> Self {
        Self {
            accounts: Accounting::new(deadline_ns, source),
            started_ns: now_ns,
            pids: [0; StageId::COUNT],
            restarts: [0; StageId::COUNT],
            series: VecDeque::with_capacity(SERIES_POINTS),
            events: VecDeque::with_capacity(EVENTS_KEPT),
            refused: 0,
            game_events_seen: 0,
        }
    }

    fn seconds(&self, now_ns: u64) -> f64 {
        now_ns.saturating_sub(self.started_ns) as f64 / 1e9
    }

    /// Judges one frame the radio sent ([`Accounting::sent`]).
    pub fn sent(&mut self, header: &ipc_types::FrameHeader) {
        self.accounts.sent(header);
    }

    /// Adds one stats frame.
    pub fn merge(&mut self, frame: &StatsFrame, now_ns: u64) -> Result<()> {
        let Some(stage) = frame.stage() else {
            return Ok(());
        };
        let index = stage as usize;
        let known = self.pids[index];
        if frame.pid != known {
            if known != 0 && frame.flags & stats_flags::READY != 0 {
                self.restarts[index] += 1;
                let t = self.seconds(now_ns);
                self.event(t, format!("{stage} restarted (pid {})", frame.pid));
            }
            self.pids[index] = frame.pid;
        }
        if let Err(error) = self.accounts.merge(stage, frame) {
            self.refused += 1;
            return Err(error);
        }
        // Either count, not their sum: garbage counts may overflow it.
        if stage == StageId::Radio && (frame.end_to_end_on_time > 0 || frame.end_to_end_late > 0) {
            let interval = stack::stats::read_histogram(&frame.end_to_end_ns)?;
            let summary = LatencySummary::of(&interval);
            if self.series.len() == SERIES_POINTS {
                self.series.pop_front();
            }
            self.series.push_back([
                self.seconds(now_ns),
                summary.p50 as f64 / 1e6,
                summary.p99 as f64 / 1e6,
            ]);
        }
        Ok(())
    }

    /// Adds the game events of `referee` not seen before to the event list. The
    /// referee's list grows during a stoppage and starts again after the game ran: a
    /// shorter list is a new one.
    pub fn referee(&mut self, referee: &RefereeFrame, now_ns: u64) {
        let count = referee.game_event_count;
        let seen = if count < self.game_events_seen {
            0
        } else {
            self.game_events_seen
        };
        let lines: Vec<&str> = referee.game_event_lines().collect();
        let new = ((count - seen) as usize).min(lines.len());
        let t = self.seconds(now_ns);
        for line in &lines[lines.len() - new..] {
            self.event(t, format!("referee: {line}"));
        }
        self.game_events_seen = count;
    }

    fn event(&mut self, t: f64, message: String) {
        if self.events.len() == EVENTS_KEPT {
            self.events.pop_front();
        }
        self.events.push_back((t, message));
    }

    /// Restarts of `stage` seen.
    pub fn restarts(&self, stage: StageId) -> u32 {
        self.restarts[stage as usize]
    }

    /// The stats message, with `clients` and `dropped` of the viewer itself.
    pub fn message(&self, now_ns: u64, clients: usize, dropped: u64) -> String {
        let ms = |ns: u64| ns as f64 / 1e6;
        let stages: Vec<serde_json::Value> = StageId::iter()
            .filter_map(|stage| {
                let totals = self.accounts.stage(stage)?;
                let interval = &totals.last_interval;
                Some(json!({
                    "name": stage.name(),
                    "pid": self.pids[stage as usize],
                    "rate_hz": (interval.rate_hz * 10.0).round() / 10.0,
                    "p50_ms": ms(interval.processing.p50),
                    "p99_ms": ms(interval.processing.p99),
                    "age_p99_ms": ms(interval.age.p99),
                    "skipped": totals.skipped,
                    "rejected": totals.rejected,
                    "restarts": self.restarts[stage as usize],
                }))
            })
            .collect();
        let end_to_end = self.accounts.end_to_end();
        json!({
            "type": "stats",
            "uptime_s": self.seconds(now_ns),
            "deadline_ms": self.accounts.deadline_ms(),
            "frames": self.accounts.frames(),
            "deadline_misses": self.accounts.deadline_misses(false),
            "end_to_end": { "p50_ms": ms(end_to_end.p50), "p99_ms": ms(end_to_end.p99), "max_ms": ms(end_to_end.max) },
            "stages": stages,
            "series": self.series,
            "events": self.events.iter().map(|(t, m)| json!([t, m])).collect::<Vec<_>>(),
            "viewer": { "clients": clients, "dropped": dropped, "refused_stats": self.refused },
        })
        .to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;

    #[test]
    fn world_message_is_json_with_the_robots_and_ball() {
        let mut frame = WorldFrame::zeroed();
        frame.ball.valid = 1;
        frame.ball.position = [1.0, -0.5, 0.0];
        frame.ours[3].valid = 1;
        frame.ours[3].position = [0.25, 0.5];
        frame.theirs[0].valid = 1;
        let mut tasks = TaskFrame::zeroed();
        tasks.robots[3].active = 1;
        tasks.robots[3].role = Role::Attacker as u32;
        tasks.robots[3].skill = Skill::ShootToGoal as u32;
        let mut debug = DebugFrame::zeroed();
        debug.path_count = 1;
        debug.paths[0].robot_id = 3;
        debug.paths[0].point_count = 2;
        debug.paths[0].points[1] = [1.0, 1.0];
        debug.tree_edge_count = 1;
        let mut out = String::new();
        world(
            &mut out,
            &Scene {
                world: &frame,
                tasks: Some(&tasks),
                debug: Some(&debug),
                referee: None,
                team_link: None,
                feedback: None,
                tree: true,
                now_ns: 0,
            },
        );
        let value: serde_json::Value = serde_json::from_str(&out).expect(&out);
        assert_eq!(value["ball"], json!([1000, -500, 0, 0]));
        assert_eq!(value["ours"][0], json!([3, 250, 500, 0, 0, 0]));
        assert_eq!(value["theirs"].as_array().map(Vec::len), Some(1));
        assert_eq!(value["tasks"][0][1], "attacker");
        assert_eq!(value["paths"][0], json!([3, [0, 0, 1000, 1000]]));
        assert_eq!(value["tree"][1], json!([0, 0, 0, 0]));
        assert!(value["referee"].is_null());
        assert!(value["team_link"].is_null());
    }

    #[test]
    fn the_referee_and_the_game_controller_link_are_shown() {
        let frame = WorldFrame::zeroed();
        let mut referee = RefereeFrame::zeroed();
        referee.command = ipc_types::RefereeCommand::Stop as u32;
        referee.next_command = ipc_types::RefereeCommand::DirectFreeBlue as u32;
        referee.blue.goalkeeper = 3;
        ipc_types::write_text(&mut referee.blue.name, "Robo\"FEI\"");
        ipc_types::write_text(&mut referee.status_message, "keep 0.5 m");
        let mut link = ipc_types::TeamLinkFrame::zeroed();
        link.state = ipc_types::TeamLinkState::Backoff as u32;
        ipc_types::write_text(&mut link.controller, "127.0.0.1:10008");
        ipc_types::write_text(&mut link.last_error, "connection refused");
        let mut feedback = ipc_types::RobotFeedbackFrame::zeroed();
        feedback.robots[2] = ipc_types::RobotFeedback {
            answered: 1,
            ball_contact: 1,
            kicker_charged: 1,
            battery: 0.874,
            errors: 0,
            reserved: 0,
        };
        let mut out = String::new();
        world(
            &mut out,
            &Scene {
                world: &frame,
                tasks: None,
                debug: None,
                referee: Some(&referee),
                team_link: Some(&link),
                feedback: Some(&feedback),
                tree: false,
                now_ns: 0,
            },
        );
        let value: serde_json::Value = serde_json::from_str(&out).expect(&out);
        let shown = &value["referee"];
        assert_eq!(shown["next_command"], "DirectFreeBlue");
        assert_eq!(shown["status_message"], "keep 0.5 m");
        assert_eq!(shown["teams"]["blue"]["name"], "Robo\"FEI\"");
        assert_eq!(shown["teams"]["blue"]["goalkeeper"], 3);
        assert_eq!(value["feedback"], json!([[2, 87, true, true, 0]]));
        assert_eq!(value["team_link"]["state"], "backoff");
        assert_eq!(value["team_link"]["last_error"], "connection refused");
    }

    #[test]
    fn game_events_join_the_event_list_once_each() {
        let mut board = LatencyBoard::new(16_666_667, StageId::Sim, 0);
        let mut referee = RefereeFrame::zeroed();
        let lines = |board: &LatencyBoard| -> Vec<String> {
            let message: serde_json::Value =
                serde_json::from_str(&board.message(0, 0, 0)).expect("json");
            message["events"]
                .as_array()
                .map(|events| {
                    events
                        .iter()
                        .map(|e| e[1].as_str().unwrap_or("").to_owned())
                        .collect()
                })
                .unwrap_or_default()
        };
        referee.set_game_events(["Ball left field touch line (blue)"].into_iter());
        board.referee(&referee, 1);
        board.referee(&referee, 2);
        referee.set_game_events(
            ["Ball left field touch line (blue)", "Yellow card for blue"].into_iter(),
        );
        board.referee(&referee, 3);
        assert_eq!(
            lines(&board),
            [
                "referee: Ball left field touch line (blue)",
                "referee: Yellow card for blue"
            ]
        );
        // A shorter list is the next stoppage's.
        referee.set_game_events(["Goal (yellow)"].into_iter());
        board.referee(&referee, 4);
        assert_eq!(
            lines(&board).last().map(String::as_str),
            Some("referee: Goal (yellow)")
        );
        assert_eq!(lines(&board).len(), 3);
    }

    #[test]
    fn radio_counts_summing_past_u64_max_still_chart_the_interval() {
        let mut board = LatencyBoard::new(16_666_667, StageId::Sim, 0);
        let mut frame = StatsFrame::zeroed();
        frame.stage = StageId::Radio as u32;
        frame.end_to_end_on_time = u64::MAX;
        frame.end_to_end_late = 1;
        let mut latencies = stack::stats::new_histogram();
        stack::stats::record(&mut latencies, 5_000_000);
        stack::stats::write_histogram(&latencies, &mut frame.end_to_end_ns);
        board.merge(&frame, 1).expect("valid");
        let message: serde_json::Value =
            serde_json::from_str(&board.message(2, 0, 0)).expect("json");
        assert_eq!(
            message["series"].as_array().map(Vec::len),
            Some(1),
            "{message}"
        );
    }

    #[test]
    fn a_new_process_of_a_stage_is_a_restart() {
        let mut board = LatencyBoard::new(16_666_667, StageId::Sim, 0);
        let mut frame = StatsFrame::zeroed();
        frame.stage = StageId::Vision as u32;
        frame.pid = 10;
        frame.flags = stats_flags::READY;
        board.merge(&frame, 1).expect("valid");
        frame.flags = 0;
        board.merge(&frame, 2).expect("valid");
        frame.pid = 11;
        frame.flags = stats_flags::READY;
        board.merge(&frame, 3).expect("valid");
        assert_eq!(board.restarts(StageId::Vision), 1);
        let message: serde_json::Value =
            serde_json::from_str(&board.message(4, 1, 0)).expect("json");
        assert_eq!(message["stages"][0]["name"], "vision");
        assert_eq!(message["stages"][0]["restarts"], 1);
        assert!(
            message["events"][0][1]
                .as_str()
                .is_some_and(|e| e.contains("vision restarted"))
        );
    }
}
