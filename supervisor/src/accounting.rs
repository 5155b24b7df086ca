//! The match report (`--report FILE`); the accounts it is made from live in
//! [`stack::accounting`], shared with the viewer.

use std::collections::BTreeMap;

use serde::Serialize;
pub use stack::accounting::{Accounting, StageTotals};
use stack::stats::LatencySummary;

/// The JSON report of a match (`--report FILE`).
#[derive(Debug, Serialize)]
pub struct Report {
    /// Seconds the match ran.
    pub duration_s: f64,
    /// Camera frames published.
    pub frames: u64,
    /// The deadline, ms.
    pub deadline_ms: f64,
    /// Camera frames that missed it.
    pub deadline_misses: u64,
    /// Camera capture to radio send.
    pub end_to_end_ns: LatencySummary,
    /// Per stage, by name.
    pub stages: BTreeMap<&'static str, StageReport>,
    /// Goals.
    pub score: Score,
}

/// One stage in the report.
#[derive(Debug, Serialize)]
pub struct StageReport {
    /// Process id of the last process of the stage (0 if none was running at the end).
    pub pid: u32,
    /// Times the stage was restarted.
    pub restarts: u32,
    /// Frames the stage began handling.
    pub frames_in: u64,
    /// Wake-ups that published.
    pub frames_out: u64,
    /// Trigger frames never handled.
    pub skipped: u64,
    /// Rejected inputs and handler errors.
    pub rejected: u64,
    /// Processing time.
    pub processing_ns: LatencySummary,
    /// Age at processing.
    pub age_ns: LatencySummary,
}

/// Goals of each team.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Score {
    /// Blue team's goals.
    pub blue: u32,
    /// Yellow team's goals.
    pub yellow: u32,
}

impl StageReport {
    /// The report of `totals`.
    pub fn new(pid: u32, restarts: u32, totals: Option<&StageTotals>) -> Self {
        let empty = StageTotals::default();
        let totals = totals.unwrap_or(&empty);
        Self {
            pid,
            restarts,
            frames_in: totals.frames_in,
            frames_out: totals.frames_out,
            skipped: totals.skipped,
            rejected: totals.rejected,
            processing_ns: LatencySummary::of(&totals.processing),
            age_ns: LatencySummary::of(&totals.age),
        }
    }
}
