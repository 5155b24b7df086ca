//! Merges the stages' interval stats into per-stage and end-to-end figures and counts
//! deadline misses: the supervisor's table and report and the viewer's latency panel
//! read the same accounts.
//!
//! Misses are judged from the frames the radio sent ([`Accounting::sent`], read off the
//! `radio` topic), not from the radio's heartbeats: a killed radio takes its last
//! interval's counts with it, and every frame of that second looked missed.

use std::collections::BTreeMap;

use crate::stats::{LatencySummary, new_histogram, read_histogram};
use anyhow::{Result, bail};
use hdrhistogram::Histogram;
use ipc_types::{FrameHeader, StageId, StatsFrame, stats_flags};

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
    /// Camera frames the radio sent within the deadline.
    on_time: u64,
    /// The newest camera frame id the radio sent.
    newest_sent: Option<u64>,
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
            on_time: 0,
            newest_sent: None,
            deadline_ns,
            source,
        }
    }

    /// Adds one stats frame. A frame with corrupt histograms, or camera ids whose last
    /// precedes the first, is refused whole.
    ///
    /// Frames come from other processes and may be garbage: the totals saturate at
    /// `u64::MAX` rather than wrap, so they never go down.
    pub fn merge(&mut self, stage: StageId, frame: &StatsFrame) -> Result<()> {
        let has_ids = frame.flags & stats_flags::HAS_CAMERA_FRAMES != 0;
        let (first, last) = (frame.first_camera_frame_id, frame.last_camera_frame_id);
        if has_ids && last < first {
            bail!(
                "stats of {stage}: first_camera_frame_id {first} is after last_camera_frame_id {last}"
            );
        }
        let processing = read_histogram(&frame.processing_ns)?;
        let age = read_histogram(&frame.age_ns)?;
        let end_to_end = read_histogram(&frame.end_to_end_ns)?;
        let totals = self.stages.entry(stage).or_default();
        totals.frames_in = totals.frames_in.saturating_add(frame.frames_in);
        totals.frames_out = totals.frames_out.saturating_add(frame.frames_out);
        totals.skipped = totals.skipped.saturating_add(frame.skipped);
        totals.rejected = totals.rejected.saturating_add(frame.rejected);
        if has_ids {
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
        Ok(())
    }

    /// Judges one frame the radio sent (its header as published on the `radio` topic):
    /// its camera frame is on time if the frame was sent within the deadline of the
    /// capture. Each camera frame counts once, the first time; frames that derive from
    /// none (stops) are not judged.
    pub fn sent(&mut self, header: &FrameHeader) {
        let id = header.camera_frame_id;
        if header.capture_time_ns == 0 || self.newest_sent.is_some_and(|newest| id <= newest) {
            return;
        }
        self.newest_sent = Some(id);
        if header
            .publish_time_ns
            .saturating_sub(header.capture_time_ns)
            <= self.deadline_ns
        {
            self.on_time = self.on_time.saturating_add(1);
        }
    }

    /// One stage's totals (empty if it never reported).
    pub fn stage(&self, stage: StageId) -> Option<&StageTotals> {
        self.stages.get(&stage)
    }

    /// Camera frames of the match, from the first to the last frame id the source saw.
    pub fn frames(&self) -> u64 {
        self.camera_ids(self.source)
            .map_or(0, |(first, last)| id_count(first, last))
    }

    /// Camera frames that never reached the radio, or reached it after the deadline.
    ///
    /// While the match runs, only frames up to the newest one the radio sent are judged
    /// (later ones may still be on their way); once the pipeline is drained at the end,
    /// every published frame is.
    pub fn deadline_misses(&self, drained: bool) -> u64 {
        let Some((first, last)) = self.camera_ids(self.source) else {
            return 0;
        };
        let judged_last = if drained {
            last
        } else {
            match self.newest_sent {
                Some(newest) => newest.min(last),
                None => return 0,
            }
        };
        id_count(first, judged_last).saturating_sub(self.on_time)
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

/// How many ids `first..=last` holds: none if `last` precedes `first`, and `u64::MAX`
/// for the whole range (one more than a `u64` counts).
fn id_count(first: u64, last: u64) -> u64 {
    last.checked_sub(first)
        .map_or(0, |span| span.saturating_add(1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::IntervalStats;
    use bytemuck::Zeroable;

    fn interval(stage: StageId, ids: std::ops::RangeInclusive<u64>) -> StatsFrame {
        let mut stats = IntervalStats::new(0);
        for id in ids {
            stats.frames_in += 1;
            stats.saw_camera_frame(id);
            crate::stats::record(&mut stats.processing, 1_000 + id);
        }
        let mut frame = StatsFrame::zeroed();
        frame.stage = stage as u32;
        stats.write_into(&mut frame, 1_000_000_000);
        frame
    }

    const DEADLINE_NS: u64 = 16_666_667;

    /// The radio sends the frames of camera frames `ids`, `late` of them after the
    /// deadline.
    fn send(accounts: &mut Accounting, ids: std::ops::RangeInclusive<u64>, late: &[u64]) {
        for id in ids {
            let capture_time_ns = 1_000_000 + id * DEADLINE_NS;
            let latency = if late.contains(&id) {
                DEADLINE_NS + 1
            } else {
                3_000_000
            };
            accounts.sent(&FrameHeader {
                sequence: id,
                camera_frame_id: id,
                capture_time_ns,
                publish_time_ns: capture_time_ns + latency,
            });
        }
    }

    #[test]
    fn every_frame_through_means_no_misses() {
        let mut accounts = Accounting::new(DEADLINE_NS, StageId::Sim);
        accounts
            .merge(StageId::Sim, &interval(StageId::Sim, 0..=59))
            .expect("valid");
        send(&mut accounts, 0..=59, &[]);
        assert_eq!(accounts.frames(), 60);
        assert_eq!(accounts.deadline_misses(true), 0);
        let sim = accounts.stage(StageId::Sim).expect("reported");
        assert_eq!(sim.frames_in, 60);
        assert!((sim.last_interval.rate_hz - 60.0).abs() < 1e-9);
    }

    #[test]
    fn lost_and_late_frames_are_misses() {
        let mut accounts = Accounting::new(DEADLINE_NS, StageId::Sim);
        accounts
            .merge(StageId::Sim, &interval(StageId::Sim, 0..=99))
            .expect("valid");
        // 80 of the first 90 on time (5 late, 5 never sent); 90..99 not sent yet.
        send(&mut accounts, 0..=44, &[10, 11, 12, 13, 14]);
        send(&mut accounts, 50..=89, &[]);
        assert_eq!(accounts.deadline_misses(false), 10);
        assert_eq!(accounts.deadline_misses(true), 20);
    }

    #[test]
    fn a_killed_radios_lost_heartbeat_costs_no_misses() {
        let mut accounts = Accounting::new(DEADLINE_NS, StageId::Sim);
        accounts
            .merge(StageId::Sim, &interval(StageId::Sim, 0..=119))
            .expect("valid");
        // The radio sent every frame on time but was killed before the heartbeat of
        // its second second: only the first reached the accounts.
        accounts
            .merge(StageId::Radio, &interval(StageId::Radio, 0..=59))
            .expect("valid");
        send(&mut accounts, 0..=119, &[]);
        assert_eq!(accounts.deadline_misses(true), 0);
    }

    #[test]
    fn a_camera_frame_sent_twice_counts_once_and_stops_are_not_judged() {
        let mut accounts = Accounting::new(DEADLINE_NS, StageId::Sim);
        accounts
            .merge(StageId::Sim, &interval(StageId::Sim, 0..=9))
            .expect("valid");
        send(&mut accounts, 0..=4, &[]);
        send(&mut accounts, 3..=4, &[]);
        accounts.sent(&FrameHeader::default());
        assert_eq!(accounts.deadline_misses(true), 5);
    }

    #[test]
    fn nothing_published_nothing_missed() {
        let accounts = Accounting::new(16_666_667, StageId::Sim);
        assert_eq!((accounts.frames(), accounts.deadline_misses(true)), (0, 0));
    }

    /// A frame claiming camera ids `first..=last`, with no histograms.
    fn ids(stage: StageId, first: u64, last: u64) -> StatsFrame {
        let mut frame = StatsFrame::zeroed();
        frame.stage = stage as u32;
        frame.flags = stats_flags::HAS_CAMERA_FRAMES;
        frame.first_camera_frame_id = first;
        frame.last_camera_frame_id = last;
        frame
    }

    #[test]
    fn counters_near_u64_max_saturate_instead_of_wrapping() {
        let mut accounts = Accounting::new(16_666_667, StageId::Sim);
        let mut frame = StatsFrame::zeroed();
        frame.stage = StageId::Vision as u32;
        frame.frames_in = u64::MAX;
        frame.frames_out = u64::MAX;
        frame.skipped = u64::MAX;
        frame.rejected = u64::MAX;
        accounts.merge(StageId::Vision, &frame).expect("valid");
        frame.frames_in = 2;
        frame.frames_out = 2;
        frame.skipped = 2;
        frame.rejected = 2;
        accounts.merge(StageId::Vision, &frame).expect("valid");
        let vision = accounts.stage(StageId::Vision).expect("reported");
        assert_eq!(
            (
                vision.frames_in,
                vision.frames_out,
                vision.skipped,
                vision.rejected
            ),
            (u64::MAX, u64::MAX, u64::MAX, u64::MAX)
        );
    }

    #[test]
    fn the_whole_id_range_counts_u64_max_frames_instead_of_wrapping_to_zero() {
        let mut accounts = Accounting::new(DEADLINE_NS, StageId::Sim);
        accounts
            .merge(StageId::Sim, &ids(StageId::Sim, 0, u64::MAX))
            .expect("valid");
        send(&mut accounts, 0..=4, &[]);
        accounts.sent(&FrameHeader {
            camera_frame_id: u64::MAX,
            capture_time_ns: 1,
            publish_time_ns: 2,
            ..FrameHeader::default()
        });
        assert_eq!(accounts.frames(), u64::MAX);
        assert_eq!(accounts.deadline_misses(true), u64::MAX - 6);
        assert_eq!(accounts.deadline_misses(false), u64::MAX - 6);
    }

    #[test]
    fn camera_ids_whose_last_precedes_the_first_are_refused_naming_both() {
        let mut accounts = Accounting::new(16_666_667, StageId::Sim);
        let error = accounts
            .merge(StageId::Sim, &ids(StageId::Sim, 10, 3))
            .expect_err("last before first")
            .to_string();
        assert!(
            error.contains("first_camera_frame_id 10") && error.contains("last_camera_frame_id 3"),
            "{error}"
        );
        assert!(accounts.stage(StageId::Sim).is_none(), "refused whole");
        assert_eq!((accounts.frames(), accounts.deadline_misses(true)), (0, 0));
    }

    #[test]
    fn corrupt_stats_are_refused_whole() {
        let mut accounts = Accounting::new(16_666_667, StageId::Sim);
        let mut frame = interval(StageId::Vision, 0..=9);
        frame.processing_ns.bytes[..8].fill(0xFF);
        assert!(accounts.merge(StageId::Vision, &frame).is_err());
        assert!(accounts.stage(StageId::Vision).is_none());
    }

    /// One stage's counters, histogram sample counts and largest sample, and id range.
    type StageSums = (StageId, [u64; 7], Option<(u64, u64)>);

    /// What [`Accounting`] has summed up, to compare before and after a merge.
    #[derive(Clone, Debug, PartialEq, Eq)]
    struct Sums {
        stages: Vec<StageSums>,
        end_to_end: u64,
        frames: u64,
    }

    fn sums(accounts: &Accounting) -> Sums {
        Sums {
            stages: accounts
                .stages
                .iter()
                .map(|(&stage, t)| {
                    let (p, a) = (
                        LatencySummary::of(&t.processing),
                        LatencySummary::of(&t.age),
                    );
                    let counts = [
                        t.frames_in,
                        t.frames_out,
                        t.skipped,
                        t.rejected,
                        t.processing.len(),
                        t.age.len(),
                        p.max.max(a.max),
                    ];
                    (stage, counts, t.camera_frame_ids)
                })
                .collect(),
            end_to_end: accounts.end_to_end.len(),
            frames: accounts.frames(),
        }
    }

    /// Every total of `after` is at least that of `before`, and every id range holds
    /// the one before.
    fn grew(before: &Sums, after: &Sums) -> bool {
        let stages = before.stages.iter().all(|(stage, counts, ids)| {
            after.stages.iter().any(|(s, c, i)| {
                s == stage
                    && counts.iter().zip(c).all(|(b, a)| a >= b)
                    && match (ids, i) {
                        (None, _) => true,
                        (Some((lo, hi)), Some((l, h))) => l <= lo && h >= hi && l <= h,
                        (Some(_), None) => false,
                    }
            })
        });
        stages && after.end_to_end >= before.end_to_end && after.frames >= before.frames
    }

    fn counter() -> impl proptest::strategy::Strategy<Value = u64> {
        use proptest::prelude::*;
        prop_oneof![
            Just(0),
            Just(u64::MAX),
            Just(u64::MAX - 1),
            0..1_000u64,
            any::<u64>()
        ]
    }

    /// A stats frame from arbitrary bytes, its fields and slots then partly set: the
    /// counters to extremes, the flags to any bits, each histogram slot left garbage,
    /// emptied, or filled with a valid histogram.
    fn any_frame() -> impl proptest::strategy::Strategy<Value = StatsFrame> {
        use proptest::prelude::*;
        (
            proptest::collection::vec(any::<u8>(), size_of::<StatsFrame>()),
            proptest::collection::vec(counter(), 10),
            0..8u32,
            proptest::collection::vec((0..3u8, proptest::collection::vec(1..=u64::MAX, 0..20)), 3),
        )
            .prop_map(|(bytes, counters, flags, slots)| {
                let mut frame: StatsFrame = bytemuck::pod_read_unaligned(&bytes);
                frame.flags = flags;
                frame.interval_start_ns = counters[0];
                frame.interval_end_ns = counters[1];
                frame.frames_in = counters[2];
                frame.frames_out = counters[3];
                frame.skipped = counters[4];
                frame.rejected = counters[5];
                frame.first_camera_frame_id = counters[6];
                frame.last_camera_frame_id = counters[7];
                frame.end_to_end_on_time = counters[8];
                frame.end_to_end_late = counters[9];
                let slots_of = [
                    &mut frame.processing_ns,
                    &mut frame.age_ns,
                    &mut frame.end_to_end_ns,
                ];
                for (slot, (how, values)) in slots_of.into_iter().zip(slots) {
                    match how {
                        0 => {}
                        1 => slot.len = 0,
                        _ => {
                            let mut histogram = new_histogram();
                            for value in values {
                                crate::stats::record(&mut histogram, value);
                            }
                            crate::stats::write_histogram(&histogram, slot);
                        }
                    }
                }
                frame
            })
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]

        #[test]
        fn arbitrary_frames_in_any_order_never_panic_and_totals_never_go_down(
            frames in proptest::collection::vec((0..StageId::COUNT as u32, any_frame()), 1..12),
        ) {
            let mut accounts = Accounting::new(16_666_667, StageId::Sim);
            let mut taken = Vec::new();
            for (stage, frame) in &frames {
                let stage = StageId::from_repr(*stage).expect("in range");
                let before = sums(&accounts);
                match accounts.merge(stage, frame) {
                    Ok(()) => {
                        proptest::prop_assert!(grew(&before, &sums(&accounts)));
                        taken.push((stage, *frame));
                    }
                    Err(_) => proptest::prop_assert_eq!(&before, &sums(&accounts), "refused whole"),
                }
                let _ = (accounts.deadline_misses(false), accounts.deadline_misses(true));
                let _ = accounts.end_to_end();
                proptest::prop_assert!(accounts.deadline_misses(true) <= accounts.frames());
            }
            // Sums do not depend on the order the frames came in.
            let mut reversed = Accounting::new(16_666_667, StageId::Sim);
            for (stage, frame) in taken.iter().rev() {
                reversed.merge(*stage, frame).expect("taken before");
            }
            proptest::prop_assert_eq!(sums(&reversed), sums(&accounts));
        }
    }
}
