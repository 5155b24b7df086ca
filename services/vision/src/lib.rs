//! Vision: camera pixels to detections of the ball and both teams' robots, after the
//! RoboFEI paper's section 3. The library has no IPC; the stage binary feeds it frames.
//!
//! The pipeline, one module a step:
//!
//! 1. [`mlp`]: a 3-20-7 sigmoid network classifies HSV colours into the seven
//!    [`ColorClass`]es, trained by back-propagation on a few dozen labelled
//!    [`Sample`]s (section 3.1; 35 at 1000 lux and 35 at 600 lux in section 7.1) read
//!    from a [sample file](color_samples#file-format).
//! 2. [`table`]: the network is far too slow per pixel, so it is baked into a
//!    [`ColorTable`]: the paper's 360 x 100 x 100 HSV table, or (default) one indexed by
//!    RGB at 6 bits a channel, 256 KiB, one load a pixel.
//! 3. [`blobs`]: classify and run-length encode each row, join runs by union-find,
//!    take area, bounding box and centroid of each [`Blob`] (section 3.2, CMVision).
//!    [`reference`](mod@reference) is a flood fill to check it against.
//! 4. [`butterfly`]: butterfly patterns around team-colour blobs give each robot's id,
//!    heading and centre (section 3.3).
//! 5. [`heuristics`]: the minimum-change Gaussian kernel and best matching pick which
//!    candidates become objects, one per team and id (section 3.3).
//! 6. [`pipeline`]: [`Vision`] runs it all on a [`CameraFrame`](ipc_types::CameraFrame)
//!    into a [`DetectionFrame`](ipc_types::DetectionFrame), configured by
//!    [`VisionConfig`] (the `[vision]` section of the match configuration).
//!
//! Around the pipeline: [`builtin`] is the committed calibration the stage uses when
//! the match configuration names no table; [`ssl_output`] encodes detections as
//! ssl-vision's `SSL_WrapperPacket`s for the stage's standard output.
//!
//! Vision never sees the simulator's truth and does not link the simulator: samples
//! reach it only as a file, labelled by a team at its own camera or written from
//! rendered frames with the ground truth by `sim samples` (`sim::calibration`). Only
//! this crate's tests and the benchmarks use the simulator, to render frames and judge
//! detections against the truth.
//!
//! The binary is the stage (`vision --prefix P --config match.toml`, started by the
//! supervisor) and the calibration tool: `vision calibrate --samples FILE --output
//! TABLE` trains the network, bakes the table and writes it; the stage loads
//! `[vision] color_table` at start, so `supervisor restart vision` deploys a new one.
//! A table file that cannot be read stops the stage with an error naming the file and
//! the problem.
//!
//! Calibrating and running, as a library:
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use std::path::Path;
//! use vision::{ColorTable, Mlp, TableKind, TrainConfig, Vision, VisionConfig};
//!
//! // Once: samples (`r g b class` lines) to a network to a table file.
//! let samples = color_samples::read_samples(Path::new("samples.txt"))?;
//! let network = Mlp::train(&samples, &TrainConfig::default(), |epoch, error| {
//!     println!("epoch {epoch}: {error}");
//! })?;
//! ColorTable::bake(&network, TableKind::Rgb).write(Path::new("rgb.table"))?;
//!
//! // In the stage: load the table and process every frame.
//! let config = VisionConfig {
//!     color_table: Some("rgb.table".into()),
//!     ..VisionConfig::default()
//! };
//! let table = config.load_table()?.ok_or("no colour table configured")?;
//! let field = field::FieldConfig::default().field();
//! let cameras = field::camera::CameraModel::layout(&field, 1, 1280, 1024, 4.0);
//! let robot = robot_model::RobotModel::default();
//! let mut vision = Vision::new(
//!     &config,
//!     table,
//!     cameras,
//!     patterns::PatternTable::paper(),
//!     &robot,
//!     &field,
//! )?;
//! let frame = bytemuck::zeroed_box::<ipc_types::CameraFrame>();
//! let mut detections: ipc_types::DetectionFrame = bytemuck::Zeroable::zeroed();
//! let times = vision.process(&frame, 0, &mut detections)?;
//! println!("{} ns", times.total_ns);
//! # Ok(())
//! # }
//! ```

pub mod blobs;
pub mod builtin;
pub mod butterfly;
pub mod color;
pub mod error;
pub mod heuristics;
pub mod mlp;
pub mod pipeline;
pub mod reference;
pub mod ssl_output;
pub mod table;

pub use blobs::{Blob, BlobDetector, BoundingBox, Run};
pub use butterfly::{ButterflyDetector, Candidate, MatchKind};
pub use color::Hsv;
pub use color_samples::{ColorClass, Sample, SampleError};
pub use error::VisionError;
pub use mlp::{Mlp, TrainConfig, TrainError};
pub use pipeline::{ConfigError, PhaseTimes, SetupError, Vision, VisionConfig};
pub use table::{ColorTable, TableError, TableKind};
