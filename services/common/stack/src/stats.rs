//! Latency histograms and counters: recorded by every stage over an interval, carried
//! in a [`StatsFrame`], merged by the supervisor into per-stage and end-to-end figures.

use anyhow::{Result, anyhow, bail};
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
///
/// The slot comes from another process and may hold anything: what hdrhistogram's
/// deserializer would believe of it unchecked is checked first ([`check_v2`]).
pub fn read_histogram(slot: &HistogramSlot) -> Result<Histogram<u64>> {
    let len = slot.len as usize;
    if len == 0 {
        return Ok(new_histogram());
    }
    let mut bytes = slot
        .bytes
        .get(..len)
        .ok_or_else(|| anyhow!("histogram slot claims {len} bytes of {HISTOGRAM_SLOT_BYTES}"))?;
    check_v2(bytes)?;
    let decoded: Histogram<u64> = Deserializer::new()
        .deserialize(&mut bytes)
        .map_err(|e| anyhow!("corrupt histogram in a stats frame: {e:?}"))?;
    let mut histogram = new_histogram();
    histogram
        .add(&decoded)
        .map_err(|e| anyhow!("histogram out of range: {e:?}"))?;
    Ok(histogram)
}

/// Bytes of a V2 histogram's header: cookie, payload length, normalizing offset,
/// significant digits, lowest and highest value, integer-to-double ratio (big-endian).
const V2_HEADER_BYTES: usize = 40;

/// The cookie of hdrhistogram's uncompressed V2 serialization, which every stage writes.
const V2_COOKIE: u32 = 0x1c84_9313;

/// Significant digits of [`new_histogram`].
const SIGNIFICANT_DIGITS: u32 = 3;

/// Checks the serialized histogram `bytes` for what hdrhistogram's deserializer takes
/// on trust: it allocates the payload length the header claims (up to 4 GiB) before
/// reading it, builds a histogram of whatever bounds the header names (tens of MB for
/// the widest), and negates a zero run of -2^63 (an overflow). So: an uncompressed V2
/// histogram (as [`write_histogram`] writes; a compressed one's inner length is
/// unchecked too), its payload within the slot, the bounds of [`new_histogram`], and
/// no count that decodes to -2^63.
fn check_v2(bytes: &[u8]) -> Result<()> {
    let Some(header) = bytes.get(..V2_HEADER_BYTES) else {
        bail!(
            "corrupt histogram in a stats frame: {} bytes, less than its {V2_HEADER_BYTES}-byte header",
            bytes.len()
        );
    };
    let u32_at = |at: usize| {
        u32::from_be_bytes([header[at], header[at + 1], header[at + 2], header[at + 3]])
    };
    let u64_at = |at: usize| u64::from(u32_at(at)) << 32 | u64::from(u32_at(at + 4));
    let cookie = u32_at(0);
    if cookie != V2_COOKIE {
        bail!(
            "corrupt histogram in a stats frame: cookie {cookie:#010x} at byte 0, expected {V2_COOKIE:#010x} (uncompressed V2)"
        );
    }
    let payload_len = u32_at(4) as usize;
    let Some(payload) = bytes[V2_HEADER_BYTES..].get(..payload_len) else {
        bail!(
            "corrupt histogram in a stats frame: payload length {payload_len} at byte 4 exceeds the {} bytes after the header",
            bytes.len() - V2_HEADER_BYTES
        );
    };
    let (digits, low, high) = (u32_at(12), u64_at(16), u64_at(24));
    if (digits, low, high) != (SIGNIFICANT_DIGITS, 1, HISTOGRAM_MAX_NS) {
        bail!(
            "corrupt histogram in a stats frame: bounds {low}..={high} at {digits} significant digits, \
             expected the stages' 1..={HISTOGRAM_MAX_NS} at {SIGNIFICANT_DIGITS}"
        );
    }
    if let Some(at) = negated_min_at(payload) {
        bail!(
            "corrupt histogram in a stats frame: the count at payload byte {at} decodes to -2^63"
        );
    }
    Ok(())
}

