//! The paper's calibration end to end (section 7.1), as a `vision calibrate` command
//! would do it: `cargo run --release -p vision --example calibrate -- [DIR]`.
//!
//! Takes 35 labelled samples from a simulated frame at 1000 lux and 35 at 600 lux,
//! writes them as a sample file, reads the file back, trains the network, bakes an
//! RGB table, writes it and loads it again. A real camera would take the same steps
//! with points an operator placed (robots at known poses, carpet, lines).

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::PathBuf;

use vision::samples::{read_samples, write_samples};
use vision::{ColorTable, Mlp, TableKind, TrainConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "/tmp".into()));
    let mut samples = common::calibration_samples(101, 3.0, 1000.0);
    samples.extend(common::calibration_samples(102, 5.0, 600.0));
    let sample_path = dir.join("vision-samples.txt");
    write_samples(
        &sample_path,
        &samples,
        "35 samples at 1000 lux, then 35 at 600 lux (r g b class)",
    )?;
    println!(
        "wrote {} samples to {}",
        samples.len(),
        sample_path.display()
    );

    let samples = read_samples(&sample_path)?;
    let config = TrainConfig::default();
    let network = Mlp::train(&samples, &config, |epoch, error| {
        if epoch % 500 == 0 {
            println!("epoch {epoch:>5}: mean squared error {error:.6}");
        }
    })?;
    println!(
        "training accuracy {:.1} %",
        network.accuracy(&samples) * 100.0
    );

    let table = ColorTable::bake(&network, TableKind::Rgb);
    let table_path = dir.join("vision-rgb.table");
    table.write(&table_path)?;
    let loaded = ColorTable::read(&table_path, TableKind::Rgb)?;
    assert_eq!(loaded, table);
    println!("wrote {} ({:?})", table_path.display(), loaded);
    Ok(())
}
