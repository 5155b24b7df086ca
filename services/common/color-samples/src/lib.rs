//! The seven colour classes of the paper's classifier (section 3.1: six colours of
//! interest and the background) and labelled colour samples: what the classifier
//! learns from (section 7.1: 70 samples from the live image, 35 at 1000 lux and 35 at
//! 600 lux), and the text file a team keeps them in.
//!
//! A crate of its own because two stages meet here and must not meet anywhere else:
//! the simulator writes samples read from its frames with its ground truth (`sim
//! samples`), a team writes them by labelling its own camera's pixels, and vision
//! learns from the file (`vision calibrate --samples FILE`) without linking the
//! simulator. So a real camera is calibrated with the same tools as the simulated one.
//!
//! # File format
//!
//! UTF-8 text, one sample a line: the pixel's red, green and blue (each a whole
//! number 0..=255) and its class name (`orange`, `yellow`, `blue`, `green`, `pink`,
//! `cyan` or `background`, any case), separated by spaces or tabs. A `#` starts a
//! comment that runs to the end of the line; blank lines are ignored.
//!
//! ```text
//! # ball at 1000 lux
//! 235 102 15 orange
//! 51 107 56 background   # carpet
//! ```

use std::fmt::{self, Write as _};
use std::path::Path;
use std::str::FromStr;

/// What a pixel is, as the classifier sees it. The discriminant is the byte a colour
/// table stores and the index of the network's output.
#[repr(u8)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ColorClass {
    /// The ball.
    Orange = 0,
    /// The yellow team's centre dot.
    Yellow = 1,
    /// The blue team's centre dot.
    Blue = 2,
    /// A green identification dot.
    Green = 3,
    /// A pink identification dot.
    Pink = 4,
    /// Cyan, a colour of interest in the paper that today's patterns do not use.
    Cyan = 5,
    /// Anything else: carpet, lines, robot tops, walls.
    #[default]
    Background = 6,
}

impl ColorClass {
    /// Number of classes.
    pub const COUNT: usize = 7;

    /// Every class, in discriminant order.
    pub const ALL: [Self; Self::COUNT] = [
        Self::Orange,
        Self::Yellow,
        Self::Blue,
        Self::Green,
        Self::Pink,
        Self::Cyan,
        Self::Background,
    ];

    /// The class stored as `byte`, or `None` for a byte that is no class.
    pub fn from_index(byte: u8) -> Option<Self> {
        Self::ALL.get(usize::from(byte)).copied()
    }

    /// The byte a colour table stores for this class.
    pub fn index(self) -> u8 {
        self as u8
    }

    /// The class's name in sample files: lower case.
    pub fn name(self) -> &'static str {
        match self {
            Self::Orange => "orange",
            Self::Yellow => "yellow",
            Self::Blue => "blue",
            Self::Green => "green",
            Self::Pink => "pink",
            Self::Cyan => "cyan",
            Self::Background => "background",
        }
    }
}

impl fmt::Display for ColorClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is no colour class.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown colour class {0:?} (expected one of orange, yellow, blue, green, pink, cyan, background)"
)]
pub struct UnknownClass(pub String);

impl FromStr for ColorClass {
    type Err = UnknownClass;

    /// Reads a class name as [`ColorClass::name`] writes it, in any case.
    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|class| class.name().eq_ignore_ascii_case(name))
            .ok_or_else(|| UnknownClass(name.to_owned()))
    }
}

/// One pixel and what it shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sample {
    /// The pixel, 8-bit RGB.
    pub rgb: [u8; 3],
    /// What it is.
    pub class: ColorClass,
}

/// Why a sample file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    /// A line does not hold a sample.
    #[error("sample line {line}: {problem}")]
    Line {
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// The file could not be read or written.
    #[error("sample file {path}")]
    Io {
        /// The file.
        path: String,
        /// What the system said.
        source: std::io::Error,
    },
}

