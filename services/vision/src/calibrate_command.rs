//! `vision calibrate`: labelled samples to a trained network to a colour table file
//! (paper sections 3.1 and 7.1).
//!
//! The samples come from a file in the [documented format](vision::samples) (a team
//! labels pixels of its own camera), or, with `--simulate`, from the built-in
//! simulator's frames with its ground truth (35 samples a luminance level, the paper's
//! 1000 and 600 lux by default). The table is written next to its destination and
//! renamed over it, so a stage (re)starting meanwhile reads the old table or the new
//! one, never half of one; then it is read back and checked. Deploy it with
//! `supervisor restart vision`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use stack::config::MatchConfig;
use vision::samples::{read_samples, write_samples};
use vision::{ColorClass, ColorTable, Mlp, Sample, TableKind, TrainConfig, VisionConfig};

/// Which table to bake.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum KindArg {
    /// Indexed by RGB, 6 bits a channel (256 KiB, one load a pixel).
    Rgb,
    /// The paper's 360 x 100 x 100 HSV table (3.6 MB).
    Hsv,
}

impl From<KindArg> for TableKind {
    fn from(kind: KindArg) -> Self {
        match kind {
            KindArg::Rgb => Self::Rgb,
            KindArg::Hsv => Self::Hsv,
        }
    }
}

/// `vision calibrate` arguments.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["samples", "simulate"])))]
pub struct CalibrateArgs {
    /// Labelled samples: one `r g b class` a line (classes orange, yellow, blue,
    /// green, pink, cyan, background; `#` comments).
    #[arg(long, value_name = "FILE")]
    samples: Option<PathBuf>,
    /// Take the samples from the built-in simulator's frames with its ground truth
    /// (the match configuration's field, camera, robots and patterns).
    #[arg(long)]
    simulate: bool,
    /// Luminance levels to simulate, lux; 35 samples at each.
    #[arg(
        long,
        value_name = "LUX",
        value_delimiter = ',',
        default_value = "1000,600"
    )]
    lux: Vec<f64>,
    /// Also write the simulated samples to this file (the sample format).
    #[arg(long, value_name = "FILE", requires = "simulate")]
    save_samples: Option<PathBuf>,
    /// Where to write the table; by default the configuration's `vision.color_table`.
    #[arg(long, short, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Kind of table; by default the configuration's `vision.table_kind`.
    #[arg(long, value_enum)]
    kind: Option<KindArg>,
    /// Match configuration (TOML): field, camera and `[vision]`.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Training epochs.
    #[arg(long)]
    epochs: Option<u32>,
    /// Seed of the initial weights and the sample order.
    #[arg(long)]
    seed: Option<u64>,
    /// No progress, only errors.
    #[arg(long, short)]
    quiet: bool,
}

/// Runs the command; errors are printed with their causes.
pub fn run(args: &CalibrateArgs) -> ExitCode {
    match calibrate(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("vision calibrate: {error:#}");
            ExitCode::FAILURE
        }
    }
}

