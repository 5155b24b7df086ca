//! Merges the stages' interval stats into per-stage and end-to-end figures and counts
//! deadline misses: the supervisor's table and report and the viewer's latency panel
//! read the same accounts.

use std::collections::BTreeMap;

use crate::stats::{LatencySummary, new_histogram, read_histogram};
use anyhow::Result;
use hdrhistogram::Histogram;
use ipc_types::{StageId, StatsFrame, stats_flags};

/// One stage's figures over the whole match, across its restarts.
pub struct StageTotals {
    /// Frames the stage began handling.
    pub frames_in: u64,
    /// Wake-ups that published.
    pub frames_out: u64,
    /// Trigger frames never handled.
    pub skipped: u64,
    /// Rejected inputs and handler errors.
    pub rejected: u64,
    /// Processing times.
    pub processing: Histogram<u64>,
    /// Ages at the start of processing.
    pub age: Histogram<u64>,
    /// Lowest and highest camera frame id handled.
    pub camera_frame_ids: Option<(u64, u64)>,
    /// The most recent interval, for the live table.
    pub last_interval: IntervalFigures,
}

/// One interval's figures of one stage.
#[derive(Clone, Copy, Debug, Default)]
pub struct IntervalFigures {
    /// Frames handled per second.
    pub rate_hz: f64,
    /// Processing time percentiles.
    pub processing: LatencySummary,
    /// Age percentiles.
    pub age: LatencySummary,
}

impl Default for StageTotals {
    fn default() -> Self {
        Self {
            frames_in: 0,
            frames_out: 0,
            skipped: 0,
            rejected: 0,
            processing: new_histogram(),
            age: new_histogram(),
            camera_frame_ids: None,
            last_interval: IntervalFigures::default(),
        }
    }
}

/// Everything the supervisor knows about the match's timing.
pub struct Accounting {
    stages: BTreeMap<StageId, StageTotals>,
    end_to_end: Histogram<u64>,
    end_to_end_on_time: u64,
    deadline_ns: u64,
    source: StageId,
}

impl Accounting {
    /// Empty accounts, judging end-to-end latency against `deadline_ns`; camera frames
    /// are counted where `source` (the simulator, or the tracker for network vision)
    /// first handles them.
    pub fn new(deadline_ns: u64, source: StageId) -> Self {
        Self {
            stages: BTreeMap::new(),
            end_to_end: new_histogram(),
            end_to_end_on_time: 0,
            deadline_ns,
            source,
        }
    }

    /// Adds one stats frame. A frame with corrupt histograms is refused whole.
    pub fn merge(&mut self, stage: StageId, frame: &StatsFrame) -> Result<()> {
        let processing = read_histogram(&frame.processing_ns)?;
        let age = read_histogram(&frame.age_ns)?;
        let end_to_end = read_histogram(&frame.end_to_end_ns)?;
        let totals = self.stages.entry(stage).or_default();
        totals.frames_in += frame.frames_in;
        totals.frames_out += frame.frames_out;
        totals.skipped += frame.skipped;
        totals.rejected += frame.rejected;
        if frame.flags & stats_flags::HAS_CAMERA_FRAMES != 0 {
            let (first, last) = (frame.first_camera_frame_id, frame.last_camera_frame_id);
            totals.camera_frame_ids = Some(match totals.camera_frame_ids {
                Some((lo, hi)) => (lo.min(first), hi.max(last)),
                None => (first, last),
            });
        }
        let seconds = frame
            .interval_end_ns
            .saturating_sub(frame.interval_start_ns) as f64
            / 1e9;
        if frame.flags & stats_flags::READY == 0 && seconds > 0.0 {
            totals.last_interval = IntervalFigures {
                rate_hz: frame.frames_in as f64 / seconds,
                processing: LatencySummary::of(&processing),
                age: LatencySummary::of(&age),
            };
        }
        // Histograms of one bound always add.
        let _ = totals.processing.add(&processing);
        let _ = totals.age.add(&age);
        let _ = self.end_to_end.add(&end_to_end);
        self.end_to_end_on_time += frame.end_to_end_on_time;
        Ok(())
    }

