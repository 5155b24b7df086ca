//! `sim samples`: labelled colour samples read from the simulator's rendered frames
//! with its ground truth, written as a [sample file](color_samples#file-format) for
//! `vision calibrate --samples FILE` (paper section 7.1: 35 samples a luminance level,
//! the paper's 1000 and 600 lux by default).
//!
//! The scene is the match configuration's: its field, robots, patterns and the first
//! of its cameras (size and height). Level `i` is match seed `101 + i` after `3 + 2 i`
//! seconds of play (see [`Venue::calibration`]), so the same levels and configuration
//! give the same file; at the defaults it is vision's built-in samples.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use field::camera::CameraModel;
use sim::calibration::Venue;
use stack::MatchConfig;

/// `sim samples` arguments.
#[derive(Debug, clap::Args)]
pub struct SamplesArgs {
    /// Luminance levels to render, lux; 35 samples at each, in this order.
    #[arg(
        long,
        value_name = "LUX",
        value_delimiter = ',',
        default_value = "1000,600"
    )]
    lux: Vec<f64>,
    /// The sample file to write (`r g b class` lines).
    #[arg(long, short, value_name = "FILE")]
    output: PathBuf,
    /// Match configuration (TOML): field, camera, robots and patterns; by default the
    /// built-in one.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// No progress, only errors.
    #[arg(long, short)]
    quiet: bool,
}

/// Runs the command; errors are printed with their causes.
pub fn run(args: &SamplesArgs) -> ExitCode {
    match samples(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("sim samples: {error:#}");
            ExitCode::FAILURE
        }
    }
}

fn samples(args: &SamplesArgs) -> Result<()> {
    let say = |line: &str| {
        if !args.quiet {
            eprintln!("{line}");
        }
    };
    if args.lux.is_empty() {
        bail!("--lux needs at least one level");
    }
    if let Some(lux) = args
        .lux
        .iter()
        .find(|l| !(l.is_finite() && (1.0..=1e5).contains(*l)))
    {
        bail!("--lux {lux} is outside 1..=100000");
    }
    let config = match &args.config {
        Some(path) => MatchConfig::load(path)?,
        None => MatchConfig::default(),
    };
    let camera = &config.camera;
    let field = config.field.field();
    let Some(camera) = CameraModel::layout(
        &field,
        camera.count,
        camera.width,
        camera.height,
        camera.height_m,
    )
    .into_iter()
    .next() else {
        bail!("the configuration describes no camera");
    };
    let venue = Venue {
        field,
        robot: config.robot.clone(),
        camera,
        patterns: config.game.patterns.table(),
    };
    let levels = args
        .lux
        .iter()
        .map(|l| format!("{l}"))
        .collect::<Vec<_>>()
        .join(", ");
    say(&format!(
        "simulating a {} x {} camera at {levels} lux",
        venue.camera.width, venue.camera.height
    ));
    let samples = venue.calibration(&args.lux, |i, lux, count| {
        say(&format!(
            "level {} of {}: {count} samples at {lux} lux",
            i + 1,
            args.lux.len()
        ));
    });
    let comment =
        format!("sim samples: 35 samples a level at {levels} lux, in that order (r g b class)");
    color_samples::write_samples(&args.output, &samples, &comment)?;
    say(&format!(
        "wrote {} samples to {}; train on them with `vision calibrate --samples {}`",
        samples.len(),
        args.output.display(),
        args.output.display()
    ));
    Ok(())
}
