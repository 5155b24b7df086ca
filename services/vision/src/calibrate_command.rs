//! `vision calibrate`: labelled samples to a trained network to a colour table file
//! (paper sections 3.1 and 7.1).
//!
//! The samples come from a file in the [documented format](color_samples#file-format):
//! a team labels pixels of its own camera, or `sim samples` writes them from the
//! built-in simulator's frames with its ground truth (vision never links the
//! simulator). The table is written next to its destination and renamed over it, so a
//! stage (re)starting meanwhile reads the old table or the new one, never half of one;
//! then it is read back and checked. Deploy it with `supervisor restart vision`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use clap::builder::StyledStr;
use clap::error::{ContextKind, ContextValue, ErrorKind};
use color_samples::read_samples;
use stack::config::MatchConfig;
use vision::{ColorClass, ColorTable, Mlp, Sample, TableKind, TrainConfig, VisionConfig};

/// Where simulated samples come from now.
const SIMULATED_SAMPLES: &str = "for samples from the simulator's frames, run `sim samples --lux 1000,600 \
     --output FILE` and then `vision calibrate --samples FILE`";

/// Options `vision calibrate` had when it simulated on its own.
const SIMULATION_OPTIONS: [&str; 3] = ["--simulate", "--lux", "--save-samples"];

/// Adds a pointer to `sim samples` to a command-line error about calibrating without
/// a sample file: an option of the old simulation, or no `--samples`.
pub fn explain(error: &mut clap::Error) {
    let about = |kind| match error.get(kind) {
        Some(ContextValue::String(arg)) => arg.clone(),
        Some(ContextValue::Strings(args)) => args.join(" "),
        _ => String::new(),
    };
    let invalid = about(ContextKind::InvalidArg);
    let relevant = match error.kind() {
        ErrorKind::UnknownArgument => SIMULATION_OPTIONS
            .iter()
            .any(|option| invalid.split('=').next() == Some(option)),
        ErrorKind::MissingRequiredArgument => invalid.contains("--samples"),
        _ => false,
    };
    if relevant {
        error.insert(
            ContextKind::Suggested,
            ContextValue::StyledStrs(vec![StyledStr::from(SIMULATED_SAMPLES)]),
        );
    }
}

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
pub struct CalibrateArgs {
    /// Labelled samples: one `r g b class` a line (classes orange, yellow, blue,
    /// green, pink, cyan, background; `#` comments). Label your own camera's pixels,
    /// or let `sim samples --output FILE` read them from the simulator's frames.
    #[arg(long, value_name = "FILE")]
    samples: PathBuf,
    /// Where to write the table; by default the configuration's `vision.color_table`.
    #[arg(long, short, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Kind of table; by default the configuration's `vision.table_kind`.
    #[arg(long, value_enum)]
    kind: Option<KindArg>,
    /// Match configuration (TOML): its `[vision]` section.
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

    let samples = read_samples(&args.samples)?;
    say(&format!(
        "read {} samples from {}",
        samples.len(),
        args.samples.display()
    ));
    if samples.is_empty() {
        bail!(
            "no samples to train on in {} ({SIMULATED_SAMPLES})",
            args.samples.display()
        );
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
