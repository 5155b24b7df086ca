//! The built-in calibration, which the stage uses when the match configuration names
//! no colour table (`[vision] color_table`): an RGB table for the built-in simulator's
//! camera, committed in `services/vision/calibration/` with the samples it was made
//! from.
//!
//! The samples follow the paper's protocol (section 7.1): 35 at 1000 lux and 35 at
//! 600 lux, read from simulator frames with the simulator's ground truth by
//! `sim samples --lux 1000,600 --output builtin-samples.txt` (the default match
//! configuration). The table is what `vision calibrate --samples builtin-samples.txt`
//! bakes from them with the default training settings (seeded, so reproducible; a
//! test checks it). It is committed rather than trained at start
//! because training and baking take about 0.3 s, three times what a hot restart may
//! take; loading it takes well under a millisecond.
//!
//! At a real venue the built-in table is of no use: calibrate the camera there
//! (`vision calibrate --samples FILE --output FILE`) and name the file in the match
//! configuration.

use color_samples::{Sample, SampleError, parse_samples};

use crate::table::{ColorTable, TableError, TableKind};

/// The samples the built-in table was trained on, in the
/// [sample file format](color_samples#file-format).
pub const SAMPLES: &str = include_str!("../calibration/builtin-samples.txt");

/// The built-in table's file, in the [table file format](crate::table).
pub const TABLE_FILE: &[u8] = include_bytes!("../calibration/builtin-rgb.table");

/// The kind of the built-in table.
pub const KIND: TableKind = TableKind::Rgb;

/// The built-in table.
pub fn table() -> Result<ColorTable, TableError> {
    ColorTable::from_bytes_of_kind(TABLE_FILE, KIND)
}

/// The samples the built-in table was trained on.
pub fn samples() -> Result<Vec<Sample>, SampleError> {
    parse_samples(SAMPLES)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Mlp, TrainConfig};

    #[test]
    fn the_table_is_what_the_samples_train() {
        let samples = samples().expect("committed samples parse");
        assert_eq!(samples.len(), 70, "35 at 1000 lux and 35 at 600 lux");
        let network = Mlp::train(&samples, &TrainConfig::default(), |_, _| {}).expect("trains");
        let table = table().expect("committed table loads");
        assert_eq!(table, ColorTable::bake(&network, KIND));
    }
}