fn calibrate(args: &CalibrateArgs) -> Result<()> {
    let started = Instant::now();
    let say = |line: &str| {
        if !args.quiet {
            println!("{line}");
        }
    };
    let config = match &args.config {
        Some(path) => MatchConfig::load(path)?,
        None => MatchConfig::default(),
    };
    let settings: VisionConfig = config.section("vision")?;
    let kind = args.kind.map_or(settings.table_kind, TableKind::from);
    let Some(output) = args.output.as_ref().or(settings.color_table.as_ref()) else {
        bail!("no table file: give --output FILE or set vision.color_table in --config");
    };

    let samples = match &args.samples {
        Some(path) => {
            let samples = read_samples(path)?;
            say(&format!(
                "read {} samples from {}",
                samples.len(),
                path.display()
            ));
            samples
        }
        None => simulate(args, &config, &say)?,
    };
    if samples.is_empty() {
        bail!("no samples to train on");
    }
    say(&format!("samples by class: {}", class_counts(&samples)));

    let defaults = TrainConfig::default();
    let train = TrainConfig {
        epochs: args.epochs.unwrap_or(defaults.epochs),
        seed: args.seed.unwrap_or(defaults.seed),
        ..defaults
    };
    let every = (train.epochs / 10).max(1);
    let network = Mlp::train(&samples, &train, |epoch, error| {
        if epoch % every == 0 || epoch == train.epochs {
            say(&format!(
                "epoch {epoch:>6} of {}: mean squared error {error:.6}",
                train.epochs
            ));
        }
    })?;
    say(&format!(
        "accuracy on the samples: {:.1} %",
        network.accuracy(&samples) * 100.0
    ));

    let baking = Instant::now();
    let table = ColorTable::bake(&network, kind);
    say(&format!(
        "baked the {kind} table ({} bins) in {:.0} ms",
        kind.bin_count(),
        baking.elapsed().as_secs_f64() * 1e3
    ));
    write_table(&table, output)?;
    let loaded = ColorTable::read(output, kind)
        .with_context(|| format!("reading back {}", output.display()))?;
    if loaded != table {
        bail!(
            "{} does not read back as the table written",
            output.display()
        );
    }
    let disagree = samples
        .iter()
        .filter(|s| table.classify(s.rgb) != network.classify(ColorTable::bin_center(kind, s.rgb)))
        .count();
    if disagree > 0 {
        bail!("the table disagrees with the network on {disagree} samples");
    }
    say(&format!(
        "wrote {} in {:.1} s; deploy it with `supervisor restart vision`",
        output.display(),
        started.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// Samples from the simulator at the requested levels.
#[cfg(feature = "simulator")]
fn simulate(args: &CalibrateArgs, config: &MatchConfig, say: &dyn Fn(&str)) -> Result<Vec<Sample>> {
    use vision::simulated::Venue;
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
    let camera = &config.camera;
    let field = config.field.field();
    let Some(camera) = field::camera::CameraModel::layout(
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
    say(&format!(
        "simulating a {} x {} camera at {} lux",
        venue.camera.width,
        venue.camera.height,
        args.lux
            .iter()
            .map(|l| format!("{l}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    let samples = venue.calibration(&args.lux, |i, lux, count| {
        say(&format!(
            "level {} of {}: {count} samples at {lux} lux",
            i + 1,
            args.lux.len()
        ));
    });
    if let Some(path) = &args.save_samples {
        let levels: Vec<String> = args.lux.iter().map(|l| format!("{l}")).collect();
        let comment = format!(
            "vision calibrate --simulate: 35 samples a level at {} lux, in that order (r g b class)",
            levels.join(", ")
        );
        write_samples(path, &samples, &comment)?;
        say(&format!("wrote the samples to {}", path.display()));
    }
    Ok(samples)
}

#[cfg(not(feature = "simulator"))]
fn simulate(_: &CalibrateArgs, _: &MatchConfig, _: &dyn Fn(&str)) -> Result<Vec<Sample>> {
    bail!("--simulate needs vision built with the `simulator` feature")
}

/// "orange 10, yellow 10, ...".
fn class_counts(samples: &[Sample]) -> String {
    let mut counts = [0usize; ColorClass::COUNT];
    for sample in samples {
        counts[sample.class.index() as usize] += 1;
    }
    ColorClass::ALL
        .iter()
        .zip(counts)
        .map(|(class, n)| format!("{class} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Writes `table` to a temporary file beside `path` and renames it over `path`.
fn write_table(table: &ColorTable, path: &Path) -> Result<()> {
    let mut name = path
        .file_name()
        .with_context(|| format!("{} is not a file name", path.display()))?
        .to_os_string();
    name.push(".partial");
    let partial = path.with_file_name(name);
    table.write(&partial)?;
    std::fs::rename(&partial, path)
        .with_context(|| format!("renaming {} to {}", partial.display(), path.display()))
}
