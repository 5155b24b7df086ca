//! Garbage in: decoding random and truncated bytes returns `Err` (or, where
//! the bytes happen to be a valid message, `Ok`) and never panics.

use ssl_proto::Message;
use ssl_proto::grsim::GrSimPacket;
use ssl_proto::referee::Referee;
use ssl_proto::simulation::RobotControl;
use ssl_proto::vision::SslWrapperPacket;

mod common;
use common::{GRSIM, REFEREE, ROBOT_CONTROL, WRAPPER, boundaries, join};

/// xorshift64: a tiny seeded pseudo-random generator.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
}

/// Decodes `bytes` as every top-level message; returns how many decoders
/// returned `Err`.
fn errors_decoding(bytes: &[u8]) -> usize {
    [
        SslWrapperPacket::decode(bytes).is_err(),
        Referee::decode(bytes).is_err(),
        GrSimPacket::decode(bytes).is_err(),
        RobotControl::decode(bytes).is_err(),
    ]
    .into_iter()
    .filter(|&e| e)
    .count()
}

#[test]
fn random_bytes_are_rejected_without_panicking() {
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let mut decodes = 0;
    let mut errors = 0;
    for _ in 0..4000 {
        let len = 8 + (rng.next() % 120) as usize;
        let bytes: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
        errors += errors_decoding(&bytes);
        decodes += 4;
    }
    // A random string of 8 or more bytes almost never parses: a field number
    // 0, a wire type 6 or 7, a length past the end or a wire type that does
    // not match the field is an error.
    assert!(
        errors * 100 >= decodes * 95,
        "only {errors} of {decodes} random decodes failed"
    );
}

#[test]
fn flipped_bytes_of_valid_packets_never_panic() {
    let mut rng = XorShift(42);
    for message in [WRAPPER, REFEREE, ROBOT_CONTROL, GRSIM] {
        let valid = join(message);
        for _ in 0..1000 {
            let mut bytes = valid.clone();
            for _ in 0..1 + rng.next() % 3 {
                let at = (rng.next() % bytes.len() as u64) as usize;
                bytes[at] = rng.next() as u8;
            }
            errors_decoding(&bytes);
        }
    }
}

/// Every cut of a valid message decodes `Ok` exactly at a top-level field
/// boundary and is `Err` everywhere else.
fn check_truncations<M: Message + Default + std::fmt::Debug>(chunks: &[&[u8]]) {
    let bytes = join(chunks);
    let whole_fields = boundaries(chunks);
    for cut in 0..=bytes.len() {
        let result = M::decode(&bytes[..cut]);
        assert_eq!(
            result.is_ok(),
            whole_fields.contains(&cut),
            "cut at {cut} of {}: {result:?}",
            bytes.len()
        );
    }
}

#[test]
fn truncated_packets_are_errors() {
    check_truncations::<SslWrapperPacket>(WRAPPER);
    check_truncations::<Referee>(REFEREE);
    check_truncations::<RobotControl>(ROBOT_CONTROL);
    check_truncations::<GrSimPacket>(GRSIM);
}
