//! Latency histograms and counters: recorded by every stage over an interval, carried
//! in a [`StatsFrame`], merged by the supervisor into per-stage and end-to-end figures.

use anyhow::{Result, anyhow};
use hdrhistogram::Histogram;
use hdrhistogram::serialization::{Deserializer, Serializer, V2Serializer};
use ipc_types::{HISTOGRAM_SLOT_BYTES, HistogramSlot, StatsFrame, stats_flags};
use serde::Serialize;

/// Longest latency a histogram distinguishes; longer ones are recorded as this.
pub const HISTOGRAM_MAX_NS: u64 = 100_000_000_000;

/// An empty nanosecond histogram: 1 ns to 100 s at three significant digits.
pub fn new_histogram() -> Histogram<u64> {
    // The bounds are constants that hdrhistogram accepts.
    Histogram::new_with_bounds(1, HISTOGRAM_MAX_NS, 3).expect("valid histogram bounds")
}

/// Records `value_ns`, clamped into the histogram's range.
pub fn record(histogram: &mut Histogram<u64>, value_ns: u64) {
    histogram.saturating_record(value_ns.clamp(1, HISTOGRAM_MAX_NS));
}

/// Serializes `histogram` into `slot`; an empty histogram leaves the slot empty, one
/// too large for the slot is left out and flagged.
pub fn write_histogram(histogram: &Histogram<u64>, slot: &mut HistogramSlot) {
    slot.len = 0;
    slot.overflowed = 0;
    if histogram.is_empty() {
        return;
    }
    let mut bytes = Vec::with_capacity(HISTOGRAM_SLOT_BYTES);
    match V2Serializer::new().serialize(histogram, &mut bytes) {
        Ok(len) if len <= HISTOGRAM_SLOT_BYTES => {
            slot.bytes[..len].copy_from_slice(&bytes[..len]);
            slot.len = len as u32;
        }
        _ => slot.overflowed = 1,
    }
}

/// Reads the histogram in `slot`; an empty slot reads as an empty histogram.
pub fn read_histogram(slot: &HistogramSlot) -> Result<Histogram<u64>> {
    let len = slot.len as usize;
    if len == 0 {
        return Ok(new_histogram());
    }
    let mut bytes = slot
        .bytes
        .get(..len)
        .ok_or_else(|| anyhow!("histogram slot claims {len} bytes of {HISTOGRAM_SLOT_BYTES}"))?;
    let decoded: Histogram<u64> = Deserializer::new()
        .deserialize(&mut bytes)
        .map_err(|e| anyhow!("corrupt histogram in a stats frame: {e:?}"))?;
    let mut histogram = new_histogram();
    histogram
        .add(&decoded)
        .map_err(|e| anyhow!("histogram out of range: {e:?}"))?;
    Ok(histogram)
}

/// Percentiles of a latency histogram, in nanoseconds, as written to reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LatencySummary {
    /// Samples recorded.
    pub count: u64,
    /// Median.
    pub p50: u64,
    /// 90th percentile.
    pub p90: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Largest sample.
    pub max: u64,
}

impl LatencySummary {
    /// Summarises `histogram`; all zero when it is empty.
    pub fn of(histogram: &Histogram<u64>) -> Self {
        if histogram.is_empty() {
            return Self::default();
        }
        Self {
            count: histogram.len(),
            p50: histogram.value_at_quantile(0.50),
            p90: histogram.value_at_quantile(0.90),
            p99: histogram.value_at_quantile(0.99),
            p999: histogram.value_at_quantile(0.999),
            max: histogram.max(),
        }
    }
}

/// What a stage counts during one stats interval.
pub struct IntervalStats {
    /// When the interval began.
    pub start_ns: u64,
    /// Frames the stage began handling.
    pub frames_in: u64,
    /// Wake-ups that published.
    pub frames_out: u64,
    /// Trigger frames never handled.
    pub skipped: u64,
    /// Rejected inputs and handler errors.
    pub rejected: u64,
    /// Camera frame ids handled, lowest and highest.
    pub camera_frame_ids: Option<(u64, u64)>,
    /// Camera frame ids that reached the end-to-end mark in time.
    pub end_to_end_on_time: u64,
    /// Camera frame ids that reached it late.
    pub end_to_end_late: u64,
    /// Processing times.
    pub processing: Histogram<u64>,
    /// Ages at the start of processing.
    pub age: Histogram<u64>,
    /// End-to-end latencies.
    pub end_to_end: Histogram<u64>,
}

