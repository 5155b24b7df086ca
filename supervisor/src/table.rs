//! The live table: per stage rate, processing and age percentiles, skipped frames and
//! restarts; end-to-end latency and deadline misses.

use std::fmt::Write as _;

use ipc_types::{ControlResponse, StageId, StageState};

/// Renders `status` as the table users watch during a match.
pub fn render(
    status: &ControlResponse,
    prefix: &str,
    deadline_ms: f64,
    events: &[String],
) -> String {
    let uptime = status.uptime_ns / 1_000_000_000;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "SSL stack  prefix {prefix}  up {:02}:{:02}:{:02}  deadline {deadline_ms:.3} ms",
        uptime / 3600,
        uptime / 60 % 60,
        uptime % 60
    );
    if status.operator_stop != 0 {
        let _ = writeln!(
            out,
            "OPERATOR STOP: every robot is held stopped (supervisor release)"
        );
    }
    let _ = writeln!(
        out,
        "{:<11} {:<10} {:>7} {:>7} {:>8} {:>9} {:>9} {:>11} {:>8} {:>8}",
        "stage",
        "state",
        "pid",
        "standby",
        "rate Hz",
        "p50 ms",
        "p99 ms",
        "age p99 ms",
        "skipped",
        "restarts"
    );
    for stage in status.stages.iter().take(status.stage_count as usize) {
        let name = StageId::from_repr(stage.stage).map_or("?", StageId::name);
        let state = StageState::from_repr(stage.state).unwrap_or_default();
        let _ = writeln!(
            out,
            "{name:<11} {:<10} {:>7} {:>7} {:>8.1} {:>9.3} {:>9.3} {:>11.3} {:>8} {:>8}",
            state.to_string(),
            stage.pid,
            if stage.standby_pid == 0 {
                "-".to_owned()
            } else {
                stage.standby_pid.to_string()
            },
            stage.rate_hz,
            ms(stage.processing_p50_ns),
            ms(stage.processing_p99_ns),
            ms(stage.age_p99_ns),
            stage.skipped,
            stage.restarts
        );
    }
    let link = &status.team_link;
    if let Some(state) = link.state().filter(|&s| s != ipc_types::TeamLinkState::Off) {
        let _ = write!(
            out,
            "game controller {}  {state}  registrations {}  rejections {}",
            link.controller(),
            link.registrations,
            link.rejections
        );
        if !link.last_error().is_empty() {
            let _ = write!(out, "  last: {}", link.last_error());
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(
        out,
        "end to end  p50 {:.3} ms  p99 {:.3} ms  deadline misses {} of {} frames",
        ms(status.end_to_end_p50_ns),
        ms(status.end_to_end_p99_ns),
        status.deadline_misses,
        status.frames
    );
    for event in events {
        let _ = writeln!(out, "  {event}");
    }
    out
}

fn ms(ns: u64) -> f64 {
    ns as f64 / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;
    use ipc_types::StageStatus;

    #[test]
    fn every_stage_gets_a_row() {
        let mut status = ControlResponse::zeroed();
        status.stage_count = StageId::COUNT as u32;
        for (i, stage) in status.stages.iter_mut().enumerate() {
            *stage = StageStatus {
                stage: i as u32,
                state: StageState::Running as u32,
                rate_hz: 60.0,
                processing_p99_ns: 1_500_000,
                ..StageStatus::default()
            };
        }
        status.frames = 600;
        let table = render(
            &status,
            "ssl",
            16.667,
            &["00:00:03 vision restarted".into()],
        );
        for name in [
            "sim",
            "vision",
            "tracker",
            "strategy",
            "planner",
            "radio",
            "logger",
            "viewer",
            "team-client",
        ] {
            assert!(
                table.lines().any(|l| l.starts_with(name)),
                "{name} in\n{table}"
            );
        }
        assert!(table.contains("1.500"), "{table}");
        assert!(table.contains("of 600 frames"), "{table}");
        assert!(table.contains("vision restarted"), "{table}");
        // No team client talking: no line about the game controller.
        assert!(!table.contains("game controller"), "{table}");
    }

    #[test]
    fn the_game_controller_link_gets_a_line() {
        let mut status = ControlResponse::zeroed();
        let link = &mut status.team_link;
        link.state = ipc_types::TeamLinkState::Backoff as u32;
        link.registrations = 1;
        link.rejections = 2;
        ipc_types::write_text(&mut link.controller, "10.0.0.2:10008");
        ipc_types::write_text(&mut link.last_error, "10.0.0.2:10008: Connection refused");
        let table = render(&status, "ssl", 16.667, &[]);
        assert!(
            table.contains(
                "game controller 10.0.0.2:10008  backoff  registrations 1  rejections 2  last: 10.0.0.2:10008: Connection refused"
            ),
            "{table}"
        );
        let json = crate::control::to_json(&status);
        assert_eq!(json["team_link"]["state"], "backoff");
        assert_eq!(json["team_link"]["rejections"], 2);
    }
}