/// Where in a V2 payload (zig-zag LEB128 varints of at most 9 bytes, the ninth whole)
/// a varint decodes to `u64::MAX`, whose zig-zag value -2^63 has no negation.
fn negated_min_at(payload: &[u8]) -> Option<usize> {
    let mut at = 0;
    while at < payload.len() {
        let continued = payload[at..]
            .iter()
            .take(8)
            .take_while(|&&b| b & 0x80 != 0)
            .count();
        let len = if continued == 8 { 9 } else { continued + 1 };
        if payload.get(at..at + len) == Some(&[0xFF; 9][..]) {
            return Some(at);
        }
        at += len;
    }
    None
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

    /// A V2 histogram header: cookie, payload length, normalizing offset, digits,
    /// lowest and highest value, integer-to-double ratio (big-endian, 40 bytes).
    fn v2_header(cookie: u32, payload_len: u32, digits: u32, low: u64, high: u64) -> Vec<u8> {
        let mut bytes = Vec::with_capacity(40);
        bytes.extend(cookie.to_be_bytes());
        bytes.extend(payload_len.to_be_bytes());
        bytes.extend(0u32.to_be_bytes());
        bytes.extend(digits.to_be_bytes());
        bytes.extend(low.to_be_bytes());
        bytes.extend(high.to_be_bytes());
        bytes.extend(1.0f64.to_be_bytes());
        bytes
    }

    /// The cookie of an uncompressed V2 histogram, and of a compressed one.
    const V2_COOKIE: u32 = 0x1c84_9313;
    const V2_COMPRESSED_COOKIE: u32 = 0x1c84_9314;

    fn slot_of(bytes: &[u8]) -> HistogramSlot {
        let mut slot = HistogramSlot::zeroed();
        let len = bytes.len().min(HISTOGRAM_SLOT_BYTES);
        slot.bytes[..len].copy_from_slice(&bytes[..len]);
        slot.len = len as u32;
        slot
    }

    fn valid_slot(values: &[u64]) -> HistogramSlot {
        let mut histogram = new_histogram();
        for &value in values {
            record(&mut histogram, value);
        }
        let mut slot = HistogramSlot::zeroed();
        write_histogram(&histogram, &mut slot);
        slot
    }

    /// What the property tests ask of any slot: an answer, and a usable histogram when
    /// it is `Ok`.
    fn read_any(slot: &HistogramSlot) -> Result<LatencySummary> {
        let histogram = read_histogram(slot)?;
        let summary = LatencySummary::of(&histogram);
        assert!(summary.max <= HISTOGRAM_MAX_NS.next_power_of_two());
        assert_eq!(summary.count, histogram.len());
        Ok(summary)
    }

    #[test]
    fn a_payload_length_beyond_the_slot_is_refused_before_anything_is_allocated() {
        // Unchecked, the deserializer first allocates (and zeroes) 4 GiB.
        let header = v2_header(V2_COOKIE, u32::MAX, 3, 1, HISTOGRAM_MAX_NS);
        let error = read_histogram(&slot_of(&header))
            .expect_err("longer than the slot")
            .to_string();
        assert!(error.contains("payload length 4294967295"), "{error}");
    }

    #[test]
    fn a_compressed_histogram_is_refused_before_its_inner_length_is_believed() {
        // A zlib stream of one stored block holding a V2 header that claims 4 GiB.
        let inner = v2_header(V2_COOKIE, u32::MAX, 3, 1, HISTOGRAM_MAX_NS);
        let mut zlib = vec![0x78, 0x01, 0x01];
        zlib.extend((inner.len() as u16).to_le_bytes());
        zlib.extend((!(inner.len() as u16)).to_le_bytes());
        zlib.extend(&inner);
        let mut bytes = V2_COMPRESSED_COOKIE.to_be_bytes().to_vec();
        bytes.extend((zlib.len() as u32).to_be_bytes());
        bytes.extend(&zlib);
        let error = read_histogram(&slot_of(&bytes))
            .expect_err("compressed")
            .to_string();
        assert!(error.contains("cookie 0x1c849314"), "{error}");
    }

    #[test]
    fn bounds_other_than_the_stages_are_refused() {
        // 1..=u64::MAX at 5 digits: a 50 MB histogram from a 40-byte header.
        let header = v2_header(V2_COOKIE, 0, 5, 1, u64::MAX);
        let error = read_histogram(&slot_of(&header))
            .expect_err("other bounds")
            .to_string();
        assert!(
            error.contains("bounds 1..=18446744073709551615 at 5 significant digits"),
            "{error}"
        );
    }

    #[test]
    fn a_zero_run_of_minus_2_pow_63_is_an_error_not_an_overflow() {
        // Zig-zag of u64::MAX is i64::MIN, which hdrhistogram negates (a panic where
        // overflow is checked).
        for lead in [0usize, 1, 3] {
            let mut payload = vec![0x02; lead];
            payload.extend([0xFF; 9]);
            let mut bytes = v2_header(V2_COOKIE, payload.len() as u32, 3, 1, HISTOGRAM_MAX_NS);
            bytes.extend(&payload);
            let error = read_histogram(&slot_of(&bytes))
                .expect_err("-2^63")
                .to_string();
            assert!(
                error.contains(&format!("payload byte {lead} decodes to -2^63")),
                "{error}"
            );
        }
        // Nine 0xFF bytes that straddle two varints are no -2^63.
        let mut payload = vec![0x80];
        payload.extend([0xFF; 9]);
        payload.push(0x01);
        let mut bytes = v2_header(V2_COOKIE, payload.len() as u32, 3, 1, HISTOGRAM_MAX_NS);
        bytes.extend(&payload);
        if let Err(error) = read_histogram(&slot_of(&bytes)) {
            assert!(!error.to_string().contains("-2^63"), "{error}");
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]

        #[test]
        fn arbitrary_slot_bytes_give_an_error_or_a_histogram(
            len in proptest::prop_oneof![0..=HISTOGRAM_SLOT_BYTES as u32, proptest::prelude::any::<u32>()],
            bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), HISTOGRAM_SLOT_BYTES),
        ) {
            let mut slot = slot_of(&bytes);
            slot.len = len;
            let _ = read_any(&slot);
        }

        #[test]
        fn arbitrary_v2_headers_and_payloads_give_an_error_or_a_histogram(
            compressed in proptest::prelude::any::<bool>(),
            payload_len in proptest::prop_oneof![0..5_000u32, proptest::prelude::any::<u32>()],
            digits in 0..8u32,
            low in proptest::prop_oneof![proptest::strategy::Just(1u64), 0..1_000u64, proptest::prelude::any::<u64>()],
            high in proptest::prop_oneof![proptest::strategy::Just(HISTOGRAM_MAX_NS), proptest::strategy::Just(u64::MAX), proptest::prelude::any::<u64>()],
            payload in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..200),
        ) {
            let cookie = if compressed { V2_COMPRESSED_COOKIE } else { V2_COOKIE };
            let mut bytes = v2_header(cookie, payload_len, digits, low, high);
            bytes.extend(&payload);
            let _ = read_any(&slot_of(&bytes));
        }

        #[test]
        fn mutated_histograms_give_an_error_or_a_histogram(
            values in proptest::collection::vec(1..=HISTOGRAM_MAX_NS, 1..300),
            edits in proptest::collection::vec((proptest::prelude::any::<u16>(), proptest::prelude::any::<u8>()), 1..8),
            cut in proptest::option::of(proptest::prelude::any::<u16>()),
        ) {
            let mut slot = valid_slot(&values);
            let len = slot.len as usize;
            for (at, byte) in edits {
                slot.bytes[at as usize % len] = byte;
            }
            if let Some(cut) = cut {
                slot.len = u32::from(cut) % (slot.len + 1);
            }
            let _ = read_any(&slot);
        }
    }
}
