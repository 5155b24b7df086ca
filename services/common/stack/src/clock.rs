//! The one clock of the pipeline: `CLOCK_MONOTONIC` in nanoseconds, comparable across
//! the processes of one machine (`std::time::Instant` is the same clock, but opaque).

use nix::time::{ClockId, clock_gettime};

/// Now, in `CLOCK_MONOTONIC` nanoseconds.
pub fn monotonic_ns() -> u64 {
    // CLOCK_MONOTONIC always exists on Linux; clock_gettime cannot fail for it.
    clock_gettime(ClockId::CLOCK_MONOTONIC).map_or(0, |now| {
        now.tv_sec() as u64 * 1_000_000_000 + now.tv_nsec() as u64
    })
}

/// Now, in unix time microseconds (the league's protocols stamp packets with it).
pub fn unix_us() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |since| since.as_micros() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_clock_advances() {
        let before = monotonic_ns();
        std::thread::sleep(std::time::Duration::from_millis(2));
        let after = monotonic_ns();
        assert!(after >= before + 2_000_000, "{before} -> {after}");
    }
}