impl IntervalStats {
    /// An empty interval starting at `start_ns`.
    pub fn new(start_ns: u64) -> Self {
        Self {
            start_ns,
            frames_in: 0,
            frames_out: 0,
            skipped: 0,
            rejected: 0,
            camera_frame_ids: None,
            end_to_end_on_time: 0,
            end_to_end_late: 0,
            processing: new_histogram(),
            age: new_histogram(),
            end_to_end: new_histogram(),
        }
    }

    /// Notes that camera frame `id` was handled.
    pub fn saw_camera_frame(&mut self, id: u64) {
        self.camera_frame_ids = Some(match self.camera_frame_ids {
            Some((first, last)) => (first.min(id), last.max(id)),
            None => (id, id),
        });
    }

    /// Writes the interval ending at `end_ns` into `frame` (all but the header).
    pub fn write_into(&self, frame: &mut StatsFrame, end_ns: u64) {
        frame.interval_start_ns = self.start_ns;
        frame.interval_end_ns = end_ns;
        frame.frames_in = self.frames_in;
        frame.frames_out = self.frames_out;
        frame.skipped = self.skipped;
        frame.rejected = self.rejected;
        if let Some((first, last)) = self.camera_frame_ids {
            frame.flags |= stats_flags::HAS_CAMERA_FRAMES;
            frame.first_camera_frame_id = first;
            frame.last_camera_frame_id = last;
        }
        frame.end_to_end_on_time = self.end_to_end_on_time;
        frame.end_to_end_late = self.end_to_end_late;
        write_histogram(&self.processing, &mut frame.processing_ns);
        write_histogram(&self.age, &mut frame.age_ns);
        write_histogram(&self.end_to_end, &mut frame.end_to_end_ns);
    }

    /// Starts the next interval at `start_ns`.
    pub fn reset(&mut self, start_ns: u64) {
        self.start_ns = start_ns;
        self.frames_in = 0;
        self.frames_out = 0;
        self.skipped = 0;
        self.rejected = 0;
        self.camera_frame_ids = None;
        self.end_to_end_on_time = 0;
        self.end_to_end_late = 0;
        self.processing.reset();
        self.age.reset();
        self.end_to_end.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;

    #[test]
    fn histogram_round_trips_through_a_slot() {
        let mut histogram = new_histogram();
        for value in (1..=1000).map(|i| i * 12_345) {
            record(&mut histogram, value);
        }
        let mut slot = HistogramSlot::zeroed();
        write_histogram(&histogram, &mut slot);
        assert!(slot.len > 0 && slot.overflowed == 0);
        let read = read_histogram(&slot).expect("valid slot");
        assert_eq!(LatencySummary::of(&read), LatencySummary::of(&histogram));
    }

    #[test]
    fn a_second_of_distinct_latencies_fits_a_slot() {
        // A stage at 60 Hz records 60 values a second; the logger a few hundred.
        let mut histogram = new_histogram();
        for i in 0..1000u64 {
            record(&mut histogram, 1_000 + i * 7_919 % 5_000_000);
        }
        let mut slot = HistogramSlot::zeroed();
        write_histogram(&histogram, &mut slot);
        assert_eq!(slot.overflowed, 0, "{} bytes", slot.len);
    }

    #[test]
    fn corrupt_slots_are_errors() {
        let mut slot = HistogramSlot::zeroed();
        slot.len = 40;
        slot.bytes[..40].fill(0xAB);
        let error = read_histogram(&slot).expect_err("garbage").to_string();
        assert!(error.contains("corrupt histogram"), "{error}");
        slot.len = u32::MAX;
        assert!(read_histogram(&slot).is_err());
    }

    #[test]
    fn summary_of_known_values() {
        let mut histogram = new_histogram();
        for value in 1..=100u64 {
            record(&mut histogram, value * 1_000_000);
        }
        let summary = LatencySummary::of(&histogram);
        assert_eq!(summary.count, 100);
        assert!(summary.p50.abs_diff(50_000_000) <= 50_000);
        assert!(summary.p99.abs_diff(99_000_000) <= 99_000);
        assert!(summary.max.abs_diff(100_000_000) <= 100_000);
        assert_eq!(
            LatencySummary::of(&new_histogram()),
            LatencySummary::default()
        );
    }
}