/// Reads samples in the [file format](crate#file-format); errors name the line and
/// the problem.
pub fn parse_samples(text: &str) -> Result<Vec<Sample>, SampleError> {
    let mut samples = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let content = line.split('#').next().unwrap_or_default().trim();
        if content.is_empty() {
            continue;
        }
        let error = |problem: String| SampleError::Line {
            line: index + 1,
            problem,
        };
        let fields: Vec<&str> = content.split_whitespace().collect();
        let [r, g, b, class] = fields[..] else {
            return Err(error(format!(
                "expected `r g b class`, found {} field(s) in {content:?}",
                fields.len()
            )));
        };
        let mut rgb = [0u8; 3];
        for ((slot, text), channel) in rgb.iter_mut().zip([r, g, b]).zip(["red", "green", "blue"]) {
            *slot = text.parse().map_err(|_| {
                error(format!(
                    "{channel} value {text:?} is not a whole number 0..=255"
                ))
            })?;
        }
        let class = class.parse().map_err(|e| error(format!("{e}")))?;
        samples.push(Sample { rgb, class });
    }
    Ok(samples)
}

/// Writes samples in the [file format](crate#file-format), one a line, after a
/// comment line `# comment` if `comment` is not empty.
pub fn format_samples(samples: &[Sample], comment: &str) -> String {
    let mut text = String::new();
    for line in comment.lines() {
        let _ = writeln!(text, "# {line}");
    }
    for sample in samples {
        let [r, g, b] = sample.rgb;
        let _ = writeln!(text, "{r} {g} {b} {}", sample.class);
    }
    text
}

/// Reads a sample file.
pub fn read_samples(path: &Path) -> Result<Vec<Sample>, SampleError> {
    let text = std::fs::read_to_string(path).map_err(|source| SampleError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_samples(&text)
}

/// Writes a sample file (see [`format_samples`]).
pub fn write_samples(path: &Path, samples: &[Sample], comment: &str) -> Result<(), SampleError> {
    std::fs::write(path, format_samples(samples, comment)).map_err(|source| SampleError::Io {
        path: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_round_trip_through_bytes_and_names() {
        for (i, class) in ColorClass::ALL.into_iter().enumerate() {
            assert_eq!(usize::from(class.index()), i);
            assert_eq!(ColorClass::from_index(class.index()), Some(class));
            assert_eq!(class.name().parse(), Ok(class));
            assert_eq!(class.to_string().to_uppercase().parse(), Ok(class));
        }
        assert_eq!(ColorClass::from_index(7), None);
        let error = "purple".parse::<ColorClass>().expect_err("no such class");
        assert!(error.to_string().contains("purple"), "{error}");
    }

    #[test]
    fn reads_what_it_writes() {
        let samples = vec![
            Sample {
                rgb: [235, 102, 15],
                class: ColorClass::Orange,
            },
            Sample {
                rgb: [0, 255, 7],
                class: ColorClass::Background,
            },
        ];
        let text = format_samples(&samples, "two samples\nat 1000 lux");
        assert!(text.starts_with("# two samples\n# at 1000 lux\n"), "{text}");
        assert_eq!(parse_samples(&text).expect("valid"), samples);
    }

    #[test]
    fn comments_blank_lines_and_case() {
        let text = "\n# header\n  12 34 56\tPink  # a dot\n\n7 8 9 CYAN\n";
        let samples = parse_samples(text).expect("valid");
        assert_eq!(samples.len(), 2);
        assert_eq!(samples[0].rgb, [12, 34, 56]);
        assert_eq!(samples[0].class, ColorClass::Pink);
        assert_eq!(samples[1].class, ColorClass::Cyan);
    }

    #[test]
    fn errors_name_the_line_and_the_problem() {
        let cases = [
            ("1 2 3 orange\n1 2 orange\n", "line 2", "3 field"),
            ("# c\n\n1 2 256 blue\n", "line 3", "blue value \"256\""),
            ("-1 2 3 blue\n", "line 1", "red value \"-1\""),
            ("1 x 3 blue\n", "line 1", "green value \"x\""),
            ("1 2 3 purple\n", "line 1", "\"purple\""),
            ("1 2 3 blue extra\n", "line 1", "5 field"),
        ];
        for (text, line, problem) in cases {
            let error = parse_samples(text).expect_err(text).to_string();
            assert!(error.contains(line) && error.contains(problem), "{error}");
        }
    }

    #[test]
    fn missing_file_is_named() {
        let error = read_samples(Path::new("/nonexistent/samples.txt")).expect_err("missing");
        assert!(
            error.to_string().contains("/nonexistent/samples.txt"),
            "{error}"
        );
    }
}