    /// One stage's totals (empty if it never reported).
    pub fn stage(&self, stage: StageId) -> Option<&StageTotals> {
        self.stages.get(&stage)
    }

    /// Camera frames of the match, from the first to the last frame id the source saw.
    pub fn frames(&self) -> u64 {
        self.camera_ids(self.source)
            .map_or(0, |(first, last)| last - first + 1)
    }

    /// Camera frames that never reached the radio, or reached it after the deadline.
    ///
    /// While the match runs, only frames up to the newest one the radio reported are
    /// judged (later ones may still be on their way); once the pipeline is drained at
    /// the end, every published frame is.
    pub fn deadline_misses(&self, drained: bool) -> u64 {
        let Some((first, last)) = self.camera_ids(self.source) else {
            return 0;
        };
        let judged_last = if drained {
            last
        } else {
            match self.camera_ids(StageId::Radio) {
                Some((_, radio_last)) => radio_last.min(last),
                None => return 0,
            }
        };
        let judged = (judged_last + 1).saturating_sub(first);
        judged.saturating_sub(self.end_to_end_on_time)
    }

    /// End-to-end latency over the match.
    pub fn end_to_end(&self) -> LatencySummary {
        LatencySummary::of(&self.end_to_end)
    }

    /// The deadline in milliseconds.
    pub fn deadline_ms(&self) -> f64 {
        self.deadline_ns as f64 / 1e6
    }

    fn camera_ids(&self, stage: StageId) -> Option<(u64, u64)> {
        self.stages.get(&stage).and_then(|s| s.camera_frame_ids)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::IntervalStats;
    use bytemuck::Zeroable;

    fn interval(stage: StageId, ids: std::ops::RangeInclusive<u64>, on_time: u64) -> StatsFrame {
        let mut stats = IntervalStats::new(0);
        for id in ids {
            stats.frames_in += 1;
            stats.saw_camera_frame(id);
            crate::stats::record(&mut stats.processing, 1_000 + id);
        }
        stats.end_to_end_on_time = on_time;
        let mut frame = StatsFrame::zeroed();
        frame.stage = stage as u32;
        stats.write_into(&mut frame, 1_000_000_000);
        frame
    }

    #[test]
    fn every_frame_through_means_no_misses() {
        let mut accounts = Accounting::new(16_666_667, StageId::Sim);
        accounts
            .merge(StageId::Sim, &interval(StageId::Sim, 0..=59, 0))
            .expect("valid");
        accounts
            .merge(StageId::Radio, &interval(StageId::Radio, 0..=59, 60))
            .expect("valid");
        assert_eq!(accounts.frames(), 60);
        assert_eq!(accounts.deadline_misses(true), 0);
        let sim = accounts.stage(StageId::Sim).expect("reported");
        assert_eq!(sim.frames_in, 60);
        assert!((sim.last_interval.rate_hz - 60.0).abs() < 1e-9);
    }

    #[test]
    fn lost_and_late_frames_are_misses() {
        let mut accounts = Accounting::new(16_666_667, StageId::Sim);
        accounts
            .merge(StageId::Sim, &interval(StageId::Sim, 0..=99, 0))
            .expect("valid");
        // 80 of the first 90 on time; 90..99 not yet reported by the radio.
        accounts
            .merge(StageId::Radio, &interval(StageId::Radio, 0..=89, 80))
            .expect("valid");
        assert_eq!(accounts.deadline_misses(false), 10);
        assert_eq!(accounts.deadline_misses(true), 20);
    }

    #[test]
    fn nothing_published_nothing_missed() {
        let accounts = Accounting::new(16_666_667, StageId::Sim);
        assert_eq!((accounts.frames(), accounts.deadline_misses(true)), (0, 0));
    }

    #[test]
    fn corrupt_stats_are_refused_whole() {
        let mut accounts = Accounting::new(16_666_667, StageId::Sim);
        let mut frame = interval(StageId::Vision, 0..=9, 0);
        frame.processing_ns.bytes[..8].fill(0xFF);
        assert!(accounts.merge(StageId::Vision, &frame).is_err());
        assert!(accounts.stage(StageId::Vision).is_none());
    }
}
