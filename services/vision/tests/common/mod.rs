//! Shared by the integration tests: a self-play match in the simulator, its camera,
//! the truth that only the tests see, and the paper's calibration (section 7.1: 35
//! samples at 1000 lux and 35 at 600 lux) done once per test binary.

#![allow(dead_code)]

use std::sync::OnceLock;

pub use sim::calibration::*;
use vision::{ColorTable, Mlp, Sample, TableKind, TrainConfig};

/// The paper's protocol: 35 samples at 1000 lux and 35 at 600 lux (section 7.1), from
/// two moments of a match.
pub fn paper_samples() -> &'static [Sample] {
    static SAMPLES: OnceLock<Vec<Sample>> = OnceLock::new();
    SAMPLES.get_or_init(|| Venue::default().calibration(&PAPER_LEVELS_LUX, |_, _, _| {}))
}

/// The network trained on [`paper_samples`].
pub fn network() -> &'static Mlp {
    static NETWORK: OnceLock<Mlp> = OnceLock::new();
    NETWORK.get_or_init(|| {
        Mlp::train(paper_samples(), &TrainConfig::default(), |_, _| {}).expect("trains")
    })
}

/// The network's table of `kind`.
pub fn table(kind: TableKind) -> &'static ColorTable {
    static RGB: OnceLock<ColorTable> = OnceLock::new();
    static HSV: OnceLock<ColorTable> = OnceLock::new();
    let cell = match kind {
        TableKind::Rgb => &RGB,
        TableKind::Hsv => &HSV,
    };
    cell.get_or_init(|| ColorTable::bake(network(), kind))
}
